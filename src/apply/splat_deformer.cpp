// Per-frame splat deformation in 8 float lanes (see anamorph/apply/splat_deformer.h).
//
// [SECTION] lanes · block kernel (Σ' and the polar rotation) · SplatDeformer
#include "anamorph/apply/splat_deformer.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/core/simd.h"
#include "anamorph/model/sh_rotation.h"
#include "core/simd_lanes.h"

namespace anamorph {
namespace {

// ------------------------------------------------------------------------------------- [SECTION] lanes
using detail::hmax;
using detail::kLanes;
using detail::V;
using detail::vabs;
using detail::VI;
using detail::vload;
using detail::vmax;
using detail::vsplat;

// Square roots: one AVX instruction, or two SSE ones in the baseline build (a portable lane loop
// where the x86 paths are not compiled; all three are IEEE square roots, so they agree exactly).
#if ANAMORPH_X86_SIMD
struct IsaAvx2 {
  __attribute__((target("avx2,fma"))) static inline V sqrt(V x) {  // inlined by block_avx2's flatten
    __m256 r = _mm256_sqrt_ps(reinterpret_cast<__m256&>(x));
    return reinterpret_cast<V&>(r);
  }
  // Writes 8 records of m ≤ 8 components (c[k] = component k of the 8 lanes) to dst (16-byte aligned) as
  // 8·m contiguous floats, streamed with non-temporal stores (an 8×8 transpose into a buffer, then
  // 16-byte stores), which bypass the caches (the output is not read again in this frame, and writing it
  // through the caches would both read each line first and evict the warps' tables).
  __attribute__((target("avx2,fma"))) static inline void stream_records(const V* c, int m, float* dst) {
    __m256 r[8];
    for (int k = 0; k < 8; ++k) r[k] = k < m ? reinterpret_cast<const __m256&>(c[k]) : _mm256_setzero_ps();
    __m256 row[8];
    detail::transpose8(r, row);
    alignas(32) float buf[72];
    for (int k = 0; k < 8; ++k) _mm256_storeu_ps(buf + m * k, row[k]);
    for (int j = 0; j < 2 * m; ++j) _mm_stream_ps(dst + 4 * j, _mm_load_ps(buf + 4 * j));
  }
  static void fence() { _mm_sfence(); }  // the streamed records are visible to other threads
  static constexpr bool kRecords = true;
};
#endif
struct IsaBase {
  static void stream_records(const V*, int, float*) {}
  static void fence() {}
  static constexpr bool kRecords = false;
  ANAMORPH_INLINE static V sqrt(V x) {
    float f[8];
    std::memcpy(f, &x, sizeof f);
#if ANAMORPH_X86_SIMD
    _mm_storeu_ps(f, _mm_sqrt_ps(_mm_loadu_ps(f)));
    _mm_storeu_ps(f + 4, _mm_sqrt_ps(_mm_loadu_ps(f + 4)));
#else
    for (float& v : f) v = __builtin_sqrtf(v);
#endif
    V r;
    std::memcpy(&r, f, sizeof r);
    return r;
  }
};

// ------------------------------------------------------------------------------- [SECTION] block kernel
struct BlockOut {
  const float* cov;  // rest covariances, 6 arrays of cstride floats
  size_t cstride;
  float* positions;  // n × 3
  float* cov6;       // n × 6
  float* quat;       // n × 4, or null
};

// Writes `lanes` records of m components to dst (8 lanes at a 16-byte aligned address, as the output
// buffers' are: streamed; else one float at a time).
template <class Isa>
ANAMORPH_INLINE void write_records(const V* c, int m, float* dst, size_t lanes) {
  if constexpr (Isa::kRecords) {
    if (lanes == kLanes && (reinterpret_cast<uintptr_t>(dst) & 15) == 0) {
      Isa::stream_records(c, m, dst);
      return;
    }
  }
  for (size_t a = 0; a < lanes; ++a)
    for (int e = 0; e < m; ++e) dst[static_cast<size_t>(m) * a + e] = c[e][a];
}

// Polar rotation of 8 Jacobians x[9] (row-major, replaced by the rotations). Newton with Frobenius
// scaling at every step (the lanes converge together in ~4–6 steps; unscaled steps after the first two,
// as polar_rotation_float takes them, need more), at most 16 steps. Newton converges quadratically: a
// step that moves every lane by less than 1e-3 leaves an error of about (1e-3)²/2, below float's
// resolution of the result, so the iteration stops there (one confirming step fewer).
// Lanes whose det J is not clearly positive are flagged in `fallback` (their x is left unusable).
template <class Isa>
ANAMORPH_INLINE void polar8(V* x, VI& fallback) {
  const V half = vsplat(0.5f);
  V n2 = V{};
  for (int e = 0; e < 9; ++e) n2 += x[e] * x[e];
  const V scale2 = n2 / vsplat(3.f);
  bool first = true;
  for (int it = 0; it < 16; ++it) {
    V c[9];
    c[0] = x[4] * x[8] - x[5] * x[7];
    c[1] = x[5] * x[6] - x[3] * x[8];
    c[2] = x[3] * x[7] - x[4] * x[6];
    c[3] = x[2] * x[7] - x[1] * x[8];
    c[4] = x[0] * x[8] - x[2] * x[6];
    c[5] = x[1] * x[6] - x[0] * x[7];
    c[6] = x[1] * x[5] - x[2] * x[4];
    c[7] = x[2] * x[3] - x[0] * x[5];
    c[8] = x[0] * x[4] - x[1] * x[3];
    V det = x[0] * c[0] + x[1] * c[1] + x[2] * c[2];
    if (first) {
      fallback = ~(det > vsplat(1e-9f) * scale2 * Isa::sqrt(scale2));  // NaN too
      first = false;
    }
    det = fallback ? vsplat(1.f) : det;  // keep flagged lanes finite; they are redone in scalar
    V cn = V{}, xn = V{};
    for (int e = 0; e < 9; ++e) {
      cn += c[e] * c[e];
      xn += x[e] * x[e];
    }
    V g = Isa::sqrt(Isa::sqrt(cn / (xn * det * det)));
    g = fallback ? vsplat(1.f) : g;
    const V a = half * g, b = half / (g * det);
    V change = V{};
    for (int e = 0; e < 9; ++e) {
      const V nx = a * x[e] + b * c[e];
      change = vmax(change, vabs(nx - x[e]));
      x[e] = nx;
    }
    change = fallback ? V{} : change;
    if (hmax(change) < 1e-3f) break;
  }
}

// Unit quaternion (w ≥ 0) of 8 rotation matrices r[9] (row-major), Shepperd's method with selects.
template <class Isa>
ANAMORPH_INLINE void quat8(const V* r, V* q) {
  const V one = vsplat(1.f), quarter = vsplat(0.25f), two = vsplat(2.f);
  const V t = r[0] + r[4] + r[8];
  const V sw = two * Isa::sqrt(vmax(one + t, vsplat(1e-12f)));
  const V sx = two * Isa::sqrt(vmax(one + r[0] - r[4] - r[8], vsplat(1e-12f)));
  const V sy = two * Isa::sqrt(vmax(one + r[4] - r[0] - r[8], vsplat(1e-12f)));
  const V sz = two * Isa::sqrt(vmax(one + r[8] - r[0] - r[4], vsplat(1e-12f)));
  const V d21 = r[7] - r[5], d02 = r[2] - r[6], d10 = r[3] - r[1];
  const V s01 = r[1] + r[3], s02 = r[2] + r[6], s12 = r[5] + r[7];
  // Largest of (t, r00, r11, r22) picks the well-conditioned branch.
  const VI use_w = (t >= r[0]) & (t >= r[4]) & (t >= r[8]);
  const VI use_x = ~use_w & (r[0] >= r[4]) & (r[0] >= r[8]);
  const VI use_y = ~use_w & ~use_x & (r[4] >= r[8]);
  const V s = use_w ? sw : (use_x ? sx : (use_y ? sy : sz));
  const V inv = one / s;
  const V w = use_w ? quarter * s : (use_x ? d21 * inv : (use_y ? d02 * inv : d10 * inv));
  const V xq = use_w ? d21 * inv : (use_x ? quarter * s : (use_y ? s01 * inv : s02 * inv));
  const V yq = use_w ? d02 * inv : (use_x ? s01 * inv : (use_y ? quarter * s : s12 * inv));
  const V zq = use_w ? d10 * inv : (use_x ? s02 * inv : (use_y ? s12 * inv : quarter * s));
  const V sign = w < 0 ? -one : one;
  const V norm = one / Isa::sqrt(w * w + xq * xq + yq * yq + zq * zq);
  const V k = sign * norm;
  q[0] = w * k;
  q[1] = xq * k;
  q[2] = yq * k;
  q[3] = zq * k;
}

template <class Isa>
ANAMORPH_INLINE void block_body(const BlockOut& o, size_t begin, size_t cnt, size_t stride, const float* p,
                                const float* jac) {
  for (size_t i = 0; i < cnt; i += kLanes) {
    const size_t lanes = std::min(kLanes, cnt - i);
    {
      const V pc[3] = {vload(p + i), vload(p + stride + i), vload(p + 2 * stride + i)};
      write_records<Isa>(pc, 3, o.positions + 3 * (begin + i), lanes);
    }
    V j[9];
    for (int e = 0; e < 9; ++e) j[e] = vload(jac + e * stride + i);
    V s[6];
    for (int k = 0; k < 6; ++k) s[k] = vload(o.cov + k * o.cstride + begin + i);
    // M = J Σ (Σ symmetric: rows (s0 s1 s2), (s1 s3 s4), (s2 s4 s5)); Σ' = M Jᵀ, upper triangle.
    V m[9];
    for (int r = 0; r < 3; ++r) {
      const V a = j[3 * r], b = j[3 * r + 1], c = j[3 * r + 2];
      m[3 * r] = a * s[0] + b * s[1] + c * s[2];
      m[3 * r + 1] = a * s[1] + b * s[3] + c * s[4];
      m[3 * r + 2] = a * s[2] + b * s[4] + c * s[5];
    }
    V out[6];
    int k = 0;
    for (int r = 0; r < 3; ++r)
      for (int c = r; c < 3; ++c)
        out[k++] = m[3 * r] * j[3 * c] + m[3 * r + 1] * j[3 * c + 1] + m[3 * r + 2] * j[3 * c + 2];
    write_records<Isa>(out, 6, o.cov6 + 6 * (begin + i), lanes);
    if (!o.quat) continue;
    V x[9];
    for (int e = 0; e < 9; ++e) x[e] = j[e];
    VI fallback;
    polar8<Isa>(x, fallback);
    V q[4];
    quat8<Isa>(x, q);
    float* qd = o.quat + 4 * (begin + i);
    write_records<Isa>(q, 4, qd, lanes);
    bool any_fallback = false;
    for (size_t a = 0; a < lanes; ++a) any_fallback |= fallback[a] != 0;
    if (!any_fallback) continue;
    for (size_t a = 0; a < lanes; ++a) {
      if (fallback[a]) {  // fold-over or degenerate: the closest rotation from the SVD, in scalar
        Eigen::Matrix3f J;
        for (int e = 0; e < 9; ++e) J(e / 3, e % 3) = j[e][a];
        const Eigen::Quaternionf r(polar_rotation_float(J));
        const float sg = r.w() < 0 ? -1.f : 1.f;
        qd[4 * a] = sg * r.w();
        qd[4 * a + 1] = sg * r.x();
        qd[4 * a + 2] = sg * r.y();
        qd[4 * a + 3] = sg * r.z();
      }
    }
  }
  Isa::fence();
}

#if ANAMORPH_X86_SIMD
__attribute__((target("avx2,fma,avx512f,avx512vl,avx512dq,avx512bw"), flatten)) void block_avx512(
    const BlockOut& o, size_t begin, size_t cnt, size_t stride, const float* p, const float* jac) {
  block_body<IsaAvx2>(o, begin, cnt, stride, p, jac);
}
__attribute__((target("avx2,fma"), flatten)) void block_avx2(const BlockOut& o, size_t begin, size_t cnt,
                                                             size_t stride, const float* p,
                                                             const float* jac) {
  block_body<IsaAvx2>(o, begin, cnt, stride, p, jac);
}
#endif
__attribute__((flatten)) void block_base(const BlockOut& o, size_t begin, size_t cnt, size_t stride,
                                         const float* p, const float* jac) {
  block_body<IsaBase>(o, begin, cnt, stride, p, jac);
}

}  // namespace

// ---------------------------------------------------------------------------- [SECTION] SplatDeformer
namespace {

// Spreads the low 10 bits of v to every third bit (Morton interleaving).
uint32_t spread3(uint32_t v) {
  v &= 0x3FFu;
  v = (v | (v << 16)) & 0x030000FFu;
  v = (v | (v << 8)) & 0x0300F00Fu;
  v = (v | (v << 4)) & 0x030C30C3u;
  v = (v | (v << 2)) & 0x09249249u;
  return v;
}

// The permutation that sorts the centres along a 30-bit Morton curve of their bounding box
// (non-finite centres last, ties by index: deterministic).
std::vector<uint32_t> morton_order(const RowMatrix3f& p) {
  const size_t n = static_cast<size_t>(p.rows());
  Eigen::Array3f lo = Eigen::Array3f::Constant(std::numeric_limits<float>::infinity()), hi = -lo;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Array3f q = p.row(static_cast<Eigen::Index>(i)).transpose().array();
    if (!q.allFinite()) continue;
    lo = lo.min(q);
    hi = hi.max(q);
  }
  const Eigen::Array3f scale = 1023.f / (hi - lo).max(1e-30f);
  std::vector<uint64_t> keys(n);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 16384), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i < r.end(); ++i) {
      const Eigen::Array3f q = p.row(static_cast<Eigen::Index>(i)).transpose().array();
      uint64_t code = 0xFFFFFFFFu;
      if (q.allFinite()) {
        const Eigen::Array3f g = ((q - lo) * scale).min(1023.f).max(0.f);
        code = spread3(static_cast<uint32_t>(g[0])) | (spread3(static_cast<uint32_t>(g[1])) << 1) |
               (spread3(static_cast<uint32_t>(g[2])) << 2);
      }
      keys[i] = (code << 32) | i;
    }
  });
  tbb::parallel_sort(keys.begin(), keys.end());
  std::vector<uint32_t> order(n);
  for (size_t k = 0; k < n; ++k) order[k] = static_cast<uint32_t>(keys[k] & 0xFFFFFFFFu);
  return order;
}

template <typename M>
void gather_rows(const M& in, const std::vector<uint32_t>& order, M& out) {
  out.resize(in.rows(), in.cols());
  if (in.rows() == 0) return;
  for (size_t k = 0; k < order.size(); ++k) out.row(static_cast<Eigen::Index>(k)) = in.row(order[k]);
}

}  // namespace

SplatDeformer::SplatDeformer(const SplatCloud& cloud) : n_(cloud.size()) {
  if (n_ > 0xFFFFFFFFu) throw InputError("SplatDeformer: more than 2^32 splats");
  order_ = morton_order(cloud.positions);
  stride_ = (n_ + kLanes - 1) / kLanes * kLanes + kLanes;
  positions_.resize(3 * n_);
  cov_.assign(6 * stride_, 0.f);
  const auto rows = static_cast<Eigen::Index>(n_);
  const bool shaped = cloud.log_scales.rows() == rows && cloud.rotations.rows() == rows;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n_, 4096), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t k = r.begin(); k < r.end(); ++k) {
      const size_t i = order_[k];
      for (int c = 0; c < 3; ++c) positions_[3 * k + c] = cloud.positions(static_cast<Eigen::Index>(i), c);
      Eigen::Matrix3f S = Eigen::Matrix3f::Constant(nan);
      if (shaped) S = cloud.covariance(i);
      const float v[6] = {S(0, 0), S(0, 1), S(0, 2), S(1, 1), S(1, 2), S(2, 2)};
      const bool ok = std::all_of(v, v + 6, [](float x) { return std::isfinite(x); });
      for (int c = 0; c < 6; ++c) cov_[c * stride_ + k] = ok ? v[c] : nan;
    }
  });
}

SplatCloud SplatDeformer::reorder(const SplatCloud& in) const {
  if (in.size() != n_)
    throw InputError("SplatDeformer::reorder: the cloud has " + std::to_string(in.size()) +
                     " splats, the deformer " + std::to_string(n_));
  SplatCloud out;
  out.sh_degree = in.sh_degree;
  gather_rows(in.positions, order_, out.positions);
  gather_rows(in.log_scales, order_, out.log_scales);
  gather_rows(in.rotations, order_, out.rotations);
  gather_rows(in.sh_dc, order_, out.sh_dc);
  gather_rows(in.sh_rest, order_, out.sh_rest);
  gather_rows(in.normals, order_, out.normals);
  out.opacity_logits.resize(in.opacity_logits.size());
  if (in.opacity_logits.size() == static_cast<Eigen::Index>(n_))
    for (size_t k = 0; k < n_; ++k)
      out.opacity_logits[static_cast<Eigen::Index>(k)] = in.opacity_logits[order_[k]];
  for (const ExtraProperty& e : in.extras) {
    ExtraProperty r{e.name, e.type, std::vector<uint8_t>(e.bytes.size())};
    const size_t w = n_ > 0 ? e.bytes.size() / n_ : 0;
    for (size_t k = 0; k < n_ && w > 0; ++k)
      std::memcpy(r.bytes.data() + k * w, e.bytes.data() + order_[k] * w, w);
    out.extras.push_back(std::move(r));
  }
  out.ply_comments = in.ply_comments;
  out.extra_elements = in.extra_elements;
  out.extra_elements_before = in.extra_elements_before;
  return out;
}

void SplatDeformer::rest_covariance(size_t i, float* c) const {
  for (int k = 0; k < 6; ++k) c[k] = cov_[k * stride_ + i];
}

void SplatDeformer::update(const DeformationField& field, const FieldView& v, DeformedSplatGeometry& out,
                           bool with_sh_rotation) const {
  const auto rows = static_cast<Eigen::Index>(n_);
  if (out.positions.rows() != rows) out.positions.resize(rows, 3);
  out.cov6.resize(6 * n_);
  out.sh_rotation.resize(with_sh_rotation ? 4 * n_ : 0);
  out.identity = field.is_identity(v);
  if (n_ == 0) return;
  if (out.identity) {  // the rest geometry
    std::memcpy(out.positions.data(), positions_.data(), 3 * n_ * sizeof(float));
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n_, 16384), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t i = r.begin(); i < r.end(); ++i) {
        rest_covariance(i, out.cov6.data() + 6 * i);
        if (with_sh_rotation) {
          float* q = out.sh_rotation.data() + 4 * i;
          q[0] = 1.f;
          q[1] = q[2] = q[3] = 0.f;
        }
      }
    });
    return;
  }
  const BlockOut o{cov_.data(), stride_, out.positions.data(), out.cov6.data(),
                   with_sh_rotation ? out.sh_rotation.data() : nullptr};
#if ANAMORPH_X86_SIMD
  static const SimdLevel level = simd_level();
#endif
  field.evaluate_blocks_soa(positions_.data(), n_, v, true,
                            [&](size_t begin, size_t cnt, size_t stride, const float* p, const float* jac) {
#if ANAMORPH_X86_SIMD
                              if (level == SimdLevel::kAvx512)
                                return block_avx512(o, begin, cnt, stride, p, jac);
                              if (level == SimdLevel::kAvx2) return block_avx2(o, begin, cnt, stride, p, jac);
#endif
                              block_base(o, begin, cnt, stride, p, jac);
                            });
}

}  // namespace anamorph
