// Turn layers in the web export: a project whose demo bunny has a rig layer and a turn layer (the ears
// turning toward the camera, field/turn_layer.h) is exported with `anamorph export-web`, and
//   1. field.json carries the turn layer's view law, and the page's weights (anamorph-views.js) are
//      DeformationField's (`benchmark --json`) within 1e-9 at several views;
//   2. numerically: the exported field.glsl, run in the browser's WebGL2 on the model's splat centres with
//      the uniforms the page's JS computes (turn_probe.html), gives `anamorph bake`'s deformed centres at
//      the same views within POINT_TOL of the model's radius (float on both sides);
//   3. visually: the page's frames match `anamorph render -p` from the same cameras (MAD / IoU as
//      test_export_web.mjs), and at views off the key view the page is nearer our render WITH the turn
//      than our render of the same project with the turn layer disabled (the turn shows and is the page's).
//
//   node test_web_turn.mjs --anamorph BIN --web WEB_DIR --work WORK_DIR
// Exit 0: passed; 1: failed; 77: skipped (web/node_modules absent or Chromium cannot start).
import { copyFileSync, readFileSync, writeFileSync } from "node:fs";
import path from "node:path";
import { fileURLToPath, pathToFileURL } from "node:url";
import { SIZE, agrees, browserTest, shot } from "./harness.mjs";
import { compare, fmt } from "./web_util.mjs";

const WEIGHT_TOL = 1e-9;
// |web − ours| / radius. Where no turn acts the two agree to 1e-7 of the radius; turned points differ by
// up to ~7e-5 of it in SwiftShader, whose sin/cos are approximations (the same shader on llvmpipe agrees
// with the CPU to 1e-7: test_gpu_field), still three orders below the turn's own motion (checked too).
const POINT_TOL = 2e-4;

const { check, webDir, work, anamorph, refs, weightsAgainstField, run } = browserTest("web_turn");
const here = path.dirname(fileURLToPath(import.meta.url));

// The x, y, z of every vertex of a binary little-endian PLY.
function plyPositions(file) {
  const buf = readFileSync(file);
  const end = buf.indexOf("end_header\n");
  const header = buf.subarray(0, end).toString("latin1").split("\n");
  if (!header.includes("format binary_little_endian 1.0")) throw new Error(`${file}: not a binary little-endian PLY`);
  const sizes = { float: 4, float32: 4, double: 8, float64: 8, uchar: 1, uint8: 1, char: 1, int8: 1, short: 2, ushort: 2, int16: 2, uint16: 2, int: 4, uint: 4, int32: 4, uint32: 4 };
  let count = 0, stride = 0, inVertex = false;
  const at = {};
  for (const line of header) {
    const w = line.trim().split(/\s+/);
    if (w[0] === "element") {
      inVertex = w[1] === "vertex";
      if (inVertex) count = Number(w[2]);
      else if (count) break;  // elements after the vertices are not read
    } else if (w[0] === "property" && inVertex) {
      if (w[1] === "list") throw new Error(`${file}: list property in the vertex element`);
      at[w[2]] = { offset: stride, type: w[1] };
      stride += sizes[w[1]];
    }
  }
  for (const c of ["x", "y", "z"]) if (!at[c] || at[c].type.startsWith("float") === false) throw new Error(`${file}: no float ${c}`);
  const body = end + "end_header\n".length;
  const out = new Float64Array(3 * count);
  for (let i = 0; i < count; ++i)
    ["x", "y", "z"].forEach((c, k) => (out[3 * i + k] = buf.readFloatLE(body + i * stride + at[c].offset)));
  return out;
}

// The turn layer, written into the project file (its format: src/project/project.cpp): the ears turn
// toward the camera about a point at the top of the head, at 0.8 of the camera's azimuth within
// [-50, 40] degrees and its full elevation within [-20, 25]; their box is that of the front camera
// (elevation 10 degrees: a tilted frame), with a falloff shell that holds the ears' base.
function addTurnLayer(project) {
  const p = JSON.parse(readFileSync(project, "utf8"));
  const rig = p.layers[0].rig;
  const e = (10 * Math.PI) / 180, rad = (d) => (d * Math.PI) / 180;
  p.version = Math.max(p.version, 3);
  p.layers.push({
    name: "ears turn", enabled: true,
    basis: { kind: "separable", width_azimuth_deg: 15, width_polar_deg: 15 },
    depth: p.layers[0].depth,
    turn: {
      view: { azimuth_rad: rig.view.azimuth, polar_rad: rig.view.polar },
      camera: { target: rig.camera.target, radius: rig.camera.radius, fov_y_rad: rig.camera.fov_y, width: rig.camera.width, height: rig.camera.height },
      pivot: [0, 0.566, -0.04],
      gain_azimuth: 0.8, gain_elevation: 1,
      limit_azimuth_rad: [rad(-50), rad(40)], limit_elevation_rad: [rad(-20), rad(25)],
      box: { centre: [0, 0.813, -0.01], frame: [1, 0, 0, 0, -Math.cos(e), Math.sin(e), 0, -Math.sin(e), -Math.cos(e)], half: [0.384, 0.238, 0.072] },
      falloff: 0.19, always_on: true,
    },
  });
  writeFileSync(project, JSON.stringify(p, null, 1));
}

run(async (browser, site) => {
  const model = "demo:20000";
  const project = path.join(work, "turn.anamorph.json");
  anamorph(["new", model, "-o", project]);
  // A rig layer (the ears pulled apart a little from the front), then the turn layer on top of it.
  writeFileSync(path.join(work, "ears.handles.json"), JSON.stringify({ handles: [
    { at: [162, 60], translate: [-12, -6] }, { at: [238, 60], translate: [12, -6] },
    { at: [200, 285] }, { at: [168, 349] }, { at: [232, 349] }, { at: [200, 210] },
  ] }));
  anamorph(["edit", project, "--add-layer", "--view", "0,10", "--width", "25,25", "--handles", path.join(work, "ears.handles.json"),
    "--size", `${SIZE}x${SIZE}`, "--name", "ears apart"]);
  const noTurn = path.join(work, "noturn.anamorph.json");  // the same project without the turn layer
  copyFileSync(project, noTurn);
  addTurnLayer(project);

  const exp = path.join(work, "exp");
  const r = anamorph(["export-web", project, "-o", exp, "--size", `${SIZE}x${SIZE}`, "--format", "ply"]);
  check(/2 layers/.test(r.out), `export-web writes the project with its turn layer (${r.out.trim()})`);
  const manifest = JSON.parse(readFileSync(path.join(exp, "field.json"), "utf8"));
  const tl = manifest.layers[1];
  check(tl && tl.turn && tl.triangles === 0 && typeof tl.turn.gain_azimuth === "number",
    `field.json has the turn layer's view law (${JSON.stringify(tl && tl.turn)})`);

  // 1. weights, JS vs C++.
  const views = await import(pathToFileURL(path.join(webDir, "src", "anamorph-views.js")).href);
  const target = manifest.layers[0].camera.target;
  const eyeOf = (v) => views.directionOf({ azimuth: (v[0] * Math.PI) / 180, polar: (v[1] * Math.PI) / 180 }).map((d, k) => target[k] + manifest.framing.radius * d);
  const pageEye = (v) => views.directionOf({ azimuth: (v[0] * Math.PI) / 180, polar: (v[1] * Math.PI) / 180 }).map((d, k) => manifest.framing.target[k] + manifest.framing.radius * d);
  const sample = [[0, 10], [20, 15], [-35, 0], [70, 25], [120, -10], [180, 10]];
  const { worst } = weightsAgainstField(views, project, manifest, sample, eyeOf, path.join(work, "weights.json"));
  check(worst <= WEIGHT_TOL, `the page's layer weights are DeformationField's at ${sample.length} views (worst ${worst.toExponential(2)})`);

  // 2. field values: the browser's WebGL2 with the page's uniforms vs `anamorph bake`.
  copyFileSync(path.join(here, "turn_probe.html"), path.join(work, "turn_probe.html"));
  const probe = await browser.newPage();
  const logs = [];
  probe.on("console", (m) => logs.push(m.text()));
  probe.on("pageerror", (e) => logs.push(`pageerror: ${e.message}`));
  await probe.goto(`${site.base}/turn_probe.html?export=exp/`);
  await probe.waitForFunction(() => window.probeReady, null, { timeout: 120000 }).catch((e) => {
    throw new Error(`turn_probe.html did not start: ${e.message}\n${logs.join("\n")}`);
  });
  const rest = plyPositions(path.join(exp, "model.ply"));
  const n = rest.length / 3;
  let lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (let i = 0; i < n; ++i) for (let k = 0; k < 3; ++k) (lo[k] = Math.min(lo[k], rest[3 * i + k])), (hi[k] = Math.max(hi[k], rest[3 * i + k]));
  const radius = 0.5 * Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
  for (const v of [[0, 10], [30, 15], [-50, -5], [95, 20]]) {
    const baked = path.join(work, `baked_${v.join("_")}.ply`);
    anamorph(["bake", project, "--view", v.join(","), "-o", baked]);
    const ours = plyPositions(baked);
    // The eye of bake's camera (the model's framing), as the page's camera stands.
    const { points, acting } = await probe.evaluate(([p, e]) => window.deform(p, e), [Array.from(rest), pageEye(v)]);
    let err = 0, moved = 0, turnedMoved = 0;
    const noTurnBaked = path.join(work, `baked_noturn_${v.join("_")}.ply`);
    anamorph(["bake", noTurn, "--view", v.join(","), "-o", noTurnBaked]);
    const base0 = plyPositions(noTurnBaked);
    for (let i = 0; i < 3 * n; i += 3) {
      err = Math.max(err, Math.hypot(points[i] - ours[i], points[i + 1] - ours[i + 1], points[i + 2] - ours[i + 2]));
      moved = Math.max(moved, Math.hypot(ours[i] - rest[i], ours[i + 1] - rest[i + 1], ours[i + 2] - rest[i + 2]));
      turnedMoved = Math.max(turnedMoved, Math.hypot(ours[i] - base0[i], ours[i + 1] - base0[i + 1], ours[i + 2] - base0[i + 2]));
    }
    console.log(`view ${v}: web field vs bake |d| ${err.toExponential(2)} (radius ${radius.toFixed(3)}), moved ${moved.toFixed(4)}, by the turn ${turnedMoved.toFixed(4)}; acting ${JSON.stringify(acting)}`);
    check(err <= POINT_TOL * radius, `view ${v}: the page's field (WebGL2, its JS uniforms) gives bake's points (|d| ${err.toExponential(2)} <= ${(POINT_TOL * radius).toExponential(2)})`);
    if (v[0] !== 0) check(turnedMoved > 0.02 * radius, `view ${v}: the turn moves the ears (${turnedMoved.toFixed(4)} > ${(0.02 * radius).toFixed(4)})`);
  }
  await probe.close();

  // 3. frames vs `render -p`.
  const page = await site.open("exp");
  const shots = { key: [0, 10], side: [35, 10], up: [-20, 30], far: [100, 5] };
  const withTurn = refs(model, project, Object.values(shots), path.join(work, "ref.png"));
  const without = refs(model, noTurn, Object.values(shots), path.join(work, "ref_noturn.png"));
  for (const [i, [name, v]] of Object.entries(shots).entries()) {
    const web = await shot(page, path.join(work, `web_${name}.png`), v, false);
    const m = compare(web, withTurn[i]), cross = compare(web, without[i]), edit = compare(withTurn[i], without[i]);
    console.log(`${name} (${v}): web vs ours ${fmt(m)}; vs ours without the turn ${fmt(cross)}; ours with vs without ${fmt(edit)}`);
    check(agrees(m), `${name}: the page matches \`render -p\` (${fmt(m)})`);
    if (name === "side" || name === "far") check(edit.mad > 0.004 && m.mad < 0.5 * cross.mad,
      `${name}: the turn shows (ours with vs without ${fmt(edit)}) and the page has it (MAD ${m.mad.toFixed(4)} < half of ${cross.mad.toFixed(4)})`);
  }
  await page.close();
});
