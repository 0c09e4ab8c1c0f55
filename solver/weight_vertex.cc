// The weight fit's per-vertex solve (solver/weight_fit_internal.h).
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

std::vector<double> SymmetricCoefficients(const Eigen::MatrixXd& q, int je) {
  std::vector<double> out(static_cast<size_t>(je) * je * 10);
  for (int a = 0; a < je; ++a) {
    for (int b = 0; b < je; ++b) {
      const auto qab = q.block<4, 4>(4 * a, 4 * b);
      double* cf = &out[(static_cast<size_t>(a) * je + b) * 10];
      int k = 0;
      for (int i = 0; i < 4; ++i)
        for (int j = i; j < 4; ++j) cf[k++] = i == j ? qab(i, i) : qab(i, j) + qab(j, i);
    }
  }
  return out;
}

void Scatter(const SkinWeights& w, int v, const Problem& p, double scale, std::vector<double>* dense) {
  for (int s = 0; s < w.max_influences(); ++s) {
    if (w.weights(s, v) <= 0) continue;
    const int slot = p.slot_of_joint[w.joints(s, v)];
    if (slot >= 0) (*dense)[slot] += scale * w.weights(s, v);
  }
}

void BuildSystem(const Problem& p, const int* cand, int n, const Outer& z, const Eigen::Vector4d& uh, const double* r,
                 MatC* h, VecC* g) {
  h->resize(n, n);
  g->resize(n);
  for (int a = 0; a < n; ++a) {
    (*g)[a] = uh.dot(Eigen::Map<const Eigen::Vector4d>(r + 4 * a)) / p.norm;
    for (int b = a; b < n; ++b) (*h)(a, b) = (*h)(b, a) = QuadForm(p, cand[a], cand[b], z) / p.norm;
  }
}

void SolveUnsparsified(const MatC& h, const VecC& g, const double* tie, const double* smooth, double lambda, MatC* hr,
                       VecC* gr, Eigen::Ref<Eigen::VectorXd> w, bool warm) {
  const int n = static_cast<int>(g.size());
  *hr = h;
  *gr = g;
  const double eps = 1e-11 * std::max(h.trace() / n, 1e-300);
  for (int a = 0; a < n; ++a) {
    (*hr)(a, a) += lambda + eps;
    (*gr)[a] += eps * tie[a] + (smooth ? lambda * smooth[a] : 0.0);
  }
  if (warm) {
    SolveSimplexQpFrom(*hr, *gr, BoolC::Constant(n, true), w);
  } else {
    SolveSimplexQp(*hr, *gr, BoolC::Constant(n, true), w);
  }
}

void StoreInfluences(const Problem& p, const int* cand, int n, const Eigen::Ref<const Eigen::VectorXd>& w,
                     bool normalize, int v, SkinWeights* out) {
  std::pair<double, int> inf[kMaxCand];
  int m = 0;
  for (int a = 0; a < n; ++a)
    if (w[a] > 0) inf[m++] = {w[a], p.eligible[cand[a]]};
  std::sort(inf, inf + m,
            [](const auto& x, const auto& y) { return x.first != y.first ? x.first > y.first : x.second < y.second; });
  double sum = 0;
  for (int i = 0; i < m; ++i) sum += inf[i].first;
  for (int s = 0; s < p.k; ++s) {
    out->joints(s, v) = s < m ? inf[s].second : 0;
    out->weights(s, v) = s < m ? (normalize ? inf[s].first / sum : inf[s].first) : 0;
  }
}

double SparsifyAndStore(const Problem& p, const int* cand, int n, const MatC& h, const VecC& g, const MatC& hr,
                        const VecC& gr, const BoolC& allowed, double bnorm, int v, Eigen::Ref<Eigen::VectorXd> w,
                        SkinWeights* out, bool exact, bool* cut) {
  exact = exact && p.exact_support;
  const SparseQpResult sparse = SolveSparseSimplexQp(hr, gr, allowed, p.k, exact ? kSupportSearchSolves : 0, w);
  *cut = exact && !sparse.complete;
  StoreInfluences(p, cand, n, w, true, v, out);
  return std::max(0.0, w.head(n).dot(h * w.head(n)) - 2 * g.dot(w.head(n)) + bnorm / p.norm);
}

double SolveVertex(const Problem& p, const VertexData& d, int v, const Eigen::Vector3d& u, const double* tie,
                   const double* smooth, double lambda, const double* prior, double mu, bool exact, Coverage* coverage,
                   SkinWeights* out) {
  const int* cand = &d.cand[static_cast<size_t>(v) * p.cmax];
  int n = 0;
  while (n < p.cmax && cand[n] >= 0) ++n;
  const Eigen::Vector4d uh(u.x(), u.y(), u.z(), 1.0);
  const Outer z = MakeOuter(uh);
  MatC h, hr;
  VecC g, gr;
  BuildSystem(p, cand, n, z, uh, d.r.col(v).data(), &h, &g);
  // Start from the vertex's weights of the previous pass (a feasible point
  // near the new minimum).
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxCand, 1> w = Eigen::VectorXd::Zero(n);
  for (int s2i = 0; s2i < p.k; ++s2i) {
    if (out->weights(s2i, v) <= 0) continue;
    const int slot = p.slot_of_joint[out->joints(s2i, v)];
    for (int a = 0; a < n; ++a)
      if (cand[a] == slot) w[a] = out->weights(s2i, v);
  }
  SolveUnsparsified(h, g, tie, smooth, lambda, &hr, &gr, w, true);
  BoolC allowed = BoolC::Constant(n, true);
  if (prior) *coverage = PullTowardPrior(p, mu, cand, n, z, h, g, d.bnorm[v], prior, &hr, &gr, &allowed, w);
  return SparsifyAndStore(p, cand, n, h, g, hr, gr, allowed, d.bnorm[v], v, w, out, exact && !coverage->pulled,
                          &coverage->search_cut);
}

double GuardWithInputWeights(const Problem& p, const int* cand, int n, const MatC& h, const VecC& g, double bnorm,
                             const double* tie_joint, bool tie_is_input, double cost, int v, SkinWeights* out) {
  if (!tie_is_input) return cost;
  VecC w_in(n);
  int nnz = 0;
  double sum = 0;
  for (int a = 0; a < n; ++a) {
    w_in[a] = tie_joint[cand[a]];
    nnz += w_in[a] > 0 ? 1 : 0;
    sum += w_in[a];
  }
  double total = 0;
  for (int a = 0; a < static_cast<int>(p.eligible.size()); ++a) total += tie_joint[a];
  if (nnz > p.k || std::abs(sum - total) > 1e-12 || !(sum > 0)) return cost;  // not all among the candidates
  w_in /= sum;
  const double cost_in = std::max(0.0, w_in.dot(h * w_in) - 2 * g.dot(w_in) + bnorm / p.norm);
  if (!(cost_in < cost)) return cost;
  StoreInfluences(p, cand, n, w_in, false, v, out);
  return cost_in;
}

double SolveAndCompleteCandidates(const Problem& p, const Eigen::Ref<const Eigen::VectorXd>& rall,
                                  const Eigen::Vector4d& uh, double bnorm, const double* tie_joint, bool tie_is_input,
                                  int* cand, int* n_io, double* r, int v, double* prior_out, bool exact,
                                  VertexOutputs& outs) {
  int n = *n_io;
  const int je = static_cast<int>(p.eligible.size());
  const Outer z = MakeOuter(uh);
  MatC h, hr;
  VecC g, gr;
  double tie[kMaxCand];
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxCand, 1> w;
  // With p.warm_from_input the first round starts from the input weights.
  const bool warm_input = p.warm_from_input && tie_is_input;
  if (warm_input) {
    w.resize(n);
    for (int a = 0; a < n; ++a) w[a] = tie_joint[cand[a]];
  }
  for (int round = 0;; ++round) {
    for (int a = 0; a < n; ++a) tie[a] = tie_joint[cand[a]];
    BuildSystem(p, cand, n, z, uh, r, &h, &g);
    // Later rounds start from the last solution (a candidate joined at 0).
    const int n_old = static_cast<int>(w.size());
    w.conservativeResize(n);
    for (int a = n_old; a < n; ++a) w[a] = 0;
    SolveUnsparsified(h, g, tie, nullptr, 0.0, &hr, &gr, w, round > 0 || warm_input);
    if (round >= 8 || n == je) break;
    double nu = 0, wmax = -1;
    for (int a = 0; a < n; ++a) {
      if (w[a] > wmax) {
        wmax = w[a];
        nu = h.row(a).dot(w) - g[a];
      }
    }
    const double scale = std::max(h.trace() / n, 1e-300);
    int best = -1;
    double most_negative = -1e-10 * scale;
    for (int j = 0; j < je; ++j) {
      if (std::find(cand, cand + n, j) != cand + n) continue;
      double hj = 0;
      for (int a = 0; a < n; ++a)
        if (w[a] > 0) hj += w[a] * QuadForm(p, j, cand[a], z);
      const double mult = (hj - uh.dot(rall.segment<4>(4 * j))) / p.norm - nu;
      if (mult < most_negative) {
        most_negative = mult;
        best = j;
      }
    }
    if (best < 0) break;
    int slot = -1;
    if (n < p.cmax) {
      slot = n++;
    } else {
      for (int a = n - 1; a >= 0 && slot < 0; --a)
        if (w[a] == 0 && !(tie_is_input && tie_joint[cand[a]] > 0)) slot = a;
      if (slot < 0) break;
    }
    cand[slot] = best;
    Eigen::Map<Eigen::Vector4d>(r + 4 * slot) = rall.segment<4>(4 * best);
  }
  *n_io = n;
  double prior[kMaxCand];
  const bool have_prior = tie_is_input && !p.qsym_turn.empty();
  if (have_prior) {
    double sum = 0;
    for (int a = 0; a < n; ++a) sum += prior[a] = tie_joint[cand[a]];
    for (int a = 0; a < n; ++a) prior[a] /= sum;
    if (prior_out) std::copy(prior, prior + n, prior_out);
  }
  // Per prior strength: the prior rule, then the support search (exact where
  // the examples determine the weights and `exact` asks for it) and the
  // guard; into *out, and with the exact search into *exact_out too when
  // that is asked for.
  double first_cost = 0;
  for (int s = 0; s < outs.count; ++s) {
    MatC hs = hr;
    VecC gs = gr, ws = w;
    BoolC allowed = BoolC::Constant(n, true);
    Coverage& coverage = outs.coverage[s];
    coverage = Coverage();
    if (have_prior && outs.mu[s] > 0) {
      coverage = PullTowardPrior(p, outs.mu[s], cand, n, z, h, g, bnorm, prior, &hs, &gs, &allowed, ws);
    }
    auto finish = [&](bool search, VecC wv, SkinWeights* dst) {
      bool cut = false;
      const double c = SparsifyAndStore(p, cand, n, h, g, hs, gs, allowed, bnorm, v, wv, dst, search, &cut);
      if (search) coverage.search_cut = cut;
      return GuardWithInputWeights(p, cand, n, h, g, bnorm, tie_joint, tie_is_input, c, v, dst);
    };
    if (outs.exact_out[s]) outs.exact_cost[s] = finish(!coverage.pulled, ws, outs.exact_out[s]);
    outs.cost[s] = finish(exact && !coverage.pulled, ws, outs.out[s]);
    if (s == 0) first_cost = outs.cost[s];
  }
  return first_cost;
}

}  // namespace weight_fit_internal
}  // namespace skinfit
