// The weight fit's prior rule for one vertex (solver/weight_fit_internal.h).
#include "solver/weight_fit_internal.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <tuple>

#include "model/weld.h"
#include "solver/parallel.h"
#include "solver/product_kernel.h"
#include "solver/turn_gram.h"

namespace skinfit {
namespace weight_fit_internal {

Coverage PullTowardPrior(const Problem& p, double mu, const int* cand, int n, const Outer& z, const MatC& h,
                         const VecC& g, double bnorm, const double* prior, MatC* hr, VecC* gr, BoolC* allowed,
                         Eigen::Ref<Eigen::VectorXd> w) {
  Coverage coverage;
  const double residual = w.head(n).dot(h * w.head(n)) - 2 * g.dot(w.head(n)) + bnorm / p.norm;
  if (residual <= kExactResidual * bnorm / p.norm) return coverage;
  int idx[kMaxCand];
  int m = 0;
  for (int a = 0; a < n; ++a)
    if (w[a] > 0 || prior[a] > 0) idx[m++] = a;
  // With the candidates next to them in the skeleton: weight slides unseen
  // between a joint and a child that barely turns, so whether the free solve
  // happened to use one of them must not decide what the rule does.
  const int m0 = m;
  for (int a = 0; a < n; ++a) {
    if (std::find(idx, idx + m0, a) != idx + m0) continue;
    bool next = false;
    for (int i = 0; i < m0 && !next; ++i) {
      next = p.parent_slot[cand[a]] == cand[idx[i]] || p.parent_slot[cand[idx[i]]] == cand[a];
    }
    if (next) idx[m++] = a;
  }
  std::sort(idx, idx + m);
  if (m < 2) return coverage;
  bool held = false;  // FitOptions::held_joints: every direction pulled
  for (int i = 0; i < m; ++i) held = held || p.held_slot[cand[idx[i]]];
  MatC basis = MatC::Zero(m, m - 1);  // Helmert: orthonormal columns, each summing to zero
  for (int k = 0; k < m - 1; ++k) {
    const double c = 1.0 / std::sqrt((k + 1.0) * (k + 2.0));
    for (int i = 0; i <= k; ++i) basis(i, k) = c;
    basis(k + 1, k) = -(k + 1) * c;
  }
  MatC hs(m, m), ts(m, m);
  const size_t je = p.eligible.size();
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < m; ++j) {
      hs(i, j) = h(idx[i], idx[j]);
      ts(i, j) = QuadForm(p.qsym_turn, je, cand[idx[i]], cand[idx[j]], z);
    }
  }
  const MatC a = basis.transpose() * hs * basis;
  MatC t = basis.transpose() * ts * basis;
  t.diagonal().array() += 1e-12 * std::max({a.trace(), t.trace(), 1e-300});
  // Every sigma >= threshold exactly when A - threshold T is positive
  // definite: one small Cholesky settles the usual case.
  if (!held && Eigen::LLT<MatC>(a - p.prior_threshold * t).info() == Eigen::Success) return coverage;
  // With T = L L^T: L^-1 A L^-T = X diag(sigma) X^T; the T-orthonormal
  // directions are P L^-T x_k, and mu sum_weak (x_k^T L^T P^T d)^2 is the
  // pull on d = w - prior.
  const Eigen::LLT<MatC> llt(t);
  MatC c = llt.matrixL().solve(a);
  c = llt.matrixL().solve(MatC(c.transpose()));
  const Eigen::SelfAdjointEigenSolver<MatC> eig(c);
  const MatC lx = llt.matrixL() * eig.eigenvectors();
  MatC weak = MatC::Zero(n, m - 1);
  int k_weak = 0;
  double determined = 0;
  for (int k = 0; k < m - 1; ++k) {
    const double sigma = std::max(0.0, eig.eigenvalues()[k]);
    if (sigma >= p.prior_threshold && !held) {
      determined += 1;
      continue;
    }
    determined += sigma / (sigma + mu);
    const VecC col = basis * lx.col(k);
    for (int i = 0; i < m; ++i) weak(idx[i], k_weak) = col[i];
    ++k_weak;
  }
  coverage.determined = static_cast<float>(determined / (m - 1));
  coverage.pulled = k_weak > 0;
  if (k_weak == 0) return coverage;
  const auto zw = weak.leftCols(k_weak);
  VecC prior_c(n);
  for (int a2 = 0; a2 < n; ++a2) prior_c[a2] = prior[a2];
  hr->noalias() += mu * zw * zw.transpose();
  gr->noalias() += mu * zw * (zw.transpose() * prior_c);
  *allowed = BoolC::Constant(n, false);
  for (int i = 0; i < m; ++i) (*allowed)[idx[i]] = true;
  SolveSimplexQpFrom(*hr, *gr, *allowed, w);
  return coverage;
}

}  // namespace weight_fit_internal
}  // namespace skinfit
