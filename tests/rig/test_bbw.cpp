// Bounded biharmonic weights: the assembly of L, M and Q against their formulas, weight properties,
// KKT optimality and agreement with an independent dense QP on an independently built Q.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <random>
#include <tuple>

#include "anamorph/core/error.h"
#include "anamorph/rig/bbw.h"
#include "anamorph/rig/rig.h"
#include "anamorph/rig/triangulate.h"
#include "rig_test_shapes.h"

using namespace anamorph;

namespace {

RigMesh small_mesh(std::vector<Eigen::Vector2d> handles, std::vector<int>* hv) {
  cv::Mat m(60, 80, CV_8U, cv::Scalar(0));
  test::ellipse(m, 40, 30, 30, 18, 10);
  MeshOptions o;
  o.max_area_px2 = 10;
  Triangulation t = triangulate_silhouette(extract_silhouette(test::to_image(m)), handles, o);
  *hv = t.handle_vertices;
  return t.mesh;
}

// Textbook primal active-set method (Nocedal & Wright 16.3) on the dense problem, one constraint change
// per iteration: min ½ wᵀQw, lo ≤ w ≤ hi on free variables, w fixed elsewhere.
Eigen::VectorXd dense_qp(const Eigen::MatrixXd& Q, const std::vector<bool>& fixed,
                         const Eigen::VectorXd& fixed_val) {
  const int n = static_cast<int>(Q.rows());
  Eigen::VectorXd w = Eigen::VectorXd::Zero(n);
  std::vector<int> work(n, 0);  // 0 free, 1 at lower, 2 at upper, 3 fixed
  for (int i = 0; i < n; ++i) {
    if (fixed[i]) {
      w[i] = fixed_val[i];
      work[i] = 3;
    } else {
      work[i] = 1;  // start feasible at w = 0 with every lower bound in the working set
    }
  }
  for (int it = 0; it < 100 * n; ++it) {
    std::vector<int> F;
    for (int i = 0; i < n; ++i)
      if (work[i] == 0) F.push_back(i);
    Eigen::VectorXd target = w;
    if (!F.empty()) {
      const int nf = static_cast<int>(F.size());
      Eigen::MatrixXd A(nf, nf);
      Eigen::VectorXd b(nf);
      for (int a = 0; a < nf; ++a) {
        b[a] = 0;
        for (int j = 0; j < n; ++j)
          if (work[j] != 0) b[a] -= Q(F[a], j) * w[j];
        for (int c = 0; c < nf; ++c) A(a, c) = Q(F[a], F[c]);
      }
      const Eigen::VectorXd x = A.ldlt().solve(b);
      for (int a = 0; a < nf; ++a) target[F[a]] = x[a];
    }
    const Eigen::VectorXd p = target - w;
    if (p.cwiseAbs().maxCoeff() < 1e-13) {
      const Eigen::VectorXd g = Q * w;
      int worst = -1;
      double most = -1e-13 * Q.diagonal().maxCoeff();
      for (int i = 0; i < n; ++i) {
        const double lambda = work[i] == 1 ? g[i] : work[i] == 2 ? -g[i] : 0.0;
        if (lambda < most) {
          most = lambda;
          worst = i;
        }
      }
      if (worst < 0) return w;
      work[worst] = 0;
      continue;
    }
    double alpha = 1.0;
    int block = -1, bound = 0;
    for (int i = 0; i < n; ++i) {
      if (work[i] != 0) continue;
      if (p[i] < 0 && w[i] + p[i] < 0) {
        const double a = -w[i] / p[i];
        if (a < alpha) alpha = a, block = i, bound = 1;
      } else if (p[i] > 0 && w[i] + p[i] > 1) {
        const double a = (1 - w[i]) / p[i];
        if (a < alpha) alpha = a, block = i, bound = 2;
      }
    }
    w += alpha * p;
    if (block >= 0) {
      work[block] = bound;
      w[block] = bound == 1 ? 0.0 : 1.0;
    }
  }
  ADD_FAILURE() << "dense QP did not converge";
  return w;
}

void expect_weight_properties(const Eigen::MatrixXd& W, const std::vector<int>& hv) {
  EXPECT_GE(W.minCoeff(), 0.0);
  EXPECT_LE(W.maxCoeff(), 1.0);
  for (Eigen::Index i = 0; i < W.rows(); ++i) EXPECT_NEAR(W.row(i).sum(), 1.0, 1e-12) << "row " << i;
  for (size_t j = 0; j < hv.size(); ++j)
    for (size_t k = 0; k < hv.size(); ++k)
      EXPECT_EQ(W(hv[j], static_cast<Eigen::Index>(k)), j == k ? 1.0 : 0.0);
}

// The discretisation written from its formulas, densely and with angles (not the solver's dot/area
// form): L_ij = −½ Σ cot θ over the angles θ opposite edge (i, j), L_ii = −Σ_j L_ij; M_ii = ⅓ of
// the incident triangles' areas; Q = L M⁻¹ L.
struct DenseReference {
  Eigen::MatrixXd L, Q;
  Eigen::VectorXd mass;
};
DenseReference dense_reference(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F) {
  const Eigen::Index n = V.rows();
  DenseReference r{Eigen::MatrixXd::Zero(n, n), Eigen::MatrixXd(), Eigen::VectorXd::Zero(n)};
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int o = F(f, k), i = F(f, (k + 1) % 3), j = F(f, (k + 2) % 3);
      const Eigen::Vector2d a = V.row(i) - V.row(o), b = V.row(j) - V.row(o);
      const double theta = std::atan2(std::abs(a.x() * b.y() - a.y() * b.x()), a.dot(b));
      const double w = 0.5 / std::tan(theta);
      r.L(i, j) -= w;
      r.L(j, i) -= w;
      r.L(i, i) += w;
      r.L(j, j) += w;
      r.mass[o] += 0.5 * std::abs(a.x() * b.y() - a.y() * b.x()) / 3.0;
    }
  r.Q = r.L * r.mass.cwiseInverse().asDiagonal() * r.L;
  return r;
}

// A flat mesh and which of its vertices are interior (not on a boundary edge).
struct FlatMesh {
  Eigen::MatrixX2d V;
  Eigen::MatrixX3i F;
  std::vector<bool> interior;
};

std::vector<bool> interior_vertices(const Eigen::MatrixX3i& F, Eigen::Index n) {
  std::map<std::pair<int, int>, int> edges;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      ++edges[{std::min(a, b), std::max(a, b)}];
    }
  std::vector<bool> in(static_cast<size_t>(n), true);
  for (const auto& [e, count] : edges)
    if (count == 1) in[static_cast<size_t>(e.first)] = in[static_cast<size_t>(e.second)] = false;
  return in;
}

// An nx × ny-cell grid over [0, w] × [0, h]: interior vertices jittered by up to 0.3 cells (the quads
// stay convex), each quad cut along a random diagonal. Its area is w·h exactly.
FlatMesh jittered_grid(int nx, int ny, double w, double h, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  FlatMesh m;
  m.V.resize((nx + 1) * (ny + 1), 2);
  for (int y = 0; y <= ny; ++y)
    for (int x = 0; x <= nx; ++x) {
      const bool inner = x > 0 && x < nx && y > 0 && y < ny;
      m.V.row(y * (nx + 1) + x) << (x + (inner ? u(rng) : 0.0)) * w / nx,
          (y + (inner ? u(rng) : 0.0)) * h / ny;
    }
  m.F.resize(2 * nx * ny, 3);
  int t = 0;
  for (int y = 0; y < ny; ++y)
    for (int x = 0; x < nx; ++x) {
      const int a = y * (nx + 1) + x, b = a + 1, c = a + nx + 1, d = c + 1;
      if (rng() & 1) {
        m.F.row(t++) << a, b, d;
        m.F.row(t++) << a, d, c;
      } else {
        m.F.row(t++) << a, b, c;
        m.F.row(t++) << b, d, c;
      }
    }
  m.interior = interior_vertices(m.F, m.V.rows());
  return m;
}

// The rig's own kind of mesh: a refined triangulation of an ellipse silhouette.
FlatMesh ellipse_mesh(double ax, double ay, double angle_deg, double max_area) {
  cv::Mat img(80, 100, CV_8U, cv::Scalar(0));
  test::ellipse(img, 50, 40, ax, ay, angle_deg);
  MeshOptions o;
  o.max_area_px2 = max_area;
  const Triangulation t = triangulate_silhouette(extract_silhouette(test::to_image(img)), {}, o);
  FlatMesh m{t.mesh.vertices, t.mesh.triangles, {}};
  m.interior = interior_vertices(m.F, m.V.rows());
  return m;
}

double triangle_area_sum(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F) {
  double s = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector2d a = V.row(F(f, 1)) - V.row(F(f, 0)), b = V.row(F(f, 2)) - V.row(F(f, 0));
    s += 0.5 * std::abs(a.x() * b.y() - a.y() * b.x());
  }
  return s;
}

}  // namespace

// L·1 = 0 everywhere; L·(linear function) = 0 at interior vertices (the cotangent Laplacian is exact
// for linear functions) but not on the boundary; uᵀLu = ∫|∇u|² = area for u = x (pins the ½ of the
// cotangent weights, which the two null-space properties cannot see); L and M equal the formulas.
TEST(BbwAssembly, LaplacianAnnihilatesConstantsAndLinearFunctionsInside) {
  std::vector<std::pair<FlatMesh, double>> meshes;  // mesh and its area
  for (unsigned seed : {1u, 2u, 3u})
    meshes.emplace_back(jittered_grid(9 + seed, 7, 90.0, 50.0 + 10 * seed, seed), 90.0 * (50.0 + 10 * seed));
  for (const auto& [ax, ay, ang] : {std::tuple{40.0, 25.0, 10.0}, {30.0, 30.0, 0.0}, {45.0, 12.0, -35.0}}) {
    FlatMesh m = ellipse_mesh(ax, ay, ang, 8.0);
    const double area = triangle_area_sum(m.V, m.F);
    meshes.emplace_back(std::move(m), area);
  }
  std::mt19937 rng(7);
  std::normal_distribution<double> g;
  for (size_t k = 0; k < meshes.size(); ++k) {
    const FlatMesh& m = meshes[k].first;
    const double area = meshes[k].second;
    const BiharmonicSystem sys = assemble_biharmonic(m.V, m.F);
    const Eigen::Index n = m.V.rows();
    ASSERT_EQ(sys.L.rows(), n);
    const double scale = Eigen::MatrixXd(sys.L).diagonal().maxCoeff();
    EXPECT_LT((sys.L * Eigen::VectorXd::Ones(n)).cwiseAbs().maxCoeff(), 1e-12 * scale) << "mesh " << k;
    int inner = 0;
    double boundary_max = 0;
    for (int trial = 0; trial < 3; ++trial) {
      const double a = g(rng), b = g(rng), c = g(rng);
      const Eigen::VectorXd u = a * m.V.col(0) + b * m.V.col(1) + c * Eigen::VectorXd::Ones(n);
      const Eigen::VectorXd lu = sys.L * u;
      for (Eigen::Index i = 0; i < n; ++i)
        if (m.interior[static_cast<size_t>(i)]) {
          EXPECT_NEAR(lu[i], 0.0, 1e-10 * scale * 100) << "mesh " << k << " vertex " << i;
          ++inner;
        } else {
          boundary_max = std::max(boundary_max, std::abs(lu[i]));
        }
    }
    EXPECT_GT(inner, 30) << "mesh " << k;
    EXPECT_GT(boundary_max, 1e-3) << "on the boundary L·u is the normal flux, not 0 (mesh " << k << ")";
    // Dirichlet energy of u = x and u = y: ∫|∇u|² dA = area.
    const Eigen::VectorXd x = m.V.col(0), y = m.V.col(1);
    EXPECT_NEAR(x.dot(sys.L * x), area, 1e-9 * area) << "mesh " << k;
    EXPECT_NEAR(y.dot(sys.L * y), area, 1e-9 * area) << "mesh " << k;
    // The lumped mass sums to the area; each vertex holds a third of its triangles.
    EXPECT_NEAR(sys.mass.sum(), area, 1e-9 * area) << "mesh " << k;
    const DenseReference ref = dense_reference(m.V, m.F);
    EXPECT_LT((sys.mass - ref.mass).cwiseAbs().maxCoeff(), 1e-12 * area) << "mesh " << k;
    EXPECT_LT((Eigen::MatrixXd(sys.L) - ref.L).cwiseAbs().maxCoeff(), 1e-12 * scale) << "mesh " << k;
  }
}

// Q = L M⁻¹ L: equal to the formula, symmetric, positive semidefinite with the constants as null space.
TEST(BbwAssembly, BiharmonicIsSymmetricPositiveSemidefinite) {
  for (unsigned seed : {4u, 5u}) {
    const FlatMesh m = jittered_grid(8, 6, 40.0, 30.0, seed);
    const BiharmonicSystem sys = assemble_biharmonic(m.V, m.F);
    const Eigen::MatrixXd Q(sys.Q);
    const DenseReference ref = dense_reference(m.V, m.F);
    const double scale = Q.cwiseAbs().maxCoeff();
    EXPECT_LT((Q - ref.Q).cwiseAbs().maxCoeff(), 1e-12 * scale);
    EXPECT_LT((Q - Q.transpose()).cwiseAbs().maxCoeff(), 1e-14 * scale);
    const Eigen::VectorXd ev =
        Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(0.5 * (Q + Q.transpose())).eigenvalues();
    EXPECT_GT(ev.minCoeff(), -1e-12 * ev.maxCoeff());
    EXPECT_LT(std::abs(ev[0]), 1e-12 * ev.maxCoeff());  // the constants
    EXPECT_GT(ev[1], 1e-9 * ev.maxCoeff());             // and nothing else (one component)
    EXPECT_LT((Q * Eigen::VectorXd::Ones(m.V.rows())).cwiseAbs().maxCoeff(), 1e-12 * scale);
  }
  // The solver uses exactly this assembly.
  const FlatMesh m = jittered_grid(6, 6, 30.0, 30.0, 6);
  const BbwSolver solver(m.V, m.F, {8, 30});
  const BiharmonicSystem sys = assemble_biharmonic(m.V, m.F);
  EXPECT_EQ(Eigen::MatrixXd(solver.biharmonic()), Eigen::MatrixXd(sys.Q));
  EXPECT_EQ(Eigen::MatrixXd(solver.laplacian()), Eigen::MatrixXd(sys.L));
  EXPECT_EQ(solver.mass(), sys.mass);
}

TEST(BbwAssembly, BadMeshesThrow) {
  const FlatMesh m = jittered_grid(3, 3, 10.0, 10.0, 1);
  Eigen::MatrixX3i F = m.F;
  F(2, 1) = static_cast<int>(m.V.rows());
  EXPECT_THROW(assemble_biharmonic(m.V, F), InputError);
  F = m.F;
  F(2, 1) = F(2, 0);  // degenerate
  EXPECT_THROW(assemble_biharmonic(m.V, F), InputError);
  Eigen::MatrixX2d V(m.V.rows() + 1, 2);
  V << m.V, Eigen::RowVector2d(50, 50);  // a vertex in no triangle
  EXPECT_THROW(assemble_biharmonic(V, m.F), InputError);
}

// The handle vertices of a rig, and the plain primal–dual active-set solver on its mesh (no band
// sweeps, no low-rank updates): the reference the fast solver must match.
std::vector<int> handle_vertices(const Rig& rig) {
  std::vector<int> hv;
  for (const RigHandle& h : rig.handles) hv.push_back(h.vertex);
  return hv;
}
BbwSolver plain_solver(const Rig& rig) {
  BbwOptions plain;
  plain.band_rings = 0;
  plain.max_update = 0;
  return BbwSolver(rig.mesh.vertices, rig.mesh.triangles, handle_vertices(rig), plain);
}

TEST(Bbw, AgreesWithDenseActiveSetAndKkt) {
  std::vector<int> hv;
  const RigMesh m = small_mesh({{15, 30}, {40, 20}, {66, 33}}, &hv);
  ASSERT_LT(m.vertices.rows(), 600);
  BbwSolver solver(m.vertices, m.triangles, hv);
  const Eigen::MatrixXd raw = solver.solve_unnormalized();
  // The reference QP is built here from the formulas, not taken from the solver; one component, so
  // only the handle vertices are fixed.
  const Eigen::MatrixXd Q = dense_reference(m.vertices, m.triangles).Q;
  std::vector<bool> fixed(static_cast<size_t>(m.vertices.rows()), false);
  for (int v : hv) fixed[static_cast<size_t>(v)] = true;
  ASSERT_EQ(solver.fixed(), fixed);
  const BbwStats& st = solver.stats();
  bool any_active = false;
  for (size_t j = 0; j < hv.size(); ++j) {
    EXPECT_TRUE(st.converged[j]);
    Eigen::VectorXd fixed_val = Eigen::VectorXd::Zero(m.vertices.rows());
    fixed_val[hv[j]] = 1.0;
    const Eigen::VectorXd ref = dense_qp(Q, fixed, fixed_val);
    EXPECT_LT((raw.col(static_cast<Eigen::Index>(j)) - ref).cwiseAbs().maxCoeff(), 1e-6) << "handle " << j;
    // KKT: zero gradient on free variables, the right sign at active bounds.
    const Eigen::VectorXd w = raw.col(static_cast<Eigen::Index>(j));
    const Eigen::VectorXd g = Q * w;
    const double tol = 1e-8 * Q.diagonal().maxCoeff();
    for (Eigen::Index i = 0; i < w.size(); ++i) {
      if (fixed[static_cast<size_t>(i)]) continue;
      if (w[i] <= 0.0) {
        any_active = true;
        EXPECT_GE(g[i], -tol);
      } else if (w[i] >= 1.0) {
        EXPECT_LE(g[i], tol);
      } else {
        EXPECT_NEAR(g[i], 0.0, tol);
      }
    }
  }
  EXPECT_TRUE(any_active) << "the test should exercise active bounds";
  expect_weight_properties(solver.solve(), hv);
}

TEST(Bbw, PropertiesOnBearWithTenHandles) {
  const Silhouette s = extract_silhouette(test::bear_mask());
  const std::vector<Eigen::Vector2d> pts = {{200, 110}, {150, 62},  {250, 62},  {200, 200}, {200, 280},
                                            {80, 240},  {320, 240}, {160, 360}, {240, 360}, {200, 160}};
  const Triangulation t = triangulate_silhouette(s, pts);
  BbwSolver solver(t.mesh.vertices, t.mesh.triangles, t.handle_vertices);
  const Eigen::MatrixXd W = solver.solve();
  expect_weight_properties(W, t.handle_vertices);
  for (bool c : solver.stats().converged) EXPECT_TRUE(c);
  // Each handle dominates near itself: at the neighbours of handle j's vertex (its 1-ring) handle j
  // has the largest weight of the row, and more than half of it.
  for (size_t j = 0; j < pts.size(); ++j) {
    const int hv = t.handle_vertices[j];
    int ring = 0;
    for (Eigen::Index f = 0; f < t.mesh.triangles.rows(); ++f)
      for (int k = 0; k < 3; ++k) {
        if (t.mesh.triangles(f, k) != hv) continue;
        for (int e : {1, 2}) {
          const int nb = t.mesh.triangles(f, (k + e) % 3);
          Eigen::Index best;
          W.row(nb).maxCoeff(&best);
          EXPECT_EQ(best, static_cast<Eigen::Index>(j)) << "handle " << j << " neighbour " << nb;
          EXPECT_GT(W(nb, static_cast<Eigen::Index>(j)), 0.5) << "handle " << j << " neighbour " << nb;
          ++ring;
        }
      }
    EXPECT_GE(ring, 6) << "handle " << j;  // each neighbour counted twice (two triangles per edge)
  }
}

TEST(Bbw, OneHandleGivesAllOnes) {
  std::vector<int> hv;
  const RigMesh m = small_mesh({{40, 30}}, &hv);
  const Eigen::MatrixXd W = bbw_weights(m.vertices, m.triangles, hv);
  ASSERT_EQ(W.cols(), 1);
  EXPECT_EQ(W.minCoeff(), 1.0);
  EXPECT_EQ(W.maxCoeff(), 1.0);
}

TEST(Bbw, ComponentWithoutHandleFollowsAsABlend) {
  const Silhouette s = extract_silhouette(test::two_blobs_with_specks());
  const Triangulation t = triangulate_silhouette(s, {{80, 200}, {140, 200}});  // both in the left disc
  BbwSolver solver(t.mesh.vertices, t.mesh.triangles, t.handle_vertices);
  const Eigen::MatrixXd W = solver.solve();
  expect_weight_properties(W, t.handle_vertices);
  // Right disc: constant rows (one affine blend), the nearer handle (140, 200) weighs more.
  Eigen::RowVectorXd first;
  for (Eigen::Index i = 0; i < W.rows(); ++i) {
    if (t.mesh.vertices(i, 0) < 210) continue;
    if (first.size() == 0) first = W.row(i);
    EXPECT_LT((W.row(i) - first).cwiseAbs().maxCoeff(), 1e-15);
  }
  ASSERT_EQ(first.size(), 2);
  EXPECT_GT(first[1], first[0]);
}

TEST(Bbw, BadInputThrows) {
  std::vector<int> hv;
  const RigMesh m = small_mesh({{20, 30}, {60, 30}}, &hv);
  EXPECT_THROW(BbwSolver(m.vertices, m.triangles, std::vector<int>{}), InputError);
  EXPECT_THROW(BbwSolver(m.vertices, m.triangles, {hv[0], hv[0]}), InputError);
  EXPECT_THROW(BbwSolver(m.vertices, m.triangles, {static_cast<int>(m.vertices.rows())}), InputError);
  Eigen::MatrixX2d V = m.vertices;
  V(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(BbwSolver(V, m.triangles, hv), InputError);
}

TEST(Bbw, CoarseToFineSeedReachesTheSameOptimum) {
  // build_rig seeds the active sets from coarser meshes; the optimum must not change.
  const std::vector<Eigen::Vector2d> pts = {{200, 110}, {150, 62}, {200, 250}, {80, 240}, {240, 360}};
  const Rig rig = build_rig(test::bear_mask(), {}, OrbitParams{}, pts);
  std::vector<int> hv;
  for (const RigHandle& h : rig.handles) hv.push_back(h.vertex);
  BbwSolver solver(rig.mesh.vertices, rig.mesh.triangles, hv);
  const Eigen::MatrixXd cold = solver.solve();
  const int cold_iters =
      std::accumulate(solver.stats().iterations.begin(), solver.stats().iterations.end(), 0);
  EXPECT_LT((rig.weights - cold).cwiseAbs().maxCoeff(), 1e-7);
  // And a seed from the cold solution itself converges at once.
  const Eigen::MatrixXd warm = solver.solve(solver.solve_unnormalized());
  EXPECT_LT((warm - cold).cwiseAbs().maxCoeff(), 1e-9);
  const int warm_iters =
      std::accumulate(solver.stats().iterations.begin(), solver.stats().iterations.end(), 0);
  EXPECT_LE(warm_iters, 2 * static_cast<int>(pts.size()));
  EXPECT_LT(warm_iters, cold_iters);
  EXPECT_THROW(solver.solve(Eigen::MatrixXd::Zero(3, 3)), InputError);
}

TEST(Bbw, BandSweepsAndSeedsMatchThePlainActiveSetOnTheBear) {
  // The fast path (band sweeps, low-rank updates, coarse-to-fine seeds, as build_rig runs it) against
  // the plain primal–dual active set (no sweeps, no updates, no seed) on the full-size bear, 10 handles.
  const std::vector<Eigen::Vector2d> pts = {{200, 110}, {150, 62},  {250, 62},  {200, 200}, {200, 280},
                                            {80, 240},  {320, 240}, {160, 360}, {240, 360}, {200, 160}};
  const Rig rig = build_rig(test::bear_mask(), {}, OrbitParams{}, pts);
  ASSERT_GT(rig.mesh.vertices.rows(), 2500);
  const std::vector<int> hv = handle_vertices(rig);
  BbwSolver reference = plain_solver(rig);
  const Eigen::MatrixXd ref = reference.solve_unnormalized();
  const int plain_iters =
      std::accumulate(reference.stats().iterations.begin(), reference.stats().iterations.end(), 0);
  BbwSolver fast(rig.mesh.vertices, rig.mesh.triangles, hv);
  const Eigen::MatrixXd raw = fast.solve_unnormalized();
  const int fast_iters = std::accumulate(fast.stats().iterations.begin(), fast.stats().iterations.end(), 0);
  const int band_solves =
      std::accumulate(fast.stats().band_factorizations.begin(), fast.stats().band_factorizations.end(), 0);
  for (size_t j = 0; j < hv.size(); ++j) {
    EXPECT_TRUE(reference.stats().converged[j]);
    EXPECT_TRUE(fast.stats().converged[j]);
  }
  EXPECT_LT((raw - ref).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_GT(band_solves, 0);
  EXPECT_EQ(std::accumulate(reference.stats().updates.begin(), reference.stats().updates.end(), 0), 0);
  EXPECT_LT(fast_iters, plain_iters);  // fewer whole-system factorisations
  // KKT of the fast result: zero gradient where free, the right sign at the bounds.
  const Eigen::SparseMatrix<double>& Q = fast.biharmonic();
  const double tol = 1e-8 * Q.diagonal().maxCoeff();
  for (Eigen::Index j = 0; j < raw.cols(); ++j) {
    const Eigen::VectorXd w = raw.col(j), g = Q * w;
    int bad = 0;
    for (Eigen::Index i = 0; i < w.size(); ++i) {
      if (fast.fixed()[static_cast<size_t>(i)]) continue;
      if (w[i] <= 0.0)
        bad += g[i] < -tol;
      else if (w[i] >= 1.0)
        bad += g[i] > tol;
      else
        bad += std::abs(g[i]) > tol;
    }
    EXPECT_EQ(bad, 0) << "handle " << j;
  }
  // The rig's weights (seeded, with sweeps) are the normalised reference.
  BbwSolver normalizer = plain_solver(rig);
  EXPECT_LT((rig.weights - normalizer.solve(ref)).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Bbw, FastPathMatchesThePlainActiveSetWithHolesAndComponents) {
  struct Case {
    Image mask;
    std::vector<Eigen::Vector2d> pts;
  };
  const std::vector<Case> cases = {
      {test::ring_mask(), {{200, 85}, {315, 200}, {200, 315}, {85, 200}, {280, 120}}},    // a hole
      {test::two_blobs_with_specks(), {{80, 200}, {140, 200}, {290, 200}, {300, 150}}}};  // two parts
  for (const Case& c : cases) {
    const Rig rig = build_rig(c.mask, {}, OrbitParams{}, c.pts);
    const std::vector<int> hv = handle_vertices(rig);
    BbwSolver reference = plain_solver(rig);
    const Eigen::MatrixXd ref = reference.solve();
    BbwSolver fast(rig.mesh.vertices, rig.mesh.triangles, hv);
    EXPECT_LT((fast.solve() - ref).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT((rig.weights - ref).cwiseAbs().maxCoeff(), 1e-9);
    for (bool ok : fast.stats().converged) EXPECT_TRUE(ok);
    expect_weight_properties(rig.weights, hv);
  }
}
