// The bake path on degenerate input: splat normals under a singular or nearly singular J (by the
// cofactor, as meshes: finite, and the normal of the plane the splats are crushed onto), and a
// project on a splat file full of bad values (repaired on load: the bake and the per-frame path stay
// finite; kept as stored: a clear error, never a NaN written out).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <random>

#include "anamorph/apply/apply_mesh.h"
#include "anamorph/apply/apply_splats.h"
#include "anamorph/apply/splat_deformer.h"
#include "anamorph/core/error.h"
#include "anamorph/field/analytic_warps.h"
#include "anamorph/io/splat_io.h"
#include "apply_test_helpers.h"

namespace anamorph {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// One layer at the front view whose φ is the affine map A about the image centre (φ(centre) = centre).
DeformationField affine_field(const Eigen::Matrix2d& a) {
  const Eigen::Vector2d c(200, 200);
  DeformationField f;
  f.add_layer(test::layer(std::make_shared<AffineWarp>(a, c - a * c), 0.0));
  return f;
}

SplatCloud cloud_with_normals(size_t n, unsigned seed) {
  SplatCloud c = test::random_cloud(n, 1, seed);
  c.normals.resize(static_cast<Eigen::Index>(n), 3);
  std::mt19937 rng(seed + 1);
  std::normal_distribution<float> g;
  for (Eigen::Index i = 0; i < c.normals.rows(); ++i)
    c.normals.row(i) = Eigen::RowVector3f(g(rng), g(rng), g(rng)).normalized();
  return c;
}

// φ(x, y) = (x, c_y) crushes the image onto its middle row, so J (rank 2) maps every splat into the
// plane through the camera centre and that row: its normal is the camera's y axis. J⁻ᵀ does not exist;
// cof(J)·n = n_y·e_y (camera frame) does, and is what the mesh path computes.
TEST(ApplyBadValues, NormalsUnderASingularJacobianAreTheCrushedPlanesNormal) {
  const DeformationField f = affine_field((Eigen::Matrix2d() << 1, 0, 0, 0).finished());
  const OrbitView key = f.layer(0).view;
  const SplatCloud c = cloud_with_normals(400, 3);
  const SplatCloud out = deform_splats(f, key, c);
  const Eigen::Vector3f ey = f.layer(0).camera.R.row(1).transpose().cast<float>();  // camera y in world
  size_t checked = 0;
  for (Eigen::Index i = 0; i < out.normals.rows(); ++i) {
    Eigen::Matrix3d J;
    f.evaluate_point(c.positions.row(i).transpose().cast<double>(), key, &J);
    ASSERT_LT(std::abs(J.determinant()), 1e-9) << "J must be singular here";
    const Eigen::Vector3f n = out.normals.row(i).transpose();
    ASSERT_TRUE(n.allFinite()) << "splat " << i;
    const float ny = c.normals.row(i).dot(ey);
    if (std::abs(ny) < 1e-3f) continue;  // n ⟂ e_y: cof(J)·n ≈ 0, any direction is noise
    EXPECT_NEAR(n.norm(), 1.f, 1e-5f);
    EXPECT_GT(n.dot(ey) * (ny > 0 ? 1.f : -1.f), 1.f - 1e-4f) << "splat " << i;
    ++checked;
  }
  EXPECT_GT(checked, 390u);

  // Dφ = 0 (everything onto the centre pixel): J has rank 1, cof(J) = 0, the normals are (0, 0, 0).
  const DeformationField point = affine_field(Eigen::Matrix2d::Zero());
  const SplatCloud crushed = deform_splats(point, key, c);
  ASSERT_TRUE(crushed.normals.allFinite());
  EXPECT_LT(crushed.normals.cwiseAbs().maxCoeff(), 1e-6f);

  // The same normals as a mesh with these vertices and normals gets.
  TriMesh m;
  m.vertices = c.positions;
  m.normals = c.normals;
  m.faces.resize(1, 3);
  m.faces << 0, 1, 2;
  const TriMesh dm = deform_mesh(f, key, m);
  EXPECT_LT((dm.normals - out.normals).cwiseAbs().maxCoeff(), 1e-6f);
}

// Nearly singular (Dφ = diag(1, 10⁻⁶)): the normals stay finite, unit and equal to the normalised
// J⁻ᵀn of the double-precision reference Jacobian (det J > 0 here, so cof(J)·n points the same way).
TEST(ApplyBadValues, NormalsUnderANearlySingularJacobianMatchTheInverseTranspose) {
  const DeformationField f = affine_field((Eigen::Matrix2d() << 1, 0, 0, 1e-6).finished());
  const OrbitView key = f.layer(0).view;
  const SplatCloud c = cloud_with_normals(300, 8);
  const SplatCloud out = deform_splats(f, key, c);
  for (Eigen::Index i = 0; i < out.normals.rows(); ++i) {
    Eigen::Matrix3d J;
    f.evaluate_point(c.positions.row(i).transpose().cast<double>(), key, &J);
    ASSERT_GT(J.determinant(), 0.0);
    const Eigen::Vector3d want =
        (J.inverse().transpose() * c.normals.row(i).transpose().cast<double>()).normalized();
    const Eigen::Vector3f n = out.normals.row(i).transpose();
    ASSERT_TRUE(n.allFinite()) << "splat " << i;
    EXPECT_LT((n.cast<double>() - want).norm(), 2e-3) << "splat " << i;
  }
}

// A splat file with every kind of bad value, as pruned or diverged training leaves them.
SplatCloud bad_cloud() {
  SplatCloud c = cloud_with_normals(300, 21);
  c.positions(3, 1) = kNaN;
  c.positions(4, 0) = kInf;
  c.log_scales(7, 0) = kNaN;
  c.log_scales(8, 2) = 60.f;
  c.log_scales(9, 1) = -kInf;
  c.opacity_logits[11] = kNaN;
  c.rotations.row(13).setZero();
  c.rotations(14, 0) = kInf;
  c.sh_dc(16, 0) = kNaN;
  c.sh_rest(17, 4) = -kInf;
  c.normals(19, 1) = kNaN;
  return c;
}

bool all_finite(const SplatCloud& c) {
  return c.positions.allFinite() && c.log_scales.allFinite() && c.rotations.allFinite() &&
         c.opacity_logits.allFinite() && c.sh_dc.allFinite() && c.sh_rest.allFinite() &&
         c.normals.allFinite();
}

TEST(ApplyBadValues, AProjectOnABadFileBakesAndDeformsWithoutNaN) {
  const std::filesystem::path file =
      std::filesystem::temp_directory_path() / ("anamorph_bad_values_" + std::to_string(::getpid()) + ".ply");
  write_splats_ply(file, bad_cloud());
  SplatReadInfo info;
  const SplatCloud c = read_splats(file, &info);
  EXPECT_EQ(info.defects.dropped, 5u);
  ASSERT_EQ(c.size(), 295u);
  DeformationField f;
  f.add_layer(test::layer(std::make_shared<SwirlWarp>(Eigen::Vector2d(200, 200), 150.0, 1.2), 0.0));
  f.add_layer(test::layer(std::make_shared<RadialBulgeWarp>(Eigen::Vector2d(190, 210), 90.0, 0.8), 15.0));
  const SplatDeformer deformer(c);
  DeformedSplatGeometry g;
  for (double az : {0.0, 7.0, 15.0, 90.0}) {
    const OrbitView v{deg_to_rad(az), 0.0};
    const SplatCloud baked = deform_splats(f, v, c);
    EXPECT_TRUE(all_finite(baked)) << az;
    EXPECT_FALSE(find_splat_defects(baked).any()) << az;
    deformer.update(f, v, g, true);
    EXPECT_TRUE(g.positions.allFinite()) << az;
    for (float x : g.cov6) ASSERT_TRUE(std::isfinite(x)) << az;
    for (float x : g.sh_rotation) ASSERT_TRUE(std::isfinite(x)) << az;
  }
  // Kept as stored, the NaN position is refused by name, not carried into the output.
  const SplatCloud kept = read_splats(file, nullptr, {.keep_invalid = true});
  try {
    deform_splats(f, {0.0, 0.0}, kept);
    FAIL() << "a NaN centre must be refused";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("point 3 is not finite"), std::string::npos) << e.what();
  }
  std::filesystem::remove(file);
}

}  // namespace
}  // namespace anamorph
