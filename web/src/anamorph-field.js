// Anamorph's view-dependent field in a three.js scene, on Spark's Gaussian-splat renderer.
//
// The field runs on the GPU as a Spark per-splat modifier (a "dyno" with custom GLSL): field.glsl, the
// one source our desktop renderer compiles too, evaluates f_v and its Jacobian J at every splat's rest
// centre; the glue below turns J into the deformed Gaussian (Σ' = J Σ Jᵀ, re-expressed as Spark's
// scales + rotation). Spark runs modifiers when it generates the frame's splats and sorts the generated
// splats, so the depth order is that of the DEFORMED centres. Per view, this module computes on the CPU
// what depends only on the view (which layers act, their weights B_k(v)) and hands it to the shader as
// uniforms, exactly as the C++ DeformationField does (composition mode).
//
// In a page of your own (three.js + Spark, an import map for "three" and "@sparkjsdev/spark"):
//   import { AnamorphModel } from "./anamorph-field.js";
//   const model = await AnamorphModel.load("./");   // the export-web folder: field.json, field.glsl, model
//   scene.add(model.mesh);                           // the field follows whatever camera renders it
import * as THREE from "three";
import { SplatMesh, dyno } from "@sparkjsdev/spark";

const MAX_ACTIVE = 64;  // the uniform arrays' size in field.glsl

// Wraps an angle to (−π, π], as core/camera.h's wrap_angle.
export function wrapAngle(a) {
  let r = a - 2 * Math.PI * Math.round(a / (2 * Math.PI));
  if (r <= -Math.PI) r += 2 * Math.PI;
  if (r > Math.PI) r -= 2 * Math.PI;
  return r;
}

// The orbit view (azimuth θ, elevation η; radians) of an eye around a target (camera.h's conventions:
// eye = target + r (cos η sin θ, sin η, cos η cos θ), Y up, the front faces +Z).
export function orbitViewOf(eye, target) {
  const d = new THREE.Vector3().subVectors(eye, target);
  const r = d.length();
  if (!(r > 0)) return { azimuth: 0, polar: 0 };
  return { azimuth: Math.atan2(d.x, d.z), polar: Math.asin(Math.max(-1, Math.min(1, d.y / r))) };
}

// The eye of orbit view (θ, η) at radius r around target.
export function orbitEye(view, radius, target) {
  const c = Math.cos(view.polar);
  return new THREE.Vector3(c * Math.sin(view.azimuth), Math.sin(view.polar), c * Math.cos(view.azimuth))
    .multiplyScalar(radius)
    .add(target);
}

function directionOf(v) {
  const c = Math.cos(v.polar);
  return [c * Math.sin(v.azimuth), Math.sin(v.polar), c * Math.cos(v.azimuth)];
}

// B_k(v) (field/view_basis.h): separable exp(−σθ Δθ² − ση Δη²) or geodesic exp(−σ angle²).
export function basisWeight(basis, key, v) {
  if (basis.kind === "geodesic") {
    const a = directionOf(key), b = directionOf(v);
    const dot = Math.max(-1, Math.min(1, a[0] * b[0] + a[1] * b[1] + a[2] * b[2]));
    const ang = Math.acos(dot);
    return Math.exp(-basis.sigma_azimuth * ang * ang);
  }
  const dt = wrapAngle(v.azimuth - key.azimuth), de = wrapAngle(v.polar - key.polar);
  return Math.exp(-basis.sigma_azimuth * dt * dt - basis.sigma_polar * de * de);
}

// The acting layers at view v, in stacking order, with their weights (DeformationField::active_layers).
export function activeLayers(manifest, v) {
  const out = { layers: [], weights: [] };
  manifest.layers.forEach((l, i) => {
    if (!l.enabled) return;
    const key = { azimuth: (l.view.azimuth_deg * Math.PI) / 180, polar: (l.view.polar_deg * Math.PI) / 180 };
    const w = basisWeight(l.basis, key, v);
    if (w > 0 && w >= manifest.weight_cutoff) {
      out.layers.push(i);
      out.weights.push(w);
    }
  });
  if (out.layers.length > MAX_ACTIVE) throw new Error(`anamorph: ${out.layers.length} layers act at this view; the shader takes ${MAX_ACTIVE}`);
  return out;
}

// Spark's Gsplat keeps scales and a rotation quaternion (x, y, z, w); the field gives J. The deformed
// covariance M Mᵀ, M = J R diag(s), is diagonalised with field.glsl's own Jacobi rotations.
const GLUE = `
mat3 anamorph_quat_mat(vec4 q) {
  return mat3(1.0 - 2.0 * (q.y * q.y + q.z * q.z), 2.0 * (q.x * q.y + q.w * q.z), 2.0 * (q.x * q.z - q.w * q.y),
              2.0 * (q.x * q.y - q.w * q.z), 1.0 - 2.0 * (q.x * q.x + q.z * q.z), 2.0 * (q.y * q.z + q.w * q.x),
              2.0 * (q.x * q.z + q.w * q.y), 2.0 * (q.y * q.z - q.w * q.x), 1.0 - 2.0 * (q.x * q.x + q.y * q.y));
}
void anamorph_deform(inout vec3 center, inout vec3 scales, inout vec4 quat) {
  if (u_field_count == 0) return;
  mat3 J;
  center = field_eval(center, J);
  mat3 M = J * anamorph_quat_mat(normalize(quat)) * mat3(scales.x, 0.0, 0.0, 0.0, scales.y, 0.0, 0.0, 0.0, scales.z);
  mat3 S = M * transpose(M), V = mat3(1.0);
  for (int sweep = 0; sweep < 8; ++sweep) {
    field_jacobi(S, V, 0, 1);
    field_jacobi(S, V, 0, 2);
    field_jacobi(S, V, 1, 2);
  }
  if (dot(V[0], cross(V[1], V[2])) < 0.0) V[2] = -V[2];
  scales = sqrt(max(vec3(S[0][0], S[1][1], S[2][2]), vec3(1e-20)));
  vec4 q = field_quaternion(V);  // (w, x, y, z)
  quat = vec4(q.y, q.z, q.w, q.x);
}
`;

function dataTexture(data, width, rows, integer) {
  const tex = integer
    ? new THREE.DataTexture(data, width, rows, THREE.RedIntegerFormat, THREE.UnsignedIntType)
    : new THREE.DataTexture(data, width, rows, THREE.RGBAFormat, THREE.FloatType);
  tex.internalFormat = integer ? "R32UI" : "RGBA32F";
  tex.minFilter = tex.magFilter = THREE.NearestFilter;
  tex.generateMipmaps = false;
  tex.flipY = false;
  tex.unpackAlignment = 4;
  tex.needsUpdate = true;
  return tex;
}

// The field: its manifest, its tables as textures, its shader, and the uniforms it sets per view.
export class AnamorphField {
  constructor(manifest, binary, glsl) {
    if (manifest.format !== "anamorph-web-field") throw new Error("anamorph: field.json is not an Anamorph web field");
    if (manifest.version > 1) throw new Error(`anamorph: field.json version ${manifest.version} is newer than this player (1)`);
    const head = new DataView(binary);
    const magic = new TextDecoder().decode(new Uint8Array(binary, 0, 8));
    if (magic !== "ANMFIELD" || binary.byteLength !== manifest.bytes)
      throw new Error(`anamorph: ${manifest.binary} is not the field the manifest describes (${binary.byteLength} bytes, expected ${manifest.bytes})`);
    if (head.getUint32(8, true) !== manifest.version) throw new Error("anamorph: field.bin and field.json versions differ");
    const t = manifest.tables;
    const w = t.width;
    const at = t.offsets;
    this.manifest = manifest;
    this.target = new THREE.Vector3(...manifest.framing.target);
    this.original = false;  // true: the undeformed model (the page's "original" toggle)
    this.active = new Int32Array(4 * 16);
    this.weights = new Float32Array(4 * 16);
    this.uniforms = {
      u_field_layers: { value: dataTexture(new Float32Array(binary, at.layers, 4 * w * t.layer_rows), w, t.layer_rows, false) },
      u_field_uints: { value: dataTexture(new Uint32Array(binary, at.uints, w * t.uint_rows), w, t.uint_rows, true) },
      u_field_tri_rest: { value: dataTexture(new Float32Array(binary, at.tri_rest, 4 * w * t.tri_rows), w, t.tri_rows, false) },
      u_field_tri_map: { value: dataTexture(new Float32Array(binary, at.tri_map, 4 * w * t.tri_rows), w, t.tri_rows, false) },
      u_field_width_log2: { value: t.width_log2 },
      u_field_count: { value: 0 },
      u_field_active: { value: this.active },
      u_field_weight: { value: this.weights },
      u_field_vdg: { value: 0 },
    };
    this.view = { azimuth: 0, polar: 0 };
    this.acting = { layers: [], weights: [] };
    const uniforms = this.uniforms;
    const globals = [glsl, GLUE];
    this.modifier = new dyno.Dyno({
      inTypes: { gsplat: dyno.Gsplat },
      outTypes: { gsplat: dyno.Gsplat },
      generate: ({ inputs, outputs }) => ({
        globals,
        uniforms,
        statements: [
          `${outputs.gsplat} = ${inputs.gsplat};`,
          `if (isGsplatActive(${outputs.gsplat}.flags)) anamorph_deform(${outputs.gsplat}.center, ${outputs.gsplat}.scales, ${outputs.gsplat}.quaternion);`,
        ],
      }),
    });
  }

  static async load(base = "./") {
    const url = (f) => new URL(f, new URL(base, document.baseURI)).href;
    const get = async (f) => {
      const r = await fetch(url(f));
      if (!r.ok) throw new Error(`anamorph: cannot load ${url(f)}: ${r.status} ${r.statusText}`);
      return r;
    };
    const manifest = await (await get("field.json")).json();
    const [binary, glsl] = await Promise.all([
      get(manifest.binary).then((r) => r.arrayBuffer()),
      get(manifest.shader).then((r) => r.text()),
    ]);
    return new AnamorphField(manifest, binary, glsl);
  }

  // Sets the uniforms for view v (radians). Returns true when they changed.
  setView(v) {
    const acting = this.original ? { layers: [], weights: [] } : activeLayers(this.manifest, v);
    const same =
      acting.layers.length === this.acting.layers.length &&
      acting.layers.every((l, i) => l === this.acting.layers[i] && Math.fround(acting.weights[i]) === this.weights[i]);
    this.view = v;
    if (same) return false;
    this.acting = acting;
    this.active.fill(0);
    this.weights.fill(0);
    acting.layers.forEach((l, i) => {
      this.active[i] = l;
      this.weights[i] = acting.weights[i];
    });
    this.uniforms.u_field_count.value = acting.layers.length;
    return true;
  }
}

// A splat model with its field: `mesh` is a Spark SplatMesh whose splats the field deforms for the
// camera that renders it (the view is that camera's direction from the model's centre, in the mesh's
// own frame, so the mesh may be moved, turned and scaled in the scene).
export class AnamorphModel {
  constructor(field, mesh) {
    this.field = field;
    this.mesh = mesh;
    mesh.objectModifier = field.modifier;
    const update = mesh.update.bind(mesh);
    const toObject = new THREE.Matrix4(), eye = new THREE.Vector3();
    mesh.update = (ctx) => {
      mesh.updateMatrixWorld();
      eye.setFromMatrixPosition(ctx.viewToWorld).applyMatrix4(toObject.copy(mesh.matrixWorld).invert());
      if (field.setView(orbitViewOf(eye, field.target))) mesh.updateVersion();
      update(ctx);
    };
  }

  static async load(base = "./", options = {}) {
    const field = await AnamorphField.load(base);
    const url = new URL(field.manifest.model.file, new URL(base, document.baseURI)).href;
    const mesh = new SplatMesh({ url, ...options });
    await mesh.initialized;
    const n = mesh.packedSplats?.numSplats ?? mesh.numSplats;
    if (n !== field.manifest.model.splats)
      throw new Error(`anamorph: ${field.manifest.model.file} has ${n} splats, the field was made for ${field.manifest.model.splats}`);
    return new AnamorphModel(field, mesh);
  }

  // Shows the undeformed model (true) or the field's (false).
  set original(on) {
    this.field.original = !!on;
    this.field.setView(this.field.view);
    this.mesh.updateVersion();
  }
  get original() {
    return this.field.original;
  }
}
