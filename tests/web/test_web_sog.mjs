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
import { existsSync, readFileSync } from "node:fs";
import path from "node:path";
import { IOU_TOL, compare, fmt } from "./web_util.mjs";
import { SIZE, agrees, browserTest, shot } from "./harness.mjs";

const { check, work, anamorph, refs, demoProject, donutProject, run } = browserTest("web_sog");

function mirroredY(img) {
  const rgb = new Uint8Array(img.rgb.length);
  for (let y = 0; y < img.height; ++y) rgb.set(img.rgb.subarray(3 * y * img.width, 3 * (y + 1) * img.width), 3 * (img.height - 1 - y) * img.width);
  return { width: img.width, height: img.height, rgb };
}

// Exports `project` as SOG and as the default format, and compares the pages with each other and with
// `render -p` at `views`; `key` names the view where the edit must show.
async function checkProject(site, name, model, project, views, key) {
  const sogDir = path.join(work, `${name}_sog`), spzDir = path.join(work, `${name}_spz`);
  const r = anamorph(["export-web", project, "-o", sogDir, "--size", `${SIZE}x${SIZE}`, "--format", "sog"]);
  check(existsSync(path.join(sogDir, "model.sog")) && !existsSync(path.join(sogDir, "model.spz")), `${name}: --format sog writes model.sog (${r.out.trim()})`);
  const manifest = JSON.parse(readFileSync(path.join(sogDir, "field.json"), "utf8"));
  check(manifest.model.file === "model.sog" && manifest.model.flip_yz === false, `${name}: field.json names model.sog, in the model's axes (${JSON.stringify(manifest.model)})`);
  const sog = readFileSync(path.join(sogDir, "model.sog"));
  check(sog.readUInt32LE(0) === 0x04034b50, `${name}: model.sog is a zip (SOG's bundle)`);
  anamorph(["export-web", project, "-o", spzDir, "--size", `${SIZE}x${SIZE}`]);
  const sp = await site.open(path.basename(sogDir));
  const dp = await site.open(path.basename(spzDir));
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
    check(agrees(m.ref), `${tag}: the SOG page matches \`render -p\` (${fmt(m.ref)})`);
    check(agrees(m.refOrig), `${tag}: the SOG page's original matches \`render\` (${fmt(m.refOrig)})`);
    check(agrees(m.spz), `${tag}: the SOG page matches the default (.spz) page (${fmt(m.spz)})`);
    check(agrees(m.spzOrig), `${tag}: undeformed, the SOG page matches the .spz page (${fmt(m.spzOrig)})`);
    if (names[i] === key) {
      const edit = compare(sd, so), flipped = compare(sd, mirroredY(refDef[i]));
      check(edit.iou < 0.97, `${tag}: the edit shows in the SOG page (deformed vs undeformed ${fmt(edit)})`);
      check(flipped.iou < IOU_TOL, `${tag}: an upside-down model would fail (vs the mirrored render ${fmt(flipped)})`);
    }
  }
  await sp.close();
  await dp.close();
}

run(async (browser, site) => {
  // The demo project, SH degree 0 …
  await checkProject(site, "demo", "demo:20000", demoProject(),
    { key: [0, 10], half: [45, 7.5], turn: [180, 10], above: [30, 60] }, "key");

  // … and a real capture (SH degree 0, 45,624 splats) with a layer that stretches its top.
  const donut = donutProject();
  if (donut) await checkProject(site, "donut", donut.ply, donut.project, { key: [0, 0], turn: [180, 0] }, "key");
});
