// The per-vertex weight problem: a small convex quadratic program over the
// probability simplex.
#ifndef SKINFIT_SOLVER_SIMPLEX_QP_H_
#define SKINFIT_SOLVER_SIMPLEX_QP_H_

#include <Eigen/Core>

namespace skinfit {

// Minimizes w^T H w - 2 g^T w subject to w >= 0 and sum(w) = 1, over the
// entries where allowed[i] is true (the others are 0), by a primal active-set
// method: exact up to rounding, finite. H (n x n, n <= ~32) must be symmetric
// positive definite on the allowed entries; w must have g's size. Returns the number of iterations,
// or -1 if no entry is allowed or the iteration limit was hit (then *w holds
// the best feasible point found).
// At most kMaxSimplexQpSize unknowns; nothing is allocated on the heap.
constexpr int kMaxSimplexQpSize = 64;
int SolveSimplexQp(const Eigen::Ref<const Eigen::MatrixXd>& h, const Eigen::Ref<const Eigen::VectorXd>& g,
                   const Eigen::Ref<const Eigen::Array<bool, Eigen::Dynamic, 1>>& allowed,
                   Eigen::Ref<Eigen::VectorXd> w);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_SIMPLEX_QP_H_
