// `anamorph export-web --format sog` in a real browser: the page loads the splats from a .sog written by
// our SOG writer (src/io/splat_sog_write.cpp), and Spark's reading of it has the model's axes. Headless
// Chromium (SwiftShader WebGL2) opens the SOG export and the default (.spz) export of the same project
// from a local HTTP server; at each view the SOG page's frame must match `anamorph render -p` from the
// same camera and the .spz page's frame, deformed and undeformed, within test_export_web.mjs's
// tolerances (its header says why they are statistical).
//
//   node test_web_sog.mjs --anamorph BIN --web WEB_DIR --work WORK_DIR [--data SHARED_DATA_DIR]
//
// With --data, the real capture donut_fused.ply is exported as SOG and checked too (skipped with a
// message when absent; a failure under ANAMORPH_REQUIRE_ALL=1).
//
// Axes: SOG stores the PLY frame (PlayCanvas's format documentation; splat-transform reads and writes it
// without a change of axes, which tests/io/test_splat_sog.cpp checks both ways). Spark 2.4.0 reads it the
// same way: the page shows a .sog as it is (field.json's flip_yz false), unlike .spz, whose RUB axes it
// turns back. The two readers agree here, so nothing is worked around. A y/z flip would not pass: the
// check on the vertically mirrored render below shows the IoU test tells an upside-down bunny apart.
//
// Exit 0: passed; 1: failed; 77 (ctest SKIP_RETURN_CODE): web/node_modules is absent or Chromium cannot
// start (a failure under ANAMORPH_REQUIRE_ALL=1).
import { existsSync, mkdirSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import path from "node:path";
import { readPng } from "./png.mjs";
import { BG, IOU_TOL, MAD_TOL, checker, cliRunner, compare, fmt, openPage, parseArgs, playwright, runBrowserTest, serve, skipper } from "./web_util.mjs";

const SIZE = 400;

const args = parseArgs();
const skip = skipper("web_sog");
const { check, failures } = checker();
const webDir = path.resolve(args.web);
const work = path.resolve(args.work);
const anamorph = cliRunner(path.resolve(args.anamorph));
const { chromium } = playwright(webDir, skip);
const bgArg = BG.map((c) => c / 255).join(",");

async function shot(page, file, view, original) {
  await page.evaluate(async ([v, o]) => {
    await window.anamorph.setOriginal(o);
    await window.anamorph.setView(v[0], v[1]);
  }, [view, original]);
  await page.locator("canvas").screenshot({ path: file });
  return readPng(file);
}

// `anamorph render` of the views (one contact sheet, SIZE × SIZE tiles, 4 to a row), cut into the views.
function refs(model, proj, views, file) {
  anamorph(["render", model, ...(proj ? ["-p", proj] : []), ...views.flatMap((v) => ["--view", v.join(",")]),
    "--size", `${SIZE}x${SIZE}`, "--background", bgArg, "-o", file]);
  const sheet = readPng(file);
  return views.map((_, i) => {
    const ox = (i % 4) * SIZE, oy = Math.floor(i / 4) * SIZE;
    const rgb = new Uint8Array(SIZE * SIZE * 3);
    for (let y = 0; y < SIZE; ++y) rgb.set(sheet.rgb.subarray(3 * ((oy + y) * sheet.width + ox), 3 * ((oy + y) * sheet.width + ox + SIZE)), 3 * y * SIZE);
    return { width: SIZE, height: SIZE, rgb };
  });
}

function mirroredY(img) {
  const rgb = new Uint8Array(img.rgb.length);
  for (let y = 0; y < img.height; ++y) rgb.set(img.rgb.subarray(3 * y * img.width, 3 * (y + 1) * img.width), 3 * (img.height - 1 - y) * img.width);
  return { width: img.width, height: img.height, rgb };
}

// Exports `project` as SOG and as the default format, and compares the pages with each other and with
// `render -p` at `views`; `key` names the view where the edit must show.
async function checkProject(browser, base, name, model, project, views, key) {
  const sogDir = path.join(work, `${name}_sog`), spzDir = path.join(work, `${name}_spz`);
  const r = anamorph(["export-web", project, "-o", sogDir, "--size", `${SIZE}x${SIZE}`, "--format", "sog"]);
  check(existsSync(path.join(sogDir, "model.sog")) && !existsSync(path.join(sogDir, "model.spz")), `${name}: --format sog writes model.sog (${r.out.trim()})`);
  const manifest = JSON.parse(readFileSync(path.join(sogDir, "field.json"), "utf8"));
  check(manifest.model.file === "model.sog" && manifest.model.flip_yz === false, `${name}: field.json names model.sog, in the model's axes (${JSON.stringify(manifest.model)})`);
  const sog = readFileSync(path.join(sogDir, "model.sog"));
  check(sog.readUInt32LE(0) === 0x04034b50, `${name}: model.sog is a zip (SOG's bundle)`);
  anamorph(["export-web", project, "-o", spzDir, "--size", `${SIZE}x${SIZE}`]);
  const url = (d) => `${base}/${path.basename(d)}/index.html?size=${SIZE}x${SIZE}&clean&bg=${bgArg}`;
  const sp = await openPage(browser, url(sogDir), SIZE);
  const dp = await openPage(browser, url(spzDir), SIZE);
  const n = await sp.evaluate(() => window.anamorph.model.mesh.packedSplats?.numSplats ?? window.anamorph.model.mesh.numSplats);
  check(n === manifest.model.splats, `${name}: Spark read ${n} splats from model.sog (the field's ${manifest.model.splats})`);
  const names = Object.keys(views), list = Object.values(views);
  const refDef = refs(model, project, list, path.join(work, `${name}_ref.png`));
  const refOrig = refs(model, null, list, path.join(work, `${name}_ref_original.png`));
  for (const [i, v] of list.entries()) {
    const tag = `${name} ${names[i]} (${v})`;
    const sd = await shot(sp, path.join(work, `${name}_sog_${names[i]}.png`), v, false);
    const so = await shot(sp, path.join(work, `${name}_sog_${names[i]}_original.png`), v, true);
    const dd = await shot(dp, path.join(work, `${name}_spz_${names[i]}.png`), v, false);
    const dO = await shot(dp, path.join(work, `${name}_spz_${names[i]}_original.png`), v, true);
    const m = { ref: compare(sd, refDef[i]), refOrig: compare(so, refOrig[i]), spz: compare(sd, dd), spzOrig: compare(so, dO) };
    console.log(`${tag}: SOG page vs render -p ${fmt(m.ref)}; undeformed ${fmt(m.refOrig)}; vs the .spz page ${fmt(m.spz)}; undeformed ${fmt(m.spzOrig)}`);
    check(m.ref.mad <= MAD_TOL && m.ref.iou >= IOU_TOL, `${tag}: the SOG page matches \`render -p\` (${fmt(m.ref)})`);
    check(m.refOrig.mad <= MAD_TOL && m.refOrig.iou >= IOU_TOL, `${tag}: the SOG page's original matches \`render\` (${fmt(m.refOrig)})`);
    check(m.spz.mad <= MAD_TOL && m.spz.iou >= IOU_TOL, `${tag}: the SOG page matches the default (.spz) page (${fmt(m.spz)})`);
    check(m.spzOrig.mad <= MAD_TOL && m.spzOrig.iou >= IOU_TOL, `${tag}: undeformed, the SOG page matches the .spz page (${fmt(m.spzOrig)})`);
    if (names[i] === key) {
      const edit = compare(sd, so), flipped = compare(sd, mirroredY(refDef[i]));
      check(edit.iou < 0.97, `${tag}: the edit shows in the SOG page (deformed vs undeformed ${fmt(edit)})`);
      check(flipped.iou < IOU_TOL, `${tag}: an upside-down model would fail (vs the mirrored render ${fmt(flipped)})`);
    }
  }
  await sp.close();
  await dp.close();
}

async function run(browser) {
  rmSync(work, { recursive: true, force: true });
  mkdirSync(work, { recursive: true });
  const server = await serve(work);
  const base = `http://127.0.0.1:${server.address().port}`;
  try {
    // The demo project (three layers: front 0°/10°, side 90°/5°, 3/4 back −135°/15°), SH degree 0 …
    anamorph(["demo", "-o", path.join(work, "demo"), "--frames", "2", "--splats", "20000"]);
    const project = path.join(work, "demo", "bun.anamorph.json");
    await checkProject(browser, base, "demo", "demo:20000", project,
      { key: [0, 10], half: [45, 7.5], turn: [180, 10], above: [30, 60] }, "key");

    // … and a real capture (SH degree 0, 45,624 splats) with a layer that stretches its top.
    const donutPly = args.data ? path.join(path.resolve(args.data), "splats", "donut_fused.ply") : "";
    if (!donutPly || !existsSync(donutPly)) {
      const why = `the real capture ${donutPly || "(no --data)"} is absent`;
      if (process.env.ANAMORPH_REQUIRE_ALL === "1") failures.push(`${why} (ANAMORPH_REQUIRE_ALL=1: this part may not skip here)`);
      else console.log(`skip: ${why}`);
    } else {
      const dd = path.join(work, "donut");
      mkdirSync(dd);
      const dp = path.join(dd, "donut.anamorph.json");
      writeFileSync(path.join(dd, "stretch.handles.json"), JSON.stringify({ handles: [
        { at: [200, 95], translate: [0, -45], rotate_deg: 0 }, { at: [200, 305], translate: [0, 0], rotate_deg: 0 },
        { at: [95, 200], translate: [0, 0], rotate_deg: 0 }, { at: [305, 200], translate: [0, 0], rotate_deg: 0 },
      ] }));
      anamorph(["new", donutPly, "-o", dp]);
      anamorph(["edit", dp, "--add-layer", "--view", "0,0", "--handles", path.join(dd, "stretch.handles.json"), "--size", "400x400", "--name", "stretch"]);
      await checkProject(browser, base, "donut", donutPly, dp, { key: [0, 0], turn: [180, 0] }, "key");
    }
  } finally {
    server.close();
  }
}

// Chromium first: where it cannot start, the test skips before any work.
runBrowserTest("web_sog", chromium, skip, failures, run);
