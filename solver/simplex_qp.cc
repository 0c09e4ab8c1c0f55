#include "solver/simplex_qp.h"

#include <Eigen/Cholesky>
#include <vector>

namespace skinfit {

int SolveSimplexQp(const Eigen::MatrixXd& h, const Eigen::VectorXd& g, const Eigen::Array<bool, Eigen::Dynamic, 1>& allowed,
                   Eigen::VectorXd* w) {
  const int n = static_cast<int>(g.size());
  w->setZero(n);
  // Start at the best vertex of the simplex: the allowed e_k with the least
  // objective H_kk - 2 g_k.
  int start = -1;
  for (int k = 0; k < n; ++k) {
    if (allowed[k] && (start < 0 || h(k, k) - 2 * g[k] < h(start, start) - 2 * g[start])) start = k;
  }
  if (start < 0) return -1;
  (*w)[start] = 1;
  std::vector<char> free(n, 0);
  free[start] = 1;
  const double scale = h.diagonal().cwiseAbs().maxCoeff() + g.cwiseAbs().maxCoeff() + 1e-300;
  const int max_iterations = 10 * n + 20;
  std::vector<int> idx;
  Eigen::MatrixXd hf;
  Eigen::VectorXd gf, z1, z2, target(n);
  for (int it = 1; it <= max_iterations; ++it) {
    idx.clear();
    for (int k = 0; k < n; ++k)
      if (free[k]) idx.push_back(k);
    const int m = static_cast<int>(idx.size());
    hf.resize(m, m);
    gf.resize(m);
    for (int a = 0; a < m; ++a) {
      gf[a] = g[idx[a]];
      for (int b = 0; b < m; ++b) hf(a, b) = h(idx[a], idx[b]);
    }
    // Equality-constrained minimum on the free set: H_F w = g_F + nu 1,
    // 1^T w = 1.
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(hf);
    z1 = ldlt.solve(gf);
    z2 = ldlt.solve(Eigen::VectorXd::Ones(m));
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
    const Eigen::VectorXd grad = h * *w - g;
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
    if (entering < 0) return it;
    free[entering] = 1;
  }
  return -1;
}

}  // namespace skinfit
