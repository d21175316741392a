// A shot in the web page: `anamorph export-web --path` gives the page a play button and a scrubber that
// fly its camera along the path's frames with the field live. Headless Chromium (SwiftShader WebGL2)
// opens the export from a local HTTP server; frames of the page are compared with `anamorph shot`'s
// frames from the same cameras (same statistical tolerances and green background as
// test_export_web.mjs, whose header says why).
//
//   node test_web_shot.mjs --anamorph BIN --web WEB_DIR --work WORK_DIR
//
// Exit 0: passed; 1: failed; 77 (ctest SKIP_RETURN_CODE): web/node_modules is absent or Chromium cannot
// start (a failure under ANAMORPH_REQUIRE_ALL=1).
import { existsSync, readFileSync, writeFileSync } from "node:fs";
import path from "node:path";
import { readPng } from "./png.mjs";
import { BG_ARG, SIZE, agrees, browserTest } from "./harness.mjs";
import { compare, fmt } from "./web_util.mjs";

const { check, work, anamorph, run } = browserTest("web_shot");

run(async (browser, site) => {
  // The demo bunny with one layer: the ears pulled apart at the front view (the README's first edit).
  const project = path.join(work, "bun.anamorph.json");
  writeFileSync(path.join(work, "ears.json"), JSON.stringify({ handles: [
    { at: [162, 51], translate: [-40, -30] }, { at: [238, 51], translate: [40, -30] },
    { at: [200, 285] }, { at: [168, 349] }, { at: [232, 349] }, { at: [200, 210] },
  ] }));
  anamorph(["new", "demo:20000", "-o", project]);
  anamorph(["edit", project, "--add-layer", "--view", "0,10", "--width", "20,20", "--handles", path.join(work, "ears.json"), "--name", "ears"]);
  // A path that starts at the layer's key view and swings round to the side: view keys (our orbit) and
  // a free look-at key, 4 fps over 2 s (frames 0 … 8); frame 3 lies between keys.
  const pathFile = path.join(work, "swing.json");
  writeFileSync(pathFile, JSON.stringify({ fps: 4, keys: [
    { t: 0, view: [0, 10] },
    { t: 1, view: [35, 12] },
    { t: 2, view: [90, 5], fov: 40 },
  ] }));
  const exp = path.join(work, "exp");
  const r = anamorph(["export-web", project, "-o", exp, "--size", `${SIZE}x${SIZE}`, "--path", pathFile]);
  const manifest = JSON.parse(readFileSync(path.join(exp, "field.json"), "utf8"));
  check(manifest.shot && manifest.shot.frames.length === 9 && manifest.shot.fps === 4,
    `export-web --path puts the path's 9 frames in field.json (${r.out.trim()})`);
  const bad = anamorph(["export-web", project, "-o", path.join(work, "exp_bad"), "--path", path.join(work, "missing.json")], { mayFail: true });
  check(bad.code !== 0 && /missing\.json/.test(bad.out) && !existsSync(path.join(work, "exp_bad")),
    `a missing path file is one error naming it, and nothing is written (${bad.out.trim()})`);

  // `anamorph shot` of the same path at the same size: the reference frames.
  const frames = path.join(work, "frames") + "/";
  anamorph(["shot", project, "--path", pathFile, "--size", `${SIZE}x${SIZE}`, "--background", BG_ARG, "-o", frames]);
  const page = await site.open("exp");
  const shotOf = async (i, original) => {
    const n = await page.evaluate(async ([k, o]) => {
      await window.anamorph.setOriginal(o);
      return window.anamorph.setShotFrame(k);
    }, [i, original]);
    const file = path.join(work, `web_frame_${n}${original ? "_original" : ""}.png`);
    await page.locator("canvas").screenshot({ path: file });
    return { n, img: readPng(file) };
  };
  for (const i of [0, 3, 8]) {
    const { n, img } = await shotOf(i, false);
    const ref = readPng(path.join(frames, `frame_${String(n).padStart(4, "0")}.png`));
    const m = compare(img, ref);
    const state = await page.evaluate(() => window.anamorph.shotState());
    const acting = await page.evaluate(() => window.anamorph.acting());
    console.log(`frame ${n}: web vs \`anamorph shot\` ${fmt(m)}; acting ${JSON.stringify(acting)}`);
    check(n === i && state.onPath && state.index === i, `frame ${i}: the page is on the path at that frame (${JSON.stringify(state)})`);
    check(agrees(m), `frame ${n}: the page matches \`anamorph shot\` (${fmt(m)})`);
    if (i === 0) {
      const orig = (await shotOf(0, true)).img;
      const edit = compare(img, orig);
      check(edit.iou < 0.97 && acting.weights[0] > 0.99, `frame 0 (the key view): the edit shows (deformed vs original IoU ${edit.iou.toFixed(3)})`);
      await page.evaluate(() => window.anamorph.setOriginal(false));
    }
    if (i === 8) check(acting.layers.length === 0 || acting.weights[0] < 0.01, `frame 8 (from the side): the layer has faded (${JSON.stringify(acting)})`);
  }
  // Play runs the path forward in time; a drag leaves it for the free orbit.
  await page.evaluate(() => window.anamorph.setShotFrame(0));
  await page.evaluate(() => [...document.querySelectorAll("#bar button")].find((b) => b.textContent === "▶").click());
  // Software WebGL draws a frame in a good part of a second: wait for the page's clock, not ours.
  const moved = await page.waitForFunction(() => window.anamorph.shotState().index > 0, null, { timeout: 60000 }).then(() => true, () => false);
  const playing = await page.evaluate(() => window.anamorph.shotState());
  check(moved && playing.onPath, `play moves along the path (${JSON.stringify(playing)})`);
  await page.mouse.move(200, 200);
  await page.mouse.down();
  await page.mouse.move(260, 200, { steps: 4 });
  await page.mouse.up();
  const free = await page.evaluate(() => window.anamorph.shotState());
  check(!free.onPath && !free.playing, `a drag leaves the path (${JSON.stringify(free)})`);
  await page.close();
});
