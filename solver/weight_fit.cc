#include "solver/weight_fit.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>
#include <sstream>
#include <tuple>

#include "model/weld.h"
#include "solver/parallel.h"
#include "solver/product_kernel.h"
#include "solver/simplex_qp.h"
#include "solver/turn_gram.h"
#include "model/work_limits.h"

namespace skinfit {

namespace {

constexpr int kBlock = 64;  // vertices per GEMM block (fixed: results do not depend on threads)

using Clock = std::chrono::steady_clock;

// Everything the per-vertex solves share.
struct Problem {
  int v_count = 0;
  int e_count = 0;                 // training examples
  std::vector<int> train;          // E: the ExampleSet index of each training example
  int first_train = -1;            // train[0] when train is a contiguous range, else -1
  std::vector<int> eligible;       // skeleton joints that may take weight
  std::vector<int> slot_of_joint;  // skeleton joint -> index in eligible, or -1
  Eigen::MatrixXd q;               // 4Je x 4Je: block (a, b) = sum_e w_e S_a^eT S_b^e
  std::vector<double> qsym;        // Je x Je x 10: u^T Q_ab u = qsym[ab] . Outer(u)
  // The prior rule: the same for the joint-turn poses ((S_a - I)^T (S_b - I)
  // summed over them, / 6 s^2), and its threshold; empty / 0 when inactive.
  std::vector<double> qsym_turn;
  double prior_threshold = 0;
  double prior_strength = 0;
  Eigen::MatrixXd mt;          // 4Je x 3E: row 4a+c, col 3e+k = w_e S_a^e(k, c)
  Eigen::VectorXd row_weight;  // 3E: w_e per target row
  double norm = 1;             // s^2 E_W
  bool exact_support = true;   // FitOptions::exact_support
  int cmax = 0;                // stored candidates per vertex
  int k = 4;
  std::vector<Eigen::Vector3d> joint_position;  // bind-space position of each eligible joint
  std::vector<int> parent_slot;                 // per eligible joint: its nearest eligible ancestor, or -1
};

// Per-vertex data kept between passes: the candidates, their r_a (4 each)
// and the weighted squared norm of the targets.
struct VertexData {
  std::vector<int> cand;           // V x cmax, -1 padded
  Eigen::MatrixXd r;               // 4 cmax x V
  Eigen::VectorXd bnorm;           // V
  std::vector<char> undetermined;  // V
};

// The 10 distinct products u_i u_j (i <= j) of a homogeneous point.
using Outer = Eigen::Matrix<double, 10, 1>;
Outer MakeOuter(const Eigen::Vector4d& u) {
  Outer z;
  int k = 0;
  for (int i = 0; i < 4; ++i)
    for (int j = i; j < 4; ++j) z[k++] = u[i] * u[j];
  return z;
}

// u^T Q_ab u from the symmetrized coefficients of Q (Je x Je blocks).
inline double QuadForm(const std::vector<double>& qsym, size_t je, int a, int b, const Outer& z) {
  const double* c = &qsym[(static_cast<size_t>(a) * je + b) * 10];
  double s = 0;
  for (int k = 0; k < 10; ++k) s += c[k] * z[k];
  return s;
}
inline double QuadForm(const Problem& p, int a, int b, const Outer& z) {
  return QuadForm(p.qsym, p.eligible.size(), a, b, z);
}

// The symmetrized coefficients of a 4Je x 4Je matrix of 4 x 4 blocks.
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

constexpr int kMaxCand = kMaxSimplexQpSize;
using MatC = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxCand, kMaxCand>;
using VecC = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxCand, 1>;
using BoolC = Eigen::Array<bool, Eigen::Dynamic, 1, 0, kMaxCand, 1>;

// Weld groups: vertices with (nearly) equal rest positions share a cell; a
// cell splits into solve groups of vertices whose targets also agree.
struct Welding {
  std::vector<int> rep;                    // V: representative vertex of each vertex's solve group
  std::vector<std::pair<int, int>> seams;  // coincident rest positions with different targets
};

Welding Weld(const Eigen::Matrix3Xd& rest, const ExampleSet& ex, const std::vector<int>& train, double tol) {
  Welding w;
  const int v_count = static_cast<int>(rest.cols());
  w.rep.resize(v_count);
  std::iota(w.rep.begin(), w.rep.end(), 0);
  // Rest-coincident groups (model/weld.h), each split into solve groups of
  // vertices whose training targets also agree within the tolerance.
  const std::vector<int> cell = WeldRepresentatives(rest, tol);
  std::vector<std::vector<int>> members(v_count);
  for (int v = 0; v < v_count; ++v)
    if (cell[v] != v) members[cell[v]].push_back(v);
  const double tol2 = tol * tol;
  for (int root = 0; root < v_count; ++root) {
    if (members[root].empty()) continue;
    std::vector<int> group = {root};
    group.insert(group.end(), members[root].begin(), members[root].end());
    std::vector<int> reps;
    for (int v : group) {
      bool merged = false;
      for (int r : reps) {
        bool same = true;
        for (size_t i = 0; i < train.size() && same; ++i) {
          const int e = train[i];
          same = (ex.targets.block<3, 1>(3 * e, v) - ex.targets.block<3, 1>(3 * e, r)).squaredNorm() <= tol2;
        }
        if (same) {
          w.rep[v] = r;
          merged = true;
          break;
        }
      }
      if (!merged) {
        for (int r : reps) w.seams.emplace_back(r, v);
        reps.push_back(v);
      }
    }
  }
  return w;
}

// Adjacency between solve groups (CSR over representatives) with rigidity
// weights.
struct Adjacency {
  std::vector<int> start;  // V + 1 (only representatives have entries)
  std::vector<int> nbr;
  std::vector<double> weight;
};

Adjacency BuildAdjacency(const Rig& rig, const Eigen::Matrix3Xd& rest, const ExampleSet& ex, const Problem& p,
                         const Welding& weld, double strain_half, int threads) {
  const int v_count = p.v_count;
  std::vector<std::pair<int, int>> edges;
  const Eigen::Matrix3Xi& t = rig.mesh.triangles;
  for (int f = 0; f < t.cols(); ++f) {
    for (int c = 0; c < 3; ++c) {
      int a = weld.rep[t(c, f)], b = weld.rep[t((c + 1) % 3, f)];
      if (a == b) continue;
      if (a > b) std::swap(a, b);
      edges.emplace_back(a, b);
    }
  }
  for (auto [a, b] : weld.seams) {
    a = weld.rep[a];
    b = weld.rep[b];
    if (a == b) continue;
    if (a > b) std::swap(a, b);
    edges.emplace_back(a, b);
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  // RMS relative length change of each edge over the training examples.
  std::vector<double> weight(edges.size());
  const double floor_len = 1e-6 * std::sqrt(p.norm / std::max(1, p.e_count)) + 1e-300;
  ParallelFor(static_cast<int>(edges.size()), 1024, threads, [&](int b0, int b1) {
    for (int i = b0; i < b1; ++i) {
      const auto [a, b] = edges[i];
      const double l0 = std::max((rest.col(a) - rest.col(b)).norm(), floor_len);
      double sum = 0, wsum = 0;
      for (int e = 0; e < p.e_count; ++e) {
        const int t = p.train[e];
        const double l = (ex.targets.block<3, 1>(3 * t, a) - ex.targets.block<3, 1>(3 * t, b)).norm();
        const double strain = (l - l0) / l0;
        sum += p.row_weight[3 * e] * strain * strain;
        wsum += p.row_weight[3 * e];
      }
      const double rms = std::sqrt(sum / std::max(wsum, 1e-300));
      weight[i] = 1.0 / (1.0 + (rms / strain_half) * (rms / strain_half));
    }
  });
  Adjacency adj;
  adj.start.assign(v_count + 1, 0);
  for (const auto& [a, b] : edges) {
    adj.start[a + 1]++;
    adj.start[b + 1]++;
  }
  for (int v = 0; v < v_count; ++v) adj.start[v + 1] += adj.start[v];
  adj.nbr.resize(adj.start[v_count]);
  adj.weight.resize(adj.start[v_count]);
  std::vector<int> fill(adj.start.begin(), adj.start.end() - 1);
  for (size_t i = 0; i < edges.size(); ++i) {
    const auto [a, b] = edges[i];
    adj.nbr[fill[a]] = b;
    adj.weight[fill[a]++] = weight[i];
    adj.nbr[fill[b]] = a;
    adj.weight[fill[b]++] = weight[i];
  }
  return adj;
}

// Dense eligible-slot weights of a vertex (for smoothing).
void Scatter(const SkinWeights& w, int v, const Problem& p, double scale, std::vector<double>* dense) {
  for (int s = 0; s < w.max_influences(); ++s) {
    if (w.weights(s, v) <= 0) continue;
    const int slot = p.slot_of_joint[w.joints(s, v)];
    if (slot >= 0) (*dense)[slot] += scale * w.weights(s, v);
  }
}

// The normalized data term of one vertex over its n candidates: H, g (from
// the candidates' r, 4 x n columns) and the constant ||b||^2 / norm.
void BuildSystem(const Problem& p, const int* cand, int n, const Outer& z, const Eigen::Vector4d& uh, const double* r,
                 MatC* h, VecC* g) {
  h->resize(n, n);
  g->resize(n);
  for (int a = 0; a < n; ++a) {
    (*g)[a] = uh.dot(Eigen::Map<const Eigen::Vector4d>(r + 4 * a)) / p.norm;
    for (int b = a; b < n; ++b) (*h)(a, b) = (*h)(b, a) = QuadForm(p, cand[a], cand[b], z) / p.norm;
  }
}

// Solves min w^T H' w - 2 g'^T w on the simplex, where H' and g' add the
// smoothing pull (lambda toward smooth) and a vanishing pull toward the
// tie-break target that makes the minimizer unique where the examples cannot
// tell joints apart (at no measurable cost). Writes the unsparsified solution.
void SolveUnsparsified(const MatC& h, const VecC& g, const double* tie, const double* smooth, double lambda, MatC* hr,
                       VecC* gr, Eigen::Ref<Eigen::VectorXd> w, bool warm = false) {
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

// Column v of *out: the positive entries of w (over the n candidates),
// largest first (ties: the lower joint), divided by their sum if `normalize`.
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

// QP solves the search for the best K-sparse support may spend per vertex.
constexpr int kSupportSearchSolves = 96;

// From the unsparsified solution (over the `allowed` entries): the best
// support of at most K influences (branch and bound; its first try is
// backward elimination), then the weights of column v of *out, sorted.
// Where the prior rule pulls on the vertex (`exact` false) the examples do
// not determine its weights, nor which K joints carry them: the support is
// the backward elimination's, which drops the smallest weights of the
// prior-pulled solution. Returns the data cost; *cut (if not null) is set
// when the search ran out of solves.
double SparsifyAndStore(const Problem& p, const int* cand, int n, const MatC& h, const VecC& g, const MatC& hr,
                        const VecC& gr, const BoolC& allowed, double bnorm, int v, Eigen::Ref<Eigen::VectorXd> w,
                        SkinWeights* out, bool exact, bool* cut) {
  exact = exact && p.exact_support;
  const SparseQpResult sparse = SolveSparseSimplexQp(hr, gr, allowed, p.k, exact ? kSupportSearchSolves : 0, w);
  *cut = exact && !sparse.complete;
  StoreInfluences(p, cand, n, w, true, v, out);
  return std::max(0.0, w.head(n).dot(h * w.head(n)) - 2 * g.dot(w.head(n)) + bnorm / p.norm);
}

// What the prior rule found for one vertex: the share of its weight
// directions the examples determine (sum of sigma / (sigma + mu) over its
// directions, 1 each where sigma >= threshold, divided by their number; 1
// with no direction), and whether the prior pulled on any of them.
struct Coverage {
  float determined = 1;
  bool pulled = false;
  bool search_cut = false;  // the support search ran out of solves
};

// The prior rule for one vertex, after the solve without it (*w, over the n
// candidates; `prior` over the same candidates, summing to one). Support: the
// joints of *w and of the prior, and the candidates that are their parents
// or children in the skeleton. Its directions on the plane sum(w) = 1 (a
// Helmert basis P) split by the generalized eigenproblem
//   P^T H P x = sigma P^T T P x
// (H the data term, T the joint-turn poses' term): sigma is how strongly the
// training examples move the skin along P x relative to the range of motion.
// Along the directions with sigma below the threshold the fit pays mu times
// the range-of-motion departure from the prior, mu (w - prior)^T T (w - prior)
// restricted to them (added to *hr and *gr); the others stay free, so what the
// examples determine is fitted as exactly as before. Then the problem is
// solved again on the support, which becomes *allowed. Where the solve
// without the rule reproduces the vertex's targets exactly (residual below
// kExactResidual of their norm: noise-free LBS data), the examples show no
// noise or mismatch to guard against and the rule stays out.
constexpr double kExactResidual = 1e-13;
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
  if (Eigen::LLT<MatC>(a - p.prior_threshold * t).info() == Eigen::Success) return coverage;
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
    if (sigma >= p.prior_threshold) {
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

// One vertex with its stored candidates (later passes); `prior` (null when
// the prior rule is off) over the same candidates.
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

// Backward elimination is not monotone: never return weights that fit the
// training examples worse than the (K-sparse) input weights do, when they
// are the tie-break (`tie_is_input`). Returns the cost of what *out holds.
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

// Where pass A stores one vertex's results, one per prior strength mu[s]
// (the candidates and the unsparsified solve are shared; the prior rule and
// the cut to K are not).
constexpr int kMaxStrengths = 16;
struct VertexOutputs {
  int count = 0;
  double mu[kMaxStrengths];
  SkinWeights* out[kMaxStrengths];
  SkinWeights* exact_out[kMaxStrengths];  // null: not asked for
  double cost[kMaxStrengths];
  double exact_cost[kMaxStrengths];
  Coverage coverage[kMaxStrengths];
};

// Pass A's solve of one vertex, whose candidate set it makes complete for
// the unsparsified problem: solves on the candidates, then checks the
// optimality (KKT) multiplier of every other eligible joint, (H w - g)_j - nu,
// from the r_j of all joints (rall, 4 Je). A joint that would lower the cost
// joins the candidates (taking the place of the lowest-ranked candidate
// without weight when the set is full) and the problem is solved again.
// The input weights' joints are never replaced. Then the prior rule (when
// active and the tie-break is the input weights: *prior_out, if not null,
// receives them over the candidates), finally sparsifies to K and stores the
// weights (the exact support search when `exact`; *exact_out, if not null,
// receives the exactly sparsified weights as well, their cost in
// *exact_cost); returns the data cost of *out.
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
  for (int round = 0;; ++round) {
    for (int a = 0; a < n; ++a) tie[a] = tie_joint[cand[a]];
    BuildSystem(p, cand, n, z, uh, r, &h, &g);
    // Later rounds start from the last solution (a candidate joined at 0).
    const int n_old = static_cast<int>(w.size());
    w.conservativeResize(n);
    for (int a = n_old; a < n; ++a) w[a] = 0;
    SolveUnsparsified(h, g, tie, nullptr, 0.0, &hr, &gr, w, round > 0);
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

// The training targets of vertices [v0, v0 + nb): 3E x nb, rows in training
// order. A view into the example set when the training examples are one
// contiguous range (the usual case), else gathered into *buffer.
Eigen::Ref<const Eigen::MatrixXd, 0, Eigen::OuterStride<>> TrainingTargets(const Problem& p, const ExampleSet& ex,
                                                                           int v0, int nb, Eigen::MatrixXd* buffer) {
  if (p.first_train >= 0) return ex.targets.block(3 * p.first_train, v0, 3 * p.e_count, nb);
  buffer->resize(3 * p.e_count, nb);
  for (int e = 0; e < p.e_count; ++e) buffer->middleRows(3 * e, 3) = ex.targets.block(3 * p.train[e], v0, 3, nb);
  return *buffer;
}

Status CheckInputs(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training, const FitOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) return Status::BadInput("fit options: " + error);
  Status s = rig.Validate();
  if (!s.ok()) return s.WithPrefix("rig");
  const int v_count = rig.mesh.vertex_count();
  if (v_count == 0) return Status::BadInput("the rig's mesh has no vertices");
  if (ex.vertex_count() != v_count) {
    return Status::BadInput("examples have " + std::to_string(ex.vertex_count()) + " vertices, the rig has " +
                            std::to_string(v_count));
  }
  if (training.empty()) return Status::BadInput("no training examples");
  if (ex.targets.rows() != 3 * ex.size()) return Status::BadInput("example targets have the wrong shape");
  std::vector<char> seen(ex.size(), 0);
  for (int e : training) {
    if (e < 0 || e >= ex.size()) {
      return Status::BadInput("training example index " + std::to_string(e) + " is not in the example set (" +
                              std::to_string(ex.size()) + " examples)");
    }
    if (seen[e]++) return Status::BadInput("example '" + ex.examples[e].name + "' is listed twice for training");
    if (!(ex.examples[e].weight > 0) || !std::isfinite(ex.examples[e].weight)) {
      return Status::BadInput("example '" + ex.examples[e].name + "' has a weight that is not positive");
    }
    if (static_cast<int>(ex.examples[e].pose.local.size()) > rig.skeleton.size()) {
      return Status::BadInput("example '" + ex.examples[e].name + "' has a pose for another skeleton");
    }
  }
  if (!options.locked_vertices.empty() && !rig.has_weights()) {
    return Status::BadInput("locked vertices need input weights");
  }
  for (int v : options.locked_vertices) {
    if (v >= v_count) return Status::BadInput("locked vertex " + std::to_string(v) + " is not a vertex of the rig");
  }
  return Status::Ok();
}

// Everything the per-vertex solves share: eligible joints, the
// normalization, Q (and its symmetric form) and Mt. *c receives the number
// of ranked candidates per vertex.
Status BuildProblem(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training, const FitOptions& options,
                    Problem* out, int* c, FitSummary* summary) {
  const Skeleton& sk = rig.skeleton;
  Problem& p = *out;
  p.v_count = rig.mesh.vertex_count();
  p.train = training;
  p.e_count = static_cast<int>(training.size());
  p.first_train = training[0];
  for (int e = 1; e < p.e_count && p.first_train >= 0; ++e)
    if (training[e] != training[0] + e) p.first_train = -1;
  p.k = options.max_influences;
  p.exact_support = options.exact_support;
  p.slot_of_joint.assign(sk.size(), -1);
  std::vector<char> locked(sk.size(), 0);
  for (const std::string& name : options.locked_joints) {
    const int j = sk.Find(name);
    if (j < 0) return Status::BadInput("locked joint '" + name + "' is not a joint of the rig");
    locked[j] = 1;
  }
  for (int j = 0; j < sk.size(); ++j) {
    if (sk.deforms[j] && !locked[j]) {
      p.slot_of_joint[j] = static_cast<int>(p.eligible.size());
      p.eligible.push_back(j);
    }
  }
  const int je = static_cast<int>(p.eligible.size());
  if (je == 0) return Status::BadInput("no joint may take weight (all are locked or structural)");
  const int c_auto = std::max(8, 2 * p.k);
  *c = std::min(je, options.candidates > 0 ? options.candidates : c_auto);
  // Room for the input weights' joints and for joints the optimality check adds.
  p.cmax = std::min(je, *c + (rig.has_weights() ? rig.weights.max_influences() : 0) + 4);
  summary->eligible_joints = je;
  summary->candidates = *c;

  // Rest scale s and the normalization s^2 E_W.
  const Eigen::Matrix3Xd& rest0 = rig.mesh.positions;
  const Eigen::Vector3d centroid = rest0.rowwise().mean();
  const double s2 = std::max((rest0.colwise() - centroid).squaredNorm() / p.v_count, 1e-300);
  double ew = 0;
  p.row_weight.resize(3 * p.e_count);
  for (int e = 0; e < p.e_count; ++e) {
    ew += ex.examples[p.train[e]].weight;
    p.row_weight.segment<3>(3 * e).setConstant(ex.examples[p.train[e]].weight);
  }
  p.norm = s2 * ew;
  // Skinning matrices of the training examples -> M (3E x 4Je), Q and Mt.
  Eigen::MatrixXd m(3 * p.e_count, 4 * je);
  for (int e = 0; e < p.e_count; ++e) {
    const std::vector<Eigen::Affine3d> sm = SkinningMatrices(sk, rig.CompletePose(ex.examples[p.train[e]].pose));
    for (int a = 0; a < je; ++a) m.block<3, 4>(3 * e, 4 * a) = sm[p.eligible[a]].matrix().topRows<3>();
  }
  if (!m.allFinite()) return Status::BadInput("an example pose gives non-finite joint transforms");
  p.mt = (p.row_weight.asDiagonal() * m).transpose();
  p.q = p.mt * m;
  p.qsym = SymmetricCoefficients(p.q, je);
  if (rig.has_weights() && options.prior_threshold > 0 && options.prior_strength > 0) {
    // The prior rule's reference: every joint but the helpers turned alone
    // (solver/turn_gram.h); per joint the mean over its six poses, on the
    // data term's scale.
    p.qsym_turn = SymmetricCoefficients(JointTurnGram(rig, p.eligible, options.prior_turn_degrees) / (6 * s2), je);
    p.prior_threshold = options.prior_threshold;
    p.prior_strength = options.prior_strength;
  }
  p.parent_slot.assign(je, -1);
  for (int a = 0; a < je; ++a) {
    int j = sk.parents[p.eligible[a]];
    while (j >= 0 && p.slot_of_joint[j] < 0) j = sk.parents[j];
    if (j >= 0) p.parent_slot[a] = p.slot_of_joint[j];
  }
  p.joint_position.resize(je);
  for (int a = 0; a < je; ++a) p.joint_position[a] = sk.inverse_bind[p.eligible[a]].inverse().translation();
  return Status::Ok();
}

// Warnings about what the examples cannot determine: joints that barely
// rotate, joints that move identically, fewer equations than unknowns.
void WarnUndetermined(const Rig& rig, const ExampleSet& ex, const Problem& p, int c, const FitOptions& options,
                      FitSummary* summary) {
  const Skeleton& sk = rig.skeleton;
  const int je = static_cast<int>(p.eligible.size());
  // Helper joints move as the pose makes them: the user asked for them, and
  // twin helpers (a twist chain at rest) are not the examples' fault.
  std::vector<char> helper(sk.size(), 0);
  for (const HelperBone& h : rig.helpers)
    if (h.helper_joint >= 0 && h.helper_joint < sk.size()) helper[h.helper_joint] = 1;
  std::vector<std::string> still;
  for (int a = 0; a < je; ++a) {
    const int j = p.eligible[a];
    if (helper[j]) continue;
    double max_deg = 0;
    for (int e : p.train) {
      if (j >= static_cast<int>(ex.examples[e].pose.local.size())) continue;  // a helper
      const Eigen::Quaterniond d = sk.rest[j].rotation.conjugate() * ex.examples[e].pose.local[j].rotation;
      max_deg = std::max(max_deg, 2 * std::acos(std::min(1.0, std::abs(d.w()))) * 180 / M_PI);
    }
    if (max_deg < options.still_joint_degrees) still.push_back(sk.names[j]);
  }
  if (!still.empty()) {
    std::string list;
    for (size_t i = 0; i < still.size() && i < 12; ++i) list += (i ? ", " : "") + still[i];
    if (still.size() > 12) list += ", ...";
    summary->warnings.push_back(std::to_string(still.size()) + " joints rotate less than " +
                                std::to_string(static_cast<int>(options.still_joint_degrees)) +
                                " degrees from rest in every training example (" + list +
                                "): their weights are poorly determined");
  }
  int identical = 0;
  std::string first_pair;
  for (int a = 0; a < je; ++a) {
    if (helper[p.eligible[a]]) continue;
    for (int b = a + 1; b < je; ++b) {
      if (helper[p.eligible[b]]) continue;
      // ||S_a - S_b||^2 summed over examples, from Q, relative to the motion.
      const double diff = (p.q.block<4, 4>(4 * a, 4 * a) + p.q.block<4, 4>(4 * b, 4 * b) -
                           p.q.block<4, 4>(4 * a, 4 * b) - p.q.block<4, 4>(4 * b, 4 * a))
                              .trace();
      const double scale = p.q.block<4, 4>(4 * a, 4 * a).trace() + p.q.block<4, 4>(4 * b, 4 * b).trace();
      if (diff <= 1e-12 * scale) {
        if (identical++ == 0) first_pair = sk.names[p.eligible[a]] + " and " + sk.names[p.eligible[b]];
      }
    }
  }
  if (identical > 0) {
    summary->warnings.push_back(
        std::to_string(identical) + " pairs of joints move identically in every training example (" + first_pair +
        (identical > 1 ? ", ..." : "") +
        "): the split of weight between them follows smoothness, then the input weights, then the nearer joint");
  }
  if (3 * p.e_count < c) {
    summary->warnings.push_back("only " + std::to_string(p.e_count) + " training examples (" +
                                std::to_string(3 * p.e_count) + " equations per vertex) for " + std::to_string(c) +
                                " candidate weights: the tie-break and smoothness decide the rest");
  }
}

// The state the passes share and refine.
struct FitState {
  VertexData d;
  std::vector<int> reps;           // representatives of the solve groups
  std::vector<double> tie;         // V x cmax tie-break targets (kept for later passes)
  std::vector<double> smooth;      // V x cmax: w~ over candidates (smoothing passes)
  std::vector<double> cost;        // V: data cost of each representative
  std::vector<double> prior;       // V x cmax: the prior over candidates (prior rule and later passes)
  std::vector<Coverage> coverage;  // V: the prior rule's outcome (empty when inactive)
  SkinWeights w;
  Eigen::Matrix3Xd rest;
  bool later_passes = false;  // smoothing or rest refinement follows pass A
  // The exact support search runs in the pass whose weights are the result;
  // the passes before it use backward elimination (their weights only feed
  // the smoothing target). With later passes, pass A can also keep its
  // exactly sparsified weights (exact_copy): the result for a smoothness of 0.
  bool exact_copy = false;
  SkinWeights w_exact;
  std::vector<double> cost_exact;
  std::vector<char> search_cut;  // V: the search ran out of solves
  double mu = 0;                 // the prior rule's strength (0: off)
};

// Pass A: r_a for every eligible joint (one read of the targets), the
// candidates, ||b||^2, and the unsmoothed solve while r_j of every joint is
// at hand (the candidates are completed by the optimality check).
// Tie-break targets per candidate: the input weights where they exist, else
// the nearest joint.
// With several states (one per prior strength, st->mu), states[0] receives
// the shared data (candidates, r, tie-break, prior) and each state its own
// weights, costs and coverage; the others are completed from states[0] after.
Status PassA(const Rig& rig, const ExampleSet& ex, const Problem& p, int c, const Welding& weld,
             const FitOptions& options, const ProgressCallback& report, const std::vector<FitState*>& states,
             FitSummary* summary) {
  FitState* st = states[0];
  const int v_count = p.v_count;
  const int je = static_cast<int>(p.eligible.size());
  const Eigen::Matrix3Xd& rest0 = rig.mesh.positions;
  VertexData& d = st->d;
  d.cand.assign(static_cast<size_t>(v_count) * p.cmax, -1);
  // The candidates' r and tie-break targets are kept only for passes after
  // the first (smoothing, rest refinement); otherwise they live in scratch.
  const bool later_passes = st->later_passes;
  if (later_passes) d.r.setZero(4 * p.cmax, v_count);
  d.bnorm.setZero(v_count);
  d.undetermined.assign(v_count, 0);
  const int n_blocks = (v_count + kBlock - 1) / kBlock;
  st->tie.assign(later_passes ? static_cast<size_t>(v_count) * p.cmax : 0, 0.0);
  for (FitState* sti : states) {
    sti->w.joints.setZero(p.k, v_count);
    sti->w.weights.setZero(p.k, v_count);
    sti->cost.assign(v_count, 0.0);
    sti->search_cut.assign(v_count, 0);
    sti->exact_copy = st->exact_copy;
    if (sti->exact_copy) sti->w_exact = sti->w;
    sti->cost_exact.assign(v_count, 0.0);
    sti->coverage.assign(!p.qsym_turn.empty() && sti->mu > 0 ? v_count : 0, Coverage());
  }
  const bool prior_rule = !p.qsym_turn.empty();
  st->prior.assign(prior_rule && later_passes ? static_cast<size_t>(v_count) * p.cmax : 0, 0.0);
  std::vector<double> start_cost(v_count, 0.0);
  st->rest = rest0;
  const bool ok = ParallelFor(
      n_blocks, 1, options.threads,
      [&](int b0, int b1) {
        Eigen::MatrixXd rblock, gathered;
        std::vector<std::pair<double, int>> ranked(je);
        std::vector<double> tie_joint(je);
        std::vector<double> scratch_r(later_passes ? 0 : 4 * p.cmax);
        for (int blk = b0; blk < b1; ++blk) {
          const int v0 = blk * kBlock, nb = std::min(kBlock, v_count - v0);
          const auto tb = TrainingTargets(p, ex, v0, nb, &gathered);
          rblock.resize(4 * je, nb);
          MultiplyBlocks(p.mt.data(), static_cast<int>(p.mt.rows()), 4 * je, 3 * p.e_count, tb.data(),
                         static_cast<int>(tb.outerStride()), nb, rblock.data(), 4 * je);
          for (int i = 0; i < nb; ++i) {
            const int v = v0 + i;
            if (weld.rep[v] != v) continue;
            d.bnorm[v] = (p.row_weight.array() * tb.col(i).array().square()).sum();
            const Eigen::Vector4d uh(rest0(0, v), rest0(1, v), rest0(2, v), 1.0);
            const Outer z = MakeOuter(uh);
            for (int a = 0; a < je; ++a) {
              const double res = QuadForm(p, a, a, z) - 2 * uh.dot(rblock.block<4, 1>(4 * a, i)) + d.bnorm[v];
              ranked[a] = {res, a};
            }
            // The c best (ascending): an insertion into a short sorted list.
            for (int a = 1; a < je; ++a) {
              const std::pair<double, int> x = ranked[a];
              if (a >= c && !(x < ranked[c - 1])) continue;
              int at = std::min(a, c - 1);
              while (at > 0 && x < ranked[at - 1]) {
                ranked[at] = ranked[at - 1];
                --at;
              }
              ranked[at] = x;
            }
            start_cost[v] = std::max(0.0, ranked[0].first / p.norm);
            int* cand = &d.cand[static_cast<size_t>(v) * p.cmax];
            int n = 0;
            for (int a = 0; a < c; ++a) cand[n++] = ranked[a].second;
            // Every candidate alike: nothing in the examples decides the vertex.
            const double spread = ranked[std::min(c, je) - 1].first - ranked[0].first;
            d.undetermined[v] = spread <= 1e-12 * (d.bnorm[v] + 1e-300);
            std::fill(tie_joint.begin(), tie_joint.end(), 0.0);
            double tie_sum = 0;
            if (rig.has_weights()) {
              for (int s2i = 0; s2i < rig.weights.max_influences(); ++s2i) {
                if (rig.weights.weights(s2i, v) <= 0) continue;
                const int slot = p.slot_of_joint[rig.weights.joints(s2i, v)];
                if (slot < 0) continue;
                tie_joint[slot] += rig.weights.weights(s2i, v);
                tie_sum += rig.weights.weights(s2i, v);
                if (n < p.cmax && std::find(cand, cand + n, slot) == cand + n) cand[n++] = slot;
              }
            }
            if (tie_sum <= 0) {
              int nearest = 0;
              for (int a = 1; a < je; ++a) {
                if ((p.joint_position[a] - rest0.col(v)).squaredNorm() <
                    (p.joint_position[nearest] - rest0.col(v)).squaredNorm()) {
                  nearest = a;
                }
              }
              tie_joint[nearest] = 1;
              if (std::find(cand, cand + n, nearest) == cand + n) {
                if (n < p.cmax) {
                  cand[n++] = nearest;
                } else {
                  cand[n - 1] = nearest;
                }
              }
            }
            double* r = later_passes ? d.r.col(v).data() : scratch_r.data();
            for (int a = 0; a < n; ++a) Eigen::Map<Eigen::Vector4d>(r + 4 * a) = rblock.block<4, 1>(4 * cand[a], i);
            double* prior = st->prior.empty() ? nullptr : &st->prior[static_cast<size_t>(v) * p.cmax];
            VertexOutputs outs;
            outs.count = static_cast<int>(states.size());
            for (int s = 0; s < outs.count; ++s) {
              outs.mu[s] = states[s]->mu;
              outs.out[s] = &states[s]->w;
              outs.exact_out[s] = states[s]->exact_copy ? &states[s]->w_exact : nullptr;
            }
            SolveAndCompleteCandidates(p, rblock.col(i), uh, d.bnorm[v], tie_joint.data(), tie_sum > 0, cand, &n, r,
                                       v, prior, !later_passes, outs);
            for (int s = 0; s < outs.count; ++s) {
              FitState* sti = states[s];
              sti->cost[v] = outs.cost[s];
              sti->cost_exact[v] = outs.exact_cost[s];
              if (!sti->coverage.empty()) sti->coverage[v] = outs.coverage[s];
              sti->search_cut[v] = outs.coverage[s].search_cut;
            }
            if (later_passes) {
              for (int a = 0; a < n; ++a) st->tie[static_cast<size_t>(v) * p.cmax + a] = tie_joint[cand[a]];
            }
          }
        }
      },
      [&](double f) { return report("weights", f); });
  if (!ok) return Status::Cancelled("fit cancelled");
  // ||b||^2 is finite exactly when every training target of the vertex is.
  for (int v : st->reps) {
    if (std::isfinite(d.bnorm[v])) continue;
    for (int e : p.train) {
      if (!ex.targets.block<3, 1>(3 * e, v).allFinite()) {
        return Status::BadInput("example '" + ex.examples[e].name + "': the target of vertex " + std::to_string(v) +
                                " is not finite");
      }
    }
    return Status::BadInput("the targets of vertex " + std::to_string(v) + " are too large to square");
  }
  for (int v : st->reps) summary->undetermined_vertices += d.undetermined[v];
  double total = 0;
  for (int v : st->reps) total += start_cost[v];
  summary->initial_cost = total / st->reps.size();
  for (size_t s = 1; s < states.size(); ++s) {
    FitState* sti = states[s];
    sti->d = st->d;
    sti->reps = st->reps;
    sti->tie = st->tie;
    sti->prior = sti->mu > 0 ? st->prior : std::vector<double>();
    sti->rest = st->rest;
    sti->later_passes = st->later_passes;
  }
  return Status::Ok();
}

// Solves every representative again with its stored candidates, with the
// smoothing pull `lambda` when w~ exists.
bool SolvePass(const Problem& p, const std::string& stage, double lambda, bool exact, const FitOptions& options,
               const ProgressCallback& report, FitState* st) {
  const bool use_smooth = lambda > 0 && !st->smooth.empty();
  return ParallelFor(
      static_cast<int>(st->reps.size()), 256, options.threads,
      [&](int i0, int i1) {
        for (int i = i0; i < i1; ++i) {
          const int v = st->reps[i];
          const size_t off = static_cast<size_t>(v) * p.cmax;
          const double* prior = st->prior.empty() || !(st->mu > 0) ? nullptr : &st->prior[off];
          Coverage coverage;
          st->cost[v] =
              SolveVertex(p, st->d, v, st->rest.col(v), &st->tie[off], use_smooth ? &st->smooth[off] : nullptr,
                          use_smooth ? lambda : 0.0, prior, st->mu, exact, &coverage, &st->w);
          if (prior) st->coverage[v] = coverage;
          st->search_cut[v] = coverage.search_cut;
        }
      },
      [&](double f) { return report(stage, f); });
}

// Smoothing passes: w~ = rigidity-weighted mean of the neighbours' weights,
// then a solve pulled toward it; w~ is the tie-break from the first pass on.
Status SmoothingPasses(const Problem& p, const Adjacency& adj, const FitOptions& options,
                       const ProgressCallback& report, FitState* st) {
  const int je = static_cast<int>(p.eligible.size());
  st->smooth.assign(static_cast<size_t>(p.v_count) * p.cmax, 0.0);
  for (int pass = 0; pass < options.smoothing_passes; ++pass) {
    ParallelFor(static_cast<int>(st->reps.size()), 256, options.threads, [&](int i0, int i1) {
      std::vector<double> dense(je, 0.0);
      for (int i = i0; i < i1; ++i) {
        const int v = st->reps[i];
        std::fill(dense.begin(), dense.end(), 0.0);
        double wsum = 0;
        for (int k = adj.start[v]; k < adj.start[v + 1]; ++k) {
          Scatter(st->w, adj.nbr[k], p, adj.weight[k], &dense);
          wsum += adj.weight[k];
        }
        if (wsum <= 0) {
          Scatter(st->w, v, p, 1.0, &dense);
          wsum = 1;
        }
        const int* cand = &st->d.cand[static_cast<size_t>(v) * p.cmax];
        double* out = &st->smooth[static_cast<size_t>(v) * p.cmax];
        for (int a = 0; a < p.cmax; ++a) out[a] = cand[a] >= 0 ? dense[cand[a]] / wsum : 0.0;
      }
    });
    st->tie = st->smooth;
    const bool last = pass + 1 == options.smoothing_passes && options.rest_refinement_iterations == 0;
    if (!SolvePass(p, "smoothing", options.smoothness, last, options, report, st)) {
      return Status::Cancelled("fit cancelled");
    }
  }
  return Status::Ok();
}

// Rest-position refinement: with the weights fixed, each rest position is
// the minimizer of a 3 x 3 least-squares problem built from Q and r; then the
// weights are solved again.
Status RefineRest(const Problem& p, const FitOptions& options, const ProgressCallback& report, FitState* st) {
  for (int it = 0; it < options.rest_refinement_iterations; ++it) {
    ParallelFor(static_cast<int>(st->reps.size()), 256, options.threads, [&](int i0, int i1) {
      for (int i = i0; i < i1; ++i) {
        const int v = st->reps[i];
        const int* cand = &st->d.cand[static_cast<size_t>(v) * p.cmax];
        Eigen::Matrix4d pm = Eigen::Matrix4d::Zero();
        Eigen::Vector4d qv = Eigen::Vector4d::Zero();
        std::vector<std::pair<int, double>> sup;  // candidate position, weight
        for (int s2i = 0; s2i < p.k; ++s2i) {
          if (st->w.weights(s2i, v) <= 0) continue;
          const int slot = p.slot_of_joint[st->w.joints(s2i, v)];
          const int a = static_cast<int>(std::find(cand, cand + p.cmax, slot) - cand);
          sup.emplace_back(a, st->w.weights(s2i, v));
        }
        for (const auto& [a, wa] : sup) {
          qv += wa * st->d.r.block<4, 1>(4 * a, v);
          for (const auto& [b, wb] : sup) pm += wa * wb * p.q.block<4, 4>(4 * cand[a], 4 * cand[b]);
        }
        const Eigen::Matrix3d a3 = pm.topLeftCorner<3, 3>();
        const Eigen::Vector3d rhs = qv.head<3>() - pm.topRightCorner<3, 1>();
        const Eigen::Vector3d u = a3.ldlt().solve(rhs);
        if (u.allFinite()) st->rest.col(v) = u;
      }
    });
    const double lambda = options.smoothness > 0 && !st->smooth.empty() ? options.smoothness : 0.0;
    const bool last = it + 1 == options.rest_refinement_iterations;
    if (!SolvePass(p, "rest refinement", lambda, last, options, report, st)) return Status::Cancelled("fit cancelled");
  }
  return Status::Ok();
}

// Welded vertices take their representative's result; locked vertices keep
// their input weights.
void FinishVertices(const Rig& rig, const Problem& p, const Welding& weld, const FitOptions& options, FitState* st,
                    FitSummary* summary) {
  double total = 0;
  for (int v : st->reps) total += st->cost[v];
  summary->final_cost = total / st->reps.size();
  for (int v : st->reps) summary->support_search_cut += st->search_cut[v];
  SkinWeights& w = st->w;
  for (int v = 0; v < p.v_count; ++v) {
    const int r = weld.rep[v];
    if (r == v) continue;
    w.joints.col(v) = w.joints.col(r);
    w.weights.col(v) = w.weights.col(r);
    st->rest.col(v) = st->rest.col(r);
  }
  if (!st->coverage.empty()) {
    summary->prior_rule = true;
    summary->determined.resize(p.v_count);
    for (int v = 0; v < p.v_count; ++v) {
      const Coverage& cv = st->coverage[weld.rep[v]];
      summary->determined[v] = cv.determined;
      summary->pulled_vertices += cv.pulled ? 1 : 0;
    }
  }
  if (!options.locked_vertices.empty()) {
    int truncated = 0;
    for (int v : options.locked_vertices) {
      const SkinWeights& in = rig.weights;
      std::vector<std::pair<double, int>> inf;
      for (int s2i = 0; s2i < in.max_influences(); ++s2i)
        if (in.weights(s2i, v) > 0) inf.emplace_back(in.weights(s2i, v), in.joints(s2i, v));
      if (static_cast<int>(inf.size()) > p.k) ++truncated;
      double sum = 0;
      for (int s2i = 0; s2i < p.k && s2i < static_cast<int>(inf.size()); ++s2i) sum += inf[s2i].first;
      for (int s2i = 0; s2i < p.k; ++s2i) {
        const bool have = s2i < static_cast<int>(inf.size());
        w.joints(s2i, v) = have ? inf[s2i].second : 0;
        w.weights(s2i, v) = have ? inf[s2i].first / sum : 0;
      }
      st->rest.col(v) = rig.mesh.positions.col(v);
      if (summary->prior_rule) summary->determined[v] = 0;
    }
    summary->locked_vertices = static_cast<int>(options.locked_vertices.size());
    if (truncated > 0) {
      summary->warnings.push_back(std::to_string(truncated) +
                                  " locked vertices had more than K influences; their K largest were kept");
    }
  }
  if (summary->undetermined_vertices > 0) {
    summary->warnings.push_back(std::to_string(summary->undetermined_vertices) +
                                " vertices move the same way under every candidate joint in the training examples "
                                "(for instance, no example moves them): their weights come from the tie-break");
  }
}

// One fit of a set that shares its first pass: smoothness and prior strength.
struct Variant {
  double smoothness = 0;
  double prior_strength = 0;
};

// The fit for each variant (options.smoothness and prior_strength are not
// read): the pass over the targets, the candidates and the unsmoothed solve
// depend on neither and are done once; the prior rule and the cut to K once
// per distinct prior strength, the smoothing passes per variant.
// (*weights_out)[i] etc. receive the fit with variants[i].
Status FitWeightsStages(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training,
                        const FitOptions& options, const std::vector<Variant>& variants,
                        std::vector<SkinWeights>* weights_out, std::vector<Eigen::Matrix3Xd>* rest_out,
                        std::vector<FitSummary>* summaries) {
  FitSummary& summary0 = summaries->front();
  summary0.vertices = rig.mesh.vertex_count();
  summary0.training_examples = static_cast<int>(training.size());
  summary0.exact_support = options.exact_support;
  std::vector<double> mus;  // distinct prior strengths, in order of first use
  std::vector<int> state_of(variants.size());
  for (size_t i = 0; i < variants.size(); ++i) {
    const auto at = std::find(mus.begin(), mus.end(), variants[i].prior_strength);
    state_of[i] = static_cast<int>(at - mus.begin());
    if (at == mus.end()) mus.push_back(variants[i].prior_strength);
  }
  if (mus.size() > static_cast<size_t>(kMaxStrengths)) {
    return Status::BadInput("at most " + std::to_string(kMaxStrengths) + " prior strengths share a pass");
  }
  FitOptions checked = options;
  checked.prior_strength = *std::max_element(mus.begin(), mus.end());
  checked.smoothness = 0;
  Status s = CheckInputs(rig, ex, training, checked);
  if (!s.ok()) return s;
  auto t_setup = Clock::now();
  const ProgressCallback report = [&](const std::string& stage, double f) {
    return !options.progress || options.progress(stage, f);
  };
  Problem p;
  int c = 0;
  s = BuildProblem(rig, ex, training, checked, &p, &c, &summary0);
  if (!s.ok()) return s;
  WarnUndetermined(rig, ex, p, c, options, &summary0);
  const Welding weld = Weld(rig.mesh.positions, ex, p.train, options.weld_tolerance * rig.mesh.BoundingBoxDiagonal());
  std::vector<FitState> states(mus.size());
  for (size_t m = 0; m < mus.size(); ++m) states[m].mu = p.qsym_turn.empty() ? 0.0 : mus[m];
  FitState& st = states[0];
  for (int v = 0; v < p.v_count; ++v)
    if (weld.rep[v] == v) st.reps.push_back(v);
  summary0.solved_vertices = static_cast<int>(st.reps.size());
  summary0.timings.emplace_back("setup", SecondsSince(t_setup));

  auto t_cand = Clock::now();
  auto later = [&](const Variant& x) {
    return (x.smoothness > 0 && options.smoothing_passes > 0) || options.rest_refinement_iterations > 0;
  };
  bool any_smoothing = false, any_plain = false;  // plain: the result is pass A's
  for (const Variant& x : variants) {
    any_smoothing = any_smoothing || (x.smoothness > 0 && options.smoothing_passes > 0);
    any_plain = any_plain || !later(x);
  }
  st.later_passes = any_smoothing || options.rest_refinement_iterations > 0;
  st.exact_copy = st.later_passes && any_plain;
  std::vector<FitState*> pointers;
  for (FitState& x : states) pointers.push_back(&x);
  s = PassA(rig, ex, p, c, weld, options, report, pointers, &summary0);
  if (!s.ok()) return s;
  summary0.timings.emplace_back("weights", SecondsSince(t_cand));
  Adjacency adj;
  if (any_smoothing) adj = BuildAdjacency(rig, st.rest, ex, p, weld, options.rigidity_strain, options.threads);
  const FitSummary after_pass_a = summary0;
  for (size_t i = 0; i < variants.size(); ++i) {
    FitSummary& summary = (*summaries)[i];
    if (i > 0) summary = after_pass_a;
    FitState& shared = states[state_of[i]];
    // The state is moved into the variant that uses it last.
    bool last = true;
    for (size_t j = i + 1; j < variants.size(); ++j) last = last && state_of[j] != state_of[i];
    FitState copy;
    if (!last) copy = shared;
    FitState& sti = last ? shared : copy;
    FitOptions o = options;
    o.smoothness = variants[i].smoothness;
    o.prior_strength = variants[i].prior_strength;
    if (!later(variants[i]) && sti.exact_copy) {
      sti.w = sti.w_exact;
      sti.cost = sti.cost_exact;
    }
    if (o.smoothness > 0 && o.smoothing_passes > 0) {
      auto t_smooth = Clock::now();
      s = SmoothingPasses(p, adj, o, report, &sti);
      if (!s.ok()) return s;
      summary.timings.emplace_back("smoothing", SecondsSince(t_smooth));
    }
    if (o.rest_refinement_iterations > 0) {
      auto t_rest = Clock::now();
      s = RefineRest(p, o, report, &sti);
      if (!s.ok()) return s;
      summary.timings.emplace_back("rest refinement", SecondsSince(t_rest));
    }
    FinishVertices(rig, p, weld, o, &sti, &summary);
    (*weights_out)[i] = std::move(sti.w);
    if (rest_out) (*rest_out)[i] = std::move(sti.rest);
  }
  return Status::Ok();
}

}  // namespace

bool FitOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (max_influences < 1 || max_influences > 8) {
    return fail("max_influences must be 1 to 8, got " + std::to_string(max_influences));
  }
  if (candidates != 0 && (candidates < max_influences || candidates > 64)) {
    return fail("candidates must be 0 (automatic) or from max_influences (" + std::to_string(max_influences) +
                ") to 64, got " + std::to_string(candidates));
  }
  if (!(smoothness >= 0) || !std::isfinite(smoothness)) {
    return fail("smoothness must be >= 0, got " + NumberText(smoothness));
  }
  if (smoothing_passes < 0 || smoothing_passes > kMaxSmoothingPasses) {
    return fail("smoothing_passes must be from 0 to " + std::to_string(kMaxSmoothingPasses) + ", got " +
                std::to_string(smoothing_passes));
  }
  if (!(rigidity_strain > 0) || !std::isfinite(rigidity_strain)) {
    return fail("rigidity_strain must be > 0, got " + NumberText(rigidity_strain));
  }
  if (rest_refinement_iterations < 0 || rest_refinement_iterations > kMaxRestRefinementIterations) {
    return fail("rest_refinement_iterations must be from 0 to " + std::to_string(kMaxRestRefinementIterations) +
                ", got " + std::to_string(rest_refinement_iterations));
  }
  if (!(weld_tolerance >= 0 && weld_tolerance <= 0.01)) {
    return fail("weld_tolerance must be from 0 (identical positions only) to 0.01 of the diagonal, got " +
                NumberText(weld_tolerance));
  }
  if (!(prior_threshold >= 0) || !std::isfinite(prior_threshold)) {
    return fail("prior_threshold must be >= 0, got " + NumberText(prior_threshold));
  }
  if (!(prior_strength >= 0) || !std::isfinite(prior_strength)) {
    return fail("prior_strength must be >= 0, got " + NumberText(prior_strength));
  }
  if (!(prior_turn_degrees > 0 && prior_turn_degrees <= 180)) {
    return fail("prior_turn_degrees must be in (0, 180], got " + NumberText(prior_turn_degrees));
  }
  if (!(still_joint_degrees >= 0))
    return fail("still_joint_degrees must be >= 0, got " + NumberText(still_joint_degrees));
  if (threads < 0 || threads > kMaxThreads) {
    return fail("threads must be from 0 (all cores) to " + std::to_string(kMaxThreads) + ", got " +
                std::to_string(threads));
  }
  for (int v : locked_vertices) {
    if (v < 0) return fail("locked_vertices must be vertex indices >= 0, got " + std::to_string(v));
  }
  return true;
}

std::string FitSummary::BriefReport() const {
  std::ostringstream ss;
  ss << BriefCommon("weight fit");
  ss << "  " << vertices << " vertices (" << solved_vertices << " solved after welding), " << training_examples
     << " training examples, " << eligible_joints << " eligible joints, " << candidates << " candidates per vertex\n";
  ss << "  normalized cost " << initial_cost << " -> " << final_cost << "\n";
  if (prior_rule) {
    ss << "  prior rule: the input weights pull on " << pulled_vertices
       << " vertices where the examples leave directions undetermined\n";
  }
  return ss.str();
}

Status FitWeights(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training, const FitOptions& options,
                  SkinWeights* weights_out, Eigen::Matrix3Xd* rest_out, FitSummary* summary_out) {
  std::vector<SkinWeights> w(1);
  std::vector<Eigen::Matrix3Xd> rest(1);
  std::vector<FitSummary> summary(1);
  std::string error;
  Status s = options.IsValid(&error) ? Status::Ok() : Status::BadInput("fit options: " + error);
  if (s.ok()) {
    s = FitWeightsStages(rig, ex, training, options, {Variant{options.smoothness, options.prior_strength}}, &w, &rest,
                         &summary);
  }
  summary[0].Close(s);
  if (s.ok()) {
    *weights_out = std::move(w[0]);
    if (rest_out) *rest_out = std::move(rest[0]);
  }
  if (summary_out) *summary_out = std::move(summary[0]);
  return s;
}

namespace {

// FitWeights for several values of one option, sharing the first pass.
Status FitWeightsForValues(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training,
                           const FitOptions& options, const std::vector<double>& values, bool smoothness,
                           std::vector<SkinWeights>* weights_out, std::vector<Eigen::Matrix3Xd>* rest_out,
                           std::vector<FitSummary>* summaries_out) {
  std::vector<FitSummary> summaries(std::max<size_t>(values.size(), 1));
  std::string error;
  Status s = options.IsValid(&error) ? Status::Ok() : Status::BadInput("fit options: " + error);
  std::vector<Variant> variants;
  for (double x : values) {
    if (!(x >= 0) || !std::isfinite(x)) {
      s = Status::BadInput(std::string(smoothness ? "smoothness" : "prior strength") + " must be >= 0, got " +
                           NumberText(x));
    }
    variants.push_back(smoothness ? Variant{x, options.prior_strength} : Variant{options.smoothness, x});
  }
  std::vector<SkinWeights> w(values.size());
  std::vector<Eigen::Matrix3Xd> rest(values.size());
  if (s.ok() && !values.empty()) s = FitWeightsStages(rig, ex, training, options, variants, &w, &rest, &summaries);
  for (FitSummary& summary : summaries) summary.Close(s);
  if (s.ok()) {
    *weights_out = std::move(w);
    if (rest_out) *rest_out = std::move(rest);
  }
  if (summaries_out) *summaries_out = std::move(summaries);
  return s;
}

}  // namespace

Status FitWeightsForSmoothness(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training,
                               const FitOptions& options, const std::vector<double>& lambdas,
                               std::vector<SkinWeights>* weights_out, std::vector<Eigen::Matrix3Xd>* rest_out,
                               std::vector<FitSummary>* summaries_out) {
  return FitWeightsForValues(rig, ex, training, options, lambdas, true, weights_out, rest_out, summaries_out);
}

Status FitWeightsForPriorStrengths(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training,
                                   const FitOptions& options, const std::vector<double>& strengths,
                                   std::vector<SkinWeights>* weights_out, std::vector<Eigen::Matrix3Xd>* rest_out,
                                   std::vector<FitSummary>* summaries_out) {
  return FitWeightsForValues(rig, ex, training, options, strengths, false, weights_out, rest_out, summaries_out);
}

Status FitWeights(const Rig& rig, const ExampleSet& ex, const FitOptions& options, SkinWeights* weights_out,
                  Eigen::Matrix3Xd* rest_out, FitSummary* summary_out) {
  return FitWeights(rig, ex, ex.TrainingIndices(), options, weights_out, rest_out, summary_out);
}

}  // namespace skinfit
