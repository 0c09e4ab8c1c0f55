// The pieces of the weight fit (solver/weight_fit.cc) that its stages share:
// the problem every per-vertex solve reads, the welding of coincident
// vertices and the smoothing adjacency (solver/weight_welding.cc), the
// per-vertex solve (solver/weight_vertex.cc) and the prior rule
// (solver/weight_prior_rule.cc). Internal to the solver: not an API.
#ifndef SKINFIT_SOLVER_WEIGHT_FIT_INTERNAL_H_
#define SKINFIT_SOLVER_WEIGHT_FIT_INTERNAL_H_

#include <Eigen/Core>
#include <utility>
#include <vector>

#include "model/example_set.h"
#include "model/rig.h"
#include "model/skin_weights.h"
#include "solver/simplex_qp.h"
#include "solver/weight_fit.h"

namespace skinfit {
namespace weight_fit_internal {

constexpr int kBlock = 64;  // vertices per GEMM block (fixed: results do not depend on threads)

// --- the problem -------------------------------------------------------------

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
  // The unsmoothed solve of a vertex starts from its input weights (they are
  // feasible; the QP is strictly convex, so its active-set method ends at
  // the same minimum from any start): WeightFitCache::warm_start.
  bool warm_from_input = false;
  int cmax = 0;                // stored candidates per vertex
  int k = 4;
  std::vector<Eigen::Vector3d> joint_position;  // bind-space position of each eligible joint
  std::vector<int> parent_slot;                 // per eligible joint: its nearest eligible ancestor, or -1
  std::vector<char> held_slot;                  // per eligible joint: 1 if FitOptions::held_joints names it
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

inline Outer MakeOuter(const Eigen::Vector4d& u) {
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
std::vector<double> SymmetricCoefficients(const Eigen::MatrixXd& q, int je);

constexpr int kMaxCand = kMaxSimplexQpSize;

using MatC = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxCand, kMaxCand>;

using VecC = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxCand, 1>;

using BoolC = Eigen::Array<bool, Eigen::Dynamic, 1, 0, kMaxCand, 1>;

// --- welding and adjacency (weight_welding.cc) -------------------------------

// Weld groups: vertices with (nearly) equal rest positions share a cell; a
// cell splits into solve groups of vertices whose targets also agree.
struct Welding {
  std::vector<int> rep;                    // V: representative vertex of each vertex's solve group
  std::vector<std::pair<int, int>> seams;  // coincident rest positions with different targets
};

Welding Weld(const Eigen::Matrix3Xd& rest, const ExampleSet& ex, const std::vector<int>& train, double tol);

// Adjacency between solve groups (CSR over representatives) with rigidity
// weights.
struct Adjacency {
  std::vector<int> start;  // V + 1 (only representatives have entries)
  std::vector<int> nbr;
  std::vector<double> weight;
};

Adjacency BuildAdjacency(const Rig& rig, const Eigen::Matrix3Xd& rest, const ExampleSet& ex, const Problem& p,
                         const Welding& weld, double strain_half, int threads);

// What a series of weight fits of one problem shares: the same rest mesh,
// triangles, training examples' targets and weights, weld tolerance and
// rigidity strain, only the poses and the input weights changing (the
// decomposition's weight steps). The welding (which reads the rest
// positions and the training targets, never the poses) and the smoothing
// adjacency (the same plus the example weights) are built by the first fit
// and reused by the others: the same values they would compute.
struct WeightFitCache {
  // Start each vertex's unsmoothed solve from its input weights (the
  // previous weight step's, near the new minimum) rather than from its best
  // single joint: the same minimum in fewer active-set steps.
  bool warm_start = false;
  bool have_weld = false;
  Welding weld;
  bool have_adjacency = false;
  Adjacency adjacency;
};

// FitWeights (no rest refinement: it would change the rest positions the
// adjacency reads) with `cache` filled by the first call and read by the
// next.
Status FitWeightsCached(const Rig& rig, const ExampleSet& examples, const std::vector<int>& training,
                        const FitOptions& options, WeightFitCache* cache, SkinWeights* weights, FitSummary* summary);

// --- the per-vertex solve (weight_vertex.cc) ---------------------------------

// Dense eligible-slot weights of a vertex (for smoothing).
void Scatter(const SkinWeights& w, int v, const Problem& p, double scale, std::vector<double>* dense);

// The normalized data term of one vertex over its n candidates: H, g (from
// the candidates' r, 4 x n columns) and the constant ||b||^2 / norm.
void BuildSystem(const Problem& p, const int* cand, int n, const Outer& z, const Eigen::Vector4d& uh, const double* r,
                 MatC* h, VecC* g);

// Solves min w^T H' w - 2 g'^T w on the simplex, where H' and g' add the
// smoothing pull (lambda toward smooth) and a vanishing pull toward the
// tie-break target that makes the minimizer unique where the examples cannot
// tell joints apart (at no measurable cost). Writes the unsparsified solution.
void SolveUnsparsified(const MatC& h, const VecC& g, const double* tie, const double* smooth, double lambda, MatC* hr,
                       VecC* gr, Eigen::Ref<Eigen::VectorXd> w, bool warm = false);

// Column v of *out: the positive entries of w (over the n candidates),
// largest first (ties: the lower joint), divided by their sum if `normalize`.
void StoreInfluences(const Problem& p, const int* cand, int n, const Eigen::Ref<const Eigen::VectorXd>& w,
                     bool normalize, int v, SkinWeights* out);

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
                        SkinWeights* out, bool exact, bool* cut);

// --- the prior rule (weight_prior_rule.cc) -----------------------------------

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
                         Eigen::Ref<Eigen::VectorXd> w);

// --- pass A and later passes (weight_vertex.cc) ------------------------------

// One vertex with its stored candidates (later passes); `prior` (null when
// the prior rule is off) over the same candidates.
double SolveVertex(const Problem& p, const VertexData& d, int v, const Eigen::Vector3d& u, const double* tie,
                   const double* smooth, double lambda, const double* prior, double mu, bool exact, Coverage* coverage,
                   SkinWeights* out);

// Backward elimination is not monotone: never return weights that fit the
// training examples worse than the (K-sparse) input weights do, when they
// are the tie-break (`tie_is_input`). Returns the cost of what *out holds.
double GuardWithInputWeights(const Problem& p, const int* cand, int n, const MatC& h, const VecC& g, double bnorm,
                             const double* tie_joint, bool tie_is_input, double cost, int v, SkinWeights* out);

// Where pass A stores one vertex's results, one per prior strength mu[s]
// (the candidates and the unsparsified solve are shared; the prior rule and
// the cut to K are not).
constexpr int kMaxStrengths = kMaxSharedPriorStrengths;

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
                                  VertexOutputs& outs);

// --- the passes' shared state and pass A (weight_pass_a.cc) -------------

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

// The training targets of vertices [v0, v0 + nb): 3E x nb, rows in training
// order. A view into the example set when the training examples are one
// contiguous range (the usual case), else gathered into *buffer.
Eigen::Ref<const Eigen::MatrixXd, 0, Eigen::OuterStride<>> TrainingTargets(const Problem& p, const ExampleSet& ex,
                                                                           int v0, int nb, Eigen::MatrixXd* buffer);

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
             FitSummary* summary);

}  // namespace weight_fit_internal
}  // namespace skinfit

#endif  // SKINFIT_SOLVER_WEIGHT_FIT_INTERNAL_H_
