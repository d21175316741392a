// Anamorph's view-dependent field in a three.js scene: Gaussian splats on Spark, meshes on three.js's own
// materials, both running field.glsl, the one GLSL source our desktop renderer compiles too.
//
// AnamorphField holds what splats and meshes share: the manifest, the field's tables as data textures,
// the shader source and the uniforms it reads. Per view, it computes on the CPU what depends only on the
// view (which layers act and their weights, for the composition and the VDG blend; anamorph-views.js,
// as the C++ DeformationField does) and sets the uniforms; the GPU evaluates f_v and its Jacobian J.
//   Splats: a Spark per-splat modifier (a "dyno" with custom GLSL) deforms every splat's centre and its
//   Gaussian (Σ' = J Σ Jᵀ, re-expressed as Spark's scales + rotation). Spark runs modifiers when it
//   generates the frame's splats and sorts the generated splats, so the depth order is that of the
//   DEFORMED centres.
//   Meshes (a .glb, loaded with GLTFLoader): the material's vertex stage (onBeforeCompile) moves each
//   vertex by field_eval and turns its normal by the cofactor cof(J) n; the z-buffer orders them.
//
// In a page of your own (an import map for "three", "three/addons/" and "@sparkjsdev/spark"; for splats a
// SparkRenderer in the scene, for meshes lights for the lit material):
//   import { AnamorphModel } from "./anamorph-field.js";
//   const model = await AnamorphModel.load("./");   // the export-web folder: field.json, field.glsl, model
//   scene.add(model.mesh);                           // the field follows whatever camera renders it
// model.mesh is a Spark SplatMesh (splat exports) or a three.js Group (mesh exports); model.original =
// true shows the undeformed model. A .spz SplatMesh is turned half a turn about X (SPZ's axes): to place
// the model, put model.mesh in a Group and move, turn or scale the group.
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
import { SplatMesh, dyno } from "@sparkjsdev/spark";
import { activeLayers, anchorEye, characterActiveLayers, directionOf, viewOfDirection } from "./anamorph-views.js";

export { activeLayers, anchorEye, basisWeight, characterActiveLayers, layerWeights, wrapAngle } from "./anamorph-views.js";

const MAX_ACTIVE = 64;  // the uniform arrays' size in field.glsl
const MAX_GROUPS = 16;  // a character's layer groups (u_anamorph_group)

// The orbit view (azimuth θ, elevation η; radians) of an eye around a target (camera.h's conventions:
// eye = target + r (cos η sin θ, sin η, cos η cos θ), Y up, the front faces +Z).
export function orbitViewOf(eye, target) {
  return viewOfDirection([eye.x - target.x, eye.y - target.y, eye.z - target.z]) ?? { azimuth: 0, polar: 0 };
}

// The eye of orbit view (θ, η) at radius r around target.
export function orbitEye(view, radius, target) {
  return new THREE.Vector3(...directionOf(view)).multiplyScalar(radius).add(target);
}

// Splats: Spark's Gsplat keeps scales and a rotation quaternion (x, y, z, w); the field gives J. The
// deformed covariance M Mᵀ, M = J R diag(s), is diagonalised with field.glsl's own Jacobi rotations.
// u_anamorph_axes: the file's axes relative to the model's frame ((1, −1, −1) for .spz, whose RUB axes
// Spark keeps): the field acts in the model's frame, F J F in the file's.
const SPLAT_GLUE = `
uniform vec3 u_anamorph_axes;
mat3 anamorph_quat_mat(vec4 q) {
  return mat3(1.0 - 2.0 * (q.y * q.y + q.z * q.z), 2.0 * (q.x * q.y + q.w * q.z), 2.0 * (q.x * q.z - q.w * q.y),
              2.0 * (q.x * q.y - q.w * q.z), 1.0 - 2.0 * (q.x * q.x + q.z * q.z), 2.0 * (q.y * q.z + q.w * q.x),
              2.0 * (q.x * q.z + q.w * q.y), 2.0 * (q.y * q.z - q.w * q.x), 1.0 - 2.0 * (q.x * q.x + q.y * q.y));
}
void anamorph_deform(inout vec3 center, inout vec3 scales, inout vec4 quat) {
  if (u_field_count == 0) return;
  mat3 J;
  vec3 F = u_anamorph_axes;
  center = F * field_eval(F * center, J);
  J = mat3(F.x * F * J[0], F.y * F * J[1], F.z * F * J[2]);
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

// Meshes: three.js's vertex chunks, with the deformed position and the cofactor normal (as deform_mesh
// and field.glsl's ANAMORPH_FIELD_MESH entry). beginnormal_vertex runs before begin_vertex.
const MESH_NORMAL = `
vec3 objectNormal = vec3( normal );
vec3 anamorph_position = position;
if (u_field_count > 0) {
  mat3 J;
  anamorph_position = field_eval(position, J);
  vec3 n = field_normal(J, objectNormal);  // field.glsl: the cofactor normal, normalised
  objectNormal = dot(n, n) > 0.0 ? n : objectNormal;
}
#ifdef USE_TANGENT
  vec3 objectTangent = vec3( tangent.xyz );
#endif
`;
const MESH_POSITION = `
vec3 transformed = anamorph_position;
#ifdef USE_ALPHAHASH
  vPosition = vec3( position );
#endif
`;

// A skinned character (field.json's "character"): the field lives in bind space and runs BEFORE three.js's
// skinning, as anamorph/apply/character_field.h. Per layer group g (consecutive layers with one authoring
// pose t_g and anchor joint) with S_g = Σ_j w_j K_j(t_g), the vertex's blended skinning transform at the
// authoring pose (from the skin weights and the pose's skinning matrices, a texture row per group):
//   D_0 = p,  D_g = S_g⁻¹ f_g(S_g D_{g−1}),  J = Π_g L_g⁻¹ Df_g L_g  (L_g the linear part of S_g),
// the normal by cof(J); three.js's skinning then poses D_n at the current time (skinning_vertex).
// f_g is field.glsl's field_eval_range over the group's acting layers, weighed (on the CPU) for the camera
// as the group's anchor sees it (anchorEye). A group at the bind pose (identity) is not conjugated; a
// vertex whose S_g is singular is left alone by that group.
const CHARACTER_GLUE = `
uniform highp sampler2D u_anamorph_pose;  // RGBA32F: row g, texels 3j..3j+2 the rows of K_j(t_g)
uniform int u_anamorph_groups;
uniform ivec4 u_anamorph_group[${MAX_GROUPS}];  // per group: begin, end (into u_field_active), identity, 0
vec3 anamorph_character(vec3 p, inout vec3 n) {
  vec3 d = p;
  mat3 J = mat3(1.0);
  bool moved = false;
  for (int g = 0; g < u_anamorph_groups; ++g) {
    ivec4 gr = u_anamorph_group[g];
    if (gr.x >= gr.y) continue;
    mat3 L = mat3(1.0);
    vec3 c = vec3(0.0);
#ifdef USE_SKINNING
    if (gr.z == 0) {
      vec4 r0 = vec4(0.0), r1 = vec4(0.0), r2 = vec4(0.0);
      for (int k = 0; k < 4; ++k) {
        float w = skinWeight[k];
        if (w == 0.0) continue;
        int j = int(skinIndex[k]);
        r0 += w * texelFetch(u_anamorph_pose, ivec2(3 * j, g), 0);
        r1 += w * texelFetch(u_anamorph_pose, ivec2(3 * j + 1, g), 0);
        r2 += w * texelFetch(u_anamorph_pose, ivec2(3 * j + 2, g), 0);
      }
      L = mat3(r0.x, r1.x, r2.x, r0.y, r1.y, r2.y, r0.z, r1.z, r2.z);
      c = vec3(r0.w, r1.w, r2.w);
    }
#endif
    if (!(abs(determinant(L)) >= 1e-12)) continue;
    mat3 Jf;
    vec3 f = field_eval_range(L * d + c, gr.x, gr.y, Jf);
    mat3 Li = inverse(L);
    d = Li * (f - c);
    J = Li * Jf * L * J;
    moved = true;
  }
  if (moved) {
    vec3 m = field_normal(J, n);
    n = dot(m, m) > 0.0 ? m : n;
  }
  return d;
}
`;
const CHARACTER_NORMAL = `
vec3 objectNormal = vec3( normal );
vec3 anamorph_position = anamorph_character(position, objectNormal);
#ifdef USE_TANGENT
  vec3 objectTangent = vec3( tangent.xyz );
#endif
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

const urlIn = (base, f) => new URL(f, new URL(base, document.baseURI)).href;

// The field: its manifest, its tables as textures, its shader, and the uniforms it sets per view. Shared
// by the splat and the mesh models (one uniforms object: every material that uses it follows).
export class AnamorphField {
  constructor(manifest, binary, glsl) {
    if (manifest.format !== "anamorph-web-field") throw new Error("anamorph: field.json is not an Anamorph web field");
    if (manifest.version > 1) throw new Error(`anamorph: field.json version ${manifest.version} is newer than this player (1)`);
    const head = new DataView(binary);
    const magic = new TextDecoder().decode(new Uint8Array(binary, 0, 8));
    if (magic !== "ANMFIELD" || binary.byteLength !== manifest.bytes)
      throw new Error(`anamorph: ${manifest.binary} is not the field the manifest describes (${binary.byteLength} bytes, expected ${manifest.bytes})`);
    if (head.getUint32(8, true) !== manifest.version) throw new Error("anamorph: field.bin and field.json versions differ");
    if (manifest.blend === "vdg" && !manifest.vdg) throw new Error("anamorph: field.json has the VDG blend but no key-view triangulation");
    const t = manifest.tables;
    const w = t.width;
    const at = t.offsets;
    this.manifest = manifest;
    this.glsl = glsl;
    this.target = new THREE.Vector3(...manifest.framing.target);
    this.original = false;  // true: the undeformed model (the page's "original" toggle)
    this.active = new Int32Array(4 * 16);
    this.weights = new Float32Array(4 * 16);
    this.turn = new Float32Array(4 * 32);  // turn layers' drive angles, 2 per acting layer
    this.uniforms = {
      u_field_layers: { value: dataTexture(new Float32Array(binary, at.layers, 4 * w * t.layer_rows), w, t.layer_rows, false) },
      u_field_uints: { value: dataTexture(new Uint32Array(binary, at.uints, w * t.uint_rows), w, t.uint_rows, true) },
      u_field_tri_rest: { value: dataTexture(new Float32Array(binary, at.tri_rest, 4 * w * t.tri_rows), w, t.tri_rows, false) },
      u_field_tri_map: { value: dataTexture(new Float32Array(binary, at.tri_map, 4 * w * t.tri_rows), w, t.tri_rows, false) },
      u_field_width_log2: { value: t.width_log2 },
      u_field_count: { value: 0 },
      u_field_active: { value: this.active },
      u_field_weight: { value: this.weights },
      u_field_turn: { value: this.turn },
      u_field_vdg: { value: manifest.blend === "vdg" ? 1 : 0 },
    };
    this.eye = orbitEye({ azimuth: 0, polar: 0 }, manifest.framing.radius, this.target);
    this.view = { azimuth: 0, polar: 0 };
    this.acting = { layers: [], weights: [], turn: [] };
    const ch = manifest.character;
    if (ch) {
      const groups = ch.groups, joints = ch.joints.length;
      if (groups.length > MAX_GROUPS) throw new Error(`anamorph: ${groups.length} layer groups on the character; the player takes ${MAX_GROUPS}`);
      const pose = new Float32Array(Math.max(1, groups.length) * 3 * joints * 4);
      groups.forEach((g, gi) => {
        if (g.skinning.length !== 12 * joints) throw new Error(`anamorph: field.json's layer group ${gi} has ${g.skinning.length / 12} joints, the character ${joints}`);
        pose.set(g.skinning, gi * 12 * joints);
      });
      this.groupRanges = new Int32Array(4 * MAX_GROUPS);
      this.anchorsThen = groups.map((g) => g.anchor_world);
      this.anchorsNow = groups.map((g) => g.anchor_world);
      this.uniforms.u_anamorph_pose = { value: dataTexture(pose, 3 * joints, Math.max(1, groups.length), false) };
      this.uniforms.u_anamorph_groups = { value: groups.length };
      this.uniforms.u_anamorph_group = { value: this.groupRanges };
    }
  }

  static async load(base = "./") {
    const get = async (f) => {
      const r = await fetch(urlIn(base, f));
      if (!r.ok) throw new Error(`anamorph: cannot load ${urlIn(base, f)}: ${r.status} ${r.statusText}`);
      return r;
    };
    const manifest = await (await get("field.json")).json();
    const [binary, glsl] = await Promise.all([
      get(manifest.binary).then((r) => r.arrayBuffer()),
      get(manifest.shader).then((r) => r.text()),
    ]);
    return new AnamorphField(manifest, binary, glsl);
  }

  // Sets the uniforms for a camera at `eye` (a THREE.Vector3 in the model's frame). Returns true when
  // they changed.
  // A character's layers are weighed for the camera as each group's anchor joint sees it now
  // (setAnchors).
  setEye(eye) {
    this.eye = eye.clone();
    this.view = orbitViewOf(eye, this.target);
    const e = [eye.x, eye.y, eye.z];
    const acting = this.original
      ? { layers: [], weights: [], ranges: [], turn: [] }
      : this.manifest.character
        ? characterActiveLayers(this.manifest, this.anchorsThen.map((then, g) => anchorEye(then, this.anchorsNow[g], e)))
        : activeLayers(this.manifest, e);
    if (acting.layers.length > MAX_ACTIVE)
      throw new Error(`anamorph: ${acting.layers.length} layers act at this view; the shader takes ${MAX_ACTIVE}`);
    const sameRanges = (a, b) => (a ?? []).length === (b ?? []).length && (a ?? []).every((r, i) => r[0] === b[i][0] && r[1] === b[i][1]);
    const same =
      acting.layers.length === this.acting.layers.length &&
      acting.layers.every((l, i) => l === this.acting.layers[i] && Math.fround(acting.weights[i]) === this.weights[i]) &&
      sameRanges(acting.ranges, this.acting.ranges) &&
      acting.turn.every((a, i) => Math.fround(a) === this.turn[i]);
    if (same) return false;
    this.acting = acting;
    this.active.fill(0);
    this.weights.fill(0);
    this.turn.fill(0);
    acting.layers.forEach((l, i) => {
      this.active[i] = l;
      this.weights[i] = acting.weights[i];
    });
    acting.turn.forEach((a, i) => (this.turn[i] = a));
    this.uniforms.u_field_count.value = acting.layers.length;
    if (this.manifest.character) {
      this.groupRanges.fill(0);
      this.manifest.character.groups.forEach((g, gi) => {
        const r = acting.ranges[gi] ?? [0, 0];
        this.groupRanges.set([r[0], r[1], g.identity ? 1 : 0, 0], 4 * gi);
      });
    }
    return true;
  }

  // A character's anchor joints now: per layer group its anchor's joint → model matrix (column-major
  // 16 numbers, as Matrix4.elements), for the next setEye.
  setAnchors(now) {
    this.anchorsNow = now;
  }

  // A Spark modifier that deforms a SplatMesh's splats; axes: the file's axes in the model's frame.
  splatModifier(axes) {
    const uniforms = { ...this.uniforms, u_anamorph_axes: { value: new THREE.Vector3(...axes) } };
    const globals = [this.glsl, SPLAT_GLUE];
    return new dyno.Dyno({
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

  // Makes a three.js material (any built-in one whose vertex shader uses the standard chunks) run the
  // field in its vertex stage (a character's: in bind space, before the skinning chunks).
  patchMaterial(material) {
    const character = !!this.manifest.character;
    const glsl = character ? `${this.glsl}\n${CHARACTER_GLUE}` : this.glsl, uniforms = this.uniforms;
    material.onBeforeCompile = (shader) => {
      Object.assign(shader.uniforms, uniforms);
      shader.vertexShader = `${glsl}\n${shader.vertexShader}`
        .replace("#include <beginnormal_vertex>", character ? CHARACTER_NORMAL : MESH_NORMAL)
        .replace("#include <begin_vertex>", MESH_POSITION);
    };
    material.customProgramCacheKey = () => (character ? "anamorph-character" : "anamorph-field");
    material.needsUpdate = true;
    return material;
  }
}

// A model with its field: `mesh` is what to add to the scene, deformed for the camera that renders it
// (the view is that camera's position in the model's own frame, so it may be moved, turned and scaled).
export class AnamorphModel {
  constructor(field, mesh, frame) {
    this.field = field;
    this.mesh = mesh;
    this.frame = frame;  // the object whose local frame is the model's
  }

  // The camera's position in the model's frame, from the camera's world matrix.
  eyeOf(cameraWorld) {
    this.frame.updateMatrixWorld();
    const toModel = new THREE.Matrix4().copy(this.frame.matrixWorld).invert();
    return new THREE.Vector3().setFromMatrixPosition(cameraWorld).applyMatrix4(toModel);
  }

  static async load(base = "./", options = {}) {
    const field = await AnamorphField.load(base);
    const m = field.manifest.model;
    return m.kind === "mesh" ? AnamorphModel.#loadMesh(field, base) : AnamorphModel.#loadSplats(field, base, options);
  }

  static async #loadSplats(field, base, options) {
    const m = field.manifest.model;
    const mesh = new SplatMesh({ url: urlIn(base, m.file), ...options });
    await mesh.initialized;
    const n = mesh.packedSplats?.numSplats ?? mesh.numSplats;
    if (n !== m.splats) throw new Error(`anamorph: ${m.file} has ${n} splats, the field was made for ${m.splats}`);
    // .spz keeps its RUB axes, (x, −y, −z) of the model's: turned back by half a turn about X.
    const axes = m.flip_yz ? [1, -1, -1] : [1, 1, 1];
    if (m.flip_yz) mesh.quaternion.set(1, 0, 0, 0);
    const model = new AnamorphModel(field, mesh, mesh);
    mesh.objectModifier = field.splatModifier(axes);
    const update = mesh.update.bind(mesh);
    const F = new THREE.Vector3(...axes);
    mesh.update = (ctx) => {
      // eyeOf gives the file's frame here (the mesh's own): F takes it to the model's.
      if (field.setEye(model.eyeOf(ctx.viewToWorld).multiply(F))) mesh.updateVersion();
      update(ctx);
    };
    model.changed = () => mesh.updateVersion();
    return model;
  }

  static async #loadMesh(field, base) {
    const m = field.manifest.model;
    const gltf = await new GLTFLoader().loadAsync(urlIn(base, m.file));
    const root = gltf.scene;
    let triangles = 0;
    const model = new AnamorphModel(field, root, root);
    const ch = field.manifest.character;
    let skeleton = null;
    root.traverse((o) => {
      if (!o.isMesh) return;
      const g = o.geometry;
      triangles += (g.index ? g.index.count : g.attributes.position.count) / 3;
      o.frustumCulled = false;  // the deformed mesh may leave its rest bounds
      const mats = Array.isArray(o.material) ? o.material : [o.material];
      mats.forEach((mat) => field.patchMaterial(mat));
      if (o.isSkinnedMesh) skeleton = o.skeleton;
      o.onBeforeRender = (_renderer, _scene, camera) => {
        if (ch && skeleton) field.setAnchors(model.anchorsNow());
        field.setEye(model.eyeOf(camera.matrixWorld));
      };
    });
    // Triangles, not vertices: writing the .glb joins identical vertices but keeps every triangle.
    if (triangles !== m.triangles)
      throw new Error(`anamorph: ${m.file} has ${triangles} triangles, the field was made for ${m.triangles}`);
    model.changed = () => {};
    if (ch) {
      // The skin's joints are the skeleton's, in field.json's order (one skin over all joints).
      if (!skeleton || skeleton.bones.length !== ch.joints.length)
        throw new Error(`anamorph: ${m.file} has no skin over the character's ${ch.joints.length} joints`);
      model.skeleton = skeleton;
      model.mixer = new THREE.AnimationMixer(root);
      model.clips = gltf.animations;
      model.clip = null;
      model.time = 0;
      if (gltf.animations.length) model.setClip(gltf.animations[0].name);
    }
    return model;
  }

  // A character: per layer group its anchor joint → model matrix now (bone world matrices in the model's
  // frame, root's local frame), column-major.
  anchorsNow() {
    this.frame.updateMatrixWorld();
    const toModel = new THREE.Matrix4().copy(this.frame.matrixWorld).invert();
    const m = new THREE.Matrix4();
    return this.field.manifest.character.groups.map((g) => m.multiplyMatrices(toModel, this.skeleton.bones[g.anchor].matrixWorld).toArray());
  }

  // A character: the clip it plays (by name) and the time in it (seconds); the pose follows at once.
  setClip(name) {
    const clip = this.clips.find((c) => c.name === name);
    if (!clip) throw new Error(`anamorph: no clip '${name}' (clips: ${this.clips.map((c) => c.name).join(", ") || "none"})`);
    this.mixer.stopAllAction();
    this.clip = clip;
    this.action = this.mixer.clipAction(clip);
    this.action.play();
    this.setTime(0);
  }
  setTime(t) {
    if (!this.action) return;
    const d = this.clip.duration;
    this.time = d > 0 ? Math.min(Math.max(t, 0), d) : 0;
    this.action.time = this.time;
    this.mixer.update(0);
  }

  // Shows the undeformed model (true) or the field's (false).
  set original(on) {
    this.field.original = !!on;
    this.field.acting = { layers: [null], weights: [], turn: [] };  // differs from any: setEye rewrites the uniforms
    this.field.setEye(this.field.eye);
    this.changed();
  }
  get original() {
    return this.field.original;
  }
}
