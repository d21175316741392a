// The frame of every browser test: its arguments (--anamorph BIN --web WEB_DIR --work WORK_DIR
// [--data SHARED_DATA_DIR]), skip and check, the CLI, Chromium, a fresh work folder served on the
// loopback address, pages opened at SIZE × SIZE on the green background, their screenshots, our renders
// of the same views cut from one contact sheet, and the statistical comparison with its tolerances
// (web_util.mjs holds the pieces; test_export_web.mjs's header says why the tolerances are what they are).
import { existsSync, mkdirSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import path from "node:path";
import { readPng } from "./png.mjs";
import { BG, IOU_TOL, MAD_TOL, checker, cliRunner, openPage, parseArgs, playwright, runBrowserTest, serve, skipper } from "./web_util.mjs";

export const SIZE = 400;
export const BG_ARG = BG.map((c) => c / 255).join(",");  // BG for --background and the page's ?bg=

// Meshes: three.js shades its own way, so a mesh page is compared by silhouette only: |A xor B| / |A or B|
// (edge pixels only; measured ≤ 0.001).
export const MESH_XOR_TOL = 0.01;

// Deformed or not, the page agrees with our render statistically: MAD ≤ MAD_TOL and IoU ≥ IOU_TOL.
export const agrees = (m) => m.mad <= MAD_TOL && m.iou >= IOU_TOL;

// Screenshot of the page's canvas at view [azimuth, elevation] (degrees), with the field off where
// `original`, at clip time `time` where given; read back as an image.
export async function shot(page, file, view, original, time) {
  await page.evaluate(async ([v, o, t]) => {
    await window.anamorph.setOriginal(o);
    if (t !== null) await window.anamorph.setTime(t);
    await window.anamorph.setView(v[0], v[1]);
  }, [view, original, time ?? null]);
  await page.locator("canvas").screenshot({ path: file });
  return readPng(file);
}

// The test called `name`: test.run(body) launches Chromium (or skips), empties the work folder, serves
// it and calls body(browser, site); then the verdict is the exit code. The CLI is test.anamorph.
export function browserTest(name) {
  const args = parseArgs();
  const skip = skipper(name);
  const { check, failures } = checker();
  const webDir = path.resolve(args.web);
  const work = path.resolve(args.work);
  const { chromium } = playwright(webDir, skip);
  const anamorph = cliRunner(path.resolve(args.anamorph));

  // `anamorph render` of `views` (with -p proj, or undeformed; `extra` arguments after the views) in one
  // contact sheet (SIZE × SIZE tiles, 4 to a row), cut into the views.
  const refs = (model, proj, views, file, extra = []) => {
    anamorph(["render", model, ...(proj ? ["-p", proj] : []), ...views.flatMap((v) => ["--view", v.join(",")]), ...extra,
      "--size", `${SIZE}x${SIZE}`, "--background", BG_ARG, "-o", file]);
    const sheet = readPng(file);
    return views.map((_, i) => {
      const ox = (i % 4) * SIZE, oy = Math.floor(i / 4) * SIZE;
      const rgb = new Uint8Array(SIZE * SIZE * 3);
      for (let y = 0; y < SIZE; ++y) rgb.set(sheet.rgb.subarray(3 * ((oy + y) * sheet.width + ox), 3 * ((oy + y) * sheet.width + ox + SIZE)), 3 * y * SIZE);
      return { width: SIZE, height: SIZE, rgb };
    });
  };

  // The demo project (three layers: front 0°/10°, side 90°/5°, 3/4 back −135°/15°) in work/demo.
  const demoProject = () => {
    anamorph(["demo", "-o", path.join(work, "demo"), "--frames", "2", "--splats", "20000"]);
    return path.join(work, "demo", "bun.anamorph.json");
  };

  // The real capture (--data's splats/donut_fused.ply) with a layer that stretches its top, in work/donut:
  // { ply, project }, or null where it is absent (a failure under ANAMORPH_REQUIRE_ALL=1).
  const donutProject = () => {
    const ply = args.data ? path.join(path.resolve(args.data), "splats", "donut_fused.ply") : "";
    if (!ply || !existsSync(ply)) {
      const why = `the real capture ${ply || "(no --data)"} is absent`;
      if (process.env.ANAMORPH_REQUIRE_ALL === "1") failures.push(`${why} (ANAMORPH_REQUIRE_ALL=1: this part may not skip here)`);
      else console.log(`skip: ${why}`);
      return null;
    }
    const dd = path.join(work, "donut");
    mkdirSync(dd);
    const project = path.join(dd, "donut.anamorph.json");
    writeFileSync(path.join(dd, "stretch.handles.json"), JSON.stringify({ handles: [
      { at: [200, 95], translate: [0, -45], rotate_deg: 0 }, { at: [200, 305], translate: [0, 0], rotate_deg: 0 },
      { at: [95, 200], translate: [0, 0], rotate_deg: 0 }, { at: [305, 200], translate: [0, 0], rotate_deg: 0 },
    ] }));
    anamorph(["new", ply, "-o", project]);
    anamorph(["edit", project, "--add-layer", "--view", "0,0", "--handles", path.join(dd, "stretch.handles.json"), "--size", "400x400", "--name", "stretch"]);
    return { ply, project };
  };

  // The page's layer weights (anamorph-views.js, `views`) against DeformationField's (`benchmark --json`
  // of `project`, written to `json`) at each of `sample`, the page's eye at eyeOf(view): the worst
  // |difference| and how many views have a partial weight (in (0.05, 0.95)).
  const weightsAgainstField = (views, project, manifest, sample, eyeOf, json) => {
    let worst = 0, partial = 0;
    for (const v of sample) {
      anamorph(["benchmark", project, "--view", v.join(","), "--frames", "1", "--no-gpu", "--json", json]);
      const ours = JSON.parse(readFileSync(json, "utf8")).layer_memory.map((l) => l.weight);
      const web = views.layerWeights(manifest, eyeOf(v));
      worst = Math.max(worst, ...web.map((w, i) => Math.abs(w - ours[i])));
      partial += web.some((w) => w > 0.05 && w < 0.95);
    }
    return { worst, partial };
  };

  // Chromium first: where it cannot start, the test skips before any work.
  const run = (body) => runBrowserTest(name, chromium, skip, failures, async (browser) => {
    rmSync(work, { recursive: true, force: true });
    mkdirSync(work, { recursive: true });
    const server = await serve(work);
    const base = `http://127.0.0.1:${server.address().port}`;
    // site.open(dir): the export in work/dir, opened at SIZE × SIZE on the green background.
    const site = { base, open: (dir) => openPage(browser, `${base}/${dir}/index.html?size=${SIZE}x${SIZE}&clean&bg=${BG_ARG}`, SIZE) };
    try {
      await body(browser, site);
    } finally {
      server.close();
    }
  });

  return { args, check, failures, webDir, work, anamorph, refs, demoProject, donutProject, weightsAgainstField, run };
}
