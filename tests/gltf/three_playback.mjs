// Plays a shot.glb in three.js (GLTFLoader + AnimationMixer, the pinned three in web/node_modules, on
// node: no browser, no GPU) and checks, at each frame time t_i given in EXPECT.json, what a three.js
// page would show: the camera's world position, view direction (its local −Z) and up (+Y), and the
// morphed positions of given vertices, computed as three's vertex shader does (base + Σ influence ×
// relative morph target), against the values the test expects (tolerance TOL, default 1e-5).
//
//   node three_playback.mjs --web WEB_DIR --glb SHOT.glb --expect EXPECT.json
//
// EXPECT.json: {"frames": [{"t": s, "eye": [x,y,z], "forward": [...], "up": [...],
//                           "vertices": [[primitive, index, x, y, z], ...]}], "tol": 1e-5}
// Exit 0: all agree; 1: a mismatch (each printed); 77: three is not installed in WEB_DIR/node_modules.
import { existsSync, readFileSync } from "node:fs";
import path from "node:path";
import { pathToFileURL } from "node:url";

const args = {};
for (let i = 2; i < process.argv.length; i += 2) args[process.argv[i].replace(/^--/, "")] = process.argv[i + 1];
const web = path.resolve(args.web);
const threeDir = path.join(web, "node_modules", "three");
if (!existsSync(path.join(threeDir, "package.json"))) {
  console.log(`three_playback: SKIP: ${threeDir} is absent (run \`npm ci\` in ${web})`);
  process.exit(77);
}
const THREE = await import(pathToFileURL(path.join(threeDir, "build", "three.module.js")).href);
const { GLTFLoader } = await import(pathToFileURL(path.join(threeDir, "examples", "jsm", "loaders", "GLTFLoader.js")).href);

const expect = JSON.parse(readFileSync(args.expect, "utf8"));
const tol = expect.tol ?? 1e-5;
const bytes = readFileSync(args.glb);
const gltf = await new GLTFLoader().parseAsync(bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength), "");

const failures = [];
const near = (a, b, what) => {
  const d = Math.max(...a.map((x, k) => Math.abs(x - b[k])));
  if (!(d <= tol)) failures.push(`${what}: three.js ${a.map((x) => x.toFixed(7))} vs expected ${b.map((x) => x.toFixed(7))} (|d| = ${d})`);
};

if (gltf.cameras.length !== 1) failures.push(`${gltf.cameras.length} cameras, expected 1`);
if (gltf.animations.length !== 1) failures.push(`${gltf.animations.length} animations, expected 1`);
const camera = gltf.cameras[0];
const meshes = [];
gltf.scene.traverse((o) => { if (o.isMesh) meshes.push(o); });
const mixer = new THREE.AnimationMixer(gltf.scene);
const action = mixer.clipAction(gltf.animations[0]);
action.setLoop(THREE.LoopOnce);  // the last frame's time holds the last frame (no wrap to the first)
action.clampWhenFinished = true;
action.play();

for (const [i, f] of expect.frames.entries()) {
  mixer.setTime(f.t);
  gltf.scene.updateMatrixWorld(true);
  const pos = new THREE.Vector3(), q = new THREE.Quaternion();
  camera.getWorldPosition(pos);
  camera.getWorldQuaternion(q);
  near(pos.toArray(), f.eye, `frame ${i}: camera position`);
  near(new THREE.Vector3(0, 0, -1).applyQuaternion(q).toArray(), f.forward, `frame ${i}: view direction`);
  near(new THREE.Vector3(0, 1, 0).applyQuaternion(q).toArray(), f.up, `frame ${i}: camera up`);
  for (const [p, v, ...want] of f.vertices) {
    const mesh = meshes[p];
    const g = mesh.geometry;
    const got = [0, 1, 2].map((c) => g.attributes.position.array[3 * v + c]);
    if (!g.morphTargetsRelative) failures.push("morph targets are not relative");
    g.morphAttributes.position.forEach((target, k) => {
      const w = mesh.morphTargetInfluences[k];
      for (let c = 0; c < 3; ++c) got[c] += w * target.array[3 * v + c];
    });
    near(got, want, `frame ${i}: primitive ${p} vertex ${v}`);
  }
}
for (const f of failures) console.log(`FAIL ${f}`);
console.log(`three_playback: ${expect.frames.length} frames, ${failures.length} mismatches (three ${THREE.REVISION})`);
process.exit(failures.length ? 1 : 0);
