// Bounded biharmonic weights: assembly and the pattern-preserving active-set solver (see bbw.h).
#include "anamorph/rig/bbw.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <Eigen/SparseCholesky>
#include <chrono>
#include <cmath>
#include <numeric>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {
namespace {

using Sparse = Eigen::SparseMatrix<double>;
using Ldlt = Eigen::SimplicialLDLT<Sparse, Eigen::Lower>;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

int find_root(std::vector<int>& parent, int i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

// A worker's numeric state: a copy of the lower-triangular pattern and a solver analysed on it.
struct Work {
  Sparse a;
  Ldlt ldlt;
  explicit Work(const Sparse& pattern) : a(pattern) { ldlt.analyzePattern(a); }
};

}  // namespace

struct BbwSolver::Impl {
  int n = 0;
  Eigen::MatrixX2d V;
  std::vector<int> handles;
  BbwOptions opt;
  Sparse L, Q, lower;  // lower: lower triangle of Q (the pattern factorised)
  std::vector<int> lower_row, lower_col;
  Eigen::VectorXd mass;
  std::vector<bool> fixed;       // handle vertices and handle-free components
  Eigen::MatrixXd fixed_values;  // #V × #H values of the fixed vertices (0 elsewhere)
  double grad_tol = 0;
  BbwStats stats;
  std::unique_ptr<tbb::enumerable_thread_specific<Work>> workers;

  // Writes into w.a the system matrix for the vertices marked in `clamp` (identity rows/columns).
  void fill(Sparse& a, const std::vector<uint8_t>& clamp) const {
    double* val = a.valuePtr();
    const double* q = lower.valuePtr();
    for (Eigen::Index k = 0; k < lower.nonZeros(); ++k) {
      const int r = lower_row[k], c = lower_col[k];
      if (r == c)
        val[k] = clamp[r] ? 1.0 : q[k];
      else
        val[k] = (clamp[r] || clamp[c]) ? 0.0 : q[k];
    }
  }

  // Right-hand side for values x (valid where clamp is set): −Q x on free rows, x on clamped rows.
  Eigen::VectorXd rhs(const Eigen::VectorXd& x, const std::vector<uint8_t>& clamp) const {
    Eigen::VectorXd xc = Eigen::VectorXd::Zero(n);
    for (int i = 0; i < n; ++i)
      if (clamp[i]) xc[i] = x[i];
    Eigen::VectorXd b = -(Q * xc);
    for (int i = 0; i < n; ++i)
      if (clamp[i]) b[i] = x[i];
    return b;
  }

  // Active-set iterations for handle h from the solution w of the fixed-only system: every bound
  // violation is added at once; when the iterate is feasible, every active bound whose multiplier has
  // the wrong sign (λ = (Qw)_i at a lower bound, −(Qw)_i at an upper one) is released. Converges when
  // neither happens (KKT). Releases only occur at the front of the active region (Q couples 2-rings),
  // so the front moves about a ring per iteration; on the 400×400 bear that is ~16 iterations.
  // With a guess (an approximate solution column), the first active set is read off it instead.
  void active_set(int h, Eigen::VectorXd& w, Work& work, int& iterations, bool& converged,
                  const double* guess) const {
    std::vector<uint8_t> state(n, 0);  // 0 free, 1 at lower bound, 2 at upper bound, 3 fixed
    for (int i = 0; i < n; ++i)
      if (fixed[i]) state[i] = 3;
    Eigen::VectorXd x = fixed_values.col(h);
    iterations = 0;
    converged = false;
    std::vector<uint8_t> clamp(n);
    auto solve_state = [&] {
      for (int i = 0; i < n; ++i) {
        clamp[i] = state[i] != 0;
        if (state[i] == 1) x[i] = 0.0;
        if (state[i] == 2) x[i] = 1.0;
      }
      fill(work.a, clamp);
      work.ldlt.factorize(work.a);
      w = work.ldlt.solve(rhs(x, clamp));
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
    constexpr int kErode = 4;  // measured on the bear: 162 instead of 201 factorisations for 10 handles
    for (int it = 0; it <= opt.max_iterations; ++it) {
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
      if (!added) {
        const Eigen::VectorXd g = Q * w;
        bool released = false;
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
      solve_state();
    }
  }
};

BbwSolver::BbwSolver(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const std::vector<int>& handles,
                     const BbwOptions& options)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  const auto t0 = Clock::now();
  m.n = static_cast<int>(V.rows());
  m.V = V;
  m.handles = handles;
  m.opt = options;
  const int n = m.n;
  if (n < 3 || F.rows() < 1) throw InputError("BbwSolver: mesh needs at least 3 vertices and 1 triangle");
  if (!V.allFinite()) throw InputError("BbwSolver: vertex positions are not finite");
  if (options.max_iterations < 0 || !(options.tolerance >= 0))
    throw InputError("BbwSolver: max_iterations and tolerance must be >= 0");
  if (handles.empty()) throw InputError("BbwSolver: no handles");
  std::vector<bool> is_handle(n, false);
  for (int hv : handles) {
    if (hv < 0 || hv >= n)
      throw InputError("BbwSolver: handle vertex " + std::to_string(hv) + " out of range");
    if (is_handle[hv]) throw InputError("BbwSolver: vertex " + std::to_string(hv) + " is two handles");
    is_handle[hv] = true;
  }

  // Cotangent Laplacian (L_ij = −½(cot α + cot β), L_ii = −Σ L_ij) and lumped barycentric mass.
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(static_cast<size_t>(F.rows()) * 12);
  m.mass = Eigen::VectorXd::Zero(n);
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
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
    if (!(area2 > 1e-12)) throw InputError("BbwSolver: triangle " + std::to_string(f) + " is degenerate");
    for (int k = 0; k < 3; ++k) {
      const int i = idx[k], j = idx[(k + 1) % 3], o = idx[(k + 2) % 3];
      const Eigen::Vector2d a = V.row(i).transpose() - V.row(o).transpose();
      const Eigen::Vector2d b = V.row(j).transpose() - V.row(o).transpose();
      const double cot = a.dot(b) / area2;  // cot of the angle at o, opposite edge (i, j)
      trip.emplace_back(i, j, -0.5 * cot);
      trip.emplace_back(j, i, -0.5 * cot);
      trip.emplace_back(i, i, 0.5 * cot);
      trip.emplace_back(j, j, 0.5 * cot);
      m.mass[i] += area2 / 6.0;
      parent[find_root(parent, i)] = find_root(parent, j);
    }
  }
  for (int i = 0; i < n; ++i)
    if (!(m.mass[i] > 0)) throw InputError("BbwSolver: vertex " + std::to_string(i) + " is in no triangle");
  m.L.resize(n, n);
  m.L.setFromTriplets(trip.begin(), trip.end());
  const Eigen::VectorXd minv = m.mass.cwiseInverse();
  m.Q = Sparse(m.L * minv.asDiagonal() * m.L);
  m.Q.makeCompressed();
  m.lower = m.Q.triangularView<Eigen::Lower>();
  m.lower.makeCompressed();
  m.lower_row.resize(static_cast<size_t>(m.lower.nonZeros()));
  m.lower_col.resize(m.lower_row.size());
  for (int c = 0; c < n; ++c)
    for (Sparse::InnerIterator it(m.lower, c); it; ++it) {
      const auto k = &it.valueRef() - m.lower.valuePtr();
      m.lower_row[static_cast<size_t>(k)] = static_cast<int>(it.row());
      m.lower_col[static_cast<size_t>(k)] = c;
    }
  m.grad_tol = options.tolerance * m.Q.diagonal().cwiseAbs().maxCoeff();

  // Fixed vertices: handles (δ) and components without a handle (Shepard weights).
  const int nh = static_cast<int>(handles.size());
  m.fixed.assign(n, false);
  m.fixed_values = Eigen::MatrixXd::Zero(n, nh);
  for (int j = 0; j < nh; ++j) {
    m.fixed[handles[j]] = true;
    m.fixed_values(handles[j], j) = 1.0;
  }
  std::vector<int> root(n);
  std::vector<bool> comp_has_handle(n, false);
  for (int i = 0; i < n; ++i) root[i] = find_root(parent, i);
  for (int hv : handles) comp_has_handle[root[hv]] = true;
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
      s[j] = 1.0 / std::max((c - V.row(handles[j]).transpose()).squaredNorm(), 1e-12);
    m.fixed_values.row(i) = (s / s.sum()).transpose();
  }
  m.stats.assembly_ms = ms_since(t0);

  const auto t1 = Clock::now();
  m.workers = std::make_unique<tbb::enumerable_thread_specific<Work>>(std::cref(m.lower));
  m.workers->local();  // analyse once on this thread now (timed); other threads analyse on first use
  m.stats.analyze_ms = ms_since(t1);
}

BbwSolver::~BbwSolver() = default;

Eigen::MatrixXd BbwSolver::solve_unnormalized() { return solve_impl(nullptr); }
Eigen::MatrixXd BbwSolver::solve_unnormalized(const Eigen::MatrixXd& guess) { return solve_impl(&guess); }
Eigen::MatrixXd BbwSolver::solve() { return normalize(solve_impl(nullptr)); }
Eigen::MatrixXd BbwSolver::solve(const Eigen::MatrixXd& guess) { return normalize(solve_impl(&guess)); }

Eigen::MatrixXd BbwSolver::solve_impl(const Eigen::MatrixXd* guess) {
  Impl& m = *impl_;
  const auto t0 = Clock::now();
  const int n = m.n, nh = static_cast<int>(m.handles.size());
  if (guess && (guess->rows() != n || guess->cols() != nh))
    throw InputError("BbwSolver: guess is " + std::to_string(guess->rows()) + "x" +
                     std::to_string(guess->cols()) + ", expected " + std::to_string(n) + "x" +
                     std::to_string(nh));
  std::vector<uint8_t> clamp(n);
  for (int i = 0; i < n; ++i) clamp[i] = m.fixed[i];
  // The first system is the same for all handles (only the fixed vertices clamped): one factorisation.
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(n, nh);
  if (!guess) {
    Work& first = m.workers->local();
    m.fill(first.a, clamp);
    first.ldlt.factorize(first.a);
    if (first.ldlt.info() != Eigen::Success)
      throw InputError("BbwSolver: the biharmonic system is singular (degenerate mesh?)");
    for (int j = 0; j < nh; ++j) W.col(j) = first.ldlt.solve(m.rhs(m.fixed_values.col(j), clamp));
  }

  m.stats.iterations.assign(nh, 0);
  std::vector<char> conv(nh, 0);
  auto run = [&](int j) {
    Eigen::VectorXd w = W.col(j);
    int iters = 0;
    bool ok = false;
    m.active_set(j, w, m.workers->local(), iters, ok, guess ? guess->col(j).data() : nullptr);
    W.col(j) = w.cwiseMax(0.0).cwiseMin(1.0);
    for (int i = 0; i < n; ++i)
      if (m.fixed[i]) W(i, j) = m.fixed_values(i, j);
    m.stats.iterations[j] = iters;
    conv[j] = ok;
  };
  if (m.opt.parallel)
    tbb::parallel_for(0, nh, run);
  else
    for (int j = 0; j < nh; ++j) run(j);
  m.stats.converged.assign(conv.begin(), conv.end());
  m.stats.solve_ms = ms_since(t0);
  return W;
}

Eigen::MatrixXd BbwSolver::normalize(Eigen::MatrixXd W) const {
  const Impl& m = *impl_;
  const int nh = static_cast<int>(m.handles.size());
  for (int i = 0; i < m.n; ++i) {
    if (m.fixed[i]) continue;  // handle rows are δ, handle-free components already sum to 1
    const double s = W.row(i).sum();
    if (s > 1e-12) {
      W.row(i) /= s;
    } else {
      Eigen::VectorXd r(nh);  // all weights vanished: Shepard fallback
      for (int j = 0; j < nh; ++j)
        r[j] = 1.0 / std::max((m.V.row(i) - m.V.row(m.handles[j])).squaredNorm(), 1e-12);
      W.row(i) = (r / r.sum()).transpose();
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
                            const std::vector<int>& handles, const BbwOptions& options) {
  return BbwSolver(V, F, handles, options).solve();
}

}  // namespace anamorph
