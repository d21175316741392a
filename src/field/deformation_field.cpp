// The view-dependent deformation field and its block-parallel float hot path
// (see anamorph/field/deformation_field.h).
//
// [SECTION] layer management · weights · double reference · float kernel · parallel drivers
#include "anamorph/field/deformation_field.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/core/simd.h"
#include "anamorph/field/vdg_identity_views.h"
#include "core/simd_lanes.h"
#include "field/turn_kernel.h"

namespace anamorph {

// ------------------------------------------------------------------------------ [SECTION] management
DeformationField::DeformationField(FieldOptions options) { set_options(options); }

void DeformationField::set_options(const FieldOptions& o) {
  if (!std::isfinite(o.weight_cutoff) || o.weight_cutoff < 0.0 || o.weight_cutoff >= 1.0)
    throw InputError("deformation field: weight_cutoff must lie in [0, 1), got " +
                     std::to_string(o.weight_cutoff));
  if (o.block_size < 1 || o.block_size > 4096)
    throw InputError("deformation field: block_size must lie in [1, 4096], got " +
                     std::to_string(o.block_size));
  const bool vdg_changed =
      o.mode != options_.mode || o.vdg_auto_identity_views != options_.vdg_auto_identity_views;
  options_ = o;
  if (vdg_changed) rebuild_vdg();
}

size_t DeformationField::add_layer(FieldLayer layer) {
  validate_layer(layer);
  layers_.push_back(std::move(layer));
  rebuild_vdg();
  return layers_.size() - 1;
}

void DeformationField::replace_layer(size_t i, FieldLayer layer) {
  if (i >= layers_.size()) throw InputError("deformation field: no layer " + std::to_string(i));
  validate_layer(layer);
  layers_[i] = std::move(layer);
  rebuild_vdg();
}

void DeformationField::remove_layer(size_t i) {
  if (i >= layers_.size()) throw InputError("deformation field: no layer " + std::to_string(i));
  layers_.erase(layers_.begin() + static_cast<std::ptrdiff_t>(i));
  rebuild_vdg();
}

void DeformationField::set_layer_enabled(size_t i, bool enabled) {
  if (i >= layers_.size()) throw InputError("deformation field: no layer " + std::to_string(i));
  layers_[i].enabled = enabled;
  rebuild_vdg();
}

void DeformationField::clear() {
  layers_.clear();
  rebuild_vdg();
}

const FieldLayer& DeformationField::layer(size_t i) const {
  if (i >= layers_.size()) throw InputError("deformation field: no layer " + std::to_string(i));
  return layers_[i];
}

void DeformationField::set_vdg_identity_views(std::vector<OrbitView> views) {
  for (const auto& v : views)
    if (!std::isfinite(v.azimuth) || !std::isfinite(v.polar))
      throw InputError("deformation field: VDG identity views must have finite angles");
  identity_views_ = std::move(views);
  rebuild_vdg();
}

void DeformationField::rebuild_vdg() {
  // Only the VDG mode uses the triangulation: composition fields skip its cost.
  vdg_keys_.clear();
  auto_identity_views_.clear();
  vdg_ = ViewTriangulation();
  if (options_.mode != BlendMode::kVdg) return;
  std::vector<Eigen::Vector3d> dirs;
  std::vector<OrbitView> keys;
  std::vector<ViewBasis> bases;
  for (size_t i = 0; i < layers_.size(); ++i)
    if (layers_[i].enabled) {
      dirs.push_back(orbit_direction(layers_[i].view));
      vdg_keys_.push_back(static_cast<int>(i));
      keys.push_back(layers_[i].view);
      bases.push_back(layers_[i].basis);
    }
  if (options_.vdg_auto_identity_views) auto_identity_views_ = anamorph::vdg_auto_identity_views(keys, bases);
  for (const auto* views : {&auto_identity_views_, &identity_views_})
    for (const auto& v : *views) {
      dirs.push_back(orbit_direction(v));
      vdg_keys_.push_back(-1);
    }
  vdg_ = ViewTriangulation(dirs);
}

// ---------------------------------------------------------------------------------- [SECTION] weights
std::vector<double> DeformationField::weights(const FieldView& v) const {
  std::vector<double> w(layers_.size(), 0.0);
  if (options_.mode == BlendMode::kVdg) {
    // One direction for the whole triangulation: about the first enabled layer's target.
    std::optional<Eigen::Vector3d> target;
    for (const FieldLayer& l : layers_)
      if (l.enabled) {
        target = l.target;
        break;
      }
    const std::vector<double> tw = vdg_.weights(orbit_direction(v.about(target)));
    for (size_t k = 0; k < tw.size(); ++k)
      if (vdg_keys_[k] >= 0) w[static_cast<size_t>(vdg_keys_[k])] = tw[k];
    return w;
  }
  for (size_t i = 0; i < layers_.size(); ++i)
    if (layers_[i].enabled)
      w[i] = layers_[i].turn && layers_[i].turn->always_on
                 ? 1.0
                 : basis_weight(layers_[i].basis, layers_[i].view, v.about(layers_[i].target));
  return w;
}

void DeformationField::active_with_weights(const FieldView& v, std::vector<size_t>& idx,
                                           std::vector<double>& w) const {
  if (!std::isfinite(v.view.azimuth) || !std::isfinite(v.view.polar))
    throw InputError("deformation field: view angles must be finite");
  if (v.eye && !v.eye->allFinite())
    throw InputError("deformation field: the camera's position must be finite");
  if (options_.mode == BlendMode::kVdg)
    for (const FieldLayer& l : layers_)
      if (l.enabled && l.turn)
        throw InputError("deformation field: layer '" + l.name +
                         "' is a turn layer, which the VDG blend mode does not take (use composition)");
  const std::vector<double> all = weights(v);
  idx.clear();
  w.clear();
  // In VDG mode a weight is a share of a partition of unity: keep every non-zero one.
  const double cut = options_.mode == BlendMode::kVdg ? 0.0 : options_.weight_cutoff;
  for (size_t i = 0; i < all.size(); ++i)
    if (all[i] > 0.0 && all[i] >= cut) {
      idx.push_back(i);
      w.push_back(all[i]);
    }
}

std::vector<size_t> DeformationField::active_layers(const FieldView& v) const {
  std::vector<size_t> idx;
  std::vector<double> w;
  active_with_weights(v, idx, w);
  return idx;
}

// ------------------------------------------------------------------------------- [SECTION] reference
Eigen::Vector3d DeformationField::evaluate_point(const Eigen::Vector3d& p, const FieldView& v,
                                                 Eigen::Matrix3d* jac) const {
  if (!p.allFinite()) {
    if (options_.nan_policy == NanPolicy::kThrow) throw InputError("deformation field: point is not finite");
    if (jac) jac->setIdentity();
    return p;
  }
  std::vector<size_t> idx;
  std::vector<double> w;
  active_with_weights(v, idx, w);
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d J = I;
  if (options_.mode == BlendMode::kVdg) {
    Eigen::Vector3d out = p;
    Eigen::Matrix3d j_sum = Eigen::Matrix3d::Zero();
    for (size_t a = 0; a < idx.size(); ++a) {
      const FieldLayer& L = layers_[idx[a]];
      Eigen::Matrix3d jl;
      out += w[a] * (lift_world(*L.warp, L.camera, L.depth, p, &jl) - p);
      j_sum += w[a] * (jl - I);
    }
    if (jac) *jac = I + j_sum;
    return out;
  }
  Eigen::Vector3d d = p;
  for (size_t a = 0; a < idx.size(); ++a) {
    const FieldLayer& L = layers_[idx[a]];
    Eigen::Matrix3d jl;
    if (L.turn) {  // D_k = T(D_{k−1}): the weight turns the angle (design §29)
      const Eigen::Vector2d ang = turn_angles(*L.turn, L.view, v.about(L.target));
      d = turn_map(*L.turn, L.view, ang, w[a], d, jac ? &jl : nullptr);
      if (jac) J = jl * J;
      continue;
    }
    const Eigen::Vector3d phi = lift_world(*L.warp, L.camera, L.depth, d, jac ? &jl : nullptr);
    d = w[a] * phi + (1.0 - w[a]) * d;
    if (jac) J = (w[a] * jl + (1.0 - w[a]) * I) * J;
  }
  if (jac) *jac = J;
  return d;
}

// ---------------------------------------------------------------------------------- [SECTION] kernel
namespace {

// A layer's data in the form the kernel wants it, made once per evaluate call.
struct Kernel {
  const Warp2D* warp = nullptr;
  float r[9];  // R row-major (world → camera)
  float t[3];
  double fx, fy, cx, cy;
  float fy_over_fx, fx_over_fy, inv_fx, inv_fy;
  float min_depth, inv_clip_falloff;
  bool use_range;
  float near_lo, far_hi, inv_range_falloff;  // ramps [near − f, near], [far, far + f]
  bool hard_range;
  float near, far;
  float blend;  // B_k(v) or the VDG weight
  // A turn layer (design §29), null for a rig layer, and its float kernel's data (turn_layer.cpp).
  const TurnLayer* turn = nullptr;
  detail::TurnKernel turn_kernel;
};

Kernel make_kernel(const FieldLayer& L, double blend, const OrbitView& seen) {
  Kernel k{};
  if (L.turn) {
    k.turn = &*L.turn;
    k.blend = static_cast<float>(blend);
    k.turn_kernel = detail::make_turn_kernel(*L.turn, L.view, blend, seen);
    return k;
  }
  k.warp = L.warp.get();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) k.r[3 * i + j] = static_cast<float>(L.camera.R(i, j));
    k.t[i] = static_cast<float>(L.camera.t[i]);
  }
  k.fx = L.camera.fx;
  k.fy = L.camera.fy;
  k.cx = L.camera.cx;
  k.cy = L.camera.cy;
  k.fy_over_fx = static_cast<float>(k.fy / k.fx);
  k.fx_over_fy = static_cast<float>(k.fx / k.fy);
  k.inv_fx = static_cast<float>(1.0 / k.fx);
  k.inv_fy = static_cast<float>(1.0 / k.fy);
  k.min_depth = static_cast<float>(L.depth.min_depth);
  k.inv_clip_falloff = static_cast<float>(1.0 / L.depth.min_depth_falloff);
  k.use_range = L.depth.use_range;
  k.hard_range = L.depth.use_range && L.depth.falloff <= 0.0;
  k.near = static_cast<float>(L.depth.near);
  k.far = static_cast<float>(L.depth.far);
  k.near_lo = static_cast<float>(L.depth.near - L.depth.falloff);
  k.far_hi = static_cast<float>(L.depth.far + L.depth.falloff);
  k.inv_range_falloff = L.depth.falloff > 0 ? static_cast<float>(1.0 / L.depth.falloff) : 0.f;
  k.blend = static_cast<float>(blend);
  return k;
}

// Per-thread scratch for one block, SoA (each array holds `cap` entries per component).
struct Scratch {
  size_t cap = 0;
  std::vector<float> p0, p, jac, z, qx, qy, du, fj;
  std::vector<float> out_aos, jac_aos;
  std::vector<unsigned char> bad;
  void ensure(size_t b) {
    if (cap >= b) return;
    cap = b;
    p0.resize(3 * b);
    p.resize(3 * b);
    jac.resize(9 * b);
    z.resize(b);
    qx.resize(b);
    qy.resize(b);
    du.resize(2 * b);
    fj.resize(4 * b);
    out_aos.resize(3 * b);
    jac_aos.resize(9 * b);
    bad.resize(b);
  }
};

// 8 float lanes (core/simd_lanes.h): AVX registers in the AVX2 build of the block body, pairs of SSE
// registers in the baseline one. Arrays in Scratch are padded to a multiple of 8 entries.
using detail::kLanes;
using detail::V;
using detail::vload;
using detail::vmax;
using detail::vmin;
using detail::vsplat;
using detail::vstore;
ANAMORPH_INLINE V vclamp01(V x) { return vmin(vmax(x, vsplat(0.f)), vsplat(1.f)); }

// One layer on a block of n points (SoA stride b, both multiples of kLanes after padding), in three
// steps: project_layer, warp_layer (φ), update_layer.
//  - Composition (!kVdg): src = dst = current points; dst += Δ, J ← (I + A)·J.
//  - VDG (kVdg): src = original points; dst += Δ, J += A (dst, J start as p0 and I).
// Δ = blend·g·Rᵀ(Φ_cam − p_cam) and A = blend·(DΦ_g,world − I) = blend·Rᵀ[E; 0]R, E = rows x, y of
// DΦ_g − I in camera space (its row z is 0). Points with z ≤ min_depth have g = g' = 0 and are fed to
// the warp at the principal point, so the lanes never branch.
// kRange: 0 the camera clip only, 1 and a hard depth range, 2 and a smooth one; 3 none of them acts on
// this block (every point beyond the clip's ramp, no range: g = 1, g' = 0 exactly, and no gate math).
constexpr int kUngated = 3;

// The first half of a layer: points to the layer's image (qx, qy) and camera depth (z); returns the
// smallest depth of the block.
template <bool kVdg>
ANAMORPH_INLINE float project_layer(const Kernel& k, size_t n, size_t b, Scratch& s) {
  const size_t n8 = (n + kLanes - 1) / kLanes * kLanes;
  float* zv = s.z.data();
  float* qxv = s.qx.data();
  float* qyv = s.qy.data();
  const V r0 = vsplat(k.r[0]), r1 = vsplat(k.r[1]), r2 = vsplat(k.r[2]), r3 = vsplat(k.r[3]),
          r4 = vsplat(k.r[4]), r5 = vsplat(k.r[5]), r6 = vsplat(k.r[6]), r7 = vsplat(k.r[7]),
          r8 = vsplat(k.r[8]), t0 = vsplat(k.t[0]), t1 = vsplat(k.t[1]), t2 = vsplat(k.t[2]);
  const V fx = vsplat(static_cast<float>(k.fx)), fy = vsplat(static_cast<float>(k.fy));
  const V cx = vsplat(static_cast<float>(k.cx)), cy = vsplat(static_cast<float>(k.cy));
  const V one = vsplat(1.f), zero = vsplat(0.f);
  const float* sx = kVdg ? s.p0.data() : s.p.data();
  const float* sy = sx + b;
  const float* sz = sx + 2 * b;
  const V min_depth = vsplat(k.min_depth);
  V zmin = vsplat(std::numeric_limits<float>::infinity());
  for (size_t i = 0; i < n8; i += kLanes) {
    const V px = vload(sx + i), py = vload(sy + i), pz = vload(sz + i);
    const V x = r0 * px + r1 * py + r2 * pz + t0;
    const V y = r3 * px + r4 * py + r5 * pz + t1;
    const V zc = r6 * px + r7 * py + r8 * pz + t2;
    zmin = vmin(zmin, zc);
    // A point at z ≤ min_depth (g = g' = 0) is sent to the principal point.
    const V live = zc > min_depth ? one : zero;
    const V iz = live / vmax(zc, min_depth);
    vstore(zv + i, zc);
    vstore(qxv + i, fx * x * iz + cx);
    vstore(qyv + i, fy * y * iz + cy);
  }
  float m = zmin[0];
  for (size_t l = 1; l < kLanes; ++l) m = std::min(m, zmin[l]);  // NaN lanes: not the minimum, but
  return m;                                                      // NaN depths are never fed here
}

// φ of the layer's warp at the projected points (displacements du, Jacobians fj).
template <bool kJac>
ANAMORPH_INLINE void warp_layer(const Kernel& k, size_t n, size_t b, Scratch& s) {
  const size_t n8 = (n + kLanes - 1) / kLanes * kLanes;
  float* dux = s.du.data();
  float* duy = dux + b;
  float* fj = s.fj.data();
  k.warp->displacement_batch(s.qx.data(), s.qy.data(), n, dux, duy, kJac ? fj : nullptr, b);
  for (size_t i = n; i < n8; ++i) dux[i] = duy[i] = 0.f;  // padding lanes: no displacement
  if constexpr (kJac)
    for (size_t i = n; i < n8; ++i) fj[i] = fj[b + i] = fj[2 * b + i] = fj[3 * b + i] = 0.f;
}

// The second half: the gates g(z) (clip and depth range), then the points and Jacobians updated.
template <bool kJac, bool kVdg, int kRange, bool kFirst>
ANAMORPH_INLINE void update_layer(const Kernel& k, size_t n, size_t b, Scratch& s) {
  const size_t n8 = (n + kLanes - 1) / kLanes * kLanes;
  const float* zv = s.z.data();
  const float* qxv = s.qx.data();
  const float* qyv = s.qy.data();
  const V r0 = vsplat(k.r[0]), r1 = vsplat(k.r[1]), r2 = vsplat(k.r[2]), r3 = vsplat(k.r[3]),
          r4 = vsplat(k.r[4]), r5 = vsplat(k.r[5]), r6 = vsplat(k.r[6]), r7 = vsplat(k.r[7]),
          r8 = vsplat(k.r[8]);
  const V cx = vsplat(static_cast<float>(k.cx)), cy = vsplat(static_cast<float>(k.cy));
  const V one = vsplat(1.f), two = vsplat(2.f), three = vsplat(3.f), six = vsplat(6.f), zero = vsplat(0.f);
  const V min_depth = vsplat(k.min_depth), inv_clip = vsplat(k.inv_clip_falloff);
  const V near = vsplat(k.near), far = vsplat(k.far), near_lo = vsplat(k.near_lo), far_hi = vsplat(k.far_hi),
          inv_rf = vsplat(k.inv_range_falloff);
  const float* dux = s.du.data();
  const float* duy = dux + b;
  float* px = s.p.data();
  float* py = px + b;
  float* pz = px + 2 * b;
  const V blend = vsplat(k.blend), inv_fx = vsplat(k.inv_fx), inv_fy = vsplat(k.inv_fy);
  const V fyx = vsplat(k.fy_over_fx), fxy = vsplat(k.fx_over_fy);
  const float* fj = s.fj.data();
  float* J = s.jac.data();
  for (size_t i = 0; i < n8; i += kLanes) {
    const V z = vload(zv + i);
    V g = one, dgz = zero;
    if constexpr (kRange != kUngated) {
      const V tc = vclamp01((z - min_depth) * inv_clip);
      g = tc * tc * (three - two * tc);
      dgz = six * tc * (one - tc) * inv_clip;
      if constexpr (kRange == 1) {  // hard cut
        const V gr = (z >= near && z <= far) ? one : zero;
        dgz *= gr;
        g *= gr;
      } else if constexpr (kRange == 2) {  // smooth ramps
        const V a = vclamp01((z - near_lo) * inv_rf), c = vclamp01((far_hi - z) * inv_rf);
        const V s1 = a * a * (three - two * a), s2 = c * c * (three - two * c);
        const V gr = s1 * s2;
        const V dgr = (six * a * (one - a) * s2 - s1 * six * c * (one - c)) * inv_rf;
        dgz = dgz * gr + g * dgr;
        g *= gr;
      }
    }
    const V du_x = vload(dux + i), du_y = vload(duy + i);
    const V ddx = z * du_x * inv_fx, ddy = z * du_y * inv_fy;  // camera-space Φ − p
    const V w = blend * g;
    vstore(px + i, vload(px + i) + w * (ddx * r0 + ddy * r3));
    vstore(py + i, vload(py + i) + w * (ddx * r1 + ddy * r4));
    vstore(pz + i, vload(pz + i) + w * (ddx * r2 + ddy * r5));
    if constexpr (kJac) {
      const V a = vload(fj + i), bb = vload(fj + b + i), c = vload(fj + 2 * b + i), d = vload(fj + 3 * b + i);
      const V qcx = vload(qxv + i) - cx, qcy = vload(qyv + i) - cy;
      const V ucx = du_x + qcx, ucy = du_y + qcy;
      const V e00 = g * (a - one), e01 = g * bb * fyx;
      const V e02 = g * (ucx - a * qcx - bb * qcy) * inv_fx + ddx * dgz;
      const V e10 = g * c * fxy, e11 = g * (d - one);
      const V e12 = g * (ucy - c * qcx - d * qcy) * inv_fy + ddy * dgz;
      // ER = blend·E·R (2 × 3); A = Rᵀ[ER; 0] = r0ᵀ·ER0 + r1ᵀ·ER1 (r0, r1 = rows of R).
      const V f0 = blend * (e00 * r0 + e01 * r3 + e02 * r6);
      const V f1 = blend * (e00 * r1 + e01 * r4 + e02 * r7);
      const V f2 = blend * (e00 * r2 + e01 * r5 + e02 * r8);
      const V h0 = blend * (e10 * r0 + e11 * r3 + e12 * r6);
      const V h1 = blend * (e10 * r1 + e11 * r4 + e12 * r7);
      const V h2 = blend * (e10 * r2 + e11 * r5 + e12 * r8);
      V j[9];  // the first layer starts from J = I (not read from the scratch)
      for (int e = 0; e < 9; ++e) j[e] = kFirst ? ((e % 4 == 0) ? one : zero) : vload(J + e * b + i);
      if constexpr (kVdg) {
        j[0] += r0 * f0 + r3 * h0;
        j[1] += r0 * f1 + r3 * h1;
        j[2] += r0 * f2 + r3 * h2;
        j[3] += r1 * f0 + r4 * h0;
        j[4] += r1 * f1 + r4 * h1;
        j[5] += r1 * f2 + r4 * h2;
        j[6] += r2 * f0 + r5 * h0;
        j[7] += r2 * f1 + r5 * h1;
        j[8] += r2 * f2 + r5 * h2;
      } else {
        // J ← J + Rᵀ[ER; 0]·J: first the two rows m = ER·J, then J += r0ᵀ m0 + r1ᵀ m1.
        const V m00 = f0 * j[0] + f1 * j[3] + f2 * j[6], m01 = f0 * j[1] + f1 * j[4] + f2 * j[7],
                m02 = f0 * j[2] + f1 * j[5] + f2 * j[8];
        const V m10 = h0 * j[0] + h1 * j[3] + h2 * j[6], m11 = h0 * j[1] + h1 * j[4] + h2 * j[7],
                m12 = h0 * j[2] + h1 * j[5] + h2 * j[8];
        j[0] += r0 * m00 + r3 * m10;
        j[1] += r0 * m01 + r3 * m11;
        j[2] += r0 * m02 + r3 * m12;
        j[3] += r1 * m00 + r4 * m10;
        j[4] += r1 * m01 + r4 * m11;
        j[5] += r1 * m02 + r4 * m12;
        j[6] += r2 * m00 + r5 * m10;
        j[7] += r2 * m01 + r5 * m11;
        j[8] += r2 * m02 + r5 * m12;
      }
      for (int e = 0; e < 9; ++e) vstore(J + e * b + i, j[e]);
    }
  }
}

// One layer on a block: project, warp, update; the gates are left out where they are 1 for the whole block.
template <bool kJac, bool kVdg, bool kFirst>
ANAMORPH_INLINE void run_layer_range(const Kernel& k, size_t n, size_t b, Scratch& s) {
  const float zmin = project_layer<kVdg>(k, n, b, s);
  warp_layer<kJac>(k, n, b, s);
  if (!k.use_range && (zmin - k.min_depth) * k.inv_clip_falloff >= 1.f)
    update_layer<kJac, kVdg, kUngated, kFirst>(k, n, b, s);
  else if (!k.use_range)
    update_layer<kJac, kVdg, 0, kFirst>(k, n, b, s);
  else if (k.hard_range)
    update_layer<kJac, kVdg, 1, kFirst>(k, n, b, s);
  else
    update_layer<kJac, kVdg, 2, kFirst>(k, n, b, s);
}
template <bool kJac, bool kVdg>
ANAMORPH_INLINE void run_layer_dispatch(const Kernel& k, size_t n, size_t b, Scratch& s, bool first) {
  if (kJac && first)
    run_layer_range<kJac, kVdg, true>(k, n, b, s);
  else
    run_layer_range<kJac, kVdg, false>(k, n, b, s);
}

}  // namespace

// --------------------------------------------------------------------------- [SECTION] parallel drivers
namespace {

struct BlockContext {
  std::vector<Kernel> kernels;
  bool vdg = false;
  NanPolicy nan_policy = NanPolicy::kThrow;
  size_t block = 512;
};

// Runs all active layers on points [begin, begin + n); leaves results in s.p (SoA) and s.jac (SoA).
ANAMORPH_INLINE void process_block_body(const BlockContext& ctx, const float* positions, size_t begin,
                                        size_t n, bool jac, Scratch& s) {
  const size_t b = ctx.block;
  s.ensure(b);
  float* px = s.p.data();
  // Rows to SoA without branches (|x| ≤ FLT_MAX is false for ±inf and NaN).
  const float* src = positions + 3 * begin;
  constexpr float kMax = std::numeric_limits<float>::max();
  unsigned nonfinite = 0;
  for (size_t i = 0; i < n; ++i) {
    const float a = src[3 * i], c = src[3 * i + 1], d = src[3 * i + 2];
    px[i] = a;
    px[b + i] = c;
    px[2 * b + i] = d;
    nonfinite |= static_cast<unsigned>(!(std::fabs(a) <= kMax)) |
                 static_cast<unsigned>(!(std::fabs(c) <= kMax)) |
                 static_cast<unsigned>(!(std::fabs(d) <= kMax));
  }
  bool any_bad = false;
  if (nonfinite) {  // some point is not finite: flag it and feed the kernel 0
    for (size_t i = 0; i < n; ++i) {
      const float* q = src + 3 * i;
      const bool ok = std::isfinite(q[0]) && std::isfinite(q[1]) && std::isfinite(q[2]);
      s.bad[i] = !ok;
      if (ok) continue;
      if (ctx.nan_policy == NanPolicy::kThrow)
        throw InputError("deformation field: point " + std::to_string(begin + i) + " is not finite");
      any_bad = true;
      px[i] = px[b + i] = px[2 * b + i] = 0.f;
    }
  }
  if (jac && (ctx.kernels.empty() || ctx.kernels[0].turn)) {  // else the first layer writes J from J = I
    for (int e = 0; e < 9; ++e) {
      const float v = (e % 4 == 0) ? 1.f : 0.f;
      std::fill_n(s.jac.data() + e * b, n, v);
    }
  }
  if (ctx.vdg) std::copy_n(px, b * 3, s.p0.data());
  bool first = true;
  for (const Kernel& k : ctx.kernels) {
    if (k.turn) {  // composition only (active_with_weights refuses VDG with turn layers)
      detail::run_turn_kernel(k.turn_kernel, n, b, jac, s.p.data(), s.jac.data());
      first = false;
      continue;
    }
    if (ctx.vdg) {
      if (jac)
        run_layer_dispatch<true, true>(k, n, b, s, first);
      else
        run_layer_dispatch<false, true>(k, n, b, s, first);
    } else {
      if (jac)
        run_layer_dispatch<true, false>(k, n, b, s, first);
      else
        run_layer_dispatch<false, false>(k, n, b, s, first);
    }
    first = false;
  }
  if (any_bad)
    for (size_t i = 0; i < n; ++i) {
      if (!s.bad[i]) continue;
      const float* q = positions + 3 * (begin + i);
      for (int c = 0; c < 3; ++c) px[c * b + i] = q[c];
      if (jac)
        for (int e = 0; e < 9; ++e) s.jac[e * b + i] = (e % 4 == 0) ? 1.f : 0.f;
    }
}

// The block body compiled three times, picked once by simd_level(): AVX-512 (the same 8 lanes, but 32
// vector registers: no spills in the Jacobian update), AVX2+FMA, and the baseline ISA (the only one
// where the x86 paths are not compiled, see core/simd_lanes.h).
#if ANAMORPH_X86_SIMD
__attribute__((target("avx2,fma,avx512f,avx512vl,avx512dq,avx512bw"))) void process_block_avx512(
    const BlockContext& ctx, const float* positions, size_t begin, size_t n, bool jac, Scratch& s) {
  process_block_body(ctx, positions, begin, n, jac, s);
}
__attribute__((target("avx2,fma"))) void process_block_avx2(const BlockContext& ctx, const float* positions,
                                                            size_t begin, size_t n, bool jac, Scratch& s) {
  process_block_body(ctx, positions, begin, n, jac, s);
}
#endif
void process_block_base(const BlockContext& ctx, const float* positions, size_t begin, size_t n, bool jac,
                        Scratch& s) {
  process_block_body(ctx, positions, begin, n, jac, s);
}
void process_block(const BlockContext& ctx, const float* positions, size_t begin, size_t n, bool jac,
                   Scratch& s) {
#if ANAMORPH_X86_SIMD
  static const SimdLevel level = simd_level();
  if (level == SimdLevel::kAvx512) return process_block_avx512(ctx, positions, begin, n, jac, s);
  if (level == SimdLevel::kAvx2) return process_block_avx2(ctx, positions, begin, n, jac, s);
#endif
  process_block_base(ctx, positions, begin, n, jac, s);
}

Scratch& thread_scratch() {
  thread_local Scratch s;
  return s;
}

}  // namespace

namespace {

// The per-evaluation context: the kernels of the active layers (idx, with weights w) and the block size.
BlockContext make_context(const FieldOptions& options, const std::vector<FieldLayer>& layers,
                          const std::vector<size_t>& idx, const std::vector<double>& w, const FieldView& v) {
  BlockContext ctx;
  ctx.vdg = options.mode == BlendMode::kVdg;
  ctx.nan_policy = options.nan_policy;
  ctx.block = (options.block_size + kLanes - 1) / kLanes * kLanes;  // lanes never straddle blocks
  for (size_t a = 0; a < idx.size(); ++a) {
    const FieldLayer& l = layers[idx[a]];
    ctx.kernels.push_back(make_kernel(l, w[a], l.turn ? v.about(l.target) : v.view));
  }
  return ctx;
}

}  // namespace

size_t DeformationField::bytes_per_layer_record() {
  // The stored layer plus the kernel record built for it at each evaluation (transient).
  return sizeof(FieldLayer) + sizeof(Kernel);
}

// The one parallel driver: evaluate_blocks and evaluate are transpositions of its blocks.
void DeformationField::evaluate_blocks_soa(const float* positions, size_t n, const FieldView& v,
                                           bool with_jac, const SoaBlockSink& sink) const {
  std::vector<size_t> idx;
  std::vector<double> w;
  active_with_weights(v, idx, w);
  const BlockContext ctx = make_context(options_, layers_, idx, w, v);
  const size_t b = ctx.block;
  const size_t nblocks = (n + b - 1) / b;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, nblocks), [&](const tbb::blocked_range<size_t>& range) {
    Scratch& s = thread_scratch();
    for (size_t blk = range.begin(); blk != range.end(); ++blk) {
      const size_t begin = blk * b, cnt = std::min(b, n - begin);
      process_block(ctx, positions, begin, cnt, with_jac, s);
      const size_t n8 = (cnt + kLanes - 1) / kLanes * kLanes;
      for (size_t i = cnt; i < n8; ++i) {  // the promised padding
        for (int c = 0; c < 3; ++c) s.p[c * b + i] = 0.f;
        if (with_jac)
          for (int e = 0; e < 9; ++e) s.jac[e * b + i] = (e % 4 == 0) ? 1.f : 0.f;
      }
      sink(begin, cnt, b, s.p.data(), with_jac ? s.jac.data() : nullptr);
    }
  });
}

namespace {

// Structure of arrays (stride b) → rows of m floats.
void soa_to_rows(const float* soa, size_t b, size_t cnt, int m, float* rows) {
  for (size_t i = 0; i < cnt; ++i)
    for (int c = 0; c < m; ++c) rows[static_cast<size_t>(m) * i + c] = soa[c * b + i];
}

}  // namespace

void DeformationField::evaluate_blocks(const float* positions, size_t n, const FieldView& v, bool with_jac,
                                       const BlockSink& sink) const {
  evaluate_blocks_soa(positions, n, v, with_jac,
                      [&](size_t begin, size_t cnt, size_t b, const float* p, const float* j) {
                        Scratch& s = thread_scratch();  // the same thread's scratch: its AoS buffers
                        soa_to_rows(p, b, cnt, 3, s.out_aos.data());
                        if (j) soa_to_rows(j, b, cnt, 9, s.jac_aos.data());
                        sink(begin, cnt, s.out_aos.data(), j ? s.jac_aos.data() : nullptr);
                      });
}

void DeformationField::evaluate(const float* positions, size_t n, const FieldView& v, float* out_points,
                                float* out_jac) const {
  evaluate_blocks_soa(positions, n, v, out_jac != nullptr,
                      [&](size_t begin, size_t cnt, size_t b, const float* p, const float* j) {
                        soa_to_rows(p, b, cnt, 3, out_points + 3 * begin);
                        if (j) soa_to_rows(j, b, cnt, 9, out_jac + 9 * begin);
                      });
}

void DeformationField::evaluate(const RowPoints3f& positions, const FieldView& v, RowPoints3f& out,
                                std::vector<float>* out_jac) const {
  const size_t n = static_cast<size_t>(positions.rows());
  if (out.rows() != positions.rows()) out.resize(positions.rows(), 3);
  if (out_jac) out_jac->resize(9 * n);
  evaluate(positions.data(), n, v, out.data(), out_jac ? out_jac->data() : nullptr);
}

}  // namespace anamorph
