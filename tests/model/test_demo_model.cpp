// The procedural demo bunny: closed parts, size and frame, splats on the visible surface with the
// surface's orientation, per-part colours, view-dependent SH, determinism, feature points.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

#include "anamorph/core/error.h"
#include "anamorph/model/demo_edits.h"
#include "anamorph/model/demo_model.h"

using namespace anamorph;

namespace {

float max_edge_length(const TriMesh& m) {
  float e = 0.f;
  for (Eigen::Index f = 0; f < m.faces.rows(); ++f)
    for (int j = 0; j < 3; ++j)
      e = std::max(e, (m.vertices.row(m.faces(f, j)) - m.vertices.row(m.faces(f, (j + 1) % 3))).norm());
  return e;
}

Eigen::Index nearest_vertex(const TriMesh& m, const Eigen::Vector3f& p, float* dist) {
  Eigen::Index best = 0;
  float bd = std::numeric_limits<float>::max();
  for (Eigen::Index v = 0; v < m.vertices.rows(); ++v) {
    const float d = (m.vertices.row(v).transpose() - p).squaredNorm();
    if (d < bd) bd = d, best = v;
  }
  *dist = std::sqrt(bd);
  return best;
}

// Largest signed distance to the face planes of a convex closed mesh: < 0 inside, ≈ 0 on it.
float max_plane_distance(const TriMesh& m, const Eigen::Vector3f& p) {
  float d = -std::numeric_limits<float>::max();
  for (Eigen::Index f = 0; f < m.faces.rows(); ++f) {
    const Eigen::Vector3f a = m.vertices.row(m.faces(f, 0)), b = m.vertices.row(m.faces(f, 1)),
                          c = m.vertices.row(m.faces(f, 2));
    d = std::max(d, (p - a).dot((b - a).cross(c - a).normalized()));
  }
  return d;
}

DemoOptions small(uint64_t seed = 1) {
  DemoOptions o;
  o.splat_count = 30000;
  o.seed = seed;
  return o;
}

}  // namespace

TEST(DemoModel, EveryPartIsClosedAndOutwardOriented) {
  const auto parts = make_demo_parts();
  ASSERT_GE(parts.size(), 12u);
  std::set<std::string> names;
  for (const TriMesh& p : parts) {
    names.insert(p.name);
    // Each directed edge exactly once and its reverse exactly once: closed, manifold, consistently
    // oriented.
    std::map<std::pair<int, int>, int> directed;
    for (Eigen::Index f = 0; f < p.faces.rows(); ++f)
      for (int j = 0; j < 3; ++j) ++directed[{p.faces(f, j), p.faces(f, (j + 1) % 3)}];
    int bad = 0;
    for (const auto& [e, count] : directed) bad += count != 1 || directed.count({e.second, e.first}) != 1;
    EXPECT_EQ(bad, 0) << p.name << ": edges not shared by exactly two triangles";
    double volume = 0;
    for (Eigen::Index f = 0; f < p.faces.rows(); ++f) {
      const Eigen::Vector3d a = p.vertices.row(p.faces(f, 0)).cast<double>(),
                            b = p.vertices.row(p.faces(f, 1)).cast<double>(),
                            c = p.vertices.row(p.faces(f, 2)).cast<double>();
      volume += a.dot(b.cross(c)) / 6.0;
    }
    EXPECT_GT(volume, 0.0) << p.name << " is inside out";
    ASSERT_EQ(p.normals.rows(), p.vertices.rows());
    ASSERT_EQ(p.colors.rows(), p.vertices.rows());
    const Eigen::Vector3f centroid = p.vertices.colwise().mean();
    int inward = 0;
    for (Eigen::Index v = 0; v < p.vertices.rows(); ++v)
      inward += p.normals.row(v).dot(p.vertices.row(v) - centroid.transpose()) <= 0.f;
    EXPECT_EQ(inward, 0) << p.name << ": normals pointing inwards";
  }
  EXPECT_EQ(names.size(), parts.size()) << "part names are unique";
  for (const char* n :
       {"head", "body", "nose", "left_ear", "right_ear", "left_eye", "left_arm", "right_leg", "tail"})
    EXPECT_TRUE(names.count(n)) << n;
  const TriMesh all = make_demo_mesh();
  size_t nf = 0;
  for (const TriMesh& p : parts) nf += static_cast<size_t>(p.faces.rows());
  EXPECT_EQ(static_cast<size_t>(all.faces.rows()), nf);
  EXPECT_LT(make_demo_mesh({.mesh_resolution = 16}).faces.rows() * 5, all.faces.rows());
}

TEST(DemoModel, TwoUnitsTallCentredFacingPlusZ) {
  const TriMesh m = make_demo_mesh({.mesh_resolution = 128});
  const Eigen::Vector3f lo = m.vertices.colwise().minCoeff(), hi = m.vertices.colwise().maxCoeff();
  EXPECT_NEAR(hi.y() - lo.y(), 2.f, 0.01f);
  EXPECT_NEAR(lo.y(), -1.f, 0.01f);
  EXPECT_NEAR(hi.y(), 1.f, 0.01f);
  EXPECT_LT((0.5f * (lo + hi)).norm(), 0.01f);
  EXPECT_LT(hi.x() - lo.x(), 2.f);
  EXPECT_NEAR(lo.x(), -hi.x(), 1e-4f) << "symmetric left/right";
  // Facing +Z: the nose is the front-most point, the tail the back-most.
  const FeaturePoint nose = demo_feature_point("nose_tip"), tail = demo_feature_point("tail");
  EXPECT_NEAR(nose.position.z(), hi.z(), 2e-3f);
  EXPECT_NEAR(tail.position.z(), lo.z(), 2e-3f);
  EXPECT_GT(nose.normal.z(), 0.99f);
  const FeaturePoint ear = demo_feature_point("left_ear_tip");
  EXPECT_NEAR(ear.position.y(), hi.y(), 2e-3f);
  EXPECT_GT(ear.position.x(), 0.f) << "the bunny's left is +X";
  EXPECT_LT(demo_feature_point("right_ear_tip").position.x(), 0.f);
  EXPECT_GT(demo_feature_point("left_hand").position.x(), 0.3f);
  EXPECT_LT(demo_feature_point("right_hand").position.x(), -0.3f);
}

TEST(DemoModel, FeaturePointsLieOnTheSurface) {
  const TriMesh m = make_demo_mesh();
  const float edge = max_edge_length(m);
  const auto points = demo_feature_points();
  std::set<std::string> names;
  for (const FeaturePoint& f : points) {
    names.insert(f.name);
    float d = 0;
    const Eigen::Index v = nearest_vertex(m, f.position, &d);
    EXPECT_LT(d, edge) << f.name;
    EXPECT_NEAR(f.normal.norm(), 1.f, 1e-5f) << f.name;
    EXPECT_GT(f.normal.dot(m.normals.row(v)), 0.8f) << f.name;
  }
  EXPECT_EQ(names.size(), points.size());
  for (const char* n : {"nose_tip", "left_ear_tip", "right_ear_tip", "left_hand", "right_hand"})
    EXPECT_TRUE(names.count(n)) << n;
  EXPECT_THROW(demo_feature_point("left_wing"), InputError);
}

TEST(DemoModel, SplatsAreDeterministicAndExactInCount) {
  const SplatCloud a = make_demo_splats(small(7)), b = make_demo_splats(small(7)),
                   c = make_demo_splats(small(8));
  ASSERT_EQ(a.size(), 30000u);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.rotations, b.rotations);
  EXPECT_EQ(a.sh_rest, b.sh_rest);
  EXPECT_EQ(a.sh_dc, b.sh_dc);
  EXPECT_EQ(c.size(), 30000u);
  EXPECT_FALSE(a.positions == c.positions) << "another seed gives other samples";
  EXPECT_EQ(make_demo_splats({.splat_count = 1}).size(), 1u);
  EXPECT_TRUE(a.positions.allFinite() && a.rotations.allFinite() && a.log_scales.allFinite() &&
              a.sh_rest.allFinite());
}

TEST(DemoModel, SplatsLieOnTheVisibleSurfaceWithItsOrientation) {
  const SplatCloud s = make_demo_splats(small());
  const TriMesh m = make_demo_mesh();
  const auto parts = make_demo_parts();
  const float edge = max_edge_length(m);
  int misaligned = 0, inside = 0, checked = 0;
  double dot_sum = 0;
  for (size_t i = 0; i < s.size(); i += 37, ++checked) {
    const Eigen::Vector3f p = s.positions.row(static_cast<Eigen::Index>(i));
    float d = 0;
    nearest_vertex(m, p, &d);
    EXPECT_LT(d, edge) << "splat " << i << " is off the surface";
    // Its own part: the one whose surface it is nearest to (all parts are convex). On the outer
    // surface: inside none of the parts.
    size_t own = 0;
    float own_d = std::numeric_limits<float>::max();
    for (size_t k = 0; k < parts.size(); ++k) {
      const float pd = max_plane_distance(parts[k], p);
      inside += pd < -1e-5f;
      if (std::abs(pd) < own_d) own_d = std::abs(pd), own = k;
    }
    const Eigen::Index v = nearest_vertex(parts[own], p, &d);
    // Thinnest axis of the splat = the disc's normal.
    const Eigen::Vector3f sc = s.scale(i);
    int k = 0;
    sc.minCoeff(&k);
    EXPECT_LT(sc[k], 0.1f * sc.maxCoeff()) << "flat disc";
    const Eigen::Vector3f axis = s.unit_rotation(i).toRotationMatrix().col(k);
    const float dot = axis.dot(parts[own].normals.row(v));
    dot_sum += dot;
    misaligned += dot < 0.9f;
  }
  EXPECT_EQ(inside, 0) << "splats hidden inside another part";
  EXPECT_LE(misaligned, checked / 100)
      << "of " << checked;  // right at part junctions the own part is ambiguous
  EXPECT_GT(dot_sum / checked, 0.98);
  // Tangent scale ≈ spacing: a disc per (2σ)² of surface at most a few times over.
  const float sigma = s.scale(0).maxCoeff();
  EXPECT_GT(sigma, 0.002f);
  EXPECT_LT(sigma, 0.05f);
  EXPECT_GT(s.opacity(0), 0.9f);
}

TEST(DemoModel, PartsHaveTheirColoursAndTheNoseIsGlossy) {
  const SplatCloud s = make_demo_splats(small());
  ASSERT_EQ(s.sh_degree, 3);
  ASSERT_EQ(s.sh_rest.cols(), 45);
  const Eigen::Vector3f nose_tip = demo_feature_point("nose_tip").position;
  const Eigen::Vector3f head_top = demo_feature_point("head_top").position;
  const Eigen::Vector3f front = -Eigen::Vector3f::UnitZ();  // camera on +Z looking at the bunny
  Eigen::Vector3f nose_dc = Eigen::Vector3f::Zero(), fur_dc = Eigen::Vector3f::Zero();
  int nose_n = 0, fur_n = 0;
  size_t a_nose = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    const Eigen::Vector3f p = s.positions.row(static_cast<Eigen::Index>(i));
    if ((p - nose_tip).norm() < 0.015f)
      nose_dc += s.sh_dc.row(static_cast<Eigen::Index>(i)).transpose(), ++nose_n, a_nose = i;
    if ((p - head_top).norm() < 0.03f)
      fur_dc += s.sh_dc.row(static_cast<Eigen::Index>(i)).transpose(), ++fur_n;
  }
  ASSERT_GT(nose_n, 0);
  ASSERT_GT(fur_n, 0);
  const Eigen::Vector3f nose_rgb = (nose_dc / nose_n) * kShC0 + Eigen::Vector3f::Constant(0.5f);
  const Eigen::Vector3f fur_rgb = (fur_dc / fur_n) * kShC0 + Eigen::Vector3f::Constant(0.5f);
  EXPECT_GT((nose_rgb - fur_rgb).norm(), 0.3f) << nose_rgb.transpose() << " vs " << fur_rgb.transpose();
  EXPECT_GT(nose_rgb.x(), nose_rgb.y()) << "the nose is pink";
  // Degree-3 coefficients are present and not zero.
  EXPECT_GT(s.sh_rest.rightCols(21).cwiseAbs().maxCoeff(), 1e-3f);
  EXPECT_GT(s.sh_rest.leftCols(9).cwiseAbs().maxCoeff(), 1e-3f);
  // View-dependent: the nose tip seen head-on is brighter than seen at a grazing angle.
  const Eigen::Vector3f head_on = s.color(a_nose, front);
  const Eigen::Vector3f grazing = s.color(a_nose, Eigen::Vector3f(1.f, 0.f, -0.05f).normalized());
  EXPECT_GT(head_on.sum(), grazing.sum() + 0.1f) << head_on.transpose() << " vs " << grazing.transpose();
  // Degree 0 has no view dependence at all.
  const SplatCloud flat = make_demo_splats({.splat_count = 1000, .sh_degree = 0});
  EXPECT_EQ(flat.sh_degree, 0);
  EXPECT_EQ(flat.sh_rest.cols(), 0);
}

TEST(DemoModel, ModelAndOptionChecks) {
  const Model ms = make_demo_model(true, {.splat_count = 500});
  EXPECT_TRUE(ms.has_splats());
  EXPECT_FALSE(ms.has_meshes());
  const Model mm = make_demo_model(false);
  EXPECT_TRUE(mm.has_meshes());
  EXPECT_FALSE(mm.has_splats());
  EXPECT_NEAR(mm.bounds().center().norm(), 0.f, 0.02f);
  EXPECT_THROW(make_demo_mesh({.mesh_resolution = 2}), InputError);
  EXPECT_THROW(make_demo_splats({.splat_count = 0}), InputError);
  EXPECT_THROW(make_demo_splats({.sh_degree = 4}), InputError);
}

// The demo's bundled edits (`anamorph demo`, and the field tests built on them) name feature points
// that exist, and each layer both moves something and pins something (else BBW has nothing to hold).
TEST(DemoModel, BundledEditsNameKnownFeaturesAndPinTheRest) {
  ASSERT_EQ(demo_edits().size(), 3u);
  std::set<std::string> names;
  for (const DemoEdit& e : demo_edits()) {
    EXPECT_TRUE(names.insert(e.name).second) << "two layers named " << e.name;
    EXPECT_GT(e.width_deg, 0.0) << e.name;
    int moving = 0, pinned = 0;
    for (const DemoHandleEdit& h : e.handles) {
      EXPECT_NO_THROW(demo_feature_point(h.feature)) << e.name << ": " << h.feature;
      (h.dx != 0.0 || h.dy != 0.0 ? moving : pinned) += 1;
    }
    EXPECT_GE(moving, 1) << e.name;
    EXPECT_GE(pinned, 2) << e.name;
  }
}
