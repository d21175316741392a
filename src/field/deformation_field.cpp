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
#include <string>

#include "anamorph/core/error.h"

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
  options_ = o;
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
  std::vector<Eigen::Vector3d> dirs;
  vdg_keys_.clear();
  for (size_t i = 0; i < layers_.size(); ++i)
    if (layers_[i].enabled) {
      dirs.push_back(orbit_direction(layers_[i].view));
      vdg_keys_.push_back(static_cast<int>(i));
    }
  for (const auto& v : identity_views_) {
    dirs.push_back(orbit_direction(v));
    vdg_keys_.push_back(-1);
  }
  vdg_ = ViewTriangulation(dirs);
}

size_t DeformationField::bytes_per_layer_record() { return sizeof(FieldLayer) + sizeof(Camera); }

// ---------------------------------------------------------------------------------- [SECTION] weights
std::vector<double> DeformationField::weights(const OrbitView& v) const {
  std::vector<double> w(layers_.size(), 0.0);
  if (options_.mode == BlendMode::kVdg) {
    const std::vector<double> tw = vdg_.weights(orbit_direction(v));
    for (size_t k = 0; k < tw.size(); ++k)
      if (vdg_keys_[k] >= 0) w[static_cast<size_t>(vdg_keys_[k])] = tw[k];
    return w;
  }
  for (size_t i = 0; i < layers_.size(); ++i)
    if (layers_[i].enabled) w[i] = basis_weight(layers_[i].basis, layers_[i].view, v);
  return w;
}

void DeformationField::active_with_weights(const OrbitView& v, std::vector<size_t>& idx,
                                           std::vector<double>& w) const {
  if (!std::isfinite(v.azimuth) || !std::isfinite(v.polar))
    throw InputError("deformation field: view angles must be finite");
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

std::vector<size_t> DeformationField::active_layers(const OrbitView& v) const {
  std::vector<size_t> idx;
  std::vector<double> w;
  active_with_weights(v, idx, w);
  return idx;
}

// ------------------------------------------------------------------------------- [SECTION] reference
Eigen::Vector3d DeformationField::evaluate_point(const Eigen::Vector3d& p, const OrbitView& v,
                                                 Eigen::Matrix3d* jac) const {
  if (!p.allFinite()) {
    if (options_.nan_policy == NanPolicy::kThrow)
      throw InputError("deformation field: point is not finite");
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
    Eigen::Matrix3d Js = Eigen::Matrix3d::Zero();
    for (size_t a = 0; a < idx.size(); ++a) {
      const FieldLayer& L = layers_[idx[a]];
      Eigen::Matrix3d jl;
      out += w[a] * (lift_world(*L.warp, L.camera, L.depth, p, &jl) - p);
      Js += w[a] * (jl - I);
    }
    if (jac) *jac = I + Js;
    return out;
  }
  Eigen::Vector3d d = p;
  for (size_t a = 0; a < idx.size(); ++a) {
    const FieldLayer& L = layers_[idx[a]];
    Eigen::Matrix3d jl;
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
  float r[9];             // R row-major (world → camera)
  float t[3];
  double fx, fy, cx, cy;
  float fy_over_fx, fx_over_fy, inv_fx, inv_fy;
  float min_depth, inv_clip_falloff;
  bool use_range;
  float near_lo, far_hi, inv_range_falloff;  // ramps [near − f, near], [far, far + f]
  bool hard_range;
  float near, far;
  float blend;  // B_k(v) or the VDG weight
};

Kernel make_kernel(const FieldLayer& L, double blend) {
  Kernel k;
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

inline float smooth(float t, float& ds) {
  t = std::clamp(t, 0.f, 1.f);
  ds = 6.f * t * (1.f - t);
  return t * t * (3.f - 2.f * t);
}

// Gate g(z) and g'(z) in float, the same function as depth_gate().
inline float gate(const Kernel& k, float z, float& dg) {
  float ds;
  float g = smooth((z - k.min_depth) * k.inv_clip_falloff, ds);
  dg = ds * k.inv_clip_falloff;
  if (k.use_range) {
    float gr, dgr;
    if (k.hard_range) {
      gr = (z >= k.near && z <= k.far) ? 1.f : 0.f;
      dgr = 0.f;
    } else {
      float d1, d2;
      const float s1 = smooth((z - k.near_lo) * k.inv_range_falloff, d1);
      const float s2 = smooth((k.far_hi - z) * k.inv_range_falloff, d2);
      gr = s1 * s2;
      dgr = (d1 * s2 - s1 * d2) * k.inv_range_falloff;
    }
    dg = dg * gr + g * dgr;
    g *= gr;
  }
  return g;
}

// Per-thread scratch for one block, SoA.
struct Scratch {
  size_t cap = 0;
  std::vector<float> p0, p, jac, disp, amat, g, dg, z, out_aos, jac_aos;
  std::vector<double> q, u, dj;
  std::vector<unsigned char> live, bad;
  void ensure(size_t b) {
    if (cap >= b) return;
    cap = b;
    p0.resize(3 * b);
    p.resize(3 * b);
    jac.resize(9 * b);
    disp.resize(3 * b);
    amat.resize(9 * b);
    g.resize(b);
    dg.resize(b);
    z.resize(b);
    out_aos.resize(3 * b);
    jac_aos.resize(9 * b);
    q.resize(2 * b);
    u.resize(2 * b);
    dj.resize(4 * b);
    live.resize(b);
    bad.resize(b);
  }
};

// One layer on a block: from source points src (SoA, 3 × b) computes the world displacement
// disp = blend·g·Rᵀ(Φ_cam − p_cam) and, if jac, amat = blend·(DΦ_g,world − I) (SoA, 9 × b).
void run_layer(const Kernel& k, size_t n, size_t b, const float* src, bool jac, Scratch& s) {
  const float* sx = src;
  const float* sy = src + b;
  const float* sz = src + 2 * b;
  const float* r = k.r;
  for (size_t i = 0; i < n; ++i) {
    const float x = r[0] * sx[i] + r[1] * sy[i] + r[2] * sz[i] + k.t[0];
    const float y = r[3] * sx[i] + r[4] * sy[i] + r[5] * sz[i] + k.t[1];
    const float zc = r[6] * sx[i] + r[7] * sy[i] + r[8] * sz[i] + k.t[2];
    float dg;
    const float g = gate(k, zc, dg);
    const bool live = zc > k.min_depth && (g != 0.f || dg != 0.f);
    s.live[i] = live;
    s.g[i] = g;
    s.dg[i] = dg;
    s.z[i] = zc;
    if (live) {
      const double iz = 1.0 / static_cast<double>(zc);
      s.q[2 * i] = k.fx * static_cast<double>(x) * iz + k.cx;
      s.q[2 * i + 1] = k.fy * static_cast<double>(y) * iz + k.cy;
    } else {  // any valid pixel: the result is multiplied by 0
      s.q[2 * i] = k.cx;
      s.q[2 * i + 1] = k.cy;
    }
  }
  k.warp->map_batch(s.q.data(), n, s.u.data(), jac ? s.dj.data() : nullptr);
  float* dx = s.disp.data();
  float* dy = dx + b;
  float* dz = dx + 2 * b;
  for (size_t i = 0; i < n; ++i) {
    if (!s.live[i]) {
      dx[i] = dy[i] = dz[i] = 0.f;
      if (jac)
        for (int e = 0; e < 9; ++e) s.amat[e * b + i] = 0.f;
      continue;
    }
    const double zc = s.z[i];
    const double qx = s.q[2 * i], qy = s.q[2 * i + 1], ux = s.u[2 * i], uy = s.u[2 * i + 1];
    // Camera-space displacement of Φ (its z component is 0).
    const float ddx = static_cast<float>(zc * (ux - qx) / k.fx);
    const float ddy = static_cast<float>(zc * (uy - qy) / k.fy);
    const float g = s.g[i];
    const float w = k.blend * g;
    dx[i] = w * (ddx * r[0] + ddy * r[3]);
    dy[i] = w * (ddx * r[1] + ddy * r[4]);
    dz[i] = w * (ddx * r[2] + ddy * r[5]);
    if (!jac) continue;
    const float a = static_cast<float>(s.dj[4 * i]), bb = static_cast<float>(s.dj[4 * i + 1]);
    const float c = static_cast<float>(s.dj[4 * i + 2]), d = static_cast<float>(s.dj[4 * i + 3]);
    const float qcx = static_cast<float>(qx - k.cx), qcy = static_cast<float>(qy - k.cy);
    const float ucx = static_cast<float>(ux - k.cx), ucy = static_cast<float>(uy - k.cy);
    const float dgz = s.dg[i];
    // E = rows x, y of DΦ_g − I in camera space (row z is 0).
    const float e00 = g * (a - 1.f), e01 = g * bb * k.fy_over_fx;
    const float e02 = g * (ucx - a * qcx - bb * qcy) * k.inv_fx + ddx * dgz;
    const float e10 = g * c * k.fx_over_fy, e11 = g * (d - 1.f);
    const float e12 = g * (ucy - c * qcx - d * qcy) * k.inv_fy + ddy * dgz;
    // ER = E·R (2 × 3), then A = blend·Rᵀ[E; 0]R = blend·(r0ᵀ ER0 + r1ᵀ ER1), r0/r1 = rows of R.
    float er0[3], er1[3];
    for (int j = 0; j < 3; ++j) {
      er0[j] = e00 * r[j] + e01 * r[3 + j] + e02 * r[6 + j];
      er1[j] = e10 * r[j] + e11 * r[3 + j] + e12 * r[6 + j];
    }
    for (int ii = 0; ii < 3; ++ii) {
      const float a0 = k.blend * r[ii], a1 = k.blend * r[3 + ii];
      for (int j = 0; j < 3; ++j) s.amat[(3 * ii + j) * b + i] = a0 * er0[j] + a1 * er1[j];
    }
  }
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
void process_block(const BlockContext& ctx, const float* positions, size_t begin, size_t n, bool jac,
                   Scratch& s) {
  const size_t b = ctx.block;
  s.ensure(b);
  float* px = s.p.data();
  bool any_bad = false;
  for (size_t i = 0; i < n; ++i) {
    const float* q = positions + 3 * (begin + i);
    const bool ok = std::isfinite(q[0]) && std::isfinite(q[1]) && std::isfinite(q[2]);
    s.bad[i] = !ok;
    if (!ok) {
      if (ctx.nan_policy == NanPolicy::kThrow)
        throw InputError("deformation field: point " + std::to_string(begin + i) + " is not finite");
      any_bad = true;
    }
    px[i] = ok ? q[0] : 0.f;
    px[b + i] = ok ? q[1] : 0.f;
    px[2 * b + i] = ok ? q[2] : 0.f;
  }
  if (jac) {
    for (int e = 0; e < 9; ++e) {
      const float v = (e % 4 == 0) ? 1.f : 0.f;
      std::fill_n(s.jac.data() + e * b, n, v);
    }
  }
  if (ctx.vdg) {
    std::copy_n(px, b * 3, s.p0.data());
    for (const Kernel& k : ctx.kernels) {
      run_layer(k, n, b, s.p0.data(), jac, s);
      for (int c = 0; c < 3; ++c)
        for (size_t i = 0; i < n; ++i) px[c * b + i] += s.disp[c * b + i];
      if (jac)
        for (int e = 0; e < 9; ++e)
          for (size_t i = 0; i < n; ++i) s.jac[e * b + i] += s.amat[e * b + i];
    }
  } else {
    for (const Kernel& k : ctx.kernels) {
      run_layer(k, n, b, px, jac, s);
      for (int c = 0; c < 3; ++c)
        for (size_t i = 0; i < n; ++i) px[c * b + i] += s.disp[c * b + i];
      if (!jac) continue;
      // J ← (I + A)·J
      float* J = s.jac.data();
      const float* A = s.amat.data();
      for (size_t i = 0; i < n; ++i) {
        float m[9];
        for (int rr = 0; rr < 3; ++rr)
          for (int cc = 0; cc < 3; ++cc)
            m[3 * rr + cc] = J[(3 * rr + cc) * b + i] + A[(3 * rr) * b + i] * J[cc * b + i] +
                             A[(3 * rr + 1) * b + i] * J[(3 + cc) * b + i] +
                             A[(3 * rr + 2) * b + i] * J[(6 + cc) * b + i];
        for (int e = 0; e < 9; ++e) J[e * b + i] = m[e];
      }
    }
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

Scratch& thread_scratch() {
  thread_local Scratch s;
  return s;
}

}  // namespace

void DeformationField::evaluate_blocks(const float* positions, size_t n, const OrbitView& v, bool with_jac,
                                       const BlockSink& sink) const {
  std::vector<size_t> idx;
  std::vector<double> w;
  active_with_weights(v, idx, w);
  BlockContext ctx;
  ctx.vdg = options_.mode == BlendMode::kVdg;
  ctx.nan_policy = options_.nan_policy;
  ctx.block = options_.block_size;
  for (size_t a = 0; a < idx.size(); ++a) ctx.kernels.push_back(make_kernel(layers_[idx[a]], w[a]));
  const size_t b = ctx.block;
  const size_t nblocks = (n + b - 1) / b;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, nblocks), [&](const tbb::blocked_range<size_t>& range) {
    Scratch& s = thread_scratch();
    for (size_t blk = range.begin(); blk != range.end(); ++blk) {
      const size_t begin = blk * b, cnt = std::min(b, n - begin);
      process_block(ctx, positions, begin, cnt, with_jac, s);
      float* pa = s.out_aos.data();
      for (size_t i = 0; i < cnt; ++i)
        for (int c = 0; c < 3; ++c) pa[3 * i + c] = s.p[c * b + i];
      float* ja = with_jac ? s.jac_aos.data() : nullptr;
      if (ja)
        for (size_t i = 0; i < cnt; ++i)
          for (int e = 0; e < 9; ++e) ja[9 * i + e] = s.jac[e * b + i];
      sink(begin, cnt, pa, ja);
    }
  });
}

void DeformationField::evaluate(const float* positions, size_t n, const OrbitView& v, float* out_points,
                                float* out_jac) const {
  std::vector<size_t> idx;
  std::vector<double> w;
  active_with_weights(v, idx, w);
  BlockContext ctx;
  ctx.vdg = options_.mode == BlendMode::kVdg;
  ctx.nan_policy = options_.nan_policy;
  ctx.block = options_.block_size;
  for (size_t a = 0; a < idx.size(); ++a) ctx.kernels.push_back(make_kernel(layers_[idx[a]], w[a]));
  const size_t b = ctx.block;
  const size_t nblocks = (n + b - 1) / b;
  const bool jac = out_jac != nullptr;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, nblocks), [&](const tbb::blocked_range<size_t>& range) {
    Scratch& s = thread_scratch();
    for (size_t blk = range.begin(); blk != range.end(); ++blk) {
      const size_t begin = blk * b, cnt = std::min(b, n - begin);
      process_block(ctx, positions, begin, cnt, jac, s);
      float* po = out_points + 3 * begin;
      for (size_t i = 0; i < cnt; ++i)
        for (int c = 0; c < 3; ++c) po[3 * i + c] = s.p[c * b + i];
      if (jac) {
        float* jo = out_jac + 9 * begin;
        for (size_t i = 0; i < cnt; ++i)
          for (int e = 0; e < 9; ++e) jo[9 * i + e] = s.jac[e * b + i];
      }
    }
  });
}

void DeformationField::evaluate(const RowPoints3f& positions, const OrbitView& v, RowPoints3f& out,
                                std::vector<float>* out_jac) const {
  const size_t n = static_cast<size_t>(positions.rows());
  if (out.rows() != positions.rows()) out.resize(positions.rows(), 3);
  if (out_jac) out_jac->resize(9 * n);
  evaluate(positions.data(), n, v, out.data(), out_jac ? out_jac->data() : nullptr);
}

}  // namespace anamorph
