// The export's page: the model (splats on Spark, or a lit mesh), orbit/zoom around it (as the studio's free view), a button per
// layer that flies to its key view, an "original" toggle. URL parameters: ?view=AZ,POLAR (degrees),
// &size=WxH (a fixed canvas instead of the window), &bg=R,G,B (background, 0..1; white by default),
// &clean (no controls drawn: for screenshots). An export with a camera path (`export-web --path`) has a
// play/pause button and a scrubber that fly the camera along the path's frames (field live); dragging
// the view, or a layer's button, leaves the path for the free orbit.
// A skinned character (an export of a project on a rigged model) plays its clip: a play/pause button and a
// time slider (&time=T starts paused at T seconds; &clip=NAME picks the clip), the field live on the
// moving character.
// window.anamorph is the page's handle for scripts and tests (setView, setOriginal, setShotFrame,
// setTime, setPlaying, clipState, settled).
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import { SparkRenderer } from "@sparkjsdev/spark";
import { AnamorphModel, orbitEye, orbitViewOf } from "./anamorph-field.js";

const params = new URLSearchParams(location.search);
const status = document.getElementById("status");
const fail = (e) => {
  const box = document.getElementById("error");
  box.textContent = `Anamorph: ${e && e.message ? e.message : e}`;
  box.style.display = "flex";
  window.anamorph = { error: String(e && e.message ? e.message : e) };
  console.error(e);
};

async function main() {
  if (params.has("clean")) document.body.classList.add("clean");
  const holder = document.getElementById("view");
  const fixed = params.get("size")?.match(/^(\d+)x(\d+)$/);
  const size = () => (fixed ? [Number(fixed[1]), Number(fixed[2])] : [window.innerWidth, window.innerHeight]);
  const renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
  if (!renderer.capabilities.isWebGL2) throw new Error("this page needs WebGL2");
  renderer.setPixelRatio(fixed ? 1 : window.devicePixelRatio);
  holder.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  const bg = params.get("bg")?.split(",").map(Number);
  scene.background = bg && bg.length === 3 && bg.every(Number.isFinite) ? new THREE.Color(...bg) : new THREE.Color(1, 1, 1);
  document.body.style.background = `#${scene.background.getHexString()}`;
  const model = await AnamorphModel.load("./");
  const isMesh = model.field.manifest.model.kind === "mesh";
  let spark = null;
  if (isMesh) {
    // A key light from above the viewer and a soft fill (three.js shades; only the shape is the field's).
    scene.add(new THREE.HemisphereLight(0xffffff, 0x808080, 1.5));
    const sun = new THREE.DirectionalLight(0xffffff, 1.5);
    sun.position.set(0.5, 1, 1);
    scene.add(sun);
  } else {
    spark = new SparkRenderer({ renderer });
    scene.add(spark);
  }
  const framing = model.field.manifest.framing;
  const target = new THREE.Vector3(...framing.target);
  const camera = new THREE.PerspectiveCamera(framing.fov_deg, 1, framing.radius * 0.01, framing.radius * 100);
  scene.add(model.mesh);
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.target.copy(target);
  controls.enableDamping = false;

  const resize = () => {
    const [w, h] = size();
    renderer.setSize(w, h, true);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  };
  resize();
  window.addEventListener("resize", resize);

  // The camera path: frame i puts the camera at the frame's eye, orientation and fov (field.json's "shot",
  // the cameras `anamorph shot` draws); the orbit controls rest meanwhile.
  const shotInfo = model.field.manifest.shot;
  let onPath = false, playing = false, playStart = 0, playFrom = 0, shotFrame = 0;
  const scrub = document.createElement("input");
  const play = document.createElement("button");
  const putShotFrame = (i) => {
    const f = shotInfo.frames[Math.max(0, Math.min(shotInfo.frames.length - 1, Math.round(i)))];
    shotFrame = shotInfo.frames.indexOf(f);
    camera.position.set(...f.eye);
    camera.quaternion.set(...f.quaternion);
    camera.fov = f.fov_deg;
    camera.updateProjectionMatrix();
    camera.updateMatrixWorld(true);
    scrub.value = String(shotFrame);
    onPath = true;
    controls.enabled = false;
  };
  const leavePath = () => {
    if (!onPath) return;
    onPath = playing = false;
    play.textContent = "▶";
    camera.fov = framing.fov_deg;
    camera.updateProjectionMatrix();
    controls.enabled = true;
  };
  if (shotInfo && shotInfo.frames.length) {
    play.textContent = "▶";
    play.title = `play the camera path (${shotInfo.source}, ${shotInfo.frames.length} frames at ${shotInfo.fps} fps)`;
    play.onclick = () => {
      if (playing) {
        playing = false;
        play.textContent = "▶";
        return;
      }
      putShotFrame(shotFrame >= shotInfo.frames.length - 1 ? 0 : shotFrame);
      playing = true;
      playStart = performance.now();
      playFrom = shotFrame;
      play.textContent = "⏸";
    };
    Object.assign(scrub, { type: "range", min: "0", max: String(shotInfo.frames.length - 1), step: "1", value: "0" });
    scrub.title = "the camera path's frames";
    scrub.oninput = () => {
      playing = false;
      play.textContent = "▶";
      putShotFrame(Number(scrub.value));
    };
    document.getElementById("bar").append(play, scrub);
    renderer.domElement.addEventListener("pointerdown", () => {
      if (!onPath) return;
      // Orbit on from where the path left the camera, about the framing's target.
      leavePath();
      controls.target.copy(target);
      controls.update();
    });
  }

  const deg = Math.PI / 180;
  const setView = (azDeg, polarDeg, radius = framing.radius) => {
    leavePath();
    controls.target.copy(target);
    camera.position.copy(orbitEye({ azimuth: azDeg * deg, polar: polarDeg * deg }, radius, target));
    camera.up.set(0, 1, 0);
    camera.lookAt(target);
    controls.update();
  };
  const start = params.get("view")?.split(",").map(Number);
  if (start && start.length === 2 && start.every(Number.isFinite)) setView(start[0], start[1]);
  else if (model.field.manifest.layers.length) {
    const v = model.field.manifest.layers[0].view;
    setView(v.azimuth_deg, v.polar_deg);
  } else setView(0, 0);

  const bar = document.getElementById("layers");
  model.field.manifest.layers.forEach((l) => {
    const b = document.createElement("button");
    b.textContent = l.name;
    b.title = `key view ${l.view.azimuth_deg.toFixed(1)}°, ${l.view.polar_deg.toFixed(1)}°${l.enabled ? "" : " (disabled)"}`;
    b.onclick = () => setView(l.view.azimuth_deg, l.view.polar_deg);
    bar.appendChild(b);
  });
  // A character's clip: play/pause and a time slider (seconds); playing loops over the clip.
  const character = model.mixer ? model : null;
  let clipPlaying = false, clipStart = 0, clipFrom = 0;
  const clipPlay = document.createElement("button");
  const clipTime = document.createElement("input");
  const clipLabel = document.createElement("span");
  const showTime = () => {
    clipTime.value = String(character.time);
    clipLabel.textContent = `${character.clip.name} ${character.time.toFixed(2)} s`;
  };
  const setClipPlaying = (on) => {
    clipPlaying = !!on && character.clip.duration > 0;
    clipPlay.textContent = clipPlaying ? "⏸" : "▶";
    clipStart = performance.now();
    clipFrom = character.time >= character.clip.duration ? 0 : character.time;
  };
  if (character && character.clip) {
    const want = params.get("clip");
    if (want) character.setClip(want);
    clipPlay.id = "clip-play";
    clipPlay.title = `play or pause the clip (${character.clips.map((c) => c.name).join(", ")})`;
    clipPlay.onclick = () => setClipPlaying(!clipPlaying);
    Object.assign(clipTime, { id: "clip-time", type: "range", min: "0", max: String(character.clip.duration), step: "0.01", value: "0" });
    clipTime.title = "the clip's time, s";
    clipTime.oninput = () => {
      setClipPlaying(false);
      character.setTime(Number(clipTime.value));
      showTime();
    };
    document.getElementById("bar").append(clipPlay, clipTime, clipLabel);
    const t0 = Number(params.get("time"));
    if (params.has("time") && Number.isFinite(t0)) {
      character.setTime(t0);
      setClipPlaying(false);
    } else setClipPlaying(true);
    showTime();
  }

  const original = document.getElementById("original");
  original.onchange = () => (model.original = original.checked);

  let frames = 0;
  renderer.setAnimationLoop(() => {
    if (playing) {
      const i = playFrom + Math.floor(((performance.now() - playStart) / 1000) * shotInfo.fps);
      if (i >= shotInfo.frames.length) {
        putShotFrame(shotInfo.frames.length - 1);
        playing = false;
        play.textContent = "▶";
      } else putShotFrame(i);
    }
    if (!onPath) controls.update();
    if (clipPlaying) {
      const d = character.clip.duration;
      character.setTime((clipFrom + (performance.now() - clipStart) / 1000) % d);
      showTime();
    }
    renderer.render(scene, camera);
    frames++;
    const v = orbitViewOf(camera.position, target);
    const acting = model.field.acting.layers.map((l, i) => `${model.field.manifest.layers[l].name} ${model.field.acting.weights[i].toFixed(2)}`);
    status.textContent = (onPath ? `frame ${shotInfo.frames[shotFrame].n} · ` : "") + (character && character.clip ? `${character.clip.name} ${character.time.toFixed(2)} s · ` : "") + `view ${(v.azimuth / deg).toFixed(1)}°, ${(v.polar / deg).toFixed(1)}° · ` +
      (model.original ? "original" : acting.length ? `acting: ${acting.join(", ")}` : "no layer acts");
  });

  // Resolves once the current view has been generated, sorted and drawn (a few frames after the last change).
  const settled = async () => {
    const waitFrames = (n) => new Promise((res) => { const f0 = frames; const tick = () => (frames >= f0 + n ? res() : requestAnimationFrame(tick)); tick(); });
    await waitFrames(3);
    for (let i = 0; spark && i < 600 && (spark.sorting || spark.sortDirty); ++i) await waitFrames(1);
    await waitFrames(3);
  };
  window.anamorph = {
    model, spark, camera, controls, manifest: model.field.manifest,
    setView: async (az, polar, radius) => { setView(az, polar, radius); await settled(); },
    // Frame i (0-based index into the path's frames) of the camera path; resolves once drawn.
    setShotFrame: async (i) => {
      if (!shotInfo) throw new Error("this export has no camera path (export-web --path)");
      playing = false;
      putShotFrame(i);
      await settled();
      return shotInfo.frames[shotFrame].n;
    },
    // Where the page is on the camera path: { onPath, playing, index, n } (n: the shot's frame number).
    shotState: () => ({ onPath, playing, index: shotFrame, n: shotInfo ? shotInfo.frames[shotFrame].n : null }),
    // A character: the clip's time t (seconds; pauses the clip), playing or not, and where it is.
    setTime: async (t, clip) => {
      if (!character || !character.clip) throw new Error("this export has no animated character");
      if (clip !== undefined && clip !== character.clip.name) character.setClip(clip);
      character.setTime(t);
      setClipPlaying(false);
      showTime();
      await settled();
      return character.time;
    },
    setPlaying: (on) => {
      if (!character || !character.clip) throw new Error("this export has no animated character");
      setClipPlaying(on);
    },
    clipState: () => (character && character.clip ? { clip: character.clip.name, time: character.time, playing: clipPlaying, duration: character.clip.duration } : null),
    setOriginal: async (on) => { original.checked = !!on; model.original = !!on; await settled(); },
    settled,
    acting: () => ({ layers: [...model.field.acting.layers], weights: [...model.field.acting.weights] }),
  };
  await settled();
  window.anamorph.ready = true;
}

main().catch(fail);
