// The per-vertex weight problem: a small convex quadratic program over the
// probability simplex.
#ifndef SKINFIT_SOLVER_SIMPLEX_QP_H_
#define SKINFIT_SOLVER_SIMPLEX_QP_H_

#include <Eigen/Core>

namespace skinfit {

// Minimizes w^T H w - 2 g^T w subject to w >= 0 and sum(w) = 1, over the
// entries where allowed[i] is true (the others are 0), by a primal active-set
// method: exact up to rounding, finite. H (n x n, n <= ~32) must be symmetric
// positive definite on the allowed entries; w must have g's size. The free
// set's Cholesky factor grows by one row per entering entry (a pivoting LDLT
// takes over if a pivot is not clearly positive). Returns the number of iterations,
// or -1 if no entry is allowed or the iteration limit was hit (then *w holds
// the best feasible point found).
// At most kMaxSimplexQpSize unknowns; nothing is allocated on the heap.
constexpr int kMaxSimplexQpSize = 64;
int SolveSimplexQp(const Eigen::Ref<const Eigen::MatrixXd>& h, const Eigen::Ref<const Eigen::VectorXd>& g,
                   const Eigen::Ref<const Eigen::Array<bool, Eigen::Dynamic, 1>>& allowed,
                   Eigen::Ref<Eigen::VectorXd> w);

// The same from a warm start: *w (restricted to the allowed entries and
// renormalized) is the first iterate, so a solve after a small change of the
// problem (one entry disallowed, one candidate added) takes an iteration or
// two. Falls back to the cold start when *w has no positive allowed entry.
int SolveSimplexQpFrom(const Eigen::Ref<const Eigen::MatrixXd>& h, const Eigen::Ref<const Eigen::VectorXd>& g,
                       const Eigen::Ref<const Eigen::Array<bool, Eigen::Dynamic, 1>>& allowed,
                       Eigen::Ref<Eigen::VectorXd> w);

// The same with at most k nonzero entries, exactly: a depth-first branch and
// bound over supports. *w must hold the solution without the cardinality
// limit (over the same allowed entries); its relaxations bound every branch
// from below. The first branch followed removes the smallest weight each
// time (backward elimination), so the result is never worse than that
// heuristic; then an entry is either removed or kept for good, and branches
// whose relaxed minimum cannot beat the best support found are cut. At most
// max_solves QP solves (0: backward elimination alone): when the search is
// cut short, *w is the best support found and the result says so.
struct SparseQpResult {
  int solves = 0;         // QP solves spent
  bool complete = true;   // the search finished: *w is the optimum
  double objective = 0;   // w^T H w - 2 g^T w at *w
};
SparseQpResult SolveSparseSimplexQp(const Eigen::Ref<const Eigen::MatrixXd>& h,
                                    const Eigen::Ref<const Eigen::VectorXd>& g,
                                    const Eigen::Ref<const Eigen::Array<bool, Eigen::Dynamic, 1>>& allowed, int k,
                                    int max_solves, Eigen::Ref<Eigen::VectorXd> w);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_SIMPLEX_QP_H_
