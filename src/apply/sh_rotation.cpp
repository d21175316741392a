// SH rotation by sampling and the polar rotation of a Jacobian (see anamorph/apply/sh_rotation.h).
#include "anamorph/apply/sh_rotation.h"

#include <Eigen/Dense>
#include <Eigen/SVD>
#include <cmath>
#include <random>

namespace anamorph {

namespace {

// Band polynomials of the 3DGS basis (the same constants and signs as eval_sh_basis).
constexpr float kC2[5] = {1.0925484305920792f, -1.0925484305920792f, 0.31539156525252005f,
                          -1.0925484305920792f, 0.5462742152960396f};
constexpr float kC3[7] = {-0.5900435899266435f, 2.890611442640554f, -0.4570457994644658f,
                          0.3731763325901154f,  -0.4570457994644658f, 1.445305721320277f,
                          -0.5900435899266435f};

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

// Sample directions and the inverse of the sampled basis, per band, chosen once (best conditioned of
// a few fixed-seed random sets).
struct BandTables {
  float dir2[5][3], dir3[7][3];
  float inv2[5][5], inv3[7][7];
  BandTables() {
    std::mt19937 rng(20250101);
    std::normal_distribution<double> nd;
    auto pick = [&](int m, auto band, float (*dirs)[3], float* inv) {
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
    pick(5, [](double x, double y, double z, double* o) { band2(x, y, z, o); }, dir2, &inv2[0][0]);
    pick(7, [](double x, double y, double z, double* o) { band3(x, y, z, o); }, dir3, &inv3[0][0]);
  }
};

const BandTables& tables() {
  static const BandTables t;
  return t;
}

// One band of degree ≥ 2: out = Y⁻¹ · Y(Rᵀd_i) · in, for the 3 channels; coefficient k0 is the band's
// first coefficient index (4 for l = 2, 9 for l = 3).
template <int M, typename Band>
inline void rotate_band(const Eigen::Matrix3f& R, const float (*dirs)[3], const float* inv, int k0,
                        const float* in, float* out, Band band) {
  float t[M][3];
  for (int i = 0; i < M; ++i) {
    // Rᵀ d_i
    const float x = R(0, 0) * dirs[i][0] + R(1, 0) * dirs[i][1] + R(2, 0) * dirs[i][2];
    const float y = R(0, 1) * dirs[i][0] + R(1, 1) * dirs[i][1] + R(2, 1) * dirs[i][2];
    const float z = R(0, 2) * dirs[i][0] + R(1, 2) * dirs[i][1] + R(2, 2) * dirs[i][2];
    float y_row[M];
    band(x, y, z, y_row);
    float a0 = 0, a1 = 0, a2 = 0;
    for (int j = 0; j < M; ++j) {
      const float* c = in + 3 * (k0 + j - 1);
      a0 += y_row[j] * c[0];
      a1 += y_row[j] * c[1];
      a2 += y_row[j] * c[2];
    }
    t[i][0] = a0;
    t[i][1] = a1;
    t[i][2] = a2;
  }
  for (int m = 0; m < M; ++m) {
    float a0 = 0, a1 = 0, a2 = 0;
    for (int i = 0; i < M; ++i) {
      const float w = inv[m * M + i];
      a0 += w * t[i][0];
      a1 += w * t[i][1];
      a2 += w * t[i][2];
    }
    float* o = out + 3 * (k0 + m - 1);
    o[0] = a0;
    o[1] = a1;
    o[2] = a2;
  }
}

}  // namespace

void rotate_sh_coefficients(const Eigen::Matrix3f& R, int degree, const float* in, float* out) {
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
  rotate_band<5>(R, t.dir2, &t.inv2[0][0], 4, in, out, [](float x, float y, float z, float* o) { band2(x, y, z, o); });
  if (degree < 3) return;
  rotate_band<7>(R, t.dir3, &t.inv3[0][0], 9, in, out, [](float x, float y, float z, float* o) { band3(x, y, z, o); });
}

Eigen::Matrix3d polar_rotation(const Eigen::Matrix3d& J) {
  const double det = J.determinant();
  if (std::isfinite(det) && det > 1e-12 * std::pow(J.squaredNorm() / 3.0, 1.5)) {
    // Scaled Newton iteration Q ← ½(γQ + (γQ)⁻ᵀ) (Higham), quadratic; J is near a rotation in practice.
    Eigen::Matrix3d Q = J;
    for (int it = 0; it < 30; ++it) {
      const Eigen::Matrix3d Qi = Q.inverse();
      const double g = std::sqrt(std::sqrt(Qi.squaredNorm() / Q.squaredNorm()));
      const Eigen::Matrix3d next = 0.5 * (g * Q + Qi.transpose() / g);
      const double change = (next - Q).squaredNorm();
      Q = next;
      if (change < 1e-24) break;
    }
    return Q;
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

}  // namespace anamorph
