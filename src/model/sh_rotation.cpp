// SH rotation by sampling and the polar rotation of a Jacobian (see anamorph/model/sh_rotation.h).
#include "anamorph/model/sh_rotation.h"

#include <Eigen/Dense>
#include <Eigen/SVD>
#include <cmath>
#include <random>

#include "anamorph/core/simd.h"
#include "core/simd_lanes.h"

// The 8-lane helpers below pass vectors by value between always-inlined functions only.
#pragma GCC diagnostic ignored "-Wpsabi"

namespace anamorph {

namespace {

// Band polynomials of the 3DGS basis (the same constants and signs as eval_sh_basis).
constexpr float kC2[5] = {1.0925484305920792f, -1.0925484305920792f, 0.31539156525252005f,
                          -1.0925484305920792f, 0.5462742152960396f};
constexpr float kC3[7] = {-0.5900435899266435f, 2.890611442640554f, -0.4570457994644658f, 0.3731763325901154f,
                          -0.4570457994644658f, 1.445305721320277f, -0.5900435899266435f};

template <typename T>
inline void band2(T x, T y, T z, T* o) {
  o[0] = T(kC2[0]) * x * y;
  o[1] = T(kC2[1]) * y * z;
  o[2] = T(kC2[2]) * (2 * z * z - x * x - y * y);
  o[3] = T(kC2[3]) * x * z;
  o[4] = T(kC2[4]) * (x * x - y * y);
}

template <typename T>
inline void band3(T x, T y, T z, T* o) {
  const T xx = x * x, yy = y * y, zz = z * z;
  o[0] = T(kC3[0]) * y * (3 * xx - yy);
  o[1] = T(kC3[1]) * x * y * z;
  o[2] = T(kC3[2]) * y * (4 * zz - xx - yy);
  o[3] = T(kC3[3]) * z * (2 * zz - 3 * xx - 3 * yy);
  o[4] = T(kC3[4]) * x * (4 * zz - xx - yy);
  o[5] = T(kC3[5]) * z * (xx - yy);
  o[6] = T(kC3[6]) * x * (xx - 3 * yy);
}

// 8 float lanes (core/simd_lanes.h): one lane per sample direction of a band (5 or 7 used).
using V8 = detail::V;
using detail::vsplat;

// A band's tables in lane form: direction components per lane, and column i of Y⁻¹ (lane m holds
// Y⁻¹(m, i)); unused lanes are zero.
struct BandLanes {
  V8 dx, dy, dz;
  V8 inv_col[7];
};

// Sample directions and the inverse of the sampled basis, per band, chosen once (best conditioned of
// a few fixed-seed random sets).
struct BandTables {
  float dir2[5][3], dir3[7][3];
  float inv2[5][5], inv3[7][7];
  BandLanes lanes2, lanes3;
  static void to_lanes(int m, const float (*dirs)[3], const float* inv, BandLanes& b) {
    b.dx = b.dy = b.dz = V8{};
    for (V8& c : b.inv_col) c = V8{};
    for (int i = 0; i < m; ++i) {
      b.dx[i] = dirs[i][0];
      b.dy[i] = dirs[i][1];
      b.dz[i] = dirs[i][2];
      for (int r = 0; r < m; ++r) b.inv_col[i][r] = inv[r * m + i];
    }
  }
  BandTables() {
    std::mt19937 rng(20250101);
    std::normal_distribution<double> nd;
    auto pick = [&](int m, auto band, float(*dirs)[3], float* inv) {
      double best = 1e300;
      for (int trial = 0; trial < 64; ++trial) {
        Eigen::MatrixXd Y(m, m), D(m, 3);
        for (int i = 0; i < m; ++i) {
          Eigen::Vector3d d(nd(rng), nd(rng), nd(rng));
          d.normalize();
          D.row(i) = d.transpose();
          double row[7];
          band(d.x(), d.y(), d.z(), row);
          for (int j = 0; j < m; ++j) Y(i, j) = row[j];
        }
        Eigen::JacobiSVD<Eigen::MatrixXd> svd(Y);
        const double cond = svd.singularValues()(0) / svd.singularValues()(m - 1);
        if (cond < best) {
          best = cond;
          const Eigen::MatrixXd Yi = Y.inverse();
          for (int i = 0; i < m; ++i) {
            for (int c = 0; c < 3; ++c) dirs[i][c] = static_cast<float>(D(i, c));
            for (int j = 0; j < m; ++j) inv[i * m + j] = static_cast<float>(Yi(i, j));
          }
        }
      }
    };
    pick(
        5, [](double x, double y, double z, double* o) { band2(x, y, z, o); }, dir2, &inv2[0][0]);
    pick(
        7, [](double x, double y, double z, double* o) { band3(x, y, z, o); }, dir3, &inv3[0][0]);
    to_lanes(5, dir2, &inv2[0][0], lanes2);
    to_lanes(7, dir3, &inv3[0][0], lanes3);
  }
};

const BandTables& tables() {
  static const BandTables t;
  return t;
}

// Band polynomials evaluated at the 8 lanes' directions at once (same formulas as band2/band3).
inline __attribute__((always_inline)) void band2_lanes(V8 x, V8 y, V8 z, V8* o) {
  o[0] = vsplat(kC2[0]) * x * y;
  o[1] = vsplat(kC2[1]) * y * z;
  o[2] = vsplat(kC2[2]) * (vsplat(2.f) * z * z - x * x - y * y);
  o[3] = vsplat(kC2[3]) * x * z;
  o[4] = vsplat(kC2[4]) * (x * x - y * y);
}
inline __attribute__((always_inline)) void band3_lanes(V8 x, V8 y, V8 z, V8* o) {
  const V8 xx = x * x, yy = y * y, zz = z * z;
  o[0] = vsplat(kC3[0]) * y * (vsplat(3.f) * xx - yy);
  o[1] = vsplat(kC3[1]) * x * y * z;
  o[2] = vsplat(kC3[2]) * y * (vsplat(4.f) * zz - xx - yy);
  o[3] = vsplat(kC3[3]) * z * (vsplat(2.f) * zz - vsplat(3.f) * xx - vsplat(3.f) * yy);
  o[4] = vsplat(kC3[4]) * x * (vsplat(4.f) * zz - xx - yy);
  o[5] = vsplat(kC3[5]) * z * (xx - yy);
  o[6] = vsplat(kC3[6]) * x * (xx - vsplat(3.f) * yy);
}

// One band of degree ≥ 2: out = Y⁻¹ · Y(Rᵀd_i) · in, for the 3 channels; coefficient k0 is the band's
// first coefficient index (4 for l = 2, 9 for l = 3). Lane i carries sample direction i: column j of
// Y(Rᵀd) is one vector, t = Y(Rᵀd)·c and Y⁻¹·t are M vector multiply-adds per channel.
template <int M, typename Band>
inline void rotate_band(const Eigen::Matrix3f& R, const BandLanes& b, int k0, const float* in, float* out,
                        Band band) {
  // Rᵀ d_i in every lane.
  const V8 x = vsplat(R(0, 0)) * b.dx + vsplat(R(1, 0)) * b.dy + vsplat(R(2, 0)) * b.dz;
  const V8 y = vsplat(R(0, 1)) * b.dx + vsplat(R(1, 1)) * b.dy + vsplat(R(2, 1)) * b.dz;
  const V8 z = vsplat(R(0, 2)) * b.dx + vsplat(R(1, 2)) * b.dy + vsplat(R(2, 2)) * b.dz;
  V8 ycol[M];
  band(x, y, z, ycol);
  for (int ch = 0; ch < 3; ++ch) {
    V8 t = V8{};
    for (int j = 0; j < M; ++j) t += ycol[j] * vsplat(in[3 * (k0 + j - 1) + ch]);
    V8 o = V8{};
    for (int i = 0; i < M; ++i) o += b.inv_col[i] * vsplat(t[i]);
    for (int m = 0; m < M; ++m) out[3 * (k0 + m - 1) + ch] = o[m];
  }
}

// The per-splat body, compiled twice (AVX2+FMA and the baseline ISA) and picked once by the CPU, as
// the field kernel does; the results differ only by FMA rounding.
#define ANAMORPH_SH_INLINE inline __attribute__((always_inline))
ANAMORPH_SH_INLINE void rotate_sh_body(const Eigen::Matrix3f& R, int degree, const float* in, float* out) {
  if (degree < 1) return;
  // Band 1: f(d) = C1·(−c0·y + c1·z − c2·x) = C1·a·d with a = (−c2, −c0, c1); f(Rᵀd) = C1·(Ra)·d.
  for (int ch = 0; ch < 3; ++ch) {
    const float c0 = in[ch], c1 = in[3 + ch], c2 = in[6 + ch];
    const Eigen::Vector3f a(-c2, -c0, c1);
    const Eigen::Vector3f b = R * a;
    out[ch] = -b.y();
    out[3 + ch] = b.z();
    out[6 + ch] = -b.x();
  }
  if (degree < 2) return;
  const BandTables& t = tables();
  rotate_band<5>(R, t.lanes2, 4, in, out, [](V8 x, V8 y, V8 z, V8* o) { band2_lanes(x, y, z, o); });
  if (degree < 3) return;
  rotate_band<7>(R, t.lanes3, 9, in, out, [](V8 x, V8 y, V8 z, V8* o) { band3_lanes(x, y, z, o); });
}

#if ANAMORPH_X86_SIMD
__attribute__((target("avx2,fma"), flatten)) void rotate_sh_avx2(const Eigen::Matrix3f& R, int degree,
                                                                 const float* in, float* out) {
  rotate_sh_body(R, degree, in, out);
}
#endif
__attribute__((flatten)) void rotate_sh_base(const Eigen::Matrix3f& R, int degree, const float* in,
                                             float* out) {
  rotate_sh_body(R, degree, in, out);
}

#if ANAMORPH_X86_SIMD
bool have_avx2() {
  static const bool avx2 = simd_level() >= SimdLevel::kAvx2;
  return avx2;
}
#endif

}  // namespace

void rotate_sh_coefficients(const Eigen::Matrix3f& R, int degree, const float* in, float* out) {
#if ANAMORPH_X86_SIMD
  if (have_avx2()) return rotate_sh_avx2(R, degree, in, out);
#endif
  rotate_sh_base(R, degree, in, out);
}

namespace {

// Cofactor matrix cof(Q) = det(Q)·Q⁻ᵀ from cross products of the columns.
template <typename M>
inline M cofactor(const M& q) {
  M c;
  c.col(0) = q.col(1).cross(q.col(2));
  c.col(1) = q.col(2).cross(q.col(0));
  c.col(2) = q.col(0).cross(q.col(1));
  return c;
}

// Newton iteration Q ← ½(γQ + (γQ)⁻ᵀ) with the determinant scaling γ = |det Q|^(−1/3) (Higham);
// quadratic, a few steps for the near-rotations a smooth deformation produces. Returns false when
// J is (nearly) singular or reflecting, for the SVD fallback.
template <typename M, typename T>
bool polar_newton(const M& J, T tol, M& Q) {
  Q = J;
  const T scale2 = J.squaredNorm() / T(3);
  for (int it = 0; it < 40; ++it) {
    const M c = cofactor(Q);
    const T det = Q.col(0).dot(c.col(0));
    if (!(det > T(1e-9) * scale2 * std::sqrt(scale2))) return false;
    // Scaling pays only while far from convergence (det → 1). Frobenius scaling (Higham):
    // γ = (‖Q⁻¹‖_F / ‖Q‖_F)^½ with Q⁻¹ = cof(Q)ᵀ/det: two square roots, cheaper than a cube root.
    const T g = it < 2 ? std::sqrt(std::sqrt(c.squaredNorm() / (Q.squaredNorm() * det * det))) : T(1);
    const M next = T(0.5) * (g * Q + c / (g * det));
    const T change = (next - Q).cwiseAbs().maxCoeff();
    Q = next;
    if (change < tol) return true;
  }
  return true;
}

template <typename M>
M polar_svd(const M& J) {
  Eigen::JacobiSVD<M> svd(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
  M D = M::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

}  // namespace

Eigen::Matrix3d polar_rotation(const Eigen::Matrix3d& J) {
  Eigen::Matrix3d Q;
  if (J.allFinite() && polar_newton(J, 1e-13, Q)) return Q;
  return polar_svd(J);
}

namespace {
#if ANAMORPH_X86_SIMD
__attribute__((target("avx2,fma"), flatten)) bool polar_newton_float_avx2(const Eigen::Matrix3f& J,
                                                                          Eigen::Matrix3f& Q) {
  return polar_newton(J, 2e-6f, Q);
}
#endif
__attribute__((flatten)) bool polar_newton_float_base(const Eigen::Matrix3f& J, Eigen::Matrix3f& Q) {
  return polar_newton(J, 2e-6f, Q);
}
bool polar_newton_float(const Eigen::Matrix3f& J, Eigen::Matrix3f& Q) {
#if ANAMORPH_X86_SIMD
  if (have_avx2()) return polar_newton_float_avx2(J, Q);
#endif
  return polar_newton_float_base(J, Q);
}
}  // namespace

Eigen::Matrix3f polar_rotation_float(const Eigen::Matrix3f& J) {
  Eigen::Matrix3f Q;
  if (J.allFinite() && polar_newton_float(J, Q)) return Q;
  return polar_svd(J);
}

}  // namespace anamorph
