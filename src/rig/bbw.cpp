// Bounded biharmonic weights: assembly and the pattern-preserving active-set solver (see bbw.h).
#include "anamorph/rig/bbw.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <Eigen/LU>
#include <Eigen/SparseCholesky>
#include <chrono>
#include <cmath>
#include <numeric>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {
namespace {

using Sparse = Eigen::SparseMatrix<double>;
// LDLᵀ of a matrix given by its upper triangle and already in a fill-reducing order (the reduced
// systems are assembled that way, see Impl::qp), factorised in place. Eigen's own compute() with
// NaturalOrdering<int> still symmetrises and "permutes" a copy (its no-ordering shortcut tests for
// NaturalOrdering<Index>, which does not compile with int indices), a copy per factorisation that this
// class skips (its share of the solve: docs/performance.md, "2D rig").
class Ldlt : public Eigen::SimplicialLDLT<Sparse, Eigen::Upper, Eigen::NaturalOrdering<int>> {
 public:
  void compute(const Sparse& upper) {
    m_P.resize(0);
    m_Pinv.resize(0);
    analyzePattern_preordered(upper, true);
    factorize_preordered<true>(upper);
  }
};
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

int find_root(std::vector<int>& parent, int i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

// A worker's numeric state: the reduced system on the free variables and its factorisation, rebuilt
// per active set (the free region of one handle is a fraction of the mesh, so this is much cheaper than
// refactorising the full pattern with identity rows).
struct Work {
  Sparse a;
  Ldlt ldlt;
  std::vector<int> local;      // vertex -> index among the free variables, −1 when clamped
  std::vector<int> local_pos;  // the same by position in Impl::vertex_of
  std::vector<int> free;       // free variables in the order of Impl::vertex_of
  std::vector<int> free_pos;   // their positions in that order
  Eigen::VectorXd b;
};

// A worker's two systems: the whole free system of the current handle (kept between active sets for
// low-rank updates) and the band systems of band_sweep().
struct Workers {
  Work whole, band;
  std::vector<uint8_t> factored;  // the clamp pattern `whole` was factorised for (empty: none)
};

}  // namespace

struct BbwSolver::Impl {
  int n = 0;
  Eigen::MatrixX2d V;
  int nh = 0;                // handles (columns of the result)
  Eigen::MatrixX2d anchors;  // per handle: a vertex position where its weight is 1
  int cols = 0;  // QP columns: the handles, then the identity handle of the pinned vertices (if any)
  BbwOptions opt;
  Sparse L, Q;
  // Upper triangle of Q permuted by one AMD ordering of the whole mesh (qp = P Q Pᵀ); vertex_of[p] is
  // the vertex at position p. A reduced system takes its free variables in this order, which
  // restricts the ordering to them: no minimum-degree pass per active set.
  Sparse qp;
  std::vector<int> vertex_of;
  Eigen::VectorXd mass;
  std::vector<bool> fixed;       // handle vertices and handle-free components
  Eigen::MatrixXd fixed_values;  // #V × #H values of the fixed vertices (0 elsewhere)
  double grad_tol = 0;
  BbwStats stats;
  std::unique_ptr<tbb::enumerable_thread_specific<Workers>> workers;
  Work first;  // the fixed-only system, the same for every handle: factorised once, on first use
  bool first_done = false, first_ok = false;

  // The QP's equality-constrained subproblem for the variables marked in `clamp` (held at given
  // values x_C): the others minimise ½wᵀQw, i.e. Q_FF w_F = −Q_FC x_C. factor() builds and factorises
  // Q_FF (false when singular); solve_factored() then solves for any x.
  bool factor(const std::vector<uint8_t>& clamp, Work& work) const {
    work.local.assign(static_cast<size_t>(n), -1);
    work.local_pos.assign(static_cast<size_t>(n), -1);
    work.free.clear();
    work.free_pos.clear();
    for (int p = 0; p < n; ++p) {
      const int i = vertex_of[static_cast<size_t>(p)];
      if (!clamp[i]) {
        work.local[i] = work.local_pos[p] = static_cast<int>(work.free.size());
        work.free.push_back(i);
        work.free_pos.push_back(p);
      }
    }
    const int nf = static_cast<int>(work.free.size());
    if (nf == 0) return true;
    // Upper triangle of Q_FF column by column, from the upper triangle qp: local order follows the
    // positions, so rows stay sorted.
    Sparse& a = work.a;
    a.resize(nf, nf);
    a.reserve(qp.nonZeros());
    const int* outer = qp.outerIndexPtr();
    const int* inner = qp.innerIndexPtr();
    const double* val = qp.valuePtr();
    const int* lp = work.local_pos.data();
    for (int k = 0; k < nf; ++k) {
      const int c = work.free_pos[static_cast<size_t>(k)];
      a.startVec(k);
      for (int e = outer[c]; e < outer[c + 1]; ++e) {
        const int lr = lp[inner[e]];
        if (lr >= 0) a.insertBack(lr, k) = val[e];
      }
    }
    a.finalize();
    work.ldlt.compute(a);
    return work.ldlt.info() == Eigen::Success;
  }

  // w = x on the clamped variables, the subproblem's solution on the free ones (after factor()).
  void solve_factored(const Eigen::VectorXd& x, Work& work, Eigen::VectorXd& w) const {
    w = x;
    const int nf = static_cast<int>(work.free.size());
    if (nf == 0) return;
    // Right-hand side −Q_FC x_C (Q is symmetric: column c holds row c's entries).
    work.b.resize(nf);
    const int* outer = Q.outerIndexPtr();
    const int* inner = Q.innerIndexPtr();
    const double* val = Q.valuePtr();
    for (int k = 0; k < nf; ++k) {
      const int c = work.free[static_cast<size_t>(k)];
      double acc = 0;
      for (int e = outer[c]; e < outer[c + 1]; ++e)
        if (work.local[static_cast<size_t>(inner[e])] < 0) acc -= val[e] * x[inner[e]];
      work.b[k] = acc;
    }
    const Eigen::VectorXd wf = work.ldlt.solve(work.b);
    for (int k = 0; k < nf; ++k) w[work.free[static_cast<size_t>(k)]] = wf[k];
  }

  // Active-set iterations for handle h from the solution w of the fixed-only system. Primal–dual steps
  // first: every bound violation is added and every active bound whose multiplier has the wrong sign
  // (λ = (Qw)_i at a lower bound, −(Qw)_i at an upper one) is released, both at once; after kPrimalDual
  // steps the primal method (add violations; release only when feasible) takes over, so cycling cannot
  // last. Converges when neither happens (KKT), always checked on a solve of the whole free system.
  // Releases only occur at the front of the active region (Q couples 2-rings), so alone the front moves
  // about a ring per iteration (~14 whole-system factorisations per handle on the 400×400 bear). So
  // before each whole-system solve of the primal–dual phase, band_sweep() runs the same iteration on a
  // band of rings around the front with the rest of w held (small systems); the whole-system solve
  // then only confirms or corrects the band's active set (about 3 per handle on the bear, seeded),
  // and when few variables changed it is a low-rank update of the last factorisation (update_solve).
  // With a guess (an approximate solution column), the first active set is read off it instead.
  void active_set(int h, Eigen::VectorXd& w, Workers& ws, int& iterations, int& band_iterations, int& updates,
                  bool& converged, const double* guess) const {
    Work& work = ws.whole;
    ws.factored.clear();
    std::vector<uint8_t> state(n, 0);  // 0 free, 1 at lower bound, 2 at upper bound, 3 fixed
    for (int i = 0; i < n; ++i)
      if (fixed[i]) state[i] = 3;
    Eigen::VectorXd x = fixed_values.col(h);
    iterations = 0;
    band_iterations = 0;
    updates = 0;
    converged = false;
    std::vector<uint8_t> clamp(n);
    auto solve_state = [&] {
      for (int i = 0; i < n; ++i) {
        clamp[i] = state[i] != 0;
        if (state[i] == 1) x[i] = 0.0;
        if (state[i] == 2) x[i] = 1.0;
      }
      if (!ws.factored.empty() && update_solve(clamp, x, ws.whole, ws.factored, w)) {
        ++updates;
        return;
      }
      factor(clamp, work);
      solve_factored(x, work, w);
      ws.factored = clamp;
      ++iterations;
    };
    if (guess) {
      for (int i = 0; i < n; ++i)
        if (state[i] == 0 && guess[i] <= 0.0)
          state[i] = 1;
        else if (state[i] == 0 && guess[i] >= 1.0)
          state[i] = 2;
      solve_state();
    }
    constexpr int kPrimalDual = 20;
    constexpr int kErode =
        4;  // rings the first active set is eroded by (tuned on the bear: docs/performance.md)
    for (int it = 0; it <= opt.max_iterations; ++it) {
      // Primal–dual steps first (Hintermüller–Ito–Kunisch): releases of wrong-signed multipliers and
      // additions of violated bounds in the same step. On a non-M-matrix Q these may cycle, so after
      // kPrimalDual steps the method falls back to the primal one (add, or release when feasible).
      const bool primal_dual = it < kPrimalDual;
      bool released = false;
      if (primal_dual) {
        const Eigen::VectorXd g = Q * w;
        for (int i = 0; i < n; ++i)
          if ((state[i] == 1 && g[i] < -grad_tol) || (state[i] == 2 && g[i] > grad_tol)) {
            state[i] = 4;  // released in this step; becomes free below (not re-added in the same step)
            released = true;
          }
      }
      bool added = false;
      for (int i = 0; i < n; ++i) {
        if (state[i] != 0) continue;
        if (w[i] < -opt.tolerance) {
          state[i] = 1;
          added = true;
        } else if (w[i] > 1.0 + opt.tolerance) {
          state[i] = 2;
          added = true;
        }
      }
      if (released)
        for (int i = 0; i < n; ++i)
          if (state[i] == 4) state[i] = 0;
      if (primal_dual && !added && !released) {
        converged = true;
        return;
      }
      if (added && it == 0 && !guess) {
        // Erode the first active set: the unconstrained solution is negative on a wider region than
        // the true zero set, and releases only move the front a ring per iteration.
        for (int step = 0; step < kErode; ++step) {
          std::vector<int> ring;
          for (int i = 0; i < n; ++i) {
            if (state[i] != 1) continue;
            for (Sparse::InnerIterator e(L, i); e; ++e)
              if (state[static_cast<size_t>(e.row())] == 0) {
                ring.push_back(i);
                break;
              }
          }
          for (int i : ring) state[i] = 0;
        }
      }
      if (!added && !primal_dual) {
        const Eigen::VectorXd g = Q * w;
        for (int i = 0; i < n; ++i)
          if ((state[i] == 1 && g[i] < -grad_tol) || (state[i] == 2 && g[i] > grad_tol)) {
            state[i] = 0;
            released = true;
          }
        if (!released) {
          converged = true;
          return;
        }
      }
      if (it == opt.max_iterations) break;
      if (primal_dual) band_iterations += band_sweep(state, w, ws.band);
      solve_state();
    }
  }

  // The whole-system solution for the active set `clamp` (values x on the clamped variables) from the
  // factorisation `work` of a nearby one (clamp pattern `old`): with K = Q_FF factorised, D the variables of
  // F now clamped and R the clamped ones now free, solve the bordered system
  //   [K  B  E] [u]   [b_F]
  //   [Bᵀ C  0] [v] = [b_R]     B = Q_FR, C = Q_RR, E = I_FD, b = −Q·x over the variables clamped in both,
  //   [Eᵀ 0  0] [μ]   [x_D]
  // by its Schur complement on (v, μ) (|R| + |D| ≤ opt.max_update, dense); then u = w_F, v = w_R. The same
  // optimum as refactorising, to rounding. False when more variables changed (nothing written).
  bool update_solve(const std::vector<uint8_t>& clamp, const Eigen::VectorXd& x, const Work& work,
                    const std::vector<uint8_t>& old, Eigen::VectorXd& w) const {
    std::vector<int> R, D;
    for (int i = 0; i < n; ++i) {
      if (clamp[i] == old[i]) continue;
      (clamp[i] ? D : R).push_back(i);
      if (static_cast<int>(R.size() + D.size()) > opt.max_update) return false;
    }
    const int nf = static_cast<int>(work.free.size()), nr = static_cast<int>(R.size()),
              nd = static_cast<int>(D.size()), m = nr + nd;
    if (nf == 0) return false;
    const int* outer = Q.outerIndexPtr();
    const int* inner = Q.innerIndexPtr();
    const double* val = Q.valuePtr();
    auto rhs = [&](int i) {  // −Σ Q_ij x_j over j clamped in both patterns
      double acc = 0;
      for (int e = outer[i]; e < outer[i + 1]; ++e) {
        const int j = inner[e];
        if (old[j] && clamp[j]) acc -= val[e] * x[j];
      }
      return acc;
    };
    Eigen::VectorXd b_free(nf);
    for (int k = 0; k < nf; ++k) b_free[k] = rhs(work.free[static_cast<size_t>(k)]);
    // Columns of [B E] in F's local numbering, then Z = K⁻¹ [B E] and u0 = K⁻¹ b_F.
    Eigen::MatrixXd be_cols = Eigen::MatrixXd::Zero(nf, m);
    for (int c = 0; c < nr; ++c)
      for (int e = outer[R[c]]; e < outer[R[c] + 1]; ++e) {
        const int l = work.local[static_cast<size_t>(inner[e])];
        if (l >= 0) be_cols(l, c) = val[e];
      }
    for (int c = 0; c < nd; ++c) be_cols(work.local[static_cast<size_t>(D[c])], nr + c) = 1.0;
    const Eigen::MatrixXd Z = work.ldlt.solve(be_cols);
    const Eigen::VectorXd u0 = work.ldlt.solve(b_free);
    // S = [[C − BᵀZ_B, −BᵀZ_E], [−EᵀZ_B, −EᵀZ_E]], r = [b_R − Bᵀu0; x_D − Eᵀu0].
    Eigen::MatrixXd S = -(be_cols.transpose() * Z);
    Eigen::VectorXd r = -(be_cols.transpose() * u0);
    for (int a = 0; a < nr; ++a) {
      r[a] += rhs(R[a]);
      for (int e = outer[R[a]]; e < outer[R[a] + 1]; ++e)
        for (int b = 0; b < nr; ++b)
          if (inner[e] == R[b]) S(a, b) += val[e];
    }
    for (int c = 0; c < nd; ++c) r[nr + c] += x[D[c]];
    const Eigen::VectorXd vm = S.fullPivLu().solve(r);
    // A singular bordered system (a free part without any clamped vertex) is left to factor().
    if (!vm.allFinite() || (S * vm - r).norm() > 1e-10 * (S.norm() * vm.norm() + r.norm())) return false;
    const Eigen::VectorXd u = u0 - Z * vm;
    w = x;
    for (int k = 0; k < nf; ++k) w[work.free[static_cast<size_t>(k)]] = u[k];
    for (int a = 0; a < nr; ++a) w[R[a]] = vm[a];
    for (int c = 0; c < nd; ++c) w[D[c]] = x[D[c]];
    return true;
  }

  // One primal–dual pass restricted to the band of vertices within opt.band_rings rings of the front
  // (free vertices next to bound ones and vice versa), the other vertices held at their values in w0,
  // repeated up to opt.band_iterations times or until the band's active set stops changing. Updates
  // `state` (the next whole-system active set); returns the number of band factorisations.
  int band_sweep(std::vector<uint8_t>& state, const Eigen::VectorXd& w0, Work& work) const {
    if (opt.band_rings <= 0 || opt.band_iterations <= 0) return 0;
    std::vector<int> dist(static_cast<size_t>(n), -1), band, frontier;
    for (int i = 0; i < n; ++i) {
      if (state[i] == 3) continue;
      const bool bound = state[i] != 0;
      for (Sparse::InnerIterator e(L, i); e; ++e) {
        const uint8_t sk = state[static_cast<size_t>(e.row())];
        if (sk != 3 && (sk != 0) != bound) {
          dist[i] = 0;
          frontier.push_back(i);
          break;
        }
      }
    }
    band = frontier;
    for (int r = 1; r <= opt.band_rings && !frontier.empty(); ++r) {
      std::vector<int> next;
      for (int i : frontier)
        for (Sparse::InnerIterator e(L, i); e; ++e) {
          const int k = static_cast<int>(e.row());
          if (dist[k] < 0 && state[k] != 3) {
            dist[k] = r;
            next.push_back(k);
          }
        }
      band.insert(band.end(), next.begin(), next.end());
      frontier.swap(next);
    }
    if (band.empty()) return 0;
    Eigen::VectorXd x = w0, wb;
    std::vector<uint8_t> clamp(static_cast<size_t>(n), 1);
    const int* outer = Q.outerIndexPtr();
    const int* inner = Q.innerIndexPtr();
    const double* val = Q.valuePtr();
    int solves = 0, rounds = 0;
    std::vector<uint8_t> factored;
    while (rounds < opt.band_iterations) {
      for (int i : band) {
        clamp[i] = state[i] != 0;
        x[i] = state[i] == 2 ? 1.0 : 0.0;
      }
      if (factored.empty() || !update_solve(clamp, x, work, factored, wb)) {
        if (!factor(clamp, work)) break;
        solve_factored(x, work, wb);
        factored = clamp;
        ++solves;
      }
      ++rounds;
      bool changed = false;
      for (int i : band) {
        const uint8_t before = state[i];
        if (before == 0) {
          state[i] = wb[i] < -opt.tolerance ? 1 : wb[i] > 1.0 + opt.tolerance ? 2 : 0;
        } else {
          double g = 0;  // (Q wb)_i; Q is symmetric
          for (int e = outer[i]; e < outer[i + 1]; ++e) g += val[e] * wb[inner[e]];
          if ((before == 1 && g < -grad_tol) || (before == 2 && g > grad_tol)) state[i] = 0;
        }
        changed |= state[i] != before;
      }
      if (!changed) break;
    }
    return solves;
  }
};

BiharmonicSystem assemble_biharmonic(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F) {
  const Eigen::Index n = V.rows();
  if (n < 3 || F.rows() < 1) throw InputError("BbwSolver: mesh needs at least 3 vertices and 1 triangle");
  if (!V.allFinite()) throw InputError("BbwSolver: vertex positions are not finite");
  // Cotangent Laplacian (L_ij = −½(cot α + cot β), L_ii = −Σ L_ij) and lumped barycentric mass.
  BiharmonicSystem sys;
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(static_cast<size_t>(F.rows()) * 12);
  sys.mass = Eigen::VectorXd::Zero(n);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    int idx[3];
    for (int k = 0; k < 3; ++k) {
      idx[k] = F(f, k);
      if (idx[k] < 0 || idx[k] >= n)
        throw InputError("BbwSolver: triangle " + std::to_string(f) + " has vertex index out of range");
    }
    const Eigen::Vector2d p0 = V.row(idx[0]), p1 = V.row(idx[1]), p2 = V.row(idx[2]);
    const Eigen::Vector2d e1 = p1 - p0, e2 = p2 - p0;
    const double area2 = std::abs(e1.x() * e2.y() - e1.y() * e2.x());
    if (!(area2 > 1e-12)) {
      auto at = [](const Eigen::Vector2d& p) {
        return "(" + std::to_string(p.x()) + ", " + std::to_string(p.y()) + ")";
      };
      throw InputError("BbwSolver: triangle " + std::to_string(f) + " " + at(p0) + " " + at(p1) + " " +
                       at(p2) + " is degenerate");
    }
    for (int k = 0; k < 3; ++k) {
      const int i = idx[k], j = idx[(k + 1) % 3], o = idx[(k + 2) % 3];
      const Eigen::Vector2d a = V.row(i).transpose() - V.row(o).transpose();
      const Eigen::Vector2d b = V.row(j).transpose() - V.row(o).transpose();
      const double cot = a.dot(b) / area2;  // cot of the angle at o, opposite edge (i, j)
      trip.emplace_back(i, j, -0.5 * cot);
      trip.emplace_back(j, i, -0.5 * cot);
      trip.emplace_back(i, i, 0.5 * cot);
      trip.emplace_back(j, j, 0.5 * cot);
      sys.mass[i] += area2 / 6.0;
    }
  }
  for (Eigen::Index i = 0; i < n; ++i)
    if (!(sys.mass[i] > 0)) throw InputError("BbwSolver: vertex " + std::to_string(i) + " is in no triangle");
  sys.L.resize(n, n);
  sys.L.setFromTriplets(trip.begin(), trip.end());
  const Eigen::VectorXd minv = sys.mass.cwiseInverse();
  sys.Q = Sparse(sys.L * minv.asDiagonal() * sys.L);
  sys.Q.makeCompressed();
  return sys;
}

BbwSolver::BbwSolver(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const std::vector<int>& handles,
                     const BbwOptions& options, const std::vector<int>& pinned)
    : impl_(std::make_unique<Impl>()) {
  BbwConstraints c;
  c.vertices = handles;
  c.values = Eigen::MatrixXd::Identity(static_cast<Eigen::Index>(handles.size()),
                                       static_cast<Eigen::Index>(handles.size()));
  init(V, F, c, options, pinned);
}

BbwSolver::BbwSolver(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const BbwConstraints& constraints,
                     const BbwOptions& options, const std::vector<int>& pinned)
    : impl_(std::make_unique<Impl>()) {
  init(V, F, constraints, options, pinned);
}

void BbwSolver::init(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const BbwConstraints& constraints,
                     const BbwOptions& options, const std::vector<int>& pinned) {
  Impl& m = *impl_;
  const auto t0 = Clock::now();
  m.n = static_cast<int>(V.rows());
  m.V = V;
  m.opt = options;
  const int n = m.n;
  if (n < 3 || F.rows() < 1) throw InputError("BbwSolver: mesh needs at least 3 vertices and 1 triangle");
  if (!V.allFinite()) throw InputError("BbwSolver: vertex positions are not finite");
  if (options.max_iterations < 0 || !(options.tolerance >= 0))
    throw InputError("BbwSolver: max_iterations and tolerance must be >= 0");
  const std::vector<int>& cv = constraints.vertices;
  const Eigen::MatrixXd& cval = constraints.values;
  const int nh = static_cast<int>(cval.cols());
  if (cv.empty() || nh == 0) throw InputError("BbwSolver: no handles");
  if (static_cast<Eigen::Index>(cv.size()) != cval.rows())
    throw InputError("BbwSolver: " + std::to_string(cv.size()) + " constrained vertices for " +
                     std::to_string(cval.rows()) + " rows of values");
  std::vector<bool> is_constrained(n, false);
  // Per handle: a vertex where its weight is 1 (where the Shepard fallbacks measure distances from).
  m.anchors = Eigen::MatrixX2d::Zero(nh, 2);
  std::vector<bool> has_anchor(static_cast<size_t>(nh), false);
  for (size_t i = 0; i < cv.size(); ++i) {
    const int v = cv[i];
    if (v < 0 || v >= n) throw InputError("BbwSolver: handle vertex " + std::to_string(v) + " out of range");
    if (is_constrained[v]) throw InputError("BbwSolver: vertex " + std::to_string(v) + " is two handles");
    is_constrained[v] = true;
    const auto row = cval.row(static_cast<Eigen::Index>(i));
    if (!row.allFinite() || row.minCoeff() < 0.0 || row.maxCoeff() > 1.0 || std::abs(row.sum() - 1.0) > 1e-9)
      throw InputError("BbwSolver: the fixed weights of vertex " + std::to_string(v) +
                       " are not in [0, 1] or do not sum to 1");
    for (int j = 0; j < nh; ++j)
      if (row[j] == 1.0 && !has_anchor[static_cast<size_t>(j)]) {
        has_anchor[static_cast<size_t>(j)] = true;
        m.anchors.row(j) = V.row(v);
      }
  }
  for (int j = 0; j < nh; ++j)
    if (!has_anchor[static_cast<size_t>(j)])
      throw InputError("BbwSolver: handle " + std::to_string(j) + " has no vertex with weight 1");
  for (int pv : pinned) {
    if (pv < 0 || pv >= n)
      throw InputError("BbwSolver: pinned vertex " + std::to_string(pv) + " out of range");
    if (is_constrained[pv])
      throw InputError("BbwSolver: vertex " + std::to_string(pv) +
                       " is a handle and pinned (on the fixed boundary)");
  }
  m.nh = nh;

  BiharmonicSystem sys = assemble_biharmonic(V, F);
  m.L = std::move(sys.L);
  m.mass = std::move(sys.mass);
  m.Q = std::move(sys.Q);
  // Connected components (union–find over the triangles' edges).
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) parent[find_root(parent, F(f, k))] = find_root(parent, F(f, (k + 1) % 3));
  {
    Eigen::AMDOrdering<int> amd;
    Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> perm;  // perm.indices()[p] = vertex
    amd(m.Q, perm);
    m.vertex_of.assign(perm.indices().data(), perm.indices().data() + n);
    std::vector<int> pos(n);
    for (int p = 0; p < n; ++p) pos[m.vertex_of[p]] = p;
    std::vector<Eigen::Triplet<double>> qt;
    qt.reserve(static_cast<size_t>(m.Q.nonZeros()));
    for (int c = 0; c < n; ++c)
      for (Sparse::InnerIterator it(m.Q, c); it; ++it)
        if (pos[static_cast<size_t>(it.row())] <= pos[c])
          qt.emplace_back(pos[static_cast<size_t>(it.row())], pos[c], it.value());
    m.qp.resize(n, n);
    m.qp.setFromTriplets(qt.begin(), qt.end());
  }
  m.grad_tol = options.tolerance * m.Q.diagonal().cwiseAbs().maxCoeff();

  // Fixed vertices: the handles' (their rows of values) and components without a handle (Shepard
  // weights). Pinned vertices are the vertices of one more handle, the identity: its column is 1
  // there (every other handle's is 0), so the moving handles' weights vanish on the fixed boundary.
  m.cols = nh + (pinned.empty() ? 0 : 1);
  m.fixed.assign(n, false);
  m.fixed_values = Eigen::MatrixXd::Zero(n, m.cols);
  for (size_t i = 0; i < cv.size(); ++i) {
    m.fixed[cv[i]] = true;
    m.fixed_values.row(cv[i]).head(nh) = cval.row(static_cast<Eigen::Index>(i));
  }
  for (int pv : pinned) {
    m.fixed[pv] = true;
    m.fixed_values(pv, nh) = 1.0;
  }
  std::vector<int> root(n);
  std::vector<bool> comp_has_handle(n, false);
  for (int i = 0; i < n; ++i) root[i] = find_root(parent, i);
  for (int cvx : cv) comp_has_handle[root[cvx]] = true;
  for (int pv : pinned) comp_has_handle[root[pv]] = true;
  std::vector<Eigen::Vector2d> centroid(n, Eigen::Vector2d::Zero());
  std::vector<int> count(n, 0);
  for (int i = 0; i < n; ++i) {
    centroid[root[i]] += V.row(i).transpose();
    ++count[root[i]];
  }
  for (int i = 0; i < n; ++i) {
    const int r = root[i];
    if (comp_has_handle[r]) continue;
    m.fixed[i] = true;
    const Eigen::Vector2d c = centroid[r] / count[r];
    Eigen::VectorXd s(nh);
    for (int j = 0; j < nh; ++j)
      s[j] = 1.0 / std::max((c - m.anchors.row(j).transpose()).squaredNorm(), 1e-12);
    m.fixed_values.row(i).head(nh) = (s / s.sum()).transpose();
  }
  m.stats.assembly_ms = ms_since(t0);

  m.workers = std::make_unique<tbb::enumerable_thread_specific<Workers>>();
}

BbwSolver::~BbwSolver() = default;

Eigen::MatrixXd BbwSolver::solve_unnormalized() { return solve_impl(nullptr); }
Eigen::MatrixXd BbwSolver::solve_unnormalized(const Eigen::MatrixXd& guess) { return solve_impl(&guess); }
Eigen::MatrixXd BbwSolver::solve() { return normalize(solve_impl(nullptr)).leftCols(impl_->nh); }
Eigen::MatrixXd BbwSolver::solve(const Eigen::MatrixXd& guess) {
  return normalize(solve_impl(&guess)).leftCols(impl_->nh);
}

Eigen::MatrixXd BbwSolver::solve_impl(const Eigen::MatrixXd* guess) {
  Impl& m = *impl_;
  const auto t0 = Clock::now();
  const int n = m.n, nh = m.cols;
  if (guess && (guess->rows() != n || guess->cols() != nh))
    throw InputError("BbwSolver: guess is " + std::to_string(guess->rows()) + "x" +
                     std::to_string(guess->cols()) + ", expected " + std::to_string(n) + "x" +
                     std::to_string(nh));
  // The first system is the same for all handles (only the fixed vertices clamped), factorised once;
  // it has its own Work, which the per-handle iterations never touch.
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(n, nh);
  if (!guess) {
    Work& first = m.first;
    if (!m.first_done) {  // factorised on first use only: a seeded solve does not need it
      const auto t1 = Clock::now();
      std::vector<uint8_t> clamp(static_cast<size_t>(n));
      for (int i = 0; i < n; ++i) clamp[i] = m.fixed[i];
      m.first_ok = m.factor(clamp, first);
      m.first_done = true;
      m.stats.analyze_ms = ms_since(t1);
    }
    if (!m.first_ok) throw InputError("BbwSolver: the biharmonic system is singular (degenerate mesh?)");
    Eigen::VectorXd w;
    for (int j = 0; j < nh; ++j) {
      m.solve_factored(m.fixed_values.col(j), first, w);
      W.col(j) = w;
    }
  }

  m.stats.iterations.assign(nh, 0);
  m.stats.band_factorizations.assign(nh, 0);
  m.stats.updates.assign(nh, 0);
  std::vector<char> conv(nh, 0);
  auto run = [&](int j) {
    Eigen::VectorXd w = W.col(j);
    int iters = 0, band = 0, updates = 0;
    bool ok = false;
    m.active_set(j, w, m.workers->local(), iters, band, updates, ok, guess ? guess->col(j).data() : nullptr);
    W.col(j) = w.cwiseMax(0.0).cwiseMin(1.0);
    for (int i = 0; i < n; ++i)
      if (m.fixed[i]) W(i, j) = m.fixed_values(i, j);
    m.stats.iterations[j] = iters;
    m.stats.band_factorizations[j] = band;
    m.stats.updates[j] = updates;
    conv[j] = ok;
  };
  if (m.opt.parallel) {
    // Largest first, each worker taking the next handle when done (the costs differ by 4× or more: a
    // handle's cost grows with its support, and an even split in index order leaves one core idle).
    std::vector<std::pair<Eigen::Index, int>> order(static_cast<size_t>(nh));
    for (int j = 0; j < nh; ++j) {
      const double* col = guess ? guess->col(j).data() : W.col(j).data();
      Eigen::Index support = 0;
      for (int i = 0; i < n; ++i) support += col[i] > 0.0;
      order[static_cast<size_t>(j)] = {-support, j};
    }
    std::sort(order.begin(), order.end());
    std::atomic<int> next{0};
    const int workers = std::min(nh, tbb::this_task_arena::max_concurrency());
    tbb::parallel_for(0, workers, [&](int) {
      for (int k = next++; k < nh; k = next++) run(order[static_cast<size_t>(k)].second);
    });
  } else
    for (int j = 0; j < nh; ++j) run(j);
  m.stats.converged.assign(conv.begin(), conv.end());
  m.stats.solve_ms = ms_since(t0);
  return W;
}

Eigen::MatrixXd BbwSolver::normalize(Eigen::MatrixXd W) const {
  const Impl& m = *impl_;
  const int nh = m.nh;
  for (int i = 0; i < m.n; ++i) {
    if (m.fixed[i]) continue;  // handle rows are δ, handle-free components already sum to 1
    const double s = W.row(i).sum();
    if (s > 1e-12) {
      W.row(i) /= s;
    } else {
      Eigen::VectorXd r(nh);  // all weights vanished: Shepard fallback (over the moving handles)
      for (int j = 0; j < nh; ++j)
        r[j] = 1.0 / std::max((m.V.row(i) - m.anchors.row(j)).squaredNorm(), 1e-12);
      W.row(i).setZero();
      W.row(i).head(nh) = (r / r.sum()).transpose();
    }
  }
  return W;
}

const Eigen::SparseMatrix<double>& BbwSolver::biharmonic() const { return impl_->Q; }
const Eigen::SparseMatrix<double>& BbwSolver::laplacian() const { return impl_->L; }
const Eigen::VectorXd& BbwSolver::mass() const { return impl_->mass; }
const std::vector<bool>& BbwSolver::fixed() const { return impl_->fixed; }
const BbwStats& BbwSolver::stats() const { return impl_->stats; }

Eigen::MatrixXd bbw_weights(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F,
                            const std::vector<int>& handles, const BbwOptions& options,
                            const std::vector<int>& pinned) {
  return BbwSolver(V, F, handles, options, pinned).solve();
}

Eigen::MatrixXd bbw_weights(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F,
                            const BbwConstraints& constraints, const BbwOptions& options,
                            const std::vector<int>& pinned) {
  return BbwSolver(V, F, constraints, options, pinned).solve();
}

}  // namespace anamorph
