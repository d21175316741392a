// Deformed splats drawn through Renderer::update_splat_geometry (new centres, covariances and SH frame
// rotations over the uploaded SH) against the same deformation baked into a cloud — SH coefficients
// rotated with rotate_sh_coefficients, scales and rotations from the covariances — uploaded normally;
// the CPU mirror of the rotation (project_splat, render_splats_reference); bad input.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "anamorph/apply/apply_splats.h"
#include "anamorph/core/error.h"
#include "anamorph/model/sh_rotation.h"
#include "anamorph/render/splat_projection.h"
#include "anamorph/render/splat_reference.h"
#include "gl_fixture.h"

namespace anamorph {
namespace {

using test::image_diff;

// A random per-splat deformation: μ' = μ + offset, Σ' = A Σ Aᵀ (A a random near-identity map),
// SH frame rotation R_i a random (large) rotation — in the renderer's form and baked into clouds.
struct Deformation {
  RowMatrix3f positions;
  std::vector<float> cov6;   // n × 6
  std::vector<float> quats;  // n × 4, w x y z (unit)
  SplatCloud geometry;       // new positions, scales and rotations from Σ', the ORIGINAL SH
  SplatCloud baked;          // the same with the SH coefficients rotated by R_i
};

Deformation deform(const SplatCloud& s, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g;
  const auto n = static_cast<Eigen::Index>(s.size());
  Deformation d;
  d.positions.resize(n, 3);
  d.cov6.resize(6 * s.size());
  d.quats.resize(4 * s.size());
  d.geometry = s;
  d.baked = s;
  for (Eigen::Index i = 0; i < n; ++i) {
    Eigen::Matrix3f A;
    for (int k = 0; k < 9; ++k) A(k / 3, k % 3) = (k % 4 == 0 ? 1.f : 0.f) + 0.3f * g(rng);
    const Eigen::Matrix3f sigma = A * s.covariance(static_cast<size_t>(i)) * A.transpose();
    d.positions.row(i) = s.positions.row(i) + 0.08f * Eigen::RowVector3f(g(rng), g(rng), g(rng));
    float* c = &d.cov6[6 * static_cast<size_t>(i)];
    c[0] = sigma(0, 0), c[1] = sigma(0, 1), c[2] = sigma(0, 2), c[3] = sigma(1, 1), c[4] = sigma(1, 2),
    c[5] = sigma(2, 2);
    const Eigen::Quaternionf q = Eigen::Quaternionf(g(rng), g(rng), g(rng), g(rng)).normalized();
    float* qd = &d.quats[4 * static_cast<size_t>(i)];
    qd[0] = q.w(), qd[1] = q.x(), qd[2] = q.y(), qd[3] = q.z();

    Eigen::Vector3f log_scale;
    Eigen::Vector4f rot;
    covariance_to_log_scale_rotation(sigma.cast<double>(), 1e-12, log_scale, rot);
    for (SplatCloud* out : {&d.geometry, &d.baked}) {
      out->positions.row(i) = d.positions.row(i);
      out->log_scales.row(i) = log_scale.transpose();
      out->rotations.row(i) = rot.transpose();
    }
    rotate_sh_coefficients(q.toRotationMatrix(), s.sh_degree, &s.sh_rest(i, 0), &d.baked.sh_rest(i, 0));
  }
  return d;
}

RenderResult draw_updated(Renderer& r, const SplatCloud& uploaded, const Deformation& d, bool with_rotation,
                          const Camera& cam, const RenderOptions& opt) {
  r.upload_meshes({});  // splats only (earlier tests may have left meshes uploaded)
  r.upload_splats(uploaded);
  r.update_splat_geometry(d.positions.data(), d.cov6.data(), with_rotation ? d.quats.data() : nullptr,
                          uploaded.size());
  r.draw(cam, opt);
  return r.read_back();
}

class SplatGeometryUpdate : public test::RasterizerTest {};

TEST_P(SplatGeometryUpdate, MatchesUploadOfCloudWithRotatedShAndNewCovariances) {
  ANAMORPH_REQUIRE_GL_P(r);
  const SplatCloud cloud = test::random_cloud(300, 5);
  const Deformation d = deform(cloud, 9);
  const RenderOptions opt{.background = Eigen::Vector3f(0.2f, 0.3f, 0.4f)};
  for (const OrbitView v : {OrbitView{0.4, 0.25}, OrbitView{2.2, -0.4}}) {
    SCOPED_TRACE(v.azimuth);
    const Camera cam = make_orbit_camera(v, {.radius = 2.6, .width = 120, .height = 96});
    // B: original cloud uploaded, then the per-frame geometry with the SH frame rotations.
    const RenderResult b = draw_updated(*r, cloud, d, true, cam, opt);
    EXPECT_EQ(r->stats().splats_skipped_invalid, 0u);
    EXPECT_EQ(r->stats().splats_uploaded, cloud.size());
    EXPECT_GT(r->stats().splats_drawn, 200u);
    // A: the baked cloud, uploaded normally right after B (upload_splats must reset the rotation,
    // else A is rotated twice).
    Model baked;
    baked.splats = d.baked;
    const RenderResult a = r->render(baked, cam, opt);
    // Control: the same geometry without the rotation; then null after a rotation must clear it.
    const RenderResult unrotated = draw_updated(*r, cloud, d, false, cam, opt);
    r->update_splat_geometry(d.positions.data(), d.cov6.data(), d.quats.data(), cloud.size());
    r->update_splat_geometry(d.positions.data(), d.cov6.data(), nullptr, cloud.size());
    r->draw(cam, opt);
    EXPECT_EQ(image_diff(r->read_back().rgba, unrotated.rgba).max, 0);

    const test::Diff ab = image_diff(a.rgba, b.rgba);
    EXPECT_LE(ab.max, 2);
    EXPECT_LT(ab.mean, 0.05);
    EXPECT_LE(image_diff(a.mask, b.mask).max, 2);
    const test::Diff control = image_diff(b.rgba, unrotated.rgba);
    EXPECT_GT(control.max, 30) << "the rotation must change the image clearly";
    EXPECT_GT(control.mean, 1.0);
    EXPECT_LE(image_diff(b.mask, unrotated.mask).max, 0) << "the rotation changes colours, not coverage";
    // The CPU reference with the rotation gives the same image.
    const RenderResult cpu =
        render_splats_reference(d.geometry, cam, opt.background, std::nullopt, d.quats.data());
    EXPECT_LE(image_diff(cpu.rgba, b.rgba).max, 3);
    EXPECT_LT(image_diff(cpu.rgba, b.rgba).mean, 0.3);
  }
}

TEST_P(SplatGeometryUpdate, NonFiniteValuesSkipSplatsUntilFiniteAgain) {
  ANAMORPH_REQUIRE_GL_P(r);
  SplatCloud cloud = test::random_cloud(60, 21);
  Deformation d = deform(cloud, 4);
  const Camera cam = make_orbit_camera({0.9, 0.1}, {.radius = 2.6, .width = 80, .height = 64});
  // Splat 7 far behind the camera (culled) draws what splat 7 skipped as invalid must draw.
  Deformation behind = d;
  const Eigen::Vector3f forward = cam.R.row(2).transpose().cast<float>();  // camera +z in world
  behind.positions.row(7) = (cam.eye().cast<float>() - 100.f * forward).transpose();
  const RenderResult reference = draw_updated(*r, cloud, behind, true, cam, {});
  EXPECT_EQ(r->stats().splats_skipped_invalid, 0u);
  Deformation nan = d;
  nan.positions(7, 1) = std::numeric_limits<float>::quiet_NaN();
  const RenderResult skipped = draw_updated(*r, cloud, nan, true, cam, {});
  EXPECT_EQ(r->stats().splats_skipped_invalid, 1u);
  EXPECT_EQ(r->stats().splats_drawn + r->stats().splats_culled, cloud.size() - 1);
  EXPECT_EQ(image_diff(reference.rgba, skipped.rgba).max, 0);

  // Infinite covariance and a NaN quaternion: two more; finite data again: all valid again.
  nan.cov6[6 * 3 + 4] = std::numeric_limits<float>::infinity();
  nan.quats[4 * 4 + 2] = std::numeric_limits<float>::quiet_NaN();
  r->update_splat_geometry(nan.positions.data(), nan.cov6.data(), nan.quats.data(), cloud.size());
  EXPECT_EQ(r->stats().splats_skipped_invalid, 3u);
  r->update_splat_geometry(nan.positions.data(), nan.cov6.data(), nullptr, cloud.size());
  EXPECT_EQ(r->stats().splats_skipped_invalid, 2u);  // without rotation the NaN quaternion is not read
  r->update_splat_geometry(d.positions.data(), d.cov6.data(), d.quats.data(), cloud.size());
  EXPECT_EQ(r->stats().splats_skipped_invalid, 0u);
  r->draw(cam, {});
  EXPECT_EQ(image_diff(r->read_back().rgba, draw_updated(*r, cloud, d, true, cam, {}).rgba).max, 0);

  // A splat invalid by its attributes at upload stays invalid whatever its new geometry.
  cloud.sh_rest(10, 5) = std::numeric_limits<float>::quiet_NaN();
  r->upload_splats(cloud);
  EXPECT_EQ(r->stats().splats_skipped_invalid, 1u);
  r->update_splat_geometry(d.positions.data(), d.cov6.data(), d.quats.data(), cloud.size());
  EXPECT_EQ(r->stats().splats_skipped_invalid, 1u);
  // A splat invalid by its geometry at upload is drawn once an update gives it finite geometry.
  cloud = test::random_cloud(60, 21);
  cloud.log_scales(12, 0) = std::numeric_limits<float>::infinity();
  r->upload_splats(cloud);
  EXPECT_EQ(r->stats().splats_skipped_invalid, 1u);
  r->update_splat_geometry(d.positions.data(), d.cov6.data(), d.quats.data(), cloud.size());
  EXPECT_EQ(r->stats().splats_skipped_invalid, 0u);
  r->draw(cam, {});
  EXPECT_EQ(
      image_diff(r->read_back().rgba, draw_updated(*r, test::random_cloud(60, 21), d, true, cam, {}).rgba)
          .max,
      0);
}

INSTANTIATE_TEST_SUITE_P(Rasterizers, SplatGeometryUpdate,
                         ::testing::Values(SplatRasterizer::kQuads, SplatRasterizer::kTiles),
                         test::rasterizer_name);

TEST(SplatGeometryUpdateInput, CountMustMatchTheLastUpload) {
  ANAMORPH_REQUIRE_GL(r);
  const SplatCloud cloud = test::random_cloud(50, 3);
  const Deformation d = deform(cloud, 1);
  r->upload_meshes({});
  r->upload_splats(cloud);
  try {
    r->update_splat_geometry(d.positions.data(), d.cov6.data(), d.quats.data(), 49);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("49"), std::string::npos) << msg;
    EXPECT_NE(msg.find("50"), std::string::npos) << msg;
  }
  EXPECT_THROW(r->update_splat_geometry(nullptr, d.cov6.data(), nullptr, 50), InputError);
  EXPECT_THROW(r->update_splat_geometry(d.positions.data(), nullptr, nullptr, 50), InputError);
  r->upload_splats(SplatCloud{});
  EXPECT_THROW(r->update_splat_geometry(d.positions.data(), d.cov6.data(), nullptr, 50), InputError);
  EXPECT_NO_THROW(r->update_splat_geometry(nullptr, nullptr, nullptr, 0));
}

// (c) The CPU mirror: colour with the SH frame rotation equals the colour of the rotated coefficients.
TEST(SplatGeometryUpdateCpu, ReferenceRotationEqualsRotatedCoefficients) {
  const SplatCloud cloud = test::random_cloud(200, 8);
  const Deformation d = deform(cloud, 2);
  const Camera cam = make_orbit_camera({1.3, 0.35}, {.radius = 2.6, .width = 100, .height = 90});
  float worst = 0, control = 0;
  int visible = 0;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector4f q = Eigen::Map<const Eigen::Vector4f>(&d.quats[4 * i]);
    const ProjectedSplat rotated = project_splat(d.geometry, i, cam, q);
    const ProjectedSplat baked = project_splat(d.baked, i, cam);
    const ProjectedSplat plain = project_splat(d.geometry, i, cam);
    ASSERT_EQ(rotated.visible, baked.visible) << i;
    if (!rotated.visible) continue;
    ++visible;
    worst = std::max(worst, (rotated.color - baked.color).cwiseAbs().maxCoeff());
    control = std::max(control, (rotated.color - plain.color).cwiseAbs().maxCoeff());
    EXPECT_EQ(rotated.center, plain.center);  // the rotation touches colour only
    EXPECT_EQ(rotated.conic, plain.conic);
  }
  EXPECT_GT(visible, 100);
  EXPECT_LT(worst, 2e-5f);
  EXPECT_GT(control, 0.1f);
  const RenderResult with_rotation =
      render_splats_reference(d.geometry, cam, Eigen::Vector3f::Ones(), std::nullopt, d.quats.data());
  const RenderResult baked = render_splats_reference(d.baked, cam);
  EXPECT_LE(image_diff(with_rotation.rgba, baked.rgba).max, 1);
  EXPECT_GT(image_diff(with_rotation.rgba, render_splats_reference(d.geometry, cam).rgba).max, 30);
}

TEST(SplatGeometryUpdateCpu, ShFrameDirectionIsTransposedRotation) {
  std::mt19937 rng(17);
  std::normal_distribution<float> g;
  for (int k = 0; k < 50; ++k) {
    const Eigen::Vector4f q(g(rng), g(rng), g(rng), g(rng));  // not unit: normalised on use
    const Eigen::Vector3f dir = Eigen::Vector3f(g(rng), g(rng), g(rng)).normalized();
    const Eigen::Matrix3f R = Eigen::Quaternionf(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
    EXPECT_LT((sh_frame_direction(q, dir) - R.transpose() * dir).norm(), 1e-5f);
    EXPECT_NEAR(sh_frame_direction(q, dir).norm(), 1.f, 1e-6f);
  }
  const Eigen::Vector3f dir(0.f, 0.6f, 0.8f);
  EXPECT_EQ(sh_frame_direction(Eigen::Vector4f::Zero(), dir), dir);  // zero quaternion: no rotation
  const SplatCloud cloud = test::random_cloud(3, 1);
  const Camera cam = make_orbit_camera({0.0, 0.0}, {.radius = 2.6, .width = 64, .height = 64});
  const Eigen::Vector4f bad(1.f, std::numeric_limits<float>::quiet_NaN(), 0.f, 0.f);
  for (size_t i = 0; i < 3; ++i) EXPECT_FALSE(project_splat(cloud, i, cam, bad).visible);
}

TEST(SplatGeometryUpdateCpu, UpdateDataRederivesExtentBoundsAndValidity) {
  const SplatCloud cloud = test::random_cloud(500, 6);
  const Deformation d = deform(cloud, 7);
  SplatUploadData data = prepare_splats(cloud);
  RowMatrix3f positions(500, 3);
  const float* storage = positions.data();
  Bounds bounds;
  update_splat_geometry_data(d.positions.data(), d.cov6.data(), d.quats.data(), 500, data, positions, bounds);
  EXPECT_EQ(positions.data(), storage);  // no reallocation
  EXPECT_EQ(positions, d.positions);
  EXPECT_EQ(data.invalid, 0u);
  ASSERT_TRUE(bounds.valid);
  EXPECT_EQ(bounds.min, d.positions.colwise().minCoeff().transpose());
  EXPECT_EQ(bounds.max, d.positions.colwise().maxCoeff().transpose());
  for (size_t i = 0; i < 500; ++i) {
    const float* c = &d.cov6[6 * i];
    for (int k = 0; k < 6; ++k) ASSERT_EQ(data.cov6[6 * i + k], c[k]);
    Eigen::Matrix3f S;
    S << c[0], c[1], c[2], c[1], c[3], c[4], c[2], c[4], c[5];
    const float sigma_max = std::sqrt(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f>(S).eigenvalues()[2]);
    EXPECT_GE(data.extent[i], sigma_max * (1 - 1e-4f)) << i;  // conservative culling
    EXPECT_LE(data.extent[i], sigma_max * 1.155f + 1e-6f) << i;
  }
  // Exact for spheres and needles.
  const float sphere[6] = {0.04f, 0, 0, 0.04f, 0, 0.04f};
  const float needle[6] = {0.09f, 0, 0, 0.0001f, 0, 0.0001f};
  std::vector<float> pos = {0, 0, 1, 0, 0, 2};
  std::vector<float> cov(sphere, sphere + 6);
  cov.insert(cov.end(), needle, needle + 6);
  SplatUploadData two = prepare_splats(test::random_cloud(2, 1));
  RowMatrix3f p2;
  update_splat_geometry_data(pos.data(), cov.data(), nullptr, 2, two, p2, bounds);
  EXPECT_NEAR(two.extent[0], 0.2f, 1e-6f);
  EXPECT_NEAR(two.extent[1], 0.3f, 1e-6f);
  // Non-finite values: invalid (NaN cov6[6i] and extent, counted, left out of the bounds).
  RowMatrix3f moved = d.positions;
  moved(0, 0) = std::numeric_limits<float>::quiet_NaN();
  moved(1, 2) = 1e6f;
  std::vector<float> cov6 = d.cov6;
  cov6[6 * 1 + 2] = -std::numeric_limits<float>::infinity();
  update_splat_geometry_data(moved.data(), cov6.data(), nullptr, 500, data, positions, bounds);
  EXPECT_EQ(data.invalid, 2u);
  EXPECT_TRUE(std::isnan(data.extent[0]) && std::isnan(data.cov6[0]));
  EXPECT_TRUE(std::isnan(data.extent[1]) && std::isnan(data.cov6[6]));
  EXPECT_LT(bounds.max.z(), 10.f);
  EXPECT_THROW(update_splat_geometry_data(moved.data(), cov6.data(), nullptr, 499, data, positions, bounds),
               InputError);
}

}  // namespace
}  // namespace anamorph
