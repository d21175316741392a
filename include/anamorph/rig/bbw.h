// Bounded biharmonic weights (Jacobson et al. 2011) on a 2D triangle mesh, for point handles and, with
// BbwConstraints, for handles made of several vertices (a bone: w = 1 on all its vertices) and for
// cage edges (each edge vertex's row is the linear interpolation of its corners' rows).
//
// Per handle j: min ½ wᵀ Q w subject to 0 ≤ w ≤ 1, w = 1 at handle j's vertex and 0 at the other
// handles' vertices, with Q = L M⁻¹ L (L the cotangent Laplacian, M the lumped barycentric mass). Then
// each vertex's row is normalised to sum to 1. Solved by a primal active-set method: per active set only
// the reduced system on the free variables (Q_FF w_F = −Q_FC x_C) is assembled and factorised (Eigen
// SimplicialLDLT, AMD ordering); a handle's free region is a fraction of the mesh, so this is far
// cheaper than refactorising the whole matrix. Between these whole-system solves, "band sweeps" run the
// same iteration on small systems in a band of rings around the active-set front (the rest held), which
// moves the front many rings per whole-system solve; the stopping test (KKT) is always made on a
// whole-system solution, so the result is the QP's optimum either way. A solve whose active set differs
// from the last factorised one in a few variables reuses that factorisation (bordered system, small
// dense Schur complement). Handles are solved in parallel (TBB), largest support first.
//
// Connected components that hold no handle have no well-posed problem: their vertices get constant
// Shepard weights (∝ 1/d² from the component's centroid to each handle), so they follow the handles
// as one affine blend. A vertex whose solved weights are all 0 gets the same fallback.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <memory>
#include <vector>

namespace anamorph {

struct BbwOptions {
  int max_iterations = 100;  // active-set iterations per handle before giving up (result is clamped)
  double tolerance = 1e-10;  // bound violation (absolute, on w) and multiplier sign (relative to max Q_ii)
  bool parallel = true;      // solve handles in parallel with TBB
  // Band sweeps that move the active-set front between whole-system solves (see bbw.cpp): the band's
  // width in rings around the front and the most band solves per sweep. 0 turns them off (the
  // optimum is the same, reached in more whole-system factorisations).
  int band_rings = 2;
  int band_iterations = 4;
  // A whole-system solve whose active set differs from the last factorised one in at most this many
  // variables reuses that factorisation (a small dense Schur complement; each changed variable costs
  // one solve with the factor, about 1/20 of a factorisation on the bear). 0: always refactorise.
  int max_update = 16;
};

struct BbwStats {
  std::vector<int> iterations;  // per handle: whole-system factorisations beyond the shared first one
  std::vector<int> band_factorizations;  // per handle: factorisations of band systems (small)
  std::vector<int> updates;     // per handle: whole-system solves by a low-rank update of the last factor
  std::vector<bool> converged;  // per handle: KKT conditions met within max_iterations
  double assembly_ms = 0;       // L, M, Q assembly
  double analyze_ms = 0;        // the shared first factorisation (only fixed vertices clamped), on the
                                // first unseeded solve (0 until then)
  double solve_ms = 0;          // last solve(): factorisations and active-set iterations
};

// The QP's matrices on their own (what BbwSolver assembles; a separate function so that tests can
// check the discretisation against its formulas).
struct BiharmonicSystem {
  // #V × #V cotangent Laplacian, L_ij = −½(cot α_ij + cot β_ij) over the one or two triangles of edge
  // (i, j) (α, β the angles opposite it), L_ii = −Σ_j L_ij: symmetric positive semidefinite, L·1 = 0.
  Eigen::SparseMatrix<double> L;
  Eigen::VectorXd mass;           // #V lumped barycentric mass: ⅓ of each incident triangle's area, px²
  Eigen::SparseMatrix<double> Q;  // L M⁻¹ L, #V × #V, symmetric positive semidefinite
};

// V: #V × 2 positions (px), F: #F × 3 triangles. Throws InputError (naming the triangle or vertex) for
// fewer than 3 vertices, non-finite positions, an index out of range, a degenerate triangle or a
// vertex in no triangle.
BiharmonicSystem assemble_biharmonic(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F);

// General boundary conditions: the weights of vertices[i] are fixed to row i of values (#C × #H, each
// row in [0, 1] and summing to 1). Handle j is the set of vertices whose row has a 1 in column j; every
// column needs one. Point handles are the special case of one vertex per handle with row e_j.
struct BbwConstraints {
  std::vector<int> vertices;
  Eigen::MatrixXd values;
};

class BbwSolver {
 public:
  // V: #V × 2 rest positions (px); F: #F × 3 triangles (indices into V, non-degenerate, every vertex
  // used); handles: #H distinct vertex indices. Throws InputError on bad input.
  // pinned: vertices of a fixed boundary (a region's border, anamorph/rig/region.h), distinct from the
  // handles: they are the vertices of one more, implicit handle, the identity, solved like the others
  // (w = 1 on them, 0 at the handles) and then left out of the result, so that the returned rows sum
  // to 1 − w_identity ≤ 1 and every handle's weight is exactly 0 on a pinned vertex.
  BbwSolver(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const std::vector<int>& handles,
            const BbwOptions& options = {}, const std::vector<int>& pinned = {});
  // The same with general boundary conditions (bones, cage edges; see BbwConstraints). Throws
  // InputError for a vertex listed twice or out of range, rows outside [0, 1] or not summing to 1, a
  // column without a vertex at 1, or a pinned vertex that is constrained.
  BbwSolver(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const BbwConstraints& constraints,
            const BbwOptions& options = {}, const std::vector<int>& pinned = {});
  ~BbwSolver();
  BbwSolver(const BbwSolver&) = delete;
  BbwSolver& operator=(const BbwSolver&) = delete;

  // #V × #H weights in [0, 1], rows summing to 1 (to 1 − the identity's weight with pinned vertices),
  // row of handle j's vertex = e_j exactly.
  Eigen::MatrixXd solve();
  // The same, with the first active sets read off an approximate solution `guess` (#V × #H, e.g. the
  // weights of a coarser mesh interpolated here): entries ≤ 0 start at the lower bound, ≥ 1 at the
  // upper. The result is the same optimum (the method stops on the KKT conditions); only the number of
  // iterations changes.
  Eigen::MatrixXd solve(const Eigen::MatrixXd& guess);
  // The per-handle QP solutions before row normalisation (clamped to [0, 1]), #V × #H (#H + 1 with
  // pinned vertices: the identity's column last). A guess for solve() has the same shape.
  Eigen::MatrixXd solve_unnormalized();
  Eigen::MatrixXd solve_unnormalized(const Eigen::MatrixXd& guess);

  const Eigen::SparseMatrix<double>& biharmonic() const;  // Q, #V × #V, symmetric
  const Eigen::SparseMatrix<double>& laplacian() const;   // L (cotangent, positive semidefinite)
  const Eigen::VectorXd& mass() const;                    // diagonal of M, px²
  // Vertices whose weights are not a QP variable: handle vertices and handle-free components.
  const std::vector<bool>& fixed() const;
  const BbwStats& stats() const;

 private:
  void init(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const BbwConstraints& constraints,
            const BbwOptions& options, const std::vector<int>& pinned);
  Eigen::MatrixXd solve_impl(const Eigen::MatrixXd* guess);
  Eigen::MatrixXd normalize(Eigen::MatrixXd W) const;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// One-shot form: BbwSolver(V, F, handles, options).solve().
Eigen::MatrixXd bbw_weights(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F,
                            const std::vector<int>& handles, const BbwOptions& options = {},
                            const std::vector<int>& pinned = {});
Eigen::MatrixXd bbw_weights(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F,
                            const BbwConstraints& constraints, const BbwOptions& options = {},
                            const std::vector<int>& pinned = {});

}  // namespace anamorph
