// Silhouette extraction and the quality triangulation.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "anamorph/core/error.h"
#include "anamorph/rig/silhouette.h"
#include "anamorph/rig/triangulate.h"
#include "rig_test_shapes.h"

using namespace anamorph;

namespace {

double min_angle_deg(const Eigen::MatrixX2d& V, const Eigen::RowVector3i& t) {
  double best = 180;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector2d a = V.row(t[(k + 1) % 3]) - V.row(t[k]), b = V.row(t[(k + 2) % 3]) - V.row(t[k]);
    best = std::min(
        best, std::acos(std::clamp(a.dot(b) / (a.norm() * b.norm()), -1.0, 1.0)) * 180 / std::numbers::pi);
  }
  return best;
}
double signed_area(const Eigen::MatrixX2d& V, const Eigen::RowVector3i& t) {
  const Eigen::Vector2d a = V.row(t[1]) - V.row(t[0]), b = V.row(t[2]) - V.row(t[0]);
  return 0.5 * (a.x() * b.y() - a.y() * b.x());
}
double polygon_area(const Eigen::MatrixX2d& P) {
  double a = 0;
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const Eigen::Index j = (i + 1) % P.rows();
    a += P(i, 0) * P(j, 1) - P(j, 0) * P(i, 1);
  }
  return 0.5 * std::abs(a);
}
double outlines_area(const Silhouette& s) {
  double a = 0;
  for (const Outline& o : s.outlines) a += (o.hole ? -1 : 1) * polygon_area(o.points);
  return a;
}
double mesh_area(const RigMesh& m) {
  double a = 0;
  for (Eigen::Index f = 0; f < m.triangles.rows(); ++f) a += signed_area(m.vertices, m.triangles.row(f));
  return a;
}

}  // namespace

TEST(Silhouette, EllipseGivesOneOutlineDilated) {
  const Silhouette s = extract_silhouette(test::ellipse_mask());
  ASSERT_EQ(s.outlines.size(), 1u);
  EXPECT_FALSE(s.outlines[0].hole);
  EXPECT_TRUE(s.hole_seeds.empty());
  // π·120·80 grown by ~3 px of dilation; the simplified polygon must be far smaller than the raw contour.
  const double a = polygon_area(s.outlines[0].points);
  EXPECT_NEAR(a, std::numbers::pi * 123 * 83, 0.02 * a);
  EXPECT_LT(s.outlines[0].points.rows(), 120);
  EXPECT_GT(s.outlines[0].points.rows(), 12);
}

TEST(Silhouette, HolesComponentsAndSpecks) {
  const Silhouette ring = extract_silhouette(test::ring_mask());
  ASSERT_EQ(ring.outlines.size(), 2u);
  EXPECT_EQ(ring.outlines[0].hole + ring.outlines[1].hole, 1);
  ASSERT_EQ(ring.hole_seeds.size(), 1u);
  EXPECT_LT((ring.hole_seeds[0] - Eigen::Vector2d(200.5, 200.5)).norm(), 2.0);
  EXPECT_FALSE(silhouette_contains(ring, {200, 200}));
  EXPECT_TRUE(silhouette_contains(ring, {200, 115}));

  const Silhouette two = extract_silhouette(test::two_blobs_with_specks());
  ASSERT_EQ(two.outlines.size(), 2u);  // the specks are gone
  EXPECT_FALSE(silhouette_contains(two, {181, 61}));
  EXPECT_TRUE(silhouette_contains(two, {110, 200}));
  EXPECT_TRUE(silhouette_contains(two, {290, 200}));
}

TEST(Silhouette, BadMasksGiveInputErrors) {
  EXPECT_THROW(extract_silhouette(Image()), InputError);
  EXPECT_THROW(extract_silhouette(Image(400, 400, 1, 0)), InputError);    // empty
  EXPECT_THROW(extract_silhouette(Image(400, 400, 1, 255)), InputError);  // covers the whole image
  Image specks(100, 100, 1, 0);
  *specks.pixel(10, 10) = 255;
  EXPECT_THROW(extract_silhouette(specks), InputError);  // only a speck
  // A one-pixel line is not a speck but has no area: a degenerate outline.
  cv::Mat line(100, 100, CV_8U, cv::Scalar(0));
  cv::line(line, {10, 50}, {90, 50}, cv::Scalar(255), 1, cv::LINE_8);
  SilhouetteOptions no_dilation;
  no_dilation.dilation_px = 0;
  try {
    extract_silhouette(test::to_image(line), no_dilation);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("degenerate"), std::string::npos) << e.what();
  }
  SilhouetteOptions bad;
  bad.simplify_epsilon_px = 0;
  EXPECT_THROW(extract_silhouette(test::ellipse_mask(), bad), InputError);
}

TEST(Triangulate, QualityBoundsAndExactDomain) {
  for (const Image& mask :
       {test::ellipse_mask(), test::ring_mask(), test::two_blobs_with_specks(), test::bear_mask()}) {
    const Silhouette s = extract_silhouette(mask);
    const Triangulation t = triangulate_silhouette(s, {});
    const RigMesh& m = t.mesh;
    ASSERT_GT(m.triangles.rows(), 100);
    int small_angles = 0;
    for (Eigen::Index f = 0; f < m.triangles.rows(); ++f) {
      EXPECT_GT(signed_area(m.vertices, m.triangles.row(f)), 0.0);
      EXPECT_LE(signed_area(m.vertices, m.triangles.row(f)), 20.0 + 1e-9);
      if (min_angle_deg(m.vertices, m.triangles.row(f)) < 32.5 - 1e-6) ++small_angles;
    }
    // Only triangles at sharp input corners of the outline may stay below the bound.
    EXPECT_LE(small_angles, 4 + static_cast<int>(0.002 * m.triangles.rows()));
    // The mesh covers exactly the outlines minus the holes.
    EXPECT_NEAR(mesh_area(m), outlines_area(s), 1e-6 * outlines_area(s));
    // Rig + skirt tile the skirt box.
    Eigen::MatrixX2d all(m.vertices.rows() + m.skirt_points.rows(), 2);
    all << m.vertices, m.skirt_points;
    double skirt = 0;
    for (Eigen::Index f = 0; f < m.skirt_triangles.rows(); ++f)
      skirt += signed_area(all, m.skirt_triangles.row(f));
    const Eigen::Vector4d b = m.skirt_box;
    EXPECT_NEAR(mesh_area(m) + skirt, (b[2] - b[0]) * (b[3] - b[1]), 1e-6 * (b[2] - b[0]) * (b[3] - b[1]));
  }
}

TEST(Triangulate, MinAngleOptionIsMet) {
  const Silhouette s = extract_silhouette(test::ellipse_mask());
  MeshOptions o;
  o.min_angle_deg = 25;
  o.max_area_px2 = 200;
  const RigMesh m = triangulate_silhouette(s, {}, o).mesh;
  for (Eigen::Index f = 0; f < m.triangles.rows(); ++f) {
    EXPECT_GE(min_angle_deg(m.vertices, m.triangles.row(f)), 25 - 1e-6);
    EXPECT_LE(signed_area(m.vertices, m.triangles.row(f)), 200 + 1e-9);
  }
  const RigMesh dense = triangulate_silhouette(s, {}).mesh;
  EXPECT_GT(dense.triangles.rows(), 5 * m.triangles.rows());
}

TEST(Triangulate, HandlesAreInsertedExactlyOrSnapped) {
  const Silhouette s = extract_silhouette(test::ring_mask());
  const std::vector<Eigen::Vector2d> pts = {{200.3, 110.7}, {300.25, 200.125}, {200.0, 200.0}, {5.0, 5.0}};
  const Triangulation t = triangulate_silhouette(s, pts);
  ASSERT_EQ(t.handle_vertices.size(), 4u);
  for (int k = 0; k < 2; ++k) {
    const Eigen::Vector2d v = t.mesh.vertices.row(t.handle_vertices[k]);
    EXPECT_EQ(v.x(), pts[k].x());
    EXPECT_EQ(v.y(), pts[k].y());
  }
  // In the hole and outside: nearest mesh vertex.
  for (int k = 2; k < 4; ++k) {
    const Eigen::Vector2d v = t.mesh.vertices.row(t.handle_vertices[k]);
    const double d = (v - pts[k]).norm();
    EXPECT_NEAR(
        d, std::sqrt((t.mesh.vertices.rowwise() - pts[k].transpose()).rowwise().squaredNorm().minCoeff()),
        1e-12);
    EXPECT_GT(d, 40.0);
  }
  EXPECT_THROW(triangulate_silhouette(s, {{200, 110}, {200.2, 110.2}}), InputError);
  EXPECT_THROW(triangulate_silhouette(s, {{std::nan(""), 110}}), InputError);
  MeshOptions bad;
  bad.min_angle_deg = 40;
  EXPECT_THROW(triangulate_silhouette(s, {}, bad), InputError);
  bad = {};
  bad.max_area_px2 = 0;
  EXPECT_THROW(triangulate_silhouette(s, {}, bad), InputError);
}

TEST(Triangulate, BearMeshSize) {
  const RigMesh m = triangulate_silhouette(extract_silhouette(test::bear_mask()), {}).mesh;
  std::cout << "bear 400x400: " << m.vertices.rows() << " vertices, " << m.triangles.rows() << " triangles, "
            << m.skirt_triangles.rows() << " skirt triangles\n";
  EXPECT_GT(m.vertices.rows(), 1000);
  EXPECT_LT(m.vertices.rows(), 20000);
}
