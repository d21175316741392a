// The web export in a real browser: `anamorph export-web` writes the page, headless Chromium (SwiftShader
// WebGL2, driven by playwright-core) opens it from a local HTTP server, and its screenshots are
// compared with `anamorph render` from the same cameras.
//
//   node test_export_web.mjs --anamorph BIN --web WEB_DIR --work WORK_DIR [--data SHARED_DATA_DIR]
//
// With --data (../shared/data), a real capture (donut_fused.ply) is exported and checked too; that part
// is skipped with a message when the file is absent.
//
// Exit 0: passed; 1: failed; 77 (ctest SKIP_RETURN_CODE): web/node_modules is absent or Chromium
// cannot start (the message says which).
//
// Tolerances, and why: Spark and our GL renderer rasterise the same Gaussians differently (Spark packs
// splats to 8-16 bit fields, cuts them at sqrt(8) sigma and adds its own anti-aliasing filter; ours keeps
// floats), so images agree only statistically: mean absolute difference <= MAD_TOL (of full scale) and
// silhouette IoU >= IOU_TOL. Both draw on a green background (no model colour is near it), so that
// the silhouette is every pixel away from it. To show that the agreement is the FIELD's, the page's deformed image must
// also be much closer to our deformed render than to our undeformed one at the key view (the edit is
// visible), and equal to the page's own "original" image where no layer acts.
// The demo is exported as .spz (the default): SPZ quantises positions to 2^-12, log scales to 1/16,
// colours to ~1/38 and rotations to 9 bits, changes far below the tolerances above (each splat's size
// by at most 3 %, its place by 1/8000 of a unit on a model ~1 unit tall); the depth-order scene uses
// --format ply, so both formats are tested.
// VDG: the page's weights (anamorph-views.js) equal DeformationField's (`benchmark --json`) within
// 1e-9 at several views for a composition and a VDG project, and a VDG export matches `render -p`.
// Meshes: three.js shades its own way (its lights and materials, not ours), so a mesh page is compared
// with `render -p` by silhouette only: the XOR of the two masks over their union (MESH_XOR_TOL); the
// undeformed page against the deformed render must miss that clearly at the key view.
import { existsSync, mkdirSync, readFileSync, writeFileSync } from "node:fs";
import path from "node:path";
import { pathToFileURL } from "node:url";
import { MESH_XOR_TOL, SIZE, agrees, browserTest, shot } from "./harness.mjs";
import { compare, fmt } from "./web_util.mjs";

const WEIGHT_TOL = 1e-9;  // JS vs C++ layer weights (both double precision, the same formulas)

const { check, webDir, work, anamorph, refs, demoProject, donutProject, weightsAgainstField, run } = browserTest("web_export");

function meanColour(img, cx, cy, r) {
  const c = [0, 0, 0];
  let n = 0;
  for (let y = cy - r; y <= cy + r; ++y)
    for (let x = cx - r; x <= cx + r; ++x, ++n) for (let k = 0; k < 3; ++k) c[k] += img.rgb[3 * (y * img.width + x) + k];
  return c.map((v) => v / n);
}

// ---- the depth-order scene: a red ball A at x = −0.25 and a blue ball B at x = +0.25. The layer,
// authored from the front, pushes A to the right past B; seen from +X (azimuth 90°) A is then in front
// of B, while undeformed B hides A. Spark must sort by the deformed centres to draw red there.
function writePartsPly(file) {
  const per = 3000;
  const props = ["x", "y", "z", "f_dc_0", "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"];
  const header = `ply\nformat binary_little_endian 1.0\nelement vertex ${2 * per}\n${props.map((p) => `property float ${p}`).join("\n")}\nend_header\n`;
  const body = Buffer.alloc(2 * per * props.length * 4);
  let seed = 12345;
  const rand = () => ((seed = (seed * 1103515245 + 12345) % 2147483648) / 2147483648);
  const dc = (c) => (c - 0.5) / 0.28209479177387814;
  let o = 0;
  for (let part = 0; part < 2; ++part) {
    const cx = part === 0 ? -0.25 : 0.25;
    const col = part === 0 ? [0.95, 0.1, 0.1] : [0.1, 0.1, 0.95];
    for (let i = 0; i < per; ++i) {
      let x, y, z;
      do [x, y, z] = [2 * rand() - 1, 2 * rand() - 1, 2 * rand() - 1];
      while (x * x + y * y + z * z > 1);
      const v = [cx + 0.1 * x, 0.1 * y, 0.1 * z, dc(col[0]), dc(col[1]), dc(col[2]), 5.0, Math.log(0.012), Math.log(0.012), Math.log(0.012), 1, 0, 0, 0];
      for (const f of v) (body.writeFloatLE(f, o), (o += 4));
    }
  }
  writeFileSync(file, Buffer.concat([Buffer.from(header, "latin1"), body]));
}

run(async (browser, site) => {
  // The demo project (three layers: front 0°/10°, side 90°/5°, 3/4 back −135°/15°).
  const project = demoProject();
  const exp = path.join(work, "exp");
  const r = anamorph(["export-web", project, "-o", exp, "--size", `${SIZE}x${SIZE}`]);
  check(/wrote .*20000 splats, 3 layers/.test(r.out), `export-web writes the demo (${r.out.trim()})`);
  for (const f of ["index.html", "anamorph-field.js", "anamorph-views.js", "field.glsl", "field.json", "field.bin", "model.spz", "vendor/spark/spark.module.js", "vendor/three/three.module.js", "vendor/three/addons/loaders/GLTFLoader.js"])
    check(existsSync(path.join(exp, f)), `export has ${f}`);
  const again = anamorph(["export-web", project, "-o", exp], { mayFail: true });
  check(again.code !== 0 && /exists.*--force/.test(again.out), `an existing folder is refused without --force (${again.out.trim()})`);
  check(anamorph(["export-web", project, "-o", exp, "--force", "--size", `${SIZE}x${SIZE}`]).code === 0, "--force replaces an earlier export");
  mkdirSync(path.join(work, "other"));
  writeFileSync(path.join(work, "other", "keep.txt"), "mine");
  const other = anamorph(["export-web", project, "-o", path.join(work, "other"), "--force"], { mayFail: true });
  check(other.code !== 0 && /not an Anamorph web export/.test(other.out) && existsSync(path.join(work, "other", "keep.txt")),
    "--force never replaces a folder that is not an export");

  // The depth-order scene.
  const parts = path.join(work, "parts");
  mkdirSync(parts);
  writePartsPly(path.join(parts, "parts.ply"));
  writeFileSync(path.join(parts, "swap.handles.json"), JSON.stringify({ handles: [
    { at: [200 - (428.9 * 0.25) / 3, 200], translate: [(428.9 * 0.8) / 3, 0], rotate_deg: 0 },
    { at: [200 + (428.9 * 0.25) / 3, 200], translate: [0, 0], rotate_deg: 0 },
  ] }));
  const partsProject = path.join(parts, "parts.anamorph.json");
  anamorph(["new", path.join(parts, "parts.ply"), "-o", partsProject]);
  anamorph(["edit", partsProject, "--add-layer", "--view", "0,0", "--handles", path.join(parts, "swap.handles.json"),
    "--width", "180,180", "--radius", "3", "--size", "400x400", "--fov", "50", "--name", "swap"]);
  anamorph(["export-web", partsProject, "-o", path.join(work, "exp_parts"), "--size", `${SIZE}x${SIZE}`, "--format", "ply"]);
  check(existsSync(path.join(work, "exp_parts", "model.ply")), "--format ply writes model.ply");

  // The same demo with the VDG blend, and a mesh project (the built-in mesh bunny, its ears pulled apart).
  const vdgDir = path.join(work, "vdg");
  mkdirSync(vdgDir);
  const vdgProject = path.join(vdgDir, "bun.anamorph.json");
  writeFileSync(vdgProject, readFileSync(project));
  anamorph(["edit", vdgProject, "--blend", "vdg"]);
  anamorph(["export-web", vdgProject, "-o", path.join(work, "exp_vdg"), "--size", `${SIZE}x${SIZE}`]);
  const meshDir = path.join(work, "mesh");
  mkdirSync(meshDir);
  const meshProject = path.join(meshDir, "mesh.anamorph.json");
  writeFileSync(path.join(meshDir, "ears.handles.json"), JSON.stringify({ handles: [
    { at: [162, 51], translate: [-60, -30] }, { at: [238, 51], translate: [60, -30] },
    { at: [200, 285] }, { at: [168, 349] }, { at: [232, 349] }, { at: [200, 210] },
  ] }));
  anamorph(["new", "demo-mesh", "-o", meshProject]);
  anamorph(["edit", meshProject, "--add-layer", "--view", "0,10", "--width", "20,20", "--handles", path.join(meshDir, "ears.handles.json"),
    "--size", "400x400", "--name", "ears"]);
  const rm = anamorph(["export-web", meshProject, "-o", path.join(work, "exp_mesh"), "--size", `${SIZE}x${SIZE}`]);
  check(existsSync(path.join(work, "exp_mesh", "model.glb")), `a mesh project exports its mesh as model.glb (${rm.out.trim()})`);

  // The page's layer weights are DeformationField's (composition and VDG), at views around the sphere.
  const viewsJs = await import(pathToFileURL(path.join(webDir, "src", "anamorph-views.js")).href);
  for (const [name, proj, exp] of [["composition", project, "exp"], ["vdg", vdgProject, "exp_vdg"]]) {
    const manifest = JSON.parse(readFileSync(path.join(work, exp, "field.json"), "utf8"));
    const target = manifest.layers[0].camera.target;
    const sample = [[0, 10], [12, 10], [30, 8], [45, 7.5], [70, 20], [100, 5], [-120, 15], [-150, -20], [180, 10], [0, -80]];
    const eyeOf = (v) => viewsJs.directionOf({ azimuth: (v[0] * Math.PI) / 180, polar: (v[1] * Math.PI) / 180 }).map((d, k) => target[k] + 3 * d);
    const { worst, partial } = weightsAgainstField(viewsJs, proj, manifest, sample, eyeOf, path.join(work, `weights_${name}.json`));
    check(worst <= WEIGHT_TOL && partial >= 2, `${name}: the page's layer weights are DeformationField's at 10 views (worst |difference| ${worst.toExponential(2)}, ${partial} views with a partial weight)`);
  }

  // Our renders from the same cameras (the framing of `render` is the page's): one `render` per model and
  // project for all views (its contact sheet), cut into the views.
  const ref = (model, proj, view, file) => refs(model, proj, [view], file)[0];

  const page = await site.open("exp");
  const gl = await page.evaluate(() => {
    const c = document.createElement("canvas").getContext("webgl2");
    const d = c && c.getExtension("WEBGL_debug_renderer_info");
    return c ? (d ? c.getParameter(d.UNMASKED_RENDERER_WEBGL) : c.getParameter(c.RENDERER)) : "none";
  });
  console.log(`WebGL2 renderer: ${gl}`);
  const views = {
    key: [0, 10],        // layer 1's key view
    half: [45, 7.5],     // halfway between layers 1 and 2
    turn: [180, 10],     // half a turn from layer 1
    none: [0, -80],      // from below: every weight < 1e-3
  };
  const model = "demo:20000";
  const results = {};
  const refDefs = refs(model, project, Object.values(views), path.join(work, "ref.png"));
  const refOrigs = refs(model, null, Object.values(views), path.join(work, "ref_original.png"));
  for (const [index, [name, v]] of Object.entries(views).entries()) {
    const webDef = await shot(page, path.join(work, `web_${name}.png`), v, false);
    const acting = await page.evaluate(() => window.anamorph.acting());
    const webOrig = await shot(page, path.join(work, `web_${name}_original.png`), v, true);
    const refDef = refDefs[index], refOrig = refOrigs[index];
    const m = { def: compare(webDef, refDef), orig: compare(webOrig, refOrig), webEdit: compare(webDef, webOrig),
      refEdit: compare(refDef, refOrig), cross: compare(webDef, refOrig), acting };
    results[name] = m;
    console.log(`view ${name} (${v}): web vs ours deformed ${fmt(m.def)}; undeformed ${fmt(m.orig)}; ` +
      `web deformed vs undeformed ${fmt(m.webEdit)}; ours ${fmt(m.refEdit)}; acting ${JSON.stringify(acting)}`);
    check(agrees(m.def), `${name}: the page matches \`render -p\` (${fmt(m.def)})`);
    check(agrees(m.orig), `${name}: the page's original matches \`render\` (${fmt(m.orig)})`);
  }
  const k = results.key;
  check(k.refEdit.iou < 0.97 && k.webEdit.iou < 0.97, `key view: the edit changes the silhouette (ours IoU ${k.refEdit.iou.toFixed(3)}, web ${k.webEdit.iou.toFixed(3)})`);
  check(k.def.mad < 0.5 * k.cross.mad, `key view: the page is nearer our deformed render (MAD ${k.def.mad.toFixed(4)}) than our undeformed one (${k.cross.mad.toFixed(4)})`);
  const h = results.half;
  check(h.acting.layers.length >= 2, `halfway: two layers act (${JSON.stringify(h.acting)})`);
  const nn = results.none;
  check(Math.max(0, ...nn.acting.weights) < 1e-3, `from below no layer acts (weights ${JSON.stringify(nn.acting.weights)})`);
  check(nn.webEdit.mad < 0.004 && nn.webEdit.iou > 0.99, `from below the page's deformed and original images agree (${fmt(nn.webEdit)})`);
  // Orbiting with the mouse moves the camera and keeps the field live (the view updates the uniforms).
  await page.evaluate(async () => {
    await window.anamorph.setOriginal(false);
    await window.anamorph.setView(0, 10);
  });
  const before = await page.evaluate(() => window.anamorph.acting());
  await page.mouse.move(200, 200);
  await page.mouse.down();
  await page.mouse.move(320, 200, { steps: 8 });
  await page.mouse.up();
  await page.evaluate(() => window.anamorph.settled());
  const after = await page.evaluate(() => window.anamorph.acting());
  check(JSON.stringify(before) !== JSON.stringify(after), `dragging orbits the camera and the weights follow (${JSON.stringify(before.weights)} -> ${JSON.stringify(after.weights)})`);
  await page.close();

  // The depth order follows the deformed centres.
  const pp = await site.open("exp_parts");
  const side = [90, 0];
  const c = SIZE / 2;
  const webDef = meanColour(await shot(pp, path.join(work, "parts_web.png"), side, false), c, c, 3);
  const webOrig = meanColour(await shot(pp, path.join(work, "parts_web_original.png"), side, true), c, c, 3);
  const ours = meanColour(ref(path.join(parts, "parts.ply"), partsProject, side, path.join(work, "parts_ref.png")), c, c, 3);
  const ourOrig = meanColour(ref(path.join(parts, "parts.ply"), null, side, path.join(work, "parts_ref_original.png")), c, c, 3);
  const rgb = (x) => x.map((v) => v.toFixed(0)).join(",");
  console.log(`parts from +X, centre colour: web ${rgb(webDef)}, web original ${rgb(webOrig)}, ours ${rgb(ours)}, ours original ${rgb(ourOrig)}`);
  check(ourOrig[2] > ourOrig[0] + 80 && webOrig[2] > webOrig[0] + 80, "undeformed, the blue part is in front (both renderers)");
  check(ours[0] > ours[2] + 80, "deformed, our renderer draws the red part in front");
  check(webDef[0] > webDef[2] + 80, "deformed, the page draws the red part in front: Spark sorts by the deformed centres");
  await pp.close();

  // VDG: at a view between the front key view and its identity ring, a partial weight acts.
  const vp = await site.open("exp_vdg");
  const vview = [12, 10];
  const vweb = await shot(vp, path.join(work, "vdg_web.png"), vview, false);
  const vacting = await vp.evaluate(() => window.anamorph.acting());
  const vweborig = await shot(vp, path.join(work, "vdg_web_original.png"), vview, true);
  const [vref] = refs(model, vdgProject, [vview], path.join(work, "vdg_ref.png"));
  const [vcomp] = refs(model, project, [vview], path.join(work, "vdg_ref_composition.png"));
  const vm = compare(vweb, vref), vedit = compare(vweb, vweborig), vcross = compare(vweb, vcomp), vrefcomp = compare(vref, vcomp);
  console.log(`vdg (${vview}): web vs ours ${fmt(vm)}; web deformed vs undeformed ${fmt(vedit)}; web vs our composition ${fmt(vcross)} (ours vdg vs composition ${fmt(vrefcomp)}); acting ${JSON.stringify(vacting)}`);
  check(vacting.weights.some((w) => w > 0.05 && w < 0.95), `vdg: a partial weight acts at ${vview} (${JSON.stringify(vacting.weights)})`);
  check(agrees(vm), `vdg: the page matches \`render -p\` of the VDG project (${fmt(vm)})`);
  check(vm.mad < vcross.mad, `vdg: the page is nearer our VDG render (MAD ${vm.mad.toFixed(4)}) than our composition one (${vcross.mad.toFixed(4)})`);
  check(vedit.mad > 2 * vm.mad, `vdg: the page's edit shows (deformed vs undeformed MAD ${vedit.mad.toFixed(4)} > 2 x ${vm.mad.toFixed(4)})`);
  await vp.close();

  // Meshes: the page's silhouettes against `render -p` at the key view, halfway (a partial weight) and
  // half a turn away; undeformed vs deformed must differ clearly at the key view.
  const mp = await site.open("exp_mesh");
  const mviews = { key: [0, 10], half: [20, 10], turn: [180, 10] };
  const mrefs = refs("demo-mesh", meshProject, Object.values(mviews), path.join(work, "mesh_ref.png"));
  const mrefOrig = refs("demo-mesh", null, [mviews.key], path.join(work, "mesh_ref_original.png"))[0];
  for (const [index, [name, v]] of Object.entries(mviews).entries()) {
    const wd = await shot(mp, path.join(work, `mesh_web_${name}.png`), v, false);
    const acting = await mp.evaluate(() => window.anamorph.acting());
    const md = compare(wd, mrefs[index]);
    console.log(`mesh ${name} (${v}): web vs ours deformed silhouette XOR ${md.xor.toFixed(4)}, IoU ${md.iou.toFixed(3)}; acting ${JSON.stringify(acting)}`);
    check(md.xor <= MESH_XOR_TOL, `mesh ${name}: the page's silhouette matches \`render -p\` (XOR ${md.xor.toFixed(4)} <= ${MESH_XOR_TOL})`);
    if (name === "half") check(acting.weights.length === 1 && acting.weights[0] > 0.2 && acting.weights[0] < 0.9, `mesh halfway: a partial weight acts (${acting.weights})`);
    if (name === "key") {
      const wo = await shot(mp, path.join(work, "mesh_web_key_original.png"), v, true);
      const off = compare(wo, mrefs[index]), orig = compare(wo, mrefOrig);
      console.log(`mesh key, field off: web original vs ours deformed XOR ${off.xor.toFixed(4)}; vs ours undeformed XOR ${orig.xor.toFixed(4)}`);
      check(off.xor > 3 * MESH_XOR_TOL && orig.xor <= MESH_XOR_TOL, `mesh key: with the field off the page misses the deformed silhouette (XOR ${off.xor.toFixed(4)}) and matches the undeformed one (${orig.xor.toFixed(4)})`);
    }
  }
  await mp.close();

  // A real capture: a layer that stretches the donut's top, checked at its key view and half a turn away.
  const donut = donutProject();
  if (donut) {
    const { ply: donutPly, project: dp } = donut;
    anamorph(["export-web", dp, "-o", path.join(work, "exp_donut"), "--size", `${SIZE}x${SIZE}`]);
    const dpage = await site.open("exp_donut");
    const dviews = { key: [0, 0], turn: [180, 0] };
    const rds = refs(donutPly, dp, Object.values(dviews), path.join(work, "donut_ref.png"));
    const ros = refs(donutPly, null, Object.values(dviews), path.join(work, "donut_ref_original.png"));
    for (const [index, [name, v]] of Object.entries(dviews).entries()) {
      const wd = await shot(dpage, path.join(work, `donut_web_${name}.png`), v, false);
      const wo = await shot(dpage, path.join(work, `donut_web_${name}_original.png`), v, true);
      const rd = rds[index], ro = ros[index];
      const md = compare(wd, rd), mo = compare(wo, ro), edit = compare(rd, ro), cross = compare(wd, ro);
      console.log(`donut ${name} (${v}): web vs ours deformed ${fmt(md)}; undeformed ${fmt(mo)}; ours deformed vs undeformed ${fmt(edit)}`);
      check(agrees(md), `donut ${name}: the page matches \`render -p\` (${fmt(md)})`);
      check(agrees(mo), `donut ${name}: the page's original matches \`render\` (${fmt(mo)})`);
      if (name === "key") check(edit.iou < 0.95 && md.mad < 0.5 * cross.mad, `donut key view: the edit shows and the page has it (${fmt(edit)})`);
    }
    await dpage.close();
  }
});
