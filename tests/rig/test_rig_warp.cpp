// The rig's map φ: skinning at vertices, identity, Jacobians, continuity everywhere, fold-overs.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/core/simd.h"
#include "anamorph/rig/rig.h"
#include "anamorph/rig/rig_warp.h"
#include "rig_test_shapes.h"

using namespace anamorph;

namespace {

// A ring (hole in the middle) with 4 handles; built once for the whole suite.
const Rig& ring_rig() {
  static const Rig rig =
      build_rig(test::ring_mask(), {}, OrbitParams{}, {{200, 100}, {300, 200}, {200, 300}, {100, 200}});
  return rig;
}

Rig posed_ring() {
  Rig rig = ring_rig();
  rig.handles[0].translation = {25, -10};
  rig.handles[0].rotation = 0.4;
  rig.handles[1].translation = {-5, 20};
  rig.handles[2].rotation = -0.3;
  rig.handles[3].translation = {-30, 0};
  return rig;
}

double max_jacobian_norm(const Rig& rig, const RigWarp& warp) {
  double L = 0;
  const Eigen::MatrixX3i& T = warp.all_triangles();
  const Eigen::MatrixX2d& P = warp.rest_points();
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    const Eigen::Vector2d c = (P.row(T(t, 0)) + P.row(T(t, 1)) + P.row(T(t, 2))).transpose() / 3.0;
    Eigen::Matrix2d J;
    warp.map(c, &J);
    L = std::max(L, J.operatorNorm());
  }
  return L;
}

}  // namespace

// The vector level the float paths use follows ANAMORPH_SIMD (CTest runs this suite once per level):
// otherwise the "scalar" and "avx2" runs would silently test the best path again.
TEST(SimdLevel, FollowsTheEnvironment) {
  const char* env = std::getenv("ANAMORPH_SIMD");
  const SimdLevel level = simd_level();
  std::printf("vector level: %s\n", simd_level_name(level));
  if (!env)
    GTEST_SKIP() << "optional: ANAMORPH_SIMD not set: the best level of this CPU (" << simd_level_name(level)
                 << ")";
  if (std::string(env) == "scalar") {
    EXPECT_EQ(level, SimdLevel::kScalar);
  } else if (std::string(env) == "avx2") {
    EXPECT_LE(level, SimdLevel::kAvx2);
  }
}

TEST(RigWarp, MapsVerticesToSkinnedPositions) {
  const Rig rig = posed_ring();
  const RigWarp warp(rig);
  const Eigen::MatrixX2d X = deformed_vertices(rig);
  for (Eigen::Index v = 0; v < X.rows(); ++v) {
    const Eigen::Vector2d p = warp.map(rig.mesh.vertices.row(v).transpose(), nullptr);
    ASSERT_LT((p - X.row(v).transpose()).norm(), 1e-9) << "vertex " << v;
  }
  // Handles move rigidly with their own transform (their weight row is δ).
  for (const RigHandle& h : rig.handles)
    EXPECT_LT((warp.map(h.rest, nullptr) - (h.rest + h.translation)).norm(), 1e-9);
}

TEST(RigWarp, IdentityHandlesGiveIdentity) {
  const Rig& rig = ring_rig();
  const RigWarp warp(rig);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-300.0, 700.0);  // inside, outside, and beyond the skirt box
  for (int k = 0; k < 20000; ++k) {
    const Eigen::Vector2d q(u(rng), u(rng));
    Eigen::Matrix2d J;
    const Eigen::Vector2d p = warp.map(q, &J);
    ASSERT_LT((p - q).norm(), 1e-9) << q.transpose();
    ASSERT_LT((J - Eigen::Matrix2d::Identity()).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(RigWarp, JacobianMatchesFiniteDifferences) {
  const Rig rig = posed_ring();
  const RigWarp warp(rig);
  const Eigen::MatrixX3i& T = warp.all_triangles();
  const Eigen::MatrixX2d& P = warp.rest_points();
  const double h = 1e-4;
  for (Eigen::Index t = 0; t < T.rows(); t += 7) {  // rig and skirt triangles
    const Eigen::Vector2d c = (P.row(T(t, 0)) + P.row(T(t, 1)) + P.row(T(t, 2))).transpose() / 3.0;
    if (warp.locate(c) != t) continue;  // a sliver whose centroid rounds into a neighbour
    Eigen::Matrix2d J, fd;
    warp.map(c, &J);
    for (int d = 0; d < 2; ++d) {
      const Eigen::Vector2d e = Eigen::Vector2d::Unit(d) * h;
      fd.col(d) = (warp.map(c + e, nullptr) - warp.map(c - e, nullptr)) / (2 * h);
    }
    EXPECT_LT((J - fd).cwiseAbs().maxCoeff(), 1e-5 * std::max(1.0, J.norm())) << "triangle " << t;
  }
  // Beyond the box: derivative of φ(p) + (q − p) in the clamped direction is 1.
  const Eigen::Vector2d far(-500, 250);
  Eigen::Matrix2d J, fd;
  warp.map(far, &J);
  for (int d = 0; d < 2; ++d) {
    const Eigen::Vector2d e = Eigen::Vector2d::Unit(d) * h;
    fd.col(d) = (warp.map(far + e, nullptr) - warp.map(far - e, nullptr)) / (2 * h);
  }
  EXPECT_LT((J - fd).cwiseAbs().maxCoeff(), 1e-5);
}

TEST(RigWarp, ContinuousAcrossBoundaryHolesAndBox) {
  const Rig rig = posed_ring();
  const RigWarp warp(rig);
  const double L = max_jacobian_norm(rig, warp);  // Lipschitz bound of the continuous PL map
  ASSERT_LT(L, 50.0) << "the bound must stay tight enough to catch a jump";
  std::cout << "max |Dphi| = " << L << "\n";
  const double step = 1e-3;
  // Lines through the hole, across the outer boundary, along a diagonal, and out past the skirt box.
  const std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> lines = {{{-250, 200.3}, {650, 200.3}},
                                                                          {{200.7, -250}, {200.7, 650}},
                                                                          {{-250, -240}, {640, 650}},
                                                                          {{60, 330}, {345, 72}}};
  for (const auto& [a, b] : lines) {
    const int n = static_cast<int>((b - a).norm() / step);
    Eigen::Vector2d prev = warp.map(a, nullptr);
    double worst = 0;
    for (int k = 1; k <= n; ++k) {
      const Eigen::Vector2d q = a + (b - a) * (static_cast<double>(k) / n);
      const Eigen::Vector2d p = warp.map(q, nullptr);
      worst = std::max(worst, (p - prev).norm());
      prev = p;
    }
    EXPECT_LE(worst, 1.01 * L * (b - a).norm() / n + 1e-9)
        << "jump along " << a.transpose() << " → " << b.transpose();
  }
  // Far away φ is a translation.
  const Eigen::Vector2d q(-1000, -900);
  EXPECT_LT(((warp.map(q, nullptr) - q) -
             (warp.map(q + Eigen::Vector2d(-50, -70), nullptr) - q - Eigen::Vector2d(-50, -70)))
                .norm(),
            1e-9);
}

TEST(RigWarp, BatchEqualsSingle) {
  const Rig rig = posed_ring();
  RigWarpOptions o;
  const RigWarp warp(rig, o);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-50.0, 450.0);
  const size_t n = 300000;  // big enough for the parallel path
  std::vector<double> q(2 * n), out(2 * n), jac(4 * n);
  for (double& v : q) v = u(rng);
  warp.map_batch(q.data(), n, out.data(), jac.data());
  for (size_t i = 0; i < n; i += 97) {
    Eigen::Matrix2d J;
    const Eigen::Vector2d p = warp.map({q[2 * i], q[2 * i + 1]}, &J);
    ASSERT_EQ(p.x(), out[2 * i]);
    ASSERT_EQ(p.y(), out[2 * i + 1]);
    ASSERT_EQ(J(0, 1), jac[4 * i + 1]);
    ASSERT_EQ(J(1, 0), jac[4 * i + 2]);
  }
  EXPECT_LT(warp.mean_candidates(), 4.0);
}

// The float structure-of-arrays path (what the field uses) is the same map as the double one, inside
// the mesh, in its hole, in the skirt, beyond the box, on vertices and edges, and for NaN.
TEST(RigWarp, FloatDisplacementsMatchTheDoubleMap) {
  const Rig rig = posed_ring();
  const RigWarp warp(rig);
  std::mt19937 rng(8);
  std::uniform_real_distribution<float> u(-400.f, 800.f), v(0.f, 400.f);
  std::vector<float> qx, qy;
  for (int i = 0; i < 20000; ++i) {
    qx.push_back(i % 2 ? u(rng) : v(rng));
    qy.push_back(i % 2 ? u(rng) : v(rng));
  }
  for (Eigen::Index k = 0; k < warp.rest_points().rows(); ++k) {  // exactly on vertices
    qx.push_back(static_cast<float>(warp.rest_points()(k, 0)));
    qy.push_back(static_cast<float>(warp.rest_points()(k, 1)));
  }
  qx.push_back(std::numeric_limits<float>::quiet_NaN());
  qy.push_back(100.f);
  const size_t n = qx.size(), stride = n + 5;
  std::vector<float> dx(n), dy(n), jac(4 * stride);
  warp.displacement_batch(qx.data(), qy.data(), n, dx.data(), dy.data(), jac.data(), stride);
  double worst = 0, worst_j = 0;
  for (size_t i = 0; i + 1 < n; ++i) {
    Eigen::Matrix2d J;
    const Eigen::Vector2d q(qx[i], qy[i]);
    const Eigen::Vector2d d = warp.map(q, &J) - q;
    worst = std::max(worst, (d - Eigen::Vector2d(dx[i], dy[i])).norm());
    // On an edge or a vertex either neighbour's A is right; compare where the point is inside.
    const Eigen::Vector2d e(1e-3, 0.7e-3);
    Eigen::Matrix2d Ja, Jb;
    warp.map(q + e, &Ja);
    warp.map(q - e, &Jb);
    if ((Ja - Jb).norm() > 1e-9) continue;
    const Eigen::Matrix2d got{{jac[i], jac[stride + i]}, {jac[2 * stride + i], jac[3 * stride + i]}};
    worst_j = std::max(worst_j, (got - J).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 2e-3);  // px; float positions of up to 800 px
  EXPECT_LT(worst_j, 1e-4);
  EXPECT_TRUE(std::isfinite(dx[n - 1]) && std::isfinite(dy[n - 1]));  // NaN: defined, no crash
}

// Around the vertices (cells with three or more candidates, where the float path reads the 0.25-px
// sub-cell words) the float path is the same map as the double one too.
TEST(RigWarp, FloatDisplacementsMatchNearVertices) {
  const Rig rig = posed_ring();
  const RigWarp warp(rig);
  std::mt19937 rng(12);
  std::uniform_real_distribution<float> u(-1.2f, 1.2f);
  std::vector<float> qx, qy;
  for (Eigen::Index k = 0; k < warp.rest_points().rows(); ++k)
    for (int r = 0; r < 24; ++r) {
      qx.push_back(static_cast<float>(warp.rest_points()(k, 0)) + u(rng));
      qy.push_back(static_cast<float>(warp.rest_points()(k, 1)) + u(rng));
    }
  const size_t n = qx.size();
  std::vector<float> dx(n), dy(n), jac(4 * n);
  warp.displacement_batch(qx.data(), qy.data(), n, dx.data(), dy.data(), jac.data(), n);
  double worst = 0, worst_j = 0;
  size_t compared = 0;
  for (size_t i = 0; i < n; ++i) {
    Eigen::Matrix2d J, Ja, Jb;
    const Eigen::Vector2d q(qx[i], qy[i]);
    worst = std::max(worst, (warp.map(q, &J) - q - Eigen::Vector2d(dx[i], dy[i])).norm());
    const Eigen::Vector2d e(1e-3, 0.7e-3);
    warp.map(q + e, &Ja);
    warp.map(q - e, &Jb);
    if ((Ja - Jb).norm() > 1e-9) continue;  // on an edge: either side's A is right
    ++compared;
    const Eigen::Matrix2d got{{jac[i], jac[n + i]}, {jac[2 * n + i], jac[3 * n + i]}};
    worst_j = std::max(worst_j, (got - J).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(compared, n / 2);
  EXPECT_LT(worst, 2e-3);
  EXPECT_LT(worst_j, 1e-4);
}

// The compact tables and the general (CSR) ones give the same map, on both paths.
TEST(RigWarp, CompactAndGeneralTablesAgree) {
  const Rig rig = posed_ring();
  RigWarpOptions general;
  general.compact_tables = false;
  const RigWarp a(rig), b(rig, general);
  EXPECT_LT(a.memory_bytes(), b.memory_bytes());
  EXPECT_DOUBLE_EQ(a.mean_candidates(), b.mean_candidates());
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(-300.f, 700.f);
  const size_t n = 5000;
  std::vector<float> qx(n), qy(n), dxa(n), dya(n), ja(4 * n), dxb(n), dyb(n), jb(4 * n);
  for (size_t i = 0; i < n; ++i) qx[i] = u(rng), qy[i] = u(rng);
  a.displacement_batch(qx.data(), qy.data(), n, dxa.data(), dya.data(), ja.data(), n);
  b.displacement_batch(qx.data(), qy.data(), n, dxb.data(), dyb.data(), jb.data(), n);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d q(qx[i], qy[i]);
    Eigen::Matrix2d Ja, Jb;
    EXPECT_EQ(a.map(q, &Ja), b.map(q, &Jb));
    EXPECT_EQ(a.locate(q), b.locate(q));
    EXPECT_NEAR(dxa[i], dxb[i], 2e-3);  // float path vs double map
    EXPECT_NEAR(dya[i], dyb[i], 2e-3);
  }
  // A copy keeps working (its tables are its own, aligned).
  const RigWarp c = a;
  std::vector<float> dxc(n), dyc(n);
  c.displacement_batch(qx.data(), qy.data(), n, dxc.data(), dyc.data(), nullptr, n);
  EXPECT_EQ(dxc, dxa);
}

TEST(RigWarp, FoldOversAreReported) {
  Rig rig = ring_rig();
  EXPECT_TRUE(folded_triangles(rig).empty());
  rig.handles[0].translation = {0, 260};  // drag the top through the bottom
  const std::vector<int> folded = folded_triangles(rig);
  ASSERT_FALSE(folded.empty());
  const RigWarp warp(rig);
  for (int t : folded) {
    const Eigen::RowVector3i tri = rig.mesh.triangles.row(t);
    const Eigen::Vector2d c =
        (rig.mesh.vertices.row(tri[0]) + rig.mesh.vertices.row(tri[1]) + rig.mesh.vertices.row(tri[2]))
            .transpose() /
        3.0;
    Eigen::Matrix2d J;
    warp.map(c, &J);
    EXPECT_LE(J.determinant(), 1e-9);
  }
  // Every non-folded triangle has a positive Jacobian.
  std::vector<bool> is_folded(static_cast<size_t>(rig.mesh.triangles.rows()), false);
  for (int t : folded) is_folded[static_cast<size_t>(t)] = true;
  for (Eigen::Index t = 0; t < rig.mesh.triangles.rows(); t += 5) {
    if (is_folded[static_cast<size_t>(t)]) continue;
    const Eigen::RowVector3i tri = rig.mesh.triangles.row(t);
    const Eigen::Vector2d c =
        (rig.mesh.vertices.row(tri[0]) + rig.mesh.vertices.row(tri[1]) + rig.mesh.vertices.row(tri[2]))
            .transpose() /
        3.0;
    if (warp.locate(c) != t) continue;
    Eigen::Matrix2d J;
    warp.map(c, &J);
    EXPECT_GT(J.determinant(), 0.0);
  }
}

TEST(RigWarp, RejectsBadOptionsAndMismatchedPose) {
  RigWarpOptions o;
  o.cell_px = 0;
  EXPECT_THROW(RigWarp(ring_rig(), o), InputError);
  RigWarp warp(ring_rig());
  Rig other = build_rig(test::ellipse_mask(), {}, OrbitParams{}, {{200, 200}});
  EXPECT_THROW(warp.set_pose(other), InputError);
}

// Points far beyond the location grid (1e16 px, NaN) and rigs whose points reach far outside the
// box: the grid cell is found by clamping before the conversion to int (the fuzzer's rig finding was
// a float-to-int overflow there, undefined behaviour that UBSan reports in the sanitizer run).
TEST(RigWarp, FarPointsAndFarVerticesStayInTheGrid) {
  const Rig rig = posed_ring();
  const RigWarp warp(rig);
  for (const Eigen::Vector2d& q :
       {Eigen::Vector2d(2.5e16, 100.0), Eigen::Vector2d(-3e18, -7e17), Eigen::Vector2d(120.0, 1e300)}) {
    Eigen::Matrix2d J;
    const Eigen::Vector2d p = warp.map(q, &J);
    EXPECT_TRUE(p.allFinite() && J.allFinite()) << q.transpose();
  }
  // A rig vertex pushed 2.5e16 px away (refused by validate_rig when read from a file, but RigWarp is
  // also built from rigs in memory): building the tables must not overflow either.
  Rig far = rig;
  far.mesh.vertices(1, 1) = 2.5e16;
  EXPECT_THROW(validate_rig(far, "test"), FormatError);
  const RigWarp far_warp(far);
  Eigen::Matrix2d J;
  EXPECT_TRUE(far_warp.map(Eigen::Vector2d(200, 200), &J).allFinite());
}
