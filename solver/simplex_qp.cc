#include "solver/simplex_qp.h"

#include <Eigen/Cholesky>
#include <cmath>

namespace skinfit {

namespace {

constexpr int kMax = kMaxSimplexQpSize;
using MatN = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMax, kMax>;
using VecN = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMax, 1>;

// The objective's scale, for the tolerance on the multipliers.
double Scale(const Eigen::Ref<const Eigen::MatrixXd>& h, const Eigen::Ref<const Eigen::VectorXd>& g) {
  return h.diagonal().cwiseAbs().maxCoeff() + g.cwiseAbs().maxCoeff() + 1e-300;
}

// The allowed e_k with the least objective H_kk - 2 g_k, or -1.
int BestVertex(const Eigen::Ref<const Eigen::MatrixXd>& h, const Eigen::Ref<const Eigen::VectorXd>& g,
               const Eigen::Ref<const Eigen::Array<bool, Eigen::Dynamic, 1>>& allowed) {
  int start = -1;
  for (int k = 0; k < g.size(); ++k) {
    if (allowed[k] && (start < 0 || h(k, k) - 2 * g[k] < h(start, start) - 2 * g[start])) start = k;
  }
  return start;
}

// The free set's Cholesky factor H_F = L L^T, rows in the order the entries
// joined (an entering entry appends one row; a leaving one refactors).
// Fails (returns false) on a pivot that is not clearly positive: the caller
// then uses the pivoting LDLT path.
class FreeSet {
 public:
  FreeSet(const Eigen::Ref<const Eigen::MatrixXd>& h) : h_(h) {}
  int size() const { return m_; }
  int at(int a) const { return idx_[a]; }
  bool Append(int k) {
    double* row = l_[m_];
    for (int b = 0; b < m_; ++b) {
      double s = h_(k, idx_[b]);
      for (int c = 0; c < b; ++c) s -= row[c] * l_[b][c];
      row[b] = s * inv_[b];
    }
    double d = h_(k, k);
    for (int c = 0; c < m_; ++c) d -= row[c] * row[c];
    if (!(d > 1e-14 * std::abs(h_(k, k)))) return false;
    row[m_] = std::sqrt(d);
    inv_[m_] = 1.0 / row[m_];
    idx_[m_++] = k;
    return true;
  }
  bool Remove(int k) {
    int keep[kMax], n = 0;
    for (int a = 0; a < m_; ++a)
      if (idx_[a] != k) keep[n++] = idx_[a];
    m_ = 0;
    for (int a = 0; a < n; ++a)
      if (!Append(keep[a])) return false;
    return true;
  }
  // Solves H_F x = y for two right-hand sides at once (in place).
  void Solve(double* y1, double* y2) const {
    for (int a = 0; a < m_; ++a) {
      double s1 = y1[a], s2 = y2[a];
      for (int c = 0; c < a; ++c) {
        s1 -= l_[a][c] * y1[c];
        s2 -= l_[a][c] * y2[c];
      }
      y1[a] = s1 * inv_[a];
      y2[a] = s2 * inv_[a];
    }
    for (int a = m_ - 1; a >= 0; --a) {
      double s1 = y1[a], s2 = y2[a];
      for (int c = a + 1; c < m_; ++c) {
        s1 -= l_[c][a] * y1[c];
        s2 -= l_[c][a] * y2[c];
      }
      y1[a] = s1 * inv_[a];
      y2[a] = s2 * inv_[a];
    }
  }

 private:
  const Eigen::Ref<const Eigen::MatrixXd>& h_;
  int m_ = 0;
  int idx_[kMax];
  double l_[kMax][kMax];
  double inv_[kMax];  // 1 / l_[a][a]
};

// The pivoting path (any H that is positive definite on the allowed
// entries, however poorly conditioned): each iteration factors the free
// block afresh with Eigen's LDLT.
int SolveWithLdlt(const Eigen::Ref<const Eigen::MatrixXd>& h, const Eigen::Ref<const Eigen::VectorXd>& g,
                  const Eigen::Ref<const Eigen::Array<bool, Eigen::Dynamic, 1>>& allowed, VecN* w) {
  const int n = static_cast<int>(g.size());
  char free[kMax] = {0};
  for (int k = 0; k < n; ++k) free[k] = (*w)[k] > 0;
  const double scale = Scale(h, g);
  const int max_iterations = 10 * n + 20;
  int idx[kMax];
  MatN hf;
  VecN gf, z1, z2, target(n), grad(n);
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
    grad.noalias() = h * *w;
    grad -= g;
    int entering = -1;
    double most_negative = -1e-13 * scale;
    for (int k = 0; k < n; ++k) {
      if (free[k] || !allowed[k]) continue;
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

// The primal active-set method from the feasible point *w (its support is
// the first free set). Returns the iterations, -1 at the limit, or -2 when
// the factor met a pivot that is not clearly positive (*w is then the last
// feasible point, a valid start for the pivoting path).
int SolveWithCholesky(const Eigen::Ref<const Eigen::MatrixXd>& h, const Eigen::Ref<const Eigen::VectorXd>& g,
                      const Eigen::Ref<const Eigen::Array<bool, Eigen::Dynamic, 1>>& allowed, VecN* w) {
  const int n = static_cast<int>(g.size());
  FreeSet fs(h);
  char free[kMax] = {0};
  for (int k = 0; k < n; ++k) {
    if ((*w)[k] > 0) {
      free[k] = 1;
      if (!fs.Append(k)) return -2;
    }
  }
  const double scale = Scale(h, g);
  const int max_iterations = 10 * n + 20;
  double z1[kMax], z2[kMax];
  for (int it = 1; it <= max_iterations; ++it) {
    const int m = fs.size();
    // Equality-constrained minimum on the free set: H_F w = g_F + nu 1,
    // 1^T w = 1.
    for (int a = 0; a < m; ++a) {
      z1[a] = g[fs.at(a)];
      z2[a] = 1;
    }
    fs.Solve(z1, z2);
    double s1 = 0, s2 = 0;
    for (int a = 0; a < m; ++a) {
      s1 += z1[a];
      s2 += z2[a];
    }
    const double nu = (1.0 - s1) / s2;
    double alpha = 1.0;
    int blocking = -1;
    for (int a = 0; a < m; ++a) {
      const int k = fs.at(a);
      const double t = z1[a] + nu * z2[a];
      z1[a] = t;
      if (t < 0) {
        const double step = (*w)[k] / ((*w)[k] - t);
        if (step < alpha) {
          alpha = step;
          blocking = k;
        }
      }
    }
    if (blocking >= 0) {
      // Move to the boundary and fix the blocking weight at 0.
      double sum = 0;
      for (int a = 0; a < m; ++a) {
        const int k = fs.at(a);
        (*w)[k] = k == blocking ? 0.0 : std::max(0.0, (*w)[k] + alpha * (z1[a] - (*w)[k]));
        sum += (*w)[k];
      }
      if (sum > 0)
        for (int a = 0; a < m; ++a) (*w)[fs.at(a)] /= sum;
      free[blocking] = 0;
      if (!fs.Remove(blocking)) return -2;
      continue;
    }
    for (int a = 0; a < m; ++a) (*w)[fs.at(a)] = z1[a];
    // Multipliers of the fixed weights: (H w - g)_k - nu.
    int entering = -1;
    double most_negative = -1e-13 * scale;
    for (int k = 0; k < n; ++k) {
      if (free[k] || !allowed[k]) continue;
      double grad = -g[k];
      for (int a = 0; a < m; ++a) grad += h(k, fs.at(a)) * z1[a];
      const double mult = grad - nu;
      if (mult < most_negative) {
        most_negative = mult;
        entering = k;
      }
    }
    if (entering < 0) return it;
    free[entering] = 1;
    if (!fs.Append(entering)) return -2;
  }
  return -1;
}

int Solve(const Eigen::Ref<const Eigen::MatrixXd>& h, const Eigen::Ref<const Eigen::VectorXd>& g,
          const Eigen::Ref<const Eigen::Array<bool, Eigen::Dynamic, 1>>& allowed, VecN* w,
          Eigen::Ref<Eigen::VectorXd> w_out) {
  int result = SolveWithCholesky(h, g, allowed, w);
  if (result == -2) result = SolveWithLdlt(h, g, allowed, w);
  w_out = *w;
  return result;
}

}  // namespace

int SolveSimplexQp(const Eigen::Ref<const Eigen::MatrixXd>& h, const Eigen::Ref<const Eigen::VectorXd>& g,
                   const Eigen::Ref<const Eigen::Array<bool, Eigen::Dynamic, 1>>& allowed,
                   Eigen::Ref<Eigen::VectorXd> w_out) {
  const int n = static_cast<int>(g.size());
  if (n > kMax) return -1;
  const int start = BestVertex(h, g, allowed);
  if (start < 0) {
    w_out.setZero();
    return -1;
  }
  VecN w = VecN::Zero(n);
  w[start] = 1;
  return Solve(h, g, allowed, &w, w_out);
}

int SolveSimplexQpFrom(const Eigen::Ref<const Eigen::MatrixXd>& h, const Eigen::Ref<const Eigen::VectorXd>& g,
                       const Eigen::Ref<const Eigen::Array<bool, Eigen::Dynamic, 1>>& allowed,
                       Eigen::Ref<Eigen::VectorXd> w_io) {
  const int n = static_cast<int>(g.size());
  if (n > kMax) return -1;
  VecN w = VecN::Zero(n);
  double sum = 0;
  for (int k = 0; k < n; ++k) {
    if (allowed[k] && w_io[k] > 0 && std::isfinite(w_io[k])) {
      w[k] = w_io[k];
      sum += w[k];
    }
  }
  if (!(sum > 0)) return SolveSimplexQp(h, g, allowed, w_io);
  w /= sum;
  return Solve(h, g, allowed, &w, w_io);
}

namespace {

using BoolN = Eigen::Array<bool, Eigen::Dynamic, 1, 0, kMax, 1>;

template <typename Vec>
double Objective(const Eigen::Ref<const Eigen::MatrixXd>& h, const Eigen::Ref<const Eigen::VectorXd>& g,
                 const Vec& w) {
  const int n = static_cast<int>(w.size());
  double f = 0;
  for (int a = 0; a < n; ++a) {
    if (w[a] == 0) continue;
    double row = 0;
    for (int b = 0; b < n; ++b)
      if (w[b] != 0) row += h(a, b) * w[b];
    f += w[a] * (row - 2 * g[a]);
  }
  return f;
}

struct Search {
  const Eigen::Ref<const Eigen::MatrixXd>& h;
  const Eigen::Ref<const Eigen::VectorXd>& g;
  int k;
  int max_solves;
  double tol;
  SparseQpResult result;
  VecN best;
  bool have_best = false;

  void Offer(const VecN& w, double f) {
    if (!have_best || f < result.objective) {
      best = w;
      result.objective = f;
      have_best = true;
    }
  }
  bool Spend() {
    if (max_solves > 0 && result.solves >= max_solves) {
      result.complete = false;
      return false;
    }
    ++result.solves;
    return true;
  }

  // A node: the entries still allowed, those kept for good (`kept` of them),
  // and the relaxed minimum over the allowed ones.
  void Explore(const BoolN& allowed, const BoolN& keep, int kept, const VecN& w, double f) {
    if (have_best && f >= result.objective - tol) return;
    int nnz = 0, branch = -1;
    for (int a = 0; a < w.size(); ++a) {
      if (w[a] <= 0) continue;
      ++nnz;
      if (!keep[a] && (branch < 0 || w[a] < w[branch])) branch = a;
    }
    if (nnz <= k) {
      Offer(w, f);
      return;
    }
    if (branch < 0) return;  // cannot happen: at most k entries are kept
    {
      BoolN without = allowed;
      without[branch] = false;
      VecN w1 = w;
      if (!Spend()) return;
      SolveSimplexQpFrom(h, g, without, w1);
      Explore(without, keep, kept, w1, Objective(h, g, w1));
    }
    if (max_solves == 0) return;  // backward elimination only
    BoolN keep2 = keep;
    keep2[branch] = true;
    if (kept + 1 < k) {
      Explore(allowed, keep2, kept + 1, w, f);
      return;
    }
    // k entries kept: the support is decided.
    if (!Spend()) return;
    VecN w2 = w;
    SolveSimplexQpFrom(h, g, keep2, w2);
    Offer(w2, Objective(h, g, w2));
  }
};

}  // namespace

SparseQpResult SolveSparseSimplexQp(const Eigen::Ref<const Eigen::MatrixXd>& h,
                                    const Eigen::Ref<const Eigen::VectorXd>& g,
                                    const Eigen::Ref<const Eigen::Array<bool, Eigen::Dynamic, 1>>& allowed, int k,
                                    int max_solves, Eigen::Ref<Eigen::VectorXd> w_io) {
  const int n = static_cast<int>(g.size());
  int nnz = 0;
  for (int a = 0; a < n; ++a) nnz += w_io[a] > 0;
  if (nnz <= k) {  // already sparse enough: the usual case on clean data
    SparseQpResult done;
    done.objective = Objective(h, g, w_io);
    return done;
  }
  Search s{h, g, k, max_solves, 0.0, SparseQpResult(), VecN(), false};
  VecN w = w_io;
  BoolN allow(n);
  for (int a = 0; a < n; ++a) allow[a] = allowed[a];
  const double f = Objective(h, g, w);
  s.tol = 1e-13 * (Scale(h, g) + std::abs(f));
  s.Explore(allow, BoolN::Constant(n, false), 0, w, f);
  if (s.have_best) w_io = s.best;
  s.result.objective = s.have_best ? s.result.objective : f;
  return s.result;
}

}  // namespace skinfit
