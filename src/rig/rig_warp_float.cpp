// RigWarp::displacement_batch, the field's float hot path (see rig_warp.h): the scalar lookup (tails,
// crowded cells, builds without the x86 paths) and the AVX2 lookup in passes, both over the compact
// tables of rig/point_location.h.
#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>

#include "anamorph/core/simd.h"
#include "anamorph/rig/rig_warp.h"
#include "core/simd_lanes.h"
#include "rig/point_location.h"

namespace anamorph {

namespace {

using detail::FloatTables;
using detail::kCrowdedId;
using detail::kNoId;
using detail::kQuad;
using detail::kQuadStride;
using detail::kSub;

// ------------------------------------------------------------------------------- the scalar lookup
// Smallest barycentric coordinate of (x, y) in test record r (NaN for degenerate slivers).
inline float inside(const float* r, float x, float y) {
  const float ex = x - r[0], ey = y - r[1];
  const float l1 = r[2] * ex + r[3] * ey, l2 = r[4] * ex + r[5] * ey;
  return std::min(std::min(l1, l2), 1.f - l1 - l2);
}

// One point (the scalar path: tails, crowded cells, CPUs without AVX2, builds without the x86 paths).
inline void displacement_one(const FloatTables& T, float x, float y, float* dx, float* dy, float* j,
                             size_t stride) {
  // Beyond the box φ continues by the displacement at the closest box point (NaN goes to x0/y0).
  const bool in_x = x >= T.x0 && x <= T.x1, in_y = y >= T.y0 && y <= T.y1;
  const float cx = in_x ? x : (x > T.x1 ? T.x1 : T.x0);
  const float cy = in_y ? y : (y > T.y1 ? T.y1 : T.y0);
  const int ci = std::min(static_cast<int>((cx - T.x0) * T.inv_cell), T.nx - 1);
  const int cj = std::min(static_cast<int>((cy - T.y0) * T.inv_cell), T.ny - 1);
  const size_t c = static_cast<size_t>(cj) * static_cast<size_t>(T.nx) + static_cast<size_t>(ci);
  const uint32_t e = T.pairs[c];
  uint32_t t = 0xFFFFu;
  if ((e & 0xFFFFu) != 0xFFFFu) {  // one or two candidates covering the cell
    t = e & 0xFFFFu;
    if ((e >> 16) != 0xFFFFu && !(inside(T.test + 8 * static_cast<size_t>(t), cx, cy) >= -1e-6f))
      t = e >> 16;  // not in the first, so in the second
  } else {          // more: the containing one, else the nearest to containing
    const uint16_t* q = T.quad + kQuadStride * static_cast<size_t>(e >> 16);
    float best_min = -std::numeric_limits<float>::infinity();
    auto consider = [&](uint32_t cand) {
      const float mn = inside(T.test + 8 * static_cast<size_t>(cand), cx, cy);
      if (mn > best_min || t == 0xFFFFu) {
        best_min = mn;
        t = cand;
      }
      return mn >= -1e-6f;
    };
    if (q[0] != kCrowdedId) {
      for (int k = 0; k < kQuad && q[k] != kNoId; ++k)
        if (consider(q[k])) break;
    } else {
      const int* list = T.crowded + (uint32_t{q[1]} | (uint32_t{q[2]} << 16));
      for (const int* it = list; it != list + q[3]; ++it)
        if (consider(static_cast<uint32_t>(*it))) break;
    }
    if (t == 0xFFFFu) {  // cannot happen for a box covered by the skirt; stay defined anyway
      *dx = *dy = 0.f;
      if (j) j[0] = 1.f, j[stride] = 0.f, j[2 * stride] = 0.f, j[3 * stride] = 1.f;
      return;
    }
  }
  const float* a = T.map + 8 * static_cast<size_t>(t);
  const float rx = cx - a[0], ry = cy - a[1];
  *dx = a[2] * rx + a[3] * ry + a[6];
  *dy = a[4] * rx + a[5] * ry + a[7];
  if (j) {  // inside: A; beyond the box along an axis: I + (A − I)·P, P = diag(in_x, in_y)
    const float px = in_x ? 1.f : 0.f, py = in_y ? 1.f : 0.f;
    j[0] = 1.f + a[2] * px;
    j[stride] = a[3] * py;
    j[2 * stride] = a[4] * px;
    j[3 * stride] = 1.f + a[5] * py;
  }
}

void displacement_scalar(const FloatTables& T, const float* qx, const float* qy, size_t begin, size_t n,
                         float* dx, float* dy, float* jac, size_t stride) {
  for (size_t i = begin; i < n; ++i)
    displacement_one(T, qx[i], qy[i], dx + i, dy + i, jac ? jac + i : nullptr, stride);
}

// ------------------------------------------------------------------ AVX2 helpers of the passes
#if ANAMORPH_X86_SIMD

// The 8-float records (of `recs`) of triangles id[0..7], transposed: f[k] holds float k for the 8 lanes.
// Records k and k + 4 share a register (16-byte loads, the upper ones inserted straight from memory, which
// needs no shuffle unit), then two in-lane 4×4 transposes: 16 shuffles where a full 8×8 transpose takes 24,
// and the shuffle port is what this lookup waits on.
__attribute__((target("avx2,fma"))) inline void load_transposed(const float* recs, const int* id, __m256* f) {
  const float* r[8];
  for (int k = 0; k < 8; ++k) r[k] = recs + 8 * static_cast<size_t>(id[k]);
  for (int h = 0; h < 2; ++h) {
    __m256 in[4];
    for (int k = 0; k < 4; ++k)
      in[k] = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_load_ps(r[k] + 4 * h)),
                                   _mm_load_ps(r[k + 4] + 4 * h), 1);
    const __m256 t0 = _mm256_unpacklo_ps(in[0], in[1]), t1 = _mm256_unpackhi_ps(in[0], in[1]);
    const __m256 t2 = _mm256_unpacklo_ps(in[2], in[3]), t3 = _mm256_unpackhi_ps(in[2], in[3]);
    f[4 * h] = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0));
    f[4 * h + 1] = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2));
    f[4 * h + 2] = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(1, 0, 1, 0));
    f[4 * h + 3] = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(3, 2, 3, 2));
  }
}

// The smallest barycentric coordinate of the points (x, y) in the triangles tid[0..7] (their test
// records: p0, ∇λ1, ∇λ2); NaN for degenerate slivers.
__attribute__((target("avx2,fma"))) inline __m256 min_barycentric8(const float* tests, const int* tid,
                                                                   __m256 x, __m256 y) {
  __m256 f[8];
  load_transposed(tests, tid, f);
  const __m256 ex = _mm256_sub_ps(x, f[0]), ey = _mm256_sub_ps(y, f[1]);
  const __m256 l1 = _mm256_fmadd_ps(f[2], ex, _mm256_mul_ps(f[3], ey));
  const __m256 l2 = _mm256_fmadd_ps(f[4], ex, _mm256_mul_ps(f[5], ey));
  return _mm256_min_ps(_mm256_min_ps(l1, l2), _mm256_sub_ps(_mm256_sub_ps(_mm256_set1_ps(1.f), l1), l2));
}

// 8 query points clamped to the box (beyond it φ continues by the displacement at the closest box point;
// NaN goes to x0/y0), with the masks of the coordinates that were inside.
__attribute__((target("avx2,fma"))) inline void clamp_to_box(const float* qx, const float* qy, __m256 x0,
                                                             __m256 y0, __m256 x1, __m256 y1, __m256& cx,
                                                             __m256& cy, __m256& in_x, __m256& in_y) {
  const __m256 x = _mm256_loadu_ps(qx), y = _mm256_loadu_ps(qy);
  in_x = _mm256_and_ps(_mm256_cmp_ps(x, x0, _CMP_GE_OQ), _mm256_cmp_ps(x, x1, _CMP_LE_OQ));
  in_y = _mm256_and_ps(_mm256_cmp_ps(y, y0, _CMP_GE_OQ), _mm256_cmp_ps(y, y1, _CMP_LE_OQ));
  cx = _mm256_blendv_ps(_mm256_blendv_ps(x0, x1, _mm256_cmp_ps(x, x1, _CMP_GT_OQ)), x, in_x);
  cy = _mm256_blendv_ps(_mm256_blendv_ps(y0, y1, _mm256_cmp_ps(y, y1, _CMP_GT_OQ)), y, in_y);
}

// The 16-bit ids at positions pos of the quad records starting at 32-bit words base (lanes of mask).
__attribute__((target("avx2,fma"))) inline __m256i quad_id_at(const int* words, __m256i base, __m256i pos,
                                                              __m256i mask) {
  const __m256i w = _mm256_mask_i32gather_epi32(_mm256_set1_epi32(-1), words,
                                                _mm256_add_epi32(base, _mm256_srli_epi32(pos, 1)), mask, 4);
  return _mm256_and_si256(
      _mm256_srlv_epi32(w, _mm256_slli_epi32(_mm256_and_si256(pos, _mm256_set1_epi32(1)), 4)),
      _mm256_set1_epi32(0xFFFF));
}

// The positions of the set bits of every 8-bit mask, packed 4 bits each (low nibble first).
constexpr std::array<uint32_t, 256> make_lane_lists() {
  std::array<uint32_t, 256> t{};
  for (unsigned m = 0; m < 256; ++m) {
    uint32_t packed = 0;
    int k = 0;
    for (unsigned b = 0; b < 8; ++b)
      if (m & (1u << b)) packed |= b << (4 * k++);
    t[m] = packed;
  }
  return t;
}
constexpr std::array<uint32_t, 256> kLaneLists = make_lane_lists();

// Appends the lanes of each of the vectors v[0..m) selected by mask (8 bits), in order, to out[k] + at
// (8 ints are written to each); returns the count of selected lanes.
template <int m>
__attribute__((target("avx2,fma"))) inline int append_lanes(int* const* out, int at, const __m256i* v,
                                                            int mask) {
  const __m256i shifts = _mm256_setr_epi32(0, 4, 8, 12, 16, 20, 24, 28);
  const __m256i lanes = _mm256_and_si256(
      _mm256_srlv_epi32(_mm256_set1_epi32(static_cast<int>(kLaneLists[static_cast<size_t>(mask)])), shifts),
      _mm256_set1_epi32(0xF));
  for (int k = 0; k < m; ++k)
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out[k] + at), _mm256_permutevar8x32_epi32(v[k], lanes));
  return __builtin_popcount(static_cast<unsigned>(mask));
}

// Lanes [0, count) of a group of 8 list entries (count ≤ 8), as a vector mask.
__attribute__((target("avx2,fma"))) inline __m256i first_lanes(int count) {
  return _mm256_cmpgt_epi32(_mm256_set1_epi32(count), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
}

// Group g (8 entries from g) of a list of `count` points: how many are real, their lane mask, and the
// coordinates the list carries (float bits in int arrays).
struct ListGroup {
  int lanes;
  __m256i valid;
  __m256 x, y;
};
__attribute__((target("avx2,fma"))) inline ListGroup list_group(const int* xs, const int* ys, int g,
                                                                int count) {
  const int lanes = std::min(8, count - g);
  return {lanes, first_lanes(lanes), _mm256_loadu_ps(reinterpret_cast<const float*>(xs + g)),
          _mm256_loadu_ps(reinterpret_cast<const float*>(ys + g))};
}

// ------------------------------------------------------------------ the AVX2 body, pass by pass
// 8 points at a time with AVX2, in passes per chunk of 256 points:
//  A. every point: its cell word; points of cells with one candidate are settled, those with two go to
//     the list of points to test, those with more to the list of sub-cell lookups;
//  B. the sub-cell lookups, 8 listed points at a time: the sub-cell's byte and the one or two ids it
//     names (two: to the test list); a sub-cell that meets three or more candidates goes to the list
//     for B', a crowded cell's point to the scalar list;
//  B'. up to 8 candidates of the cell's record tested in turn, 8 listed points at a time;
//  C. the tests, 8 listed points at a time: inside the first candidate, else the second;
//  D. every point: the affine map of its triangle; then the scalar list by the scalar path.
// Listing the points that need B, B' or C packs them into full vectors: the dependent gathers of those
// steps run once per 8 such points instead of once per 8 points of which one or two need them, and
// which candidate contains a point is a select, not a (mispredicted) branch. Each pass is one
// always-inlined function; the body below runs them.

constexpr size_t kChunk = 256;

// The broadcast constants every pass uses.
struct BoxLanes {
  __m256 x0, y0, x1, y1, inv, one, zero, tol;
  __m256i nxm, nym, nx, none;
};
__attribute__((target("avx2,fma"))) ANAMORPH_INLINE BoxLanes box_lanes(const FloatTables& T) {
  return {_mm256_set1_ps(T.x0),        _mm256_set1_ps(T.y0),       _mm256_set1_ps(T.x1),
          _mm256_set1_ps(T.y1),        _mm256_set1_ps(T.inv_cell), _mm256_set1_ps(1.f),
          _mm256_setzero_ps(),         _mm256_set1_ps(-1e-6f),     _mm256_set1_epi32(T.nx - 1),
          _mm256_set1_epi32(T.ny - 1), _mm256_set1_epi32(T.nx),    _mm256_set1_epi32(kNoId)};
}

// A chunk's per-point state and lists. The lists: chunk offset, the point clamped to the box (float
// bits), the cell word's halves (sub, many: the quad record; test: the two candidates).
struct ChunkLists {
  alignas(32) int tri[kChunk];               // each point's triangle
  alignas(32) float cx[kChunk], cy[kChunk];  // each point clamped to the box
  uint8_t beyond[kChunk / 8];                // per 8 points: whether any lies beyond the box
  alignas(32) int sub_at[kChunk + 8], sub_x[kChunk + 8], sub_y[kChunk + 8], sub_rec[kChunk + 8];
  alignas(32) int test_at[kChunk + 8], test_x[kChunk + 8], test_y[kChunk + 8], test_c0[kChunk + 8],
      test_c1[kChunk + 8];
  alignas(32) int many_at[kChunk + 8], many_x[kChunk + 8], many_y[kChunk + 8], many_rec[kChunk + 8];
  alignas(32) int slow_at[kChunk + 8];
};
// The lists' lengths, apart from the lists (stores into a list then cannot alias them, so they stay
// in registers).
struct ListCounts {
  int sub = 0, test = 0, many = 0, slow = 0;
};

// A. The cell words of points [chunk, end).
__attribute__((target("avx2,fma"))) ANAMORPH_INLINE void pass_cell_words(const FloatTables& T,
                                                                         const BoxLanes& B, const float* qx,
                                                                         const float* qy, size_t chunk,
                                                                         size_t end, ChunkLists& L,
                                                                         ListCounts& len) {
  int* const sub_lists[4] = {L.sub_at, L.sub_x, L.sub_y, L.sub_rec};
  int* const test_lists[5] = {L.test_at, L.test_x, L.test_y, L.test_c0, L.test_c1};
  for (size_t i = chunk; i < end; i += 8) {
    __m256 cx, cy, in_x, in_y;
    clamp_to_box(qx + i, qy + i, B.x0, B.y0, B.x1, B.y1, cx, cy, in_x, in_y);
    const __m256i ci =
        _mm256_min_epi32(_mm256_cvttps_epi32(_mm256_mul_ps(_mm256_sub_ps(cx, B.x0), B.inv)), B.nxm);
    const __m256i cj =
        _mm256_min_epi32(_mm256_cvttps_epi32(_mm256_mul_ps(_mm256_sub_ps(cy, B.y0), B.inv)), B.nym);
    const __m256i cell = _mm256_add_epi32(_mm256_mullo_epi32(cj, B.nx), ci);
    const __m256i e = _mm256_i32gather_epi32(reinterpret_cast<const int*>(T.pairs), cell, 4);
    const __m256i c0 = _mm256_and_si256(e, B.none),
                  c1 = _mm256_srli_epi32(e, 16);  // more: kNoId, quad record
    _mm256_store_si256(reinterpret_cast<__m256i*>(L.tri + (i - chunk)), c0);
    _mm256_store_ps(L.cx + (i - chunk), cx);
    _mm256_store_ps(L.cy + (i - chunk), cy);
    L.beyond[(i - chunk) / 8] = _mm256_movemask_ps(_mm256_and_ps(in_x, in_y)) != 0xFF;
    const int multi = _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpeq_epi32(c0, B.none)));
    const int second = _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpeq_epi32(c1, B.none))) ^ 0xFF;
    if ((multi | second) == 0) continue;
    const __m256i v[5] = {_mm256_add_epi32(_mm256_set1_epi32(static_cast<int>(i - chunk)),
                                           _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7)),
                          _mm256_castps_si256(cx), _mm256_castps_si256(cy), c0, c1};
    const __m256i w[4] = {v[0], v[1], v[2], c1};
    len.sub += append_lanes<4>(sub_lists, len.sub, w, multi);
    len.test += append_lanes<5>(test_lists, len.test, v, second & ~multi);
  }
}

// B. Sub-cells of the listed points of cells with three or more candidates (coordinates already
// clamped to the box).
__attribute__((target("avx2,fma"))) ANAMORPH_INLINE void pass_subcells(const FloatTables& T,
                                                                       const BoxLanes& B, ChunkLists& L,
                                                                       ListCounts& len) {
  const int* words = reinterpret_cast<const int*>(T.quad);
  int* const test_lists[5] = {L.test_at, L.test_x, L.test_y, L.test_c0, L.test_c1};
  int* const many_lists[4] = {L.many_at, L.many_x, L.many_y, L.many_rec};
  int* const slow_lists[1] = {L.slow_at};
  for (int g = 0; g < len.sub; g += 8) {
    const auto [lanes, valid, cx, cy] = list_group(L.sub_x, L.sub_y, g, len.sub);
    const __m256 gx = _mm256_mul_ps(_mm256_sub_ps(cx, B.x0), B.inv),
                 gy = _mm256_mul_ps(_mm256_sub_ps(cy, B.y0), B.inv);
    const __m256i ci = _mm256_min_epi32(_mm256_cvttps_epi32(gx), B.nxm);
    const __m256i cj = _mm256_min_epi32(_mm256_cvttps_epi32(gy), B.nym);
    const __m256 sub = _mm256_set1_ps(static_cast<float>(kSub));
    const __m256i top = _mm256_set1_epi32(kSub - 1), zi = _mm256_setzero_si256();
    const __m256i si = _mm256_max_epi32(
        _mm256_min_epi32(_mm256_cvttps_epi32(_mm256_mul_ps(_mm256_sub_ps(gx, _mm256_cvtepi32_ps(ci)), sub)),
                         top),
        zi);
    const __m256i sj = _mm256_max_epi32(
        _mm256_min_epi32(_mm256_cvttps_epi32(_mm256_mul_ps(_mm256_sub_ps(gy, _mm256_cvtepi32_ps(cj)), sub)),
                         top),
        zi);
    // The sub-cell's byte (record q: 32-bit words 8q … 8q + 7, the bytes from word 4), then the ids at
    // the positions it names (the same cache line).
    const __m256i rec =
        _mm256_and_si256(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(L.sub_rec + g)), valid);
    const __m256i base = _mm256_mullo_epi32(rec, _mm256_set1_epi32(kQuadStride / 2));
    const __m256i sidx = _mm256_add_epi32(si, _mm256_mullo_epi32(sj, _mm256_set1_epi32(kSub)));
    const __m256i bw = _mm256_mask_i32gather_epi32(
        _mm256_set1_epi32(-1), words,
        _mm256_add_epi32(_mm256_add_epi32(base, _mm256_set1_epi32(kQuad / 2)), _mm256_srli_epi32(sidx, 2)),
        valid, 4);
    const __m256i byte = _mm256_and_si256(
        _mm256_srlv_epi32(bw, _mm256_slli_epi32(_mm256_and_si256(sidx, _mm256_set1_epi32(3)), 3)),
        _mm256_set1_epi32(0xFF));
    const __m256i p0 = _mm256_and_si256(byte, _mm256_set1_epi32(0xF)), p1 = _mm256_srli_epi32(byte, 4);
    const __m256i fifteen = _mm256_set1_epi32(0xF);
    const __m256i found = _mm256_andnot_si256(_mm256_cmpeq_epi32(p0, fifteen), valid);
    const __m256i has1 = _mm256_andnot_si256(_mm256_cmpeq_epi32(p1, fifteen), found);
    // Not found (the cell's whole list, or a crowded cell): triangle 0 for now, then B' or the scalar path.
    const __m256i id0 = _mm256_blendv_epi8(zi, quad_id_at(words, base, p0, found), found);
    const __m256i id1 = _mm256_blendv_epi8(B.none, quad_id_at(words, base, p1, has1), has1);
    alignas(32) int at[8], tri[8];
    const __m256i atv = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(L.sub_at + g));
    _mm256_store_si256(reinterpret_cast<__m256i*>(at), atv);
    _mm256_store_si256(reinterpret_cast<__m256i*>(tri), id0);
    for (int k = 0; k < lanes; ++k) L.tri[at[k]] = tri[k];
    {  // not found: the record's list of up to 8 (in step B'), or a crowded cell's (the scalar path)
      const __m256i crowded =
          _mm256_cmpeq_epi32(quad_id_at(words, base, zi, valid), _mm256_set1_epi32(kCrowdedId));
      const int lost = ~_mm256_movemask_ps(_mm256_castsi256_ps(found)) & ((1 << lanes) - 1);
      const int cm = _mm256_movemask_ps(_mm256_castsi256_ps(crowded));
      len.slow += append_lanes<1>(slow_lists, len.slow, &atv, lost & cm);
      const __m256i w[4] = {atv, _mm256_castps_si256(cx), _mm256_castps_si256(cy), rec};
      len.many += append_lanes<4>(many_lists, len.many, w, lost & ~cm);
    }
    const __m256i v[5] = {atv, _mm256_castps_si256(cx), _mm256_castps_si256(cy), id0, id1};
    len.test += append_lanes<5>(test_lists, len.test, v, _mm256_movemask_ps(_mm256_castsi256_ps(has1)));
  }
}

// B'. Listed points whose sub-cell meets three or more of the cell's candidates: the first that
// contains the point, else the one nearest to containing it (as the scalar path decides).
__attribute__((target("avx2,fma"))) ANAMORPH_INLINE void pass_many(const FloatTables& T, const BoxLanes& B,
                                                                   ChunkLists& L, const ListCounts& len) {
  const int* words = reinterpret_cast<const int*>(T.quad);
  for (int g = 0; g < len.many; g += 8) {
    const auto [lanes, valid, cx, cy] = list_group(L.many_x, L.many_y, g, len.many);
    const __m256i rec =
        _mm256_and_si256(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(L.many_rec + g)), valid);
    const __m256i base = _mm256_mullo_epi32(rec, _mm256_set1_epi32(kQuadStride / 2));
    __m256i best = quad_id_at(words, base, _mm256_setzero_si256(), valid);
    best = _mm256_and_si256(best, valid);  // unused lanes: triangle 0
    __m256 best_min = _mm256_set1_ps(-std::numeric_limits<float>::infinity());
    __m256i resolved = _mm256_xor_si256(valid, _mm256_set1_epi32(-1));
    for (int c = 0; c < kQuad && _mm256_movemask_ps(_mm256_castsi256_ps(resolved)) != 0xFF; ++c) {
      const __m256i open = _mm256_xor_si256(resolved, _mm256_set1_epi32(-1));
      const __m256i id = quad_id_at(words, base, _mm256_set1_epi32(c), open);
      const __m256i exists = _mm256_andnot_si256(_mm256_cmpeq_epi32(id, B.none), open);
      alignas(32) int tid[8];
      _mm256_store_si256(reinterpret_cast<__m256i*>(tid), _mm256_and_si256(id, exists));
      const __m256 mn = min_barycentric8(T.test, tid, cx, cy);
      const __m256i better =
          _mm256_and_si256(exists, _mm256_castps_si256(_mm256_cmp_ps(mn, best_min, _CMP_GT_OQ)));
      best = _mm256_blendv_epi8(best, id, better);
      best_min = _mm256_blendv_ps(best_min, mn, _mm256_castsi256_ps(better));
      const __m256i inside =
          _mm256_and_si256(exists, _mm256_castps_si256(_mm256_cmp_ps(mn, B.tol, _CMP_GE_OQ)));
      resolved = _mm256_or_si256(resolved, _mm256_or_si256(inside, _mm256_andnot_si256(exists, open)));
    }
    alignas(32) int tri[8];
    _mm256_store_si256(reinterpret_cast<__m256i*>(tri), best);
    for (int k = 0; k < lanes; ++k) L.tri[L.many_at[g + k]] = tri[k];
  }
}

// C. The listed tests: inside the first candidate, else the second (the cell or sub-cell is covered
// by the two).
__attribute__((target("avx2,fma"))) ANAMORPH_INLINE void pass_tests(const FloatTables& T, const BoxLanes& B,
                                                                    ChunkLists& L, const ListCounts& len) {
  for (int g = 0; g < len.test; g += 8) {
    const auto [lanes, valid, cx, cy] = list_group(L.test_x, L.test_y, g, len.test);
    const __m256i c0 =
        _mm256_and_si256(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(L.test_c0 + g)), valid);
    const __m256i c1 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(L.test_c1 + g));
    alignas(32) int tid[8], best[8];
    _mm256_store_si256(reinterpret_cast<__m256i*>(tid), c0);
    const __m256 mn = min_barycentric8(T.test, tid, cx, cy);
    const __m256i in0 = _mm256_castps_si256(_mm256_cmp_ps(mn, B.tol, _CMP_GE_OQ));
    _mm256_store_si256(reinterpret_cast<__m256i*>(best), _mm256_blendv_epi8(c1, c0, in0));
    for (int k = 0; k < lanes; ++k) L.tri[L.test_at[g + k]] = best[k];
  }
}

// D. The affine maps of the chosen triangles for points [chunk, end): displacements and Jacobians.
__attribute__((target("avx2,fma"))) ANAMORPH_INLINE void pass_maps(const FloatTables& T, const BoxLanes& B,
                                                                   const float* qx, const float* qy,
                                                                   size_t chunk, size_t end,
                                                                   const ChunkLists& L, float* dx, float* dy,
                                                                   float* jac, size_t stride) {
  for (size_t i = chunk; i < end; i += 8) {
    const __m256 cx = _mm256_load_ps(L.cx + (i - chunk)), cy = _mm256_load_ps(L.cy + (i - chunk));
    __m256 f[8];
    load_transposed(T.map, L.tri + (i - chunk), f);  // p0, A − I, φ(p0) − p0
    const __m256 rx = _mm256_sub_ps(cx, f[0]), ry = _mm256_sub_ps(cy, f[1]);
    const __m256 a2 = f[2], a3 = f[3], a4 = f[4], a5 = f[5];
    _mm256_storeu_ps(dx + i, _mm256_fmadd_ps(a2, rx, _mm256_fmadd_ps(a3, ry, f[6])));
    _mm256_storeu_ps(dy + i, _mm256_fmadd_ps(a4, rx, _mm256_fmadd_ps(a5, ry, f[7])));
    if (jac && !L.beyond[(i - chunk) / 8]) {  // inside: A
      _mm256_storeu_ps(jac + i, _mm256_add_ps(a2, B.one));
      _mm256_storeu_ps(jac + stride + i, a3);
      _mm256_storeu_ps(jac + 2 * stride + i, a4);
      _mm256_storeu_ps(jac + 3 * stride + i, _mm256_add_ps(a5, B.one));
    } else if (jac) {  // beyond the box along an axis: I + (A − I)·P, P = diag(in_x, in_y)
      __m256 ccx, ccy, in_x, in_y;
      clamp_to_box(qx + i, qy + i, B.x0, B.y0, B.x1, B.y1, ccx, ccy, in_x, in_y);
      const __m256 px = _mm256_blendv_ps(B.zero, B.one, in_x), py = _mm256_blendv_ps(B.zero, B.one, in_y);
      _mm256_storeu_ps(jac + i, _mm256_fmadd_ps(a2, px, B.one));
      _mm256_storeu_ps(jac + stride + i, _mm256_mul_ps(a3, py));
      _mm256_storeu_ps(jac + 2 * stride + i, _mm256_mul_ps(a4, px));
      _mm256_storeu_ps(jac + 3 * stride + i, _mm256_fmadd_ps(a5, py, B.one));
    }
  }
}

__attribute__((target("avx2,fma"))) ANAMORPH_INLINE void displacement_avx2_body(const FloatTables& T,
                                                                                const float* qx,
                                                                                const float* qy, size_t n,
                                                                                float* dx, float* dy,
                                                                                float* jac, size_t stride) {
  const BoxLanes B = box_lanes(T);
  const size_t n8 = n / 8 * 8;
  ChunkLists L;
  for (size_t chunk = 0; chunk < n8; chunk += kChunk) {
    const size_t end = std::min(n8, chunk + kChunk);
    ListCounts len;
    pass_cell_words(T, B, qx, qy, chunk, end, L, len);
    pass_subcells(T, B, L, len);
    pass_many(T, B, L, len);
    pass_tests(T, B, L, len);
    pass_maps(T, B, qx, qy, chunk, end, L, dx, dy, jac, stride);
    for (int k = 0; k < len.slow; ++k) {  // crowded cells
      const size_t i = chunk + static_cast<size_t>(L.slow_at[k]);
      displacement_one(T, qx[i], qy[i], dx + i, dy + i, jac ? jac + i : nullptr, stride);
    }
  }
  displacement_scalar(T, qx, qy, n8, n, dx, dy, jac, stride);
}

// The body compiled twice: for AVX2 + FMA, and with AVX-512VL (the same 8 lanes and instructions, but
// 32 vector registers, so the many constants and lists of the passes stay in registers).
__attribute__((target("avx2,fma"))) void displacement_avx2(const FloatTables& T, const float* qx,
                                                           const float* qy, size_t n, float* dx, float* dy,
                                                           float* jac, size_t stride) {
  displacement_avx2_body(T, qx, qy, n, dx, dy, jac, stride);
}
__attribute__((target("avx2,fma,avx512f,avx512vl,avx512dq,avx512bw"))) void displacement_avx512(
    const FloatTables& T, const float* qx, const float* qy, size_t n, float* dx, float* dy, float* jac,
    size_t stride) {
  displacement_avx2_body(T, qx, qy, n, dx, dy, jac, stride);
}

#endif  // ANAMORPH_X86_SIMD

}  // namespace

void RigWarp::displacement_batch(const float* qx, const float* qy, size_t n, float* dx, float* dy, float* jac,
                                 size_t stride) const {
  if (!loc_->compact()) {  // too many triangles for the 16-bit tables
    Warp2D::displacement_batch(qx, qy, n, dx, dy, jac, stride);
    return;
  }
  const FloatTables T = loc_->float_tables();
#if ANAMORPH_X86_SIMD
  static const SimdLevel level = simd_level();
  if (level == SimdLevel::kAvx512) return displacement_avx512(T, qx, qy, n, dx, dy, jac, stride);
  if (level == SimdLevel::kAvx2) return displacement_avx2(T, qx, qy, n, dx, dy, jac, stride);
#endif
  displacement_scalar(T, qx, qy, 0, n, dx, dy, jac, stride);
}

}  // namespace anamorph
