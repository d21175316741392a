// The 8-lane per-frame kernel of CharacterMeshDeformer (see character_lanes.h, docs/design.md §23).
#include "apply/character_lanes.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "anamorph/core/simd.h"
#include "core/simd_lanes.h"

namespace anamorph::detail {

namespace {

// Square roots and the 8 × 16 transposition of the blended transforms: AVX instructions, or portable
// lane loops in the baseline copy (IEEE square roots either way, so the copies agree).
#if ANAMORPH_X86_SIMD
struct IsaAvx2 {
  __attribute__((target("avx2,fma"))) static inline V sqrt(V x) {
    __m256 r = _mm256_sqrt_ps(reinterpret_cast<__m256&>(x));
    return reinterpret_cast<V&>(r);
  }
  // rows: 8 records of 16 floats; m[e] = element e of the 8 records (e < 12).
  __attribute__((target("avx2,fma"))) static inline void columns(const float* rows, V* m) {
    __m256 in[8], out[8];
    for (int r = 0; r < 8; ++r) in[r] = _mm256_loadu_ps(rows + 16 * r);
    detail::transpose8(in, out);
    for (int e = 0; e < 8; ++e) m[e] = reinterpret_cast<const V&>(out[e]);
    for (int r = 0; r < 8; ++r) in[r] = _mm256_loadu_ps(rows + 16 * r + 8);
    detail::transpose8(in, out);
    for (int e = 0; e < 4; ++e) m[8 + e] = reinterpret_cast<const V&>(out[e]);
  }
};
#endif
struct IsaBase {
  ANAMORPH_INLINE static V sqrt(V x) {
    float f[8];
    std::memcpy(f, &x, sizeof f);
    for (float& v : f) v = std::sqrt(v);
    V r;
    std::memcpy(&r, f, sizeof r);
    return r;
  }
  ANAMORPH_INLINE static void columns(const float* rows, V* m) {
    for (int e = 0; e < 12; ++e)
      for (size_t a = 0; a < kLanes; ++a) m[e][a] = rows[16 * a + static_cast<size_t>(e)];
  }
};

// c = a·b for 3×3 matrices in lanes (row-major).
ANAMORPH_INLINE void mul33(const V* a, const V* b, V* c) {
  for (int r = 0; r < 3; ++r)
    for (int q = 0; q < 3; ++q)
      c[3 * r + q] = a[3 * r] * b[q] + a[3 * r + 1] * b[3 + q] + a[3 * r + 2] * b[6 + q];
}

// The unit normals cof(M)·n / |cof(M)·n| in lanes (the columns of cof(M) are cross products of M's
// columns); a zero vector stays zero.
template <class Isa>
ANAMORPH_INLINE void cofactor_normal(const V* m, const V* n, V* out) {
  const V a0 = m[0], a1 = m[3], a2 = m[6], b0 = m[1], b1 = m[4], b2 = m[7], c0 = m[2], c1 = m[5], c2 = m[8];
  const V bc0 = b1 * c2 - b2 * c1, bc1 = b2 * c0 - b0 * c2, bc2 = b0 * c1 - b1 * c0;
  const V ca0 = c1 * a2 - c2 * a1, ca1 = c2 * a0 - c0 * a2, ca2 = c0 * a1 - c1 * a0;
  const V ab0 = a1 * b2 - a2 * b1, ab1 = a2 * b0 - a0 * b2, ab2 = a0 * b1 - a1 * b0;
  const V r0 = bc0 * n[0] + ca0 * n[1] + ab0 * n[2];
  const V r1 = bc1 * n[0] + ca1 * n[1] + ab1 * n[2];
  const V r2 = bc2 * n[0] + ca2 * n[1] + ab2 * n[2];
  const V len2 = r0 * r0 + r1 * r1 + r2 * r2;
  const auto pos = len2 > 0.f;
  const V inv = pos ? vsplat(1.f) / Isa::sqrt(pos ? len2 : vsplat(1.f)) : vsplat(1.f);
  out[0] = r0 * inv;
  out[1] = r1 * inv;
  out[2] = r2 * inv;
}

// The blended transforms S(t) = Σ w·S_j of the 8 vertices of record q, in lanes (m[12], 3×4 row-major):
// each vertex's sum over its own influences in 16-float rows, then transposed.
template <class Isa>
ANAMORPH_INLINE void blend8(const LaneFrame& f, size_t q, V* m) {
  const uint32_t s0 = f.influence_start[q], s1 = f.influence_start[q + 1];
  alignas(32) float rows[8 * 16];
  for (size_t a = 0; a < kLanes; ++a) {
    V lo{}, hi{};
    for (uint32_t s = s0; s < s1; ++s) {
      const float w = f.influence_w[8 * s + a];
      const float* j = f.joints16 + kJointRecord * static_cast<size_t>(f.influence_j[8 * s + a]);
      lo += w * vload(j);
      hi += w * vload(j + 8);
    }
    vstore(rows + 16 * a, lo);
    vstore(rows + 16 * a + 8, hi);
  }
  Isa::columns(rows, m);
}

template <class Isa>
ANAMORPH_INLINE void lane_body(const LaneFrame& f, size_t begin, size_t cnt, size_t stride, const float* p,
                               const float* jf) {
  const V one = vsplat(1.f), zero = vsplat(0.f);
  const bool normals = f.bind_normals != nullptr;
  for (size_t i = 0; i < cnt; i += kLanes) {
    const size_t lanes = std::min(kLanes, cnt - i);
    const size_t v0 = begin + i, q = v0 / kLanes;  // blocks start at multiples of 8
    V x = vload(p + i), y = vload(p + stride + i), z = vload(p + 2 * stride + i);
    V j[9];  // the field part's Jacobian so far
    bool have_j = false;
    if (f.field_jacobians && jf) {
      for (int e = 0; e < 9; ++e) j[e] = vload(jf + static_cast<size_t>(e) * stride + i);
      have_j = true;
    }
    V alone = zero;
    if (f.inverse) {  // D = S_g⁻¹·f,  J ← L⁻¹·J_f·L
      const float* r = f.inverse + kInverseRecord * kLanes * q;
      V m[12];
      for (int e = 0; e < 12; ++e) m[e] = vload(r + kLanes * static_cast<size_t>(e));
      alone = vload(r + kLanes * 12);
      const V dx = m[0] * x + m[1] * y + m[2] * z + m[3];
      const V dy = m[4] * x + m[5] * y + m[6] * z + m[7];
      const V dz = m[8] * x + m[9] * y + m[10] * z + m[11];
      x = dx;
      y = dy;
      z = dz;
      if (have_j) {
        const float* fw = f.forward + 12 * kLanes * q;
        V l[9], li[9], t[9];
        for (int r3 = 0; r3 < 3; ++r3)
          for (int c = 0; c < 3; ++c) {
            l[3 * r3 + c] = vload(fw + kLanes * static_cast<size_t>(4 * r3 + c));
            li[3 * r3 + c] = m[4 * r3 + c];
          }
        mul33(j, l, t);
        mul33(li, t, j);
      }
    }
    if (f.jac_in) {
      V jo[9];
      const float* src = f.jac_in + 9 * kLanes * q;
      for (int e = 0; e < 9; ++e) jo[e] = vload(src + kLanes * static_cast<size_t>(e));
      if (have_j) {
        V t[9];
        mul33(j, jo, t);
        for (int e = 0; e < 9; ++e) j[e] = t[e];
      } else {
        for (int e = 0; e < 9; ++e) j[e] = jo[e];
      }
      have_j = true;
    }
    if (hmax(alone) > 0.f) {  // singular S_g: the group leaves these vertices alone
      for (size_t a = 0; a < lanes; ++a) {
        if (alone[a] == 0.f) continue;
        const float* prev = f.prev_rows + 3 * (v0 + a);
        x[a] = prev[0];
        y[a] = prev[1];
        z[a] = prev[2];
        if (!have_j) continue;
        for (int e = 0; e < 9; ++e)
          j[e][a] = f.jac_in ? f.jac_in[9 * kLanes * q + kLanes * static_cast<size_t>(e) + a]
                             : (e % 4 == 0 ? 1.f : 0.f);
      }
    }
    if (!f.last) {
      float* d = f.next_rows + 3 * v0;
      for (size_t a = 0; a < lanes; ++a) {
        d[3 * a] = x[a];
        d[3 * a + 1] = y[a];
        d[3 * a + 2] = z[a];
      }
      if (f.jac_out) {
        float* dst = f.jac_out + 9 * kLanes * q;
        if (!have_j)
          for (int e = 0; e < 9; ++e) j[e] = e % 4 == 0 ? one : zero;
        for (int e = 0; e < 9; ++e) vstore(dst + kLanes * static_cast<size_t>(e), j[e]);
      }
      continue;
    }
    V o[3] = {x, y, z};
    V n[3];
    if (normals) {
      const float* bn = f.bind_normals + 3 * kLanes * q;
      for (int c = 0; c < 3; ++c) n[c] = vload(bn + kLanes * static_cast<size_t>(c));
    }
    if (f.joints16) {  // x = S(t)·D,  n ∝ cof(A(t)·J)·n
      V m[12];
      blend8<Isa>(f, q, m);
      for (int r3 = 0; r3 < 3; ++r3)
        o[r3] = m[4 * r3] * x + m[4 * r3 + 1] * y + m[4 * r3 + 2] * z + m[4 * r3 + 3];
      if (normals) {
        V a[9];
        for (int r3 = 0; r3 < 3; ++r3)
          for (int c = 0; c < 3; ++c) a[3 * r3 + c] = m[4 * r3 + c];
        V aj[9];
        if (have_j)
          mul33(a, j, aj);
        else
          for (int e = 0; e < 9; ++e) aj[e] = a[e];
        V t[3];
        cofactor_normal<Isa>(aj, n, t);
        for (int c = 0; c < 3; ++c) n[c] = t[c];
      }
    } else if (normals && have_j) {
      V t[3];
      cofactor_normal<Isa>(j, n, t);
      for (int c = 0; c < 3; ++c) n[c] = t[c];
    }
    float* xo = f.out_points + 3 * v0;
    for (size_t a = 0; a < lanes; ++a) {
      xo[3 * a] = o[0][a];
      xo[3 * a + 1] = o[1][a];
      xo[3 * a + 2] = o[2][a];
    }
    if (normals) {
      float* no = f.out_normals + 3 * v0;
      for (size_t a = 0; a < lanes; ++a) {
        no[3 * a] = n[0][a];
        no[3 * a + 1] = n[1][a];
        no[3 * a + 2] = n[2][a];
      }
    }
  }
}

#if ANAMORPH_X86_SIMD
__attribute__((target("avx2,fma,avx512f,avx512vl,avx512dq,avx512bw"), flatten)) void lanes_avx512(
    const LaneFrame& f, size_t begin, size_t cnt, size_t stride, const float* p, const float* jf) {
  lane_body<IsaAvx2>(f, begin, cnt, stride, p, jf);
}
__attribute__((target("avx2,fma"), flatten)) void lanes_avx2(const LaneFrame& f, size_t begin, size_t cnt,
                                                             size_t stride, const float* p, const float* jf) {
  lane_body<IsaAvx2>(f, begin, cnt, stride, p, jf);
}
#endif
__attribute__((flatten)) void lanes_base(const LaneFrame& f, size_t begin, size_t cnt, size_t stride,
                                         const float* p, const float* jf) {
  lane_body<IsaBase>(f, begin, cnt, stride, p, jf);
}

}  // namespace

void run_lanes(const LaneFrame& f, size_t begin, size_t cnt, size_t stride, const float* p, const float* jf) {
#if ANAMORPH_X86_SIMD
  static const SimdLevel level = simd_level();
  if (level == SimdLevel::kAvx512) return lanes_avx512(f, begin, cnt, stride, p, jf);
  if (level == SimdLevel::kAvx2) return lanes_avx2(f, begin, cnt, stride, p, jf);
#endif
  lanes_base(f, begin, cnt, stride, p, jf);
}

void to_records(const float* rows, size_t n, size_t m, std::vector<float>& out) {
  const size_t n8 = (n + kLanes - 1) / kLanes * kLanes;
  out.assign(n8 * m, 0.f);
  for (size_t i = 0; i < n; ++i)
    for (size_t e = 0; e < m; ++e) out[(i / kLanes) * kLanes * m + kLanes * e + i % kLanes] = rows[m * i + e];
}

}  // namespace anamorph::detail
