// Derived per-splat quantities and the real SH basis of the reference 3DGS rasteriser.
#include "anamorph/model/splat_cloud.h"

#include <algorithm>
#include <cmath>

#include "../core/huge_pages.h"

namespace anamorph {

namespace {
constexpr float kShC1 = 0.4886025119029199f;
constexpr float kShC2[5] = {1.0925484305920792f, -1.0925484305920792f, 0.31539156525252005f,
                            -1.0925484305920792f, 0.5462742152960396f};
constexpr float kShC3[7] = {-0.5900435899266435f, 2.890611442640554f,   -0.4570457994644658f,
                            0.3731763325901154f,  -0.4570457994644658f, 1.445305721320277f,
                            -0.5900435899266435f};
}  // namespace

void eval_sh_basis(int degree, const Eigen::Vector3f& d, float* out) {
  out[0] = kShC0;
  if (degree < 1) return;
  const float x = d.x(), y = d.y(), z = d.z();
  out[1] = -kShC1 * y;
  out[2] = kShC1 * z;
  out[3] = -kShC1 * x;
  if (degree < 2) return;
  const float xx = x * x, yy = y * y, zz = z * z, xy = x * y, yz = y * z, xz = x * z;
  out[4] = kShC2[0] * xy;
  out[5] = kShC2[1] * yz;
  out[6] = kShC2[2] * (2.f * zz - xx - yy);
  out[7] = kShC2[3] * xz;
  out[8] = kShC2[4] * (xx - yy);
  if (degree < 3) return;
  out[9] = kShC3[0] * y * (3.f * xx - yy);
  out[10] = kShC3[1] * xy * z;
  out[11] = kShC3[2] * y * (4.f * zz - xx - yy);
  out[12] = kShC3[3] * z * (2.f * zz - 3.f * xx - 3.f * yy);
  out[13] = kShC3[4] * x * (4.f * zz - xx - yy);
  out[14] = kShC3[5] * z * (xx - yy);
  out[15] = kShC3[6] * x * (xx - 3.f * yy);
}

void SplatCloud::resize(size_t n, int degree, bool with_normals) {
  const auto rows = static_cast<Eigen::Index>(n);
  sh_degree = degree;
  positions.resize(rows, 3);
  log_scales.resize(rows, 3);
  rotations.resize(rows, 4);
  opacity_logits.resize(rows);
  sh_dc.resize(rows, 3);
  sh_rest.resize(rows, 3 * (sh_coeff_count(degree) - 1));
  normals.resize(with_normals ? rows : 0, 3);
  // The arrays are about to be filled: huge pages spare most of the first-write page faults.
  auto advise = [](auto& m) {
    detail::advise_huge_pages(m.data(), static_cast<size_t>(m.size()) * sizeof(float));
  };
  advise(positions);
  advise(log_scales);
  advise(rotations);
  advise(opacity_logits);
  advise(sh_dc);
  advise(sh_rest);
  advise(normals);
}

float SplatCloud::opacity(size_t i) const {
  return 1.f / (1.f + std::exp(-opacity_logits[static_cast<Eigen::Index>(i)]));
}

Eigen::Vector3f SplatCloud::scale(size_t i) const {
  return log_scales.row(static_cast<Eigen::Index>(i)).transpose().array().exp();
}

Eigen::Quaternionf SplatCloud::unit_rotation(size_t i) const {
  const auto r = rotations.row(static_cast<Eigen::Index>(i));
  Eigen::Quaternionf q(r(0), r(1), r(2), r(3));
  const float n = q.norm();
  if (!(n > 0.f) || !std::isfinite(n)) return Eigen::Quaternionf::Identity();
  q.coeffs() /= n;
  return q;
}

Eigen::Matrix3f SplatCloud::covariance(size_t i) const {
  const Eigen::Matrix3f R = unit_rotation(i).toRotationMatrix();
  const Eigen::Vector3f s = scale(i);
  const Eigen::Matrix3f M = R * s.asDiagonal();
  return M * M.transpose();
}

Eigen::Vector3f SplatCloud::color(size_t i, const Eigen::Vector3f& dir) const {
  float basis[16];
  eval_sh_basis(sh_degree, dir, basis);
  const auto row = static_cast<Eigen::Index>(i);
  Eigen::Vector3f c = basis[0] * sh_dc.row(row).transpose();
  const int k_count = sh_coeff_count(sh_degree);
  for (int k = 1; k < k_count; ++k)
    for (int ch = 0; ch < 3; ++ch) c[ch] += basis[k] * sh_rest(row, 3 * (k - 1) + ch);
  c.array() += 0.5f;
  return c.cwiseMax(0.f);
}

}  // namespace anamorph
