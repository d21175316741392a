// Internal helpers of the 8-lane float hot paths (field kernel, splat deformer, rig warp, SH rotation):
// the portable 8-lane vector type and its loads, and — only where the x86 paths are compiled — the
// AVX helpers they share. Not part of the library's interface (it lives under src/).
//
// ANAMORPH_X86_SIMD is 1 where the x86 vector paths (AVX2+FMA, AVX-512) are compiled: the CMake
// option ANAMORPH_X86_SIMD (default ON on x86-64) with an x86-64 compiler. With it 0, no intrinsic,
// no target attribute and no x86 builtin is compiled: the kernels run their portable paths (the
// GCC/Clang vector extension below lowers to whatever the target has) and simd_level() is kScalar.
#pragma once

#include <cstddef>
#include <cstring>

#ifndef ANAMORPH_X86_SIMD
#if defined(__x86_64__)
#define ANAMORPH_X86_SIMD 1
#else
#define ANAMORPH_X86_SIMD 0
#endif
#endif
#if ANAMORPH_X86_SIMD && !defined(__x86_64__)
#error "ANAMORPH_X86_SIMD=1 needs an x86-64 target; configure with -DANAMORPH_X86_SIMD=OFF"
#endif

#if ANAMORPH_X86_SIMD
#include <immintrin.h>
#endif

// The 8-lane types are only passed between always-inlined internal functions, so the ABI note about
// passing AVX vectors without AVX concerns no interface (this silences it for the including file).
#pragma GCC diagnostic ignored "-Wpsabi"

// Forces inlining into the per-ISA copies of a kernel body (each copy is compiled with its own target).
#define ANAMORPH_INLINE inline __attribute__((always_inline))

namespace anamorph::detail {

// 8 float / int lanes (GCC/Clang vector extension): one AVX register in the AVX2 copies of a kernel,
// two SSE (or NEON) registers in the baseline one.
typedef float V __attribute__((vector_size(32)));
typedef int VI __attribute__((vector_size(32)));
constexpr size_t kLanes = 8;

ANAMORPH_INLINE V vload(const float* p) {
  V v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
ANAMORPH_INLINE void vstore(float* p, V v) { std::memcpy(p, &v, sizeof v); }
ANAMORPH_INLINE V vsplat(float x) { return V{} + x; }
ANAMORPH_INLINE V vmin(V a, V b) { return a < b ? a : b; }
ANAMORPH_INLINE V vmax(V a, V b) { return a > b ? a : b; }
ANAMORPH_INLINE V vabs(V x) { return x < 0 ? -x : x; }
ANAMORPH_INLINE float hmax(V x) {
  float m = x[0];
  for (size_t k = 1; k < kLanes; ++k) m = m < x[k] ? x[k] : m;
  return m;
}

#if ANAMORPH_X86_SIMD
// out[k] = (in[0][k], in[1][k], …, in[7][k]): rows become columns (only inside target("avx2") code).
__attribute__((target("avx2"))) inline void transpose8(const __m256* in, __m256* out) {
  const __m256 t0 = _mm256_unpacklo_ps(in[0], in[1]), t1 = _mm256_unpackhi_ps(in[0], in[1]);
  const __m256 t2 = _mm256_unpacklo_ps(in[2], in[3]), t3 = _mm256_unpackhi_ps(in[2], in[3]);
  const __m256 t4 = _mm256_unpacklo_ps(in[4], in[5]), t5 = _mm256_unpackhi_ps(in[4], in[5]);
  const __m256 t6 = _mm256_unpacklo_ps(in[6], in[7]), t7 = _mm256_unpackhi_ps(in[6], in[7]);
  const __m256 u0 = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0));
  const __m256 u1 = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2));
  const __m256 u2 = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(1, 0, 1, 0));
  const __m256 u3 = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(3, 2, 3, 2));
  const __m256 u4 = _mm256_shuffle_ps(t4, t6, _MM_SHUFFLE(1, 0, 1, 0));
  const __m256 u5 = _mm256_shuffle_ps(t4, t6, _MM_SHUFFLE(3, 2, 3, 2));
  const __m256 u6 = _mm256_shuffle_ps(t5, t7, _MM_SHUFFLE(1, 0, 1, 0));
  const __m256 u7 = _mm256_shuffle_ps(t5, t7, _MM_SHUFFLE(3, 2, 3, 2));
  out[0] = _mm256_permute2f128_ps(u0, u4, 0x20);
  out[1] = _mm256_permute2f128_ps(u1, u5, 0x20);
  out[2] = _mm256_permute2f128_ps(u2, u6, 0x20);
  out[3] = _mm256_permute2f128_ps(u3, u7, 0x20);
  out[4] = _mm256_permute2f128_ps(u0, u4, 0x31);
  out[5] = _mm256_permute2f128_ps(u1, u5, 0x31);
  out[6] = _mm256_permute2f128_ps(u2, u6, 0x31);
  out[7] = _mm256_permute2f128_ps(u3, u7, 0x31);
}
#endif

}  // namespace anamorph::detail
