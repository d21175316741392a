// The view-only part of Anamorph's field, in plain JavaScript (no three.js, no DOM: node imports it too):
// which layers act at a camera position and with which weights, exactly as the C++ DeformationField
// computes them (src/field/deformation_field.cpp), for both blend modes:
//   composition: B_k(v) of each enabled layer (field/view_basis.h), v = the camera's direction about the
//     LAYER's own orbit target; layers below the manifest's weight cutoff are skipped.
//   VDG: the barycentric (Wachspress) weights of the key views on the view sphere
//     (field/view_triangulation.h), v = the camera's direction about the first enabled layer's target;
//     the hull, its virtual directions and their shares come precomputed in field.json's "vdg"; every
//     non-zero weight acts (a partition of unity, no cutoff).
//   turn layers (field/turn_layer.h): an always-on one weighs 1; each acting one gets its drive angles
//     (α, β) from the view about its target (turnAngles), which the shader turns its part by.
// Angles are radians; directions follow core/camera.h: (cos η sin θ, sin η, cos η cos θ), Y up.

// Wraps an angle to (−π, π], as core/camera.h's wrap_angle.
export function wrapAngle(a) {
  let r = a - 2 * Math.PI * Math.round(a / (2 * Math.PI));
  if (r <= -Math.PI) r += 2 * Math.PI;
  if (r > Math.PI) r -= 2 * Math.PI;
  return r;
}

export function directionOf(v) {
  const c = Math.cos(v.polar);
  return [c * Math.sin(v.azimuth), Math.sin(v.polar), c * Math.cos(v.azimuth)];
}

// The orbit view of direction d (field_view.h's orbit_view_of; azimuth 0 at the poles).
export function viewOfDirection(d) {
  const r = Math.hypot(d[0], d[1], d[2]);
  if (!(r > 0)) return null;
  const polar = Math.asin(Math.max(-1, Math.min(1, d[1] / r)));
  const azimuth = Math.abs(d[1] / r) >= 1 ? 0 : Math.atan2(d[0], d[2]);
  return { azimuth, polar };
}

const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const norm = (a) => Math.hypot(a[0], a[1], a[2]);
const degView = (v) => ({ azimuth: (v.azimuth_deg * Math.PI) / 180, polar: (v.polar_deg * Math.PI) / 180 });

// B_k(v): separable exp(−σθ Δθ² − ση Δη²) or geodesic exp(−σ angle²).
export function basisWeight(basis, key, v) {
  if (basis.kind === "geodesic") {
    const a = directionOf(key), b = directionOf(v);
    const ang = Math.atan2(norm(cross(a, b)), dot(a, b));
    return Math.exp(-basis.sigma_azimuth * ang * ang);
  }
  const dt = wrapAngle(v.azimuth - key.azimuth), de = wrapAngle(v.polar - key.polar);
  return Math.exp(-basis.sigma_azimuth * dt * dt - basis.sigma_polar * de * de);
}

// A turn layer's drive angles at view v (turn_angles): α = clamp(g_θ wrap(θ − θ_k)), β = clamp(g_η (η − η_k)).
export function turnAngles(turn, key, v) {
  const clamp = (x, lo, hi) => Math.min(Math.max(x, lo), hi);
  return [
    clamp(turn.gain_azimuth * wrapAngle(v.azimuth - key.azimuth), turn.min_azimuth, turn.max_azimuth),
    clamp(turn.gain_elevation * (v.polar - key.polar), turn.min_elevation, turn.max_elevation),
  ];
}

// ---- VDG: ViewTriangulation::weights on the exported hull
function arcWeights(a, b, v) {
  const g = dot(a, b), va = dot(v, a), vb = dot(v, b);
  let ca = Math.max(va - g * vb, 0), cb = Math.max(vb - g * va, 0);
  if (ca + cb <= 0) ca = 1;
  return [ca / (ca + cb), cb / (ca + cb)];
}

function faceWeights(dirs, corners, v, w) {
  const k = corners.length;
  const q = corners.map((c) => dirs[c]);
  const edges = q.map((qi, i) => cross(qi, q[(i + 1) % k]));
  const av = edges.map((e) => Math.max(dot(e, v), 0));
  let nearest = 0, nearestDist = Infinity;
  for (let j = 0; j < k; ++j) {
    const d = av[j] / norm(edges[j]);
    if (d < nearestDist) [nearestDist, nearest] = [d, j];
  }
  if (k === 3) {
    const s = av[0] + av[1] + av[2];
    if (s > 0) {
      for (let i = 0; i < 3; ++i) w[corners[i]] += av[(i + 1) % 3] / s;
      return;
    }
  }
  if (nearestDist < 1e-14 || k === 3) {
    const ca = corners[nearest], cb = corners[(nearest + 1) % k];
    const [wa, wb] = arcWeights(dirs[ca], dirs[cb], v);
    w[ca] += wa;
    w[cb] += wb;
    return;
  }
  // Wachspress: w_i ∝ det(q_{i−1}, q_i, q_{i+1}) / (a_{i−1} a_i), in logarithms.
  const l = q.map((qi, i) => Math.log(dot(q[(i + k - 1) % k], cross(qi, q[(i + 1) % k]))) - Math.log(av[(i + k - 1) % k]) - Math.log(av[i]));
  const lmax = Math.max(...l);
  let s = 0;
  for (let i = 0; i < k; ++i) s += l[i] = Math.exp(l[i] - lmax);
  for (let i = 0; i < k; ++i) w[corners[i]] += l[i] / s;
}

// One weight per triangulated view (field.json's vdg.views), summing to 1.
export function vdgViewWeights(vdg, direction) {
  const r = norm(direction);
  const v = direction.map((x) => x / r);
  const dirs = vdg.directions, real = vdg.real;
  const w = new Array(dirs.length).fill(0);
  if (vdg.mode === "empty") return [];
  if (vdg.mode === "single") w[0] = 1;
  else if (vdg.mode === "antipodal") {
    w[1] = Math.atan2(norm(cross(v, dirs[0])), dot(v, dirs[0])) / Math.PI;
    w[0] = 1 - w[1];
  } else {
    const at = dirs.findIndex((d) => dot(sub(v, d), sub(v, d)) < 1e-18);
    if (at >= 0) w[at] = 1;
    else {
      let best = null, bestInside = -Infinity;
      for (const f of vdg.faces) {
        let inside = Infinity;
        for (let j = 0; j < f.length && inside > bestInside; ++j) {
          const e = cross(dirs[f[j]], dirs[f[(j + 1) % f.length]]);
          inside = Math.min(inside, dot(e, v) / norm(e));
        }
        if (inside > bestInside) [bestInside, best] = [inside, f];
      }
      if (!best) for (let i = 0; i < real; ++i) w[i] = 1 / real;
      else faceWeights(dirs, best, v, w);
    }
    for (let j = real; j < dirs.length; ++j) {
      if (w[j] === 0) continue;
      for (const [k, share] of vdg.shares[j - real]) w[k] += w[j] * share;
      w[j] = 0;
    }
  }
  let total = 0;
  for (let i = 0; i < real; ++i) total += w[i];
  const size = new Array(real).fill(0);
  for (const x of vdg.views) size[x.group]++;
  return vdg.views.map((x) => w[x.group] / (total * size[x.group]));
}

// Per layer its weight for a camera at `eye` (the model's frame; [x, y, z]); 0 for disabled layers.
export function layerWeights(manifest, eye) {
  const about = (target) => viewOfDirection(sub(eye, target ?? manifest.framing.target));
  if (manifest.blend === "vdg") {
    const w = manifest.layers.map(() => 0);
    const vdg = manifest.vdg;
    const v = about(vdg.target);
    if (!v) return w;
    vdgViewWeights(vdg, directionOf(v)).forEach((x, i) => {
      const l = vdg.views[i].layer;
      if (l >= 0) w[l] = x;
    });
    return w;
  }
  return manifest.layers.map((l) => {
    if (l.enabled && l.turn && l.turn.always_on) return 1;
    const v = about(l.camera.target);
    return l.enabled && v ? basisWeight(l.basis, degView(l.view), v) : 0;
  });
}

// The shader's two angles of layer l for a camera at `eye`: a turn layer's (α, β), or (α + β, 0) with a
// fixed axis (field_gpu_view); [0, 0] for a rig layer.
export function layerTurn(manifest, l, eye) {
  const layer = manifest.layers[l];
  if (!layer.turn) return [0, 0];
  const target = layer.camera.target ?? manifest.framing.target;
  const v = viewOfDirection(sub(eye, target)) ?? degView(layer.view);
  const [a, b] = turnAngles(layer.turn, degView(layer.view), v);
  return layer.turn.fixed_axis ? [a + b, 0] : [a, b];
}

// The acting layers for a camera at `eye`, in stacking order, with their weights and turn angles (2 each)
// (DeformationField::active_layers: weight > 0 and ≥ the cutoff; no cutoff in VDG mode).
export function activeLayers(manifest, eye) {
  const cut = manifest.blend === "vdg" ? 0 : manifest.weight_cutoff;
  const out = { layers: [], weights: [], turn: [] };
  layerWeights(manifest, eye).forEach((w, i) => {
    if (w > 0 && w >= cut) {
      out.layers.push(i);
      out.weights.push(w);
      out.turn.push(...layerTurn(manifest, i, eye));
    }
  });
  return out;
}

// ---- characters (field.json's "character": the layers in groups of one authoring pose and anchor)

// The camera at `eye` as the anchor sees it: carried from the anchor joint's frame now into its frame
// at the group's authoring pose, then · now⁻¹ · eye (CharacterField::group_view). then, now: 4×4
// column-major arrays (joint → model space).
export function anchorEye(then, now, eye) {
  const m = (a, r, c) => a[4 * c + r];
  // now⁻¹ · eye for a rigid-or-affine now: solve now · x = eye (3×3 linear part, Cramer).
  const b = [eye[0] - m(now, 0, 3), eye[1] - m(now, 1, 3), eye[2] - m(now, 2, 3)];
  const c0 = [m(now, 0, 0), m(now, 1, 0), m(now, 2, 0)], c1 = [m(now, 0, 1), m(now, 1, 1), m(now, 2, 1)], c2 = [m(now, 0, 2), m(now, 1, 2), m(now, 2, 2)];
  const det = dot(c0, cross(c1, c2));
  if (!(Math.abs(det) > 0)) return eye.slice();
  const x = [dot(b, cross(c1, c2)) / det, dot(c0, cross(b, c2)) / det, dot(c0, cross(c1, b)) / det];
  return [0, 1, 2].map((r) => m(then, r, 0) * x[0] + m(then, r, 1) * x[1] + m(then, r, 2) * x[2] + m(then, r, 3));
}

// The acting layers of a character's field: group g's layers weighed for the camera at eyes[g] (its
// anchorEye), in stacking order, with their turn angles (2 each, from the same eye: a turn layer turns
// toward the camera as its anchor sees it), and per group the range [begin, end) of them in `layers`.
export function characterActiveLayers(manifest, eyes) {
  const cut = manifest.blend === "vdg" ? 0 : manifest.weight_cutoff;
  const out = { layers: [], weights: [], turn: [], ranges: [] };
  manifest.character.groups.forEach((g, gi) => {
    const w = layerWeights(manifest, eyes[gi]);
    const begin = out.layers.length;
    for (let i = g.first; i < g.first + g.count; ++i)
      if (w[i] > 0 && w[i] >= cut) {
        out.layers.push(i);
        out.weights.push(w[i]);
        out.turn.push(...layerTurn(manifest, i, eyes[gi]));
      }
    out.ranges.push([begin, out.layers.length]);
  });
  return out;
}
