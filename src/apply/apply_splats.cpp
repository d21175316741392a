// Deforming Gaussian splats by a view-dependent field (see anamorph/apply/apply_splats.h).
#include "anamorph/apply/apply_splats.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "anamorph/apply/splat_deformer.h"
#include "anamorph/core/error.h"
#include "anamorph/core/simd.h"
#include "anamorph/model/sh_rotation.h"
#include "core/simd_lanes.h"

namespace anamorph {

void covariance_to_log_scale_rotation(const Eigen::Matrix3d& sigma, double min_rel,
                                      Eigen::Vector3f& log_scale, Eigen::Vector4f& quat) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
  es.computeDirect(sigma);
  Eigen::Matrix3d V = es.eigenvectors();
  Eigen::Vector3d lam = es.eigenvalues();
  if (!V.allFinite() || !lam.allFinite()) {  // not expected for a finite Σ; keep something sane
    V.setIdentity();
    lam = sigma.diagonal().cwiseAbs();
  }
  if (V.determinant() < 0) V.col(0) = -V.col(0);
  const double floor = std::max(lam.cwiseAbs().maxCoeff() * min_rel, 1e-30);
  for (int k = 0; k < 3; ++k) log_scale[k] = static_cast<float>(0.5 * std::log(std::max(lam[k], floor)));
  const Eigen::Quaterniond q(V);
  quat << static_cast<float>(q.w()), static_cast<float>(q.x()), static_cast<float>(q.y()),
      static_cast<float>(q.z());
}

namespace {

inline bool is_identity(const float* j) {
  return j[0] == 1.f && j[4] == 1.f && j[8] == 1.f && j[1] == 0.f && j[2] == 0.f && j[3] == 0.f &&
         j[5] == 0.f && j[6] == 0.f && j[7] == 0.f;
}

// Σ-factor M = R·diag(s) of splat i (float quaternion as SplatCloud::unit_rotation does it).
inline Eigen::Matrix3d splat_factor(const SplatCloud& c, size_t i) {
  const Eigen::Matrix3d R = c.unit_rotation(i).toRotationMatrix().cast<double>();
  const Eigen::Vector3d s =
      c.log_scales.row(static_cast<Eigen::Index>(i)).transpose().cast<double>().array().exp();
  return R * s.asDiagonal();
}

// Every per-splat array must have size() rows (a half-filled cloud would be read out of bounds).
void validate_cloud(const SplatCloud& c) {
  const Eigen::Index n = c.positions.rows();
  auto check = [&](Eigen::Index rows, const char* what) {
    if (rows != n)
      throw InputError(std::string("deform_splats: ") + what + " has " + std::to_string(rows) + " rows for " +
                       std::to_string(n) + " splats");
  };
  check(c.log_scales.rows(), "log_scales");
  check(c.rotations.rows(), "rotations");
  check(c.opacity_logits.rows(), "opacity_logits");
  check(c.sh_dc.rows(), "sh_dc");
  if (c.sh_rest.cols() > 0) check(c.sh_rest.rows(), "sh_rest");
  if (c.normals.rows() > 0) check(c.normals.rows(), "normals");
}

void prepare_output(const SplatCloud& in, SplatCloud& out, const SplatApplyOptions& o) {
  const bool resized = out.size() != in.size() || out.sh_degree != in.sh_degree ||
                       out.sh_rest.cols() != in.sh_rest.cols() || out.normals.rows() != in.normals.rows();
  if (resized) out.resize(in.size(), in.sh_degree, in.normals.rows() > 0);
  if (resized || o.copy_static) {
    out.opacity_logits = in.opacity_logits;
    out.sh_dc = in.sh_dc;
    out.extras = in.extras;
    out.ply_comments = in.ply_comments;
    out.extra_elements = in.extra_elements;
    out.extra_elements_before = in.extra_elements_before;
    out.sh_degree = in.sh_degree;
  }
}

struct SplatBlockContext {
  const SplatCloud& in;
  SplatCloud& out;
  const SplatApplyOptions& o;
  int degree;
  Eigen::Index ksh;
  bool has_normals;
};

// One block of deform_splats (deformed points p: cnt × 3, Jacobians jac: cnt × 9 or null), compiled
// twice (AVX2+FMA and the baseline ISA, everything inlined) and picked once by the CPU.
inline __attribute__((always_inline)) void splat_block_body(const SplatBlockContext& ctx, size_t begin,
                                                            size_t cnt, const float* p, const float* jac) {
  const SplatCloud& in = ctx.in;
  SplatCloud& out = ctx.out;
  const SplatApplyOptions& o = ctx.o;
  const int degree = ctx.degree;
  const Eigen::Index ksh = ctx.ksh;
  const bool has_normals = ctx.has_normals;
  std::memcpy(out.positions.data() + 3 * begin, p, cnt * 3 * sizeof(float));
  for (size_t a = 0; a < cnt; ++a) {
    const size_t i = begin + a;
    const auto row = static_cast<Eigen::Index>(i);
    const float* j = jac ? jac + 9 * a : nullptr;
    const bool ident = !j || is_identity(j);
    Eigen::Matrix3d J;
    if (!ident) J = Eigen::Map<const Eigen::Matrix<float, 3, 3, Eigen::RowMajor>>(j).cast<double>();
    // Covariance.
    if (ident || !o.update_covariance) {
      out.log_scales.row(row) = in.log_scales.row(row);
      out.rotations.row(row) = in.rotations.row(row);
    } else {
      const Eigen::Matrix3d M = J * splat_factor(in, i);
      Eigen::Vector3f ls;
      Eigen::Vector4f q;
      covariance_to_log_scale_rotation(M * M.transpose(), o.min_eigenvalue_rel, ls, q);
      out.log_scales.row(row) = ls.transpose();
      out.rotations.row(row) = q.transpose();
    }
    // Spherical harmonics.
    if (ksh > 0) {
      const float* src = in.sh_rest.data() + row * ksh;
      float* dst = out.sh_rest.data() + row * ksh;
      bool rotated = false;
      if (!ident && o.rotate_sh) {
        const Eigen::Matrix3f Q = polar_rotation_float(Eigen::Matrix3f(J.cast<float>()));
        if ((Q - Eigen::Matrix3f::Identity()).cwiseAbs().maxCoeff() > 1e-7f) {
          rotate_sh_coefficients(Q, degree, src, dst);
          rotated = true;
        }
      }
      if (!rotated) std::memcpy(dst, src, static_cast<size_t>(ksh) * sizeof(float));
    }
    // Normals (the reference files store zeros; a zero normal stays zero), as meshes do it: by the
    // cofactor cof(J) = det(J)·J⁻ᵀ, built from cross products without a division, so a singular J
    // (a splat flattened by the field) gives a finite normal, or zero where cof(J)·n vanishes.
    if (has_normals) {
      const Eigen::Vector3f nin = in.normals.row(row).transpose();
      if (ident || nin.squaredNorm() == 0.f) {
        out.normals.row(row) = nin.transpose();
      } else {
        Eigen::Matrix3d cof;
        cof.col(0) = J.col(1).cross(J.col(2));
        cof.col(1) = J.col(2).cross(J.col(0));
        cof.col(2) = J.col(0).cross(J.col(1));
        const Eigen::Vector3d nn = cof * nin.cast<double>();
        const double len = nn.norm();
        out.normals.row(row) = (len > 0 ? (nn / len).eval() : nn).cast<float>().transpose();
      }
    }
  }
}

#if ANAMORPH_X86_SIMD
__attribute__((target("avx2,fma"), flatten)) void splat_block_avx2(const SplatBlockContext& ctx, size_t begin,
                                                                   size_t cnt, const float* p,
                                                                   const float* jac) {
  splat_block_body(ctx, begin, cnt, p, jac);
}
#endif
__attribute__((flatten)) void splat_block_base(const SplatBlockContext& ctx, size_t begin, size_t cnt,
                                               const float* p, const float* jac) {
  splat_block_body(ctx, begin, cnt, p, jac);
}

}  // namespace

void deform_splats(const DeformationField& field, const FieldView& v, const SplatCloud& in, SplatCloud& out,
                   const SplatApplyOptions& o) {
  if (&in == &out) throw InputError("deform_splats: output must be a different SplatCloud than the input");
  if (in.sh_rest.cols() != 3 * (sh_coeff_count(in.sh_degree) - 1) || in.sh_degree < 0 || in.sh_degree > 3)
    throw InputError("deform_splats: SH degree " + std::to_string(in.sh_degree) + " does not match " +
                     std::to_string(in.sh_rest.cols()) + " higher-order coefficients");
  if (!(o.min_eigenvalue_rel >= 0.0) || !std::isfinite(o.min_eigenvalue_rel))
    throw InputError("deform_splats: min_eigenvalue_rel must be finite and >= 0");
  validate_cloud(in);
  prepare_output(in, out, o);
  const size_t n = in.size();
  if (n == 0) return;
  const int degree = in.sh_degree;
  const Eigen::Index ksh = in.sh_rest.cols();
  const bool has_normals = in.normals.rows() > 0;
  const bool need_jac = o.update_covariance || (o.rotate_sh && degree > 0) || has_normals;
  const SplatBlockContext ctx{in, out, o, degree, ksh, has_normals};
#if ANAMORPH_X86_SIMD
  static const bool avx2 = simd_level() >= SimdLevel::kAvx2;
#endif
  field.evaluate_blocks(in.positions.data(), n, v, need_jac,
                        [&](size_t begin, size_t cnt, const float* p, const float* jac) {
#if ANAMORPH_X86_SIMD
                          if (avx2) return splat_block_avx2(ctx, begin, cnt, p, jac);
#endif
                          splat_block_base(ctx, begin, cnt, p, jac);
                        });
}

SplatCloud deform_splats(const DeformationField& field, const FieldView& v, const SplatCloud& in,
                         const SplatApplyOptions& o) {
  SplatCloud out;
  deform_splats(field, v, in, out, o);
  return out;
}

void deform_splat_covariances(const DeformationField& field, const FieldView& v, const SplatCloud& in,
                              RowMatrix3f& out_positions, std::vector<float>& out_cov6) {
  validate_cloud(in);
  const SplatDeformer d(in);
  DeformedSplatGeometry g;
  d.update(field, v, g, false);
  // Back to the input's order.
  const size_t n = in.size();
  out_positions.resize(static_cast<Eigen::Index>(n), 3);
  out_cov6.resize(6 * n);
  const std::vector<uint32_t>& order = d.order();
  for (size_t k = 0; k < n; ++k) {
    std::memcpy(out_positions.data() + 3 * size_t{order[k]}, g.positions.data() + 3 * k, 3 * sizeof(float));
    std::memcpy(out_cov6.data() + 6 * size_t{order[k]}, g.cov6.data() + 6 * k, 6 * sizeof(float));
  }
}

}  // namespace anamorph
