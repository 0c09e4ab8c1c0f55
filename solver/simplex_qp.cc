#include "solver/simplex_qp.h"

#include <Eigen/Cholesky>

namespace skinfit {

namespace {
constexpr int kMax = kMaxSimplexQpSize;
using MatN = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMax, kMax>;
using VecN = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMax, 1>;
}  // namespace

int SolveSimplexQp(const Eigen::Ref<const Eigen::MatrixXd>& h, const Eigen::Ref<const Eigen::VectorXd>& g,
                   const Eigen::Ref<const Eigen::Array<bool, Eigen::Dynamic, 1>>& allowed,
                   Eigen::Ref<Eigen::VectorXd> w_out) {
  const int n = static_cast<int>(g.size());
  if (n > kMax) return -1;
  VecN w_store = VecN::Zero(n);
  VecN* w = &w_store;
  // Start at the best vertex of the simplex: the allowed e_k with the least
  // objective H_kk - 2 g_k.
  int start = -1;
  for (int k = 0; k < n; ++k) {
    if (allowed[k] && (start < 0 || h(k, k) - 2 * g[k] < h(start, start) - 2 * g[start])) start = k;
  }
  if (start < 0) {
    w_out.setZero();
    return -1;
  }
  (*w)[start] = 1;
  char free[kMax] = {0};
  free[start] = 1;
  const double scale = h.diagonal().cwiseAbs().maxCoeff() + g.cwiseAbs().maxCoeff() + 1e-300;
  const int max_iterations = 10 * n + 20;
  int idx[kMax];
  MatN hf;
  VecN gf, z1, z2, target(n), grad(n);
  int result = -1;
  for (int it = 1; it <= max_iterations; ++it) {
    int m = 0;
    for (int k = 0; k < n; ++k)
      if (free[k]) idx[m++] = k;
    hf.resize(m, m);
    gf.resize(m);
    for (int a = 0; a < m; ++a) {
      gf[a] = g[idx[a]];
      for (int b = 0; b < m; ++b) hf(a, b) = h(idx[a], idx[b]);
    }
    // Equality-constrained minimum on the free set: H_F w = g_F + nu 1,
    // 1^T w = 1.
    const Eigen::LDLT<MatN> ldlt(hf);
    z1 = ldlt.solve(gf);
    z2 = ldlt.solve(VecN::Ones(m));
    const double nu = (1.0 - z1.sum()) / z2.sum();
    target.setZero();
    for (int a = 0; a < m; ++a) target[idx[a]] = z1[a] + nu * z2[a];
    double alpha = 1.0;
    int blocking = -1;
    for (int a = 0; a < m; ++a) {
      const int k = idx[a];
      if (target[k] < 0) {
        const double step = (*w)[k] / ((*w)[k] - target[k]);
        if (step < alpha) {
          alpha = step;
          blocking = k;
        }
      }
    }
    if (blocking >= 0) {
      // Move to the boundary and fix the blocking weight at 0.
      *w += alpha * (target - *w);
      (*w)[blocking] = 0;
      free[blocking] = 0;
      for (int k = 0; k < n; ++k)
        if (!free[k]) (*w)[k] = 0;
      const double sum = w->sum();
      if (sum > 0) *w /= sum;
      continue;
    }
    *w = target;
    // Multipliers of the fixed weights: grad_k - nu, where grad = H w - g.
    grad.noalias() = h * *w;
    grad -= g;
    int entering = -1;
    double most_negative = -1e-13 * scale;
    for (int k = 0; k < n; ++k) {
      if (free[k] || !allowed[k]) continue;
      // On the free set H w - g = nu 1; the multiplier of w_k >= 0 is grad_k - nu.
      const double mult = grad[k] - nu;
      if (mult < most_negative) {
        most_negative = mult;
        entering = k;
      }
    }
    if (entering < 0) {
      result = it;
      break;
    }
    free[entering] = 1;
  }
  w_out = *w;
  return result;
}

}  // namespace skinfit
