// A skinned character in the web page: `anamorph export-web` of a project on the rigged demo bunny
// (demo-character) writes a page in which the bunny plays its clip (three.js SkinnedMesh and
// AnimationMixer from the exported .glb) with the field live, evaluated in bind space before three.js's
// skinning. Headless Chromium (SwiftShader WebGL2) opens it from a local HTTP server; frames of the page
// at several (camera, clip time) pairs are compared with `anamorph render -p PROJECT --clip C --time T`
// from the same cameras, by silhouette (three.js shades its own way), as test_export_web.mjs compares its
// mesh page (MESH_XOR_TOL, the same green background).
//
// The project: `anamorph demo --character` (its ears layer, authored in the rest pose from the front and
// anchored to the head) and a second layer authored at t = 2 s of the clip (the bunny turned half round)
// from behind, anchored to the body, pulling one ear out: two layer groups, the second conjugated by
// the skinning transforms of its authoring pose. Then a turn layer on the character (an ear, authored at
// t = 2 s, anchored to the head) against `render -p --clip --time` at two times.
//
//   node test_web_character.mjs --anamorph BIN --web WEB_DIR --work WORK_DIR
//
// Exit 0: passed; 1: failed; 77 (ctest SKIP_RETURN_CODE): web/node_modules is absent or Chromium cannot
// start (a failure under ANAMORPH_REQUIRE_ALL=1).
import { existsSync, readFileSync, writeFileSync } from "node:fs";
import path from "node:path";
import { MESH_XOR_TOL, SIZE, browserTest, shot } from "./harness.mjs";
import { compare } from "./web_util.mjs";

const CLIP = "turn_and_wave";

const { check, work, anamorph, refs: render, run } = browserTest("web_character");

// `render` of the model (with -p project, or undeformed) at clip time t from views, cut into SIZE² tiles.
const refs = (project, t, views, file) => render("demo-character", project, views, file, ["--clip", CLIP, "--time", String(t)]);

run(async (browser, site) => {
  const demo = path.join(work, "demo");
  anamorph(["demo", "--character", "-o", demo, "--frames", "2"]);
  const project = path.join(demo, "character.anamorph.json");
  // The second layer, at t = 2 s: the bunny faces −Z, seen from behind the rest pose's front (180°, 10°)
  // it shows its face; one ear (its left, on the image's right) pulled out and up, the other ear, the face
  // and the feet held. One-sided, so that a displacement not carried through the pose's half turn would
  // pull the wrong ear.
  writeFileSync(path.join(work, "ear.handles.json"), JSON.stringify({ handles: [
    { at: [162, 51] }, { at: [238, 51], translate: [45, -35] },
    { at: [200, 285] }, { at: [168, 349] }, { at: [232, 349] }, { at: [200, 210] },
  ] }));
  anamorph(["edit", project, "--add-layer", "--view", "180,10", "--width", "25,25", "--handles", path.join(work, "ear.handles.json"),
    "--size", `${SIZE}x${SIZE}`, "--clip", CLIP, "--time", "2", "--anchor", "body", "--name", "one ear (t=2)"]);
  const exp = path.join(work, "exp");
  const r = anamorph(["export-web", project, "-o", exp, "--size", `${SIZE}x${SIZE}`]);
  const manifest = JSON.parse(readFileSync(path.join(exp, "field.json"), "utf8"));
  const ch = manifest.character;
  check(existsSync(path.join(exp, "model.glb")) && ch && ch.joints.length === 7 && ch.clips.some((c) => c.name === CLIP),
    `export-web of a character writes its skinned glb and field.json's "character" (${r.out.trim()})`);
  check(ch && ch.groups.length === 2 && ch.groups[0].identity && !ch.groups[1].identity &&
    ch.joints[ch.groups[0].anchor] === "head" && ch.joints[ch.groups[1].anchor] === "body" && ch.groups[1].pose.time === 2,
  `two layer groups: the ears at the rest pose anchored to the head, one ear at t = 2 anchored to the body (${JSON.stringify(ch?.groups.map((g) => [g.first, g.count, ch.joints[g.anchor], g.pose, g.identity]))})`);
  // The glb read back by our own reader keeps the rig (info lists the skeleton and the clip).
  const info = anamorph(["info", path.join(exp, "model.glb")]).out;
  check(/turn_and_wave/.test(info) && /ear_l/.test(info), "the exported model.glb keeps its skeleton and clip (anamorph info)");

  // (camera view, clip time) pairs: rest pose from the front (both layers on: the body's turn maps the
  // camera onto the second layer's key view); turned a quarter, seen from where the face now looks
  // (strongly on); turned a quarter, seen from the rest pose's front (the side of the head: off); and a
  // time between keys with the arm up, from a three-quarter view.
  const cases = [
    { name: "rest-front", view: [0, 10], t: 0, on: true },
    { name: "turned-face", view: [90, 10], t: 1, on: true },
    { name: "turned-side", view: [0, 10], t: 1, on: false },
    { name: "wave-three-quarter", view: [-150, 15], t: 2.3, on: null },
  ];
  const byTime = new Map();
  cases.forEach((c) => byTime.set(c.t, [...(byTime.get(c.t) ?? []), c]));
  for (const [t, cs] of byTime) {
    const defs = refs(project, t, cs.map((c) => c.view), path.join(work, `ref_t${t}.png`));
    const origs = refs(null, t, cs.map((c) => c.view), path.join(work, `ref_t${t}_original.png`));
    cs.forEach((c, i) => Object.assign(c, { ref: defs[i], refOrig: origs[i] }));
  }

  const page = await site.open("exp");
  const state = await page.evaluate(() => window.anamorph.clipState());
  check(state && state.clip === CLIP && state.playing && Math.abs(state.duration - 4) < 1e-9, `the page plays the clip on load (${JSON.stringify(state)})`);
  for (const c of cases) {
    const web = await shot(page, path.join(work, `web_${c.name}.png`), c.view, false, c.t);
    const acting = await page.evaluate(() => window.anamorph.acting());
    const m = compare(web, c.ref), edit = compare(c.ref, c.refOrig);
    console.log(`${c.name} (view ${c.view}, t ${c.t}): web vs ours deformed XOR ${m.xor.toFixed(4)}; ours deformed vs undeformed XOR ${edit.xor.toFixed(4)}; acting ${JSON.stringify(acting)}`);
    check(m.xor <= MESH_XOR_TOL, `${c.name}: the page's silhouette matches \`render -p --clip ${CLIP} --time ${c.t}\` (XOR ${m.xor.toFixed(4)} <= ${MESH_XOR_TOL})`);
    if (c.on === true) {
      check(acting.layers.length === 2 && acting.weights.every((w) => w > 0.9) && edit.xor > 5 * MESH_XOR_TOL,
        `${c.name}: both layers act strongly and the edit shows (weights ${acting.weights.map((w) => w.toFixed(3))}, edit XOR ${edit.xor.toFixed(4)})`);
      const off = await shot(page, path.join(work, `web_${c.name}_original.png`), c.view, true, c.t);
      const vsDef = compare(off, c.ref), vsOrig = compare(off, c.refOrig);
      check(vsDef.xor > 3 * MESH_XOR_TOL && vsOrig.xor <= MESH_XOR_TOL,
        `${c.name}, field off: the page misses the deformed silhouette (XOR ${vsDef.xor.toFixed(4)}) and matches the posed, undeformed \`render --clip --time\` (${vsOrig.xor.toFixed(4)})`);
    }
    if (c.on === false)
      check(acting.weights.every((w) => w < 0.05) && edit.xor <= MESH_XOR_TOL,
        `${c.name}: seen from the side of the turned head, no layer acts much (weights ${acting.weights.map((w) => w.toFixed(3))})`);
  }
  // What the agreement rests on: the same page with the second group NOT conjugated by its authoring
  // pose's skinning transforms (its bind-space displacement taken as posed-space), or with the anchors
  // ignored (the view measured in the model's frame), misses `render -p` where the bunny has turned.
  const turned = cases.find((c) => c.name === "turned-face");
  for (const [what, broken] of [["no conjugation", "conj"], ["no anchors", "anchor"]]) {
    await page.evaluate(async (b) => {
      const { model } = window.anamorph, f = model.field;
      if (b === "conj") f.manifest.character.groups[1].identity = true;
      else model.anchorsNow = () => f.anchorsThen;
      f.acting = { layers: [null], weights: [], ranges: [] };  // rewrite the uniforms
      await window.anamorph.settled();
    }, broken);
    const img = await shot(page, path.join(work, `web_broken_${broken}.png`), turned.view, false, turned.t);
    const m = compare(img, turned.ref);
    check(m.xor > 3 * MESH_XOR_TOL, `${what}: the page would miss \`render -p\` at ${turned.name} (XOR ${m.xor.toFixed(4)} > ${3 * MESH_XOR_TOL})`);
    await page.evaluate(async (b) => {
      const { model } = window.anamorph, f = model.field;
      if (b === "conj") f.manifest.character.groups[1].identity = false;
      else delete model.anchorsNow;
      f.acting = { layers: [null], weights: [], ranges: [] };
      await window.anamorph.settled();
    }, broken);
  }
  const again = compare(await shot(page, path.join(work, "web_turned-face_again.png"), turned.view, false, turned.t), turned.ref);
  check(again.xor <= MESH_XOR_TOL, `restored, the page matches again (XOR ${again.xor.toFixed(4)})`);

  // Playing moves the clip on; the slider's time is the clip's.
  const s0 = await page.evaluate(() => window.anamorph.clipState());
  await page.evaluate(() => window.anamorph.setPlaying(true));
  await page.waitForTimeout(800);
  const s1 = await page.evaluate(() => window.anamorph.clipState());
  const slider = await page.evaluate(() => Number(document.getElementById("clip-time").value));
  await page.evaluate(() => window.anamorph.setPlaying(false));
  check(!s0.playing && s1.playing && s1.time > s0.time + 0.2 && Math.abs(slider - s1.time) < 0.05,
    `play moves the paused clip on from ${s0.time.toFixed(2)} s (now ${s1.time.toFixed(2)} s, slider ${slider.toFixed(2)})`);
  await page.close();

  // A turn layer on the character (design §30): the left ear, picked at t = 2 s from the face view and
  // anchored to the head, turns toward the camera as the head sees it. Its drive angles in the page come
  // from the anchor's eye; without them (the page before) the ear would not turn.
  const turnProject = path.join(work, "turn.anamorph.json");
  anamorph(["new", "demo-character", "-o", turnProject]);
  anamorph(["edit", turnProject, "--add-turn-layer", "--view", "180,0", "--size", "200x200", "--pick", "115,50",
    "--clip", CLIP, "--time", "2", "--anchor", "head", "--limit-az", "-60,60", "--gain-el", "0", "--name", "ear"]);
  anamorph(["export-web", turnProject, "-o", path.join(work, "turn_exp"), "--size", `${SIZE}x${SIZE}`]);
  const turnCases = [
    { name: "turn-key", view: [180, 0], t: 2, alpha: 0 },
    { name: "turn-side-t2", view: [220, 0], t: 2, alpha: 40 },
    { name: "turn-side-t1", view: [130, 0], t: 1, alpha: 40 },
    { name: "turn-limit-t1", view: [200, 0], t: 1, alpha: 60 },
  ];
  for (const c of turnCases) {
    [c.ref] = refs(turnProject, c.t, [c.view], path.join(work, `turn_ref_${c.name}.png`));
    [c.refOrig] = refs(null, c.t, [c.view], path.join(work, `turn_orig_${c.name}.png`));
  }
  const turnPage = await site.open("turn_exp");
  for (const c of turnCases) {
    const web = await shot(turnPage, path.join(work, `web_${c.name}.png`), c.view, false, c.t);
    const angles = await turnPage.evaluate(() => [...window.anamorph.model.field.acting.turn]);
    const m = compare(web, c.ref), edit = compare(c.ref, c.refOrig), vsOrig = compare(web, c.refOrig);
    console.log(`${c.name} (view ${c.view}, t ${c.t}): web vs ours XOR ${m.xor.toFixed(4)}; ours turned vs plain ${edit.xor.toFixed(4)}; web vs plain ${vsOrig.xor.toFixed(4)}; angles ${JSON.stringify(angles)}`);
    check(m.xor <= MESH_XOR_TOL, `${c.name}: the page's turned ear matches \`render -p --clip ${CLIP} --time ${c.t}\` (XOR ${m.xor.toFixed(4)} <= ${MESH_XOR_TOL})`);
    const a = (angles[0] ?? 0) * 180 / Math.PI;
    check(Math.abs(Math.abs(a) - c.alpha) < 1.5, `${c.name}: the ear's azimuth turn is ${c.alpha} degrees as the head sees the camera (${a.toFixed(2)})`);
    if (c.alpha >= 40) check(edit.xor > 2 * m.xor, `${c.name}: the turn shows (turned vs plain XOR ${edit.xor.toFixed(4)} > 2 × ${m.xor.toFixed(4)})`);
  }
  await turnPage.close();
});
