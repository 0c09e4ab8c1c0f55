// Fitting linear blend skinning weights to examples (Mohr & Gleicher 2003;
// the weight step of SSDR / Dem Bones).
//
// For vertex i with rest position u_i and candidate joints c_1..c_C, column a
// of A_i stacks S_{c_a}^e [u_i; 1] over the training examples e, and b_i
// stacks the targets. The fit solves, exactly, per vertex:
//
//   min_w  ||A_i w - b_i||^2_W / (s^2 E_W)  +  lambda_s ||w - w~_i||^2
//   s.t.   w >= 0,  1^T w = 1,  nnz(w) <= K
//
// (the cardinality limit exactly, by a search over supports: see
// FitOptions::exact_support)
// where W holds the example weights (E_W their sum), s is the RMS distance
// of the rest vertices to their centroid (so lambda_s means the same on every
// asset) and w~_i is the weights of the vertex's neighbours averaged with
// weights that measure how rigid each edge stays across the examples.
#ifndef SKINFIT_SOLVER_WEIGHT_FIT_H_
#define SKINFIT_SOLVER_WEIGHT_FIT_H_

#include <Eigen/Core>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "model/example_set.h"
#include "model/rig.h"
#include "model/skin_weights.h"
#include "model/status.h"
#include "solver/stage_summary.h"

namespace skinfit {

struct FitOptions {
  // K: the most influences a vertex may have, 1 to 8.
  int max_influences = 4;
  // Candidate joints per vertex, chosen by how well each joint alone explains
  // the vertex's motion (plus the input weights' joints). 0 = automatic:
  // max(8, 2K), at most the number of eligible joints. Otherwise >= K.
  int candidates = 0;
  // lambda_s >= 0: pull toward the rigidity-weighted average of the neighbours'
  // weights. 0 gives the plain constrained least-squares fit.
  double smoothness = 0;
  // Smoothing passes after the unsmoothed one (each recomputes w~), >= 0.
  int smoothing_passes = 2;
  // Edge strain (relative length change, RMS over the examples) at which an
  // edge's smoothing weight has fallen to one half, > 0.
  double rigidity_strain = 0.02;
  // Joints that may not receive weight (skeleton joint names).
  std::vector<std::string> locked_joints;
  // Vertices whose input weights are kept as they are (needs input weights).
  std::vector<int> locked_vertices;
  // Alternations of rest-position refinement and weight fitting after the
  // weight passes (Mohr & Gleicher), 0 to kMaxRestRefinementIterations. 0
  // keeps the rest mesh.
  int rest_refinement_iterations = 0;
  // Rest positions closer than this (relative to the bounding-box diagonal)
  // are welded: neighbours for smoothing, and solved once when their targets
  // also coincide in every example. 0 to 0.01; 0 welds identical positions
  // only (model/weld.h).
  double weld_tolerance = 1e-7;
  // The prior rule (active when the rig has input weights: they are the
  // prior). Per vertex, over the joints of its fit and of its prior, the
  // directions in which the weights can move (keeping their sum) are ranked
  // by sigma: how much the training examples move the skin along them, in
  // mean square, relative to turning each joint alone by
  // +-prior_turn_degrees about its axes. Directions with sigma >=
  // prior_threshold are fitted freely; along the others the fit also pays
  // prior_strength times the departure from the prior in those turns, so the
  // weights move only as far as the examples justify. Vertices whose targets
  // the fit reproduces exactly (noise-free LBS data) are left to the
  // examples. prior_strength or prior_threshold 0 turns the rule off. Both
  // >= 0.
  double prior_threshold = 0.05;
  double prior_strength = 1e-3;
  // Joints whose vertices the prior holds: over a vertex's joints that
  // include one of them, every direction is pulled (whatever its sigma),
  // unless the fit reproduces the vertex's targets exactly. The fit job sets
  // them to the joints the range-of-motion check flags when no strength
  // clears it (pipeline/fit_job.h). Names of the rig's joints.
  std::vector<std::string> held_joints;
  // The turn that stands for a joint's range of motion, in (0, 180].
  double prior_turn_degrees = 45;
  // Joints whose local rotation never leaves the rest pose by more than this
  // many degrees in the training examples are reported (their weights are
  // poorly determined). >= 0.
  double still_joint_degrees = 5.0;
  // The K joints of a vertex: true finds the support that minimizes the
  // vertex's objective exactly (a branch and bound whose first branch is
  // backward elimination; at most 96 QP solves per vertex), where the
  // examples determine its weights (where the prior rule pulls, the
  // elimination's support is kept). false: backward elimination alone
  // (faster on noisy data; what the option choices' trial fits use).
  bool exact_support = true;
  // The scales of the normalization, for a fit of part of a mesh that must
  // mean what the whole mesh's fit means (the option choices' vertex sample,
  // solver/option_choice.h): the whole rest mesh's s^2 (model/mesh.h
  // MeanSquaredRadius) and bounding-box diagonal (the weld tolerance's
  // unit). 0: the rig's own mesh. Both >= 0.
  double rest_mean_squared_radius = 0;
  double rest_diagonal = 0;
  // Worker threads; 0 = all cores. Results do not depend on it.
  int threads = 0;
  // Optional progress and cancellation.
  ProgressCallback progress;

  // True if every field is in range; otherwise false with *error naming the
  // field.
  bool IsValid(std::string* error) const;
};

// Filled whatever the outcome (termination, message and the counts known
// when the fit stopped).
struct FitSummary : StageSummary {
  // Mean over vertices of the normalized data term ||A w - b||^2 / (s^2 E_W):
  // at the solver's start (each vertex on its single best joint) and at the end.
  double initial_cost = 0;
  double final_cost = 0;
  int vertices = 0;
  int solved_vertices = 0;  // after welding coincident vertices with equal data
  int training_examples = 0;
  int eligible_joints = 0;
  int candidates = 0;             // per vertex (before adding input joints)
  int undetermined_vertices = 0;  // every candidate explains them equally
  int locked_vertices = 0;
  // The prior rule (false / empty when it was not active): per vertex, the
  // share of its weight directions (over the joints of its fit and of its
  // prior) that the examples determine, each counted sigma / (sigma +
  // prior_strength), or 1 when sigma >= prior_threshold; 1 where a single
  // joint leaves nothing to decide, 0 for locked vertices.
  bool prior_rule = false;
  Eigen::VectorXf determined;
  int pulled_vertices = 0;  // vertices with a direction the prior pulled on
  // Vertices whose search for the best K joints ran out of its QP solves
  // (their weights are the best support found, at least backward
  // elimination's).
  int support_search_cut = 0;
  bool exact_support = true;  // FitOptions::exact_support of the fit

  // A few lines for humans.
  std::string BriefReport() const;
};

// Fits weights for every vertex of `rig` to the examples listed in
// `training` (indices into `examples`, each at most once; the fit reads only
// those). rig.weights, when present, are the input weights: they join the
// candidates, break ties and serve locked vertices. On success *weights is
// K x V and *rest_positions (if not null) receives the (possibly refined)
// 3 x V rest positions. Errors: kBadInput for inconsistent inputs or options,
// kCancelled if the progress callback asked to stop (outputs untouched).
// *summary (if not null) is filled in every case.
Status FitWeights(const Rig& rig, const ExampleSet& examples, const std::vector<int>& training,
                  const FitOptions& options, SkinWeights* weights, Eigen::Matrix3Xd* rest_positions,
                  FitSummary* summary);

// The fits for several smoothness values (options.smoothness is not read;
// each value >= 0) at the cost of one fit plus the smoothing passes of each:
// the pass over the targets, the candidates and the unsmoothed solve do not
// depend on the smoothness and are shared. (*weights)[i], (*rest_positions)[i]
// and (*summaries)[i] are what FitWeights gives with lambdas[i], exactly.
// On error the outputs are untouched but *summaries (one per value).
Status FitWeightsForSmoothness(const Rig& rig, const ExampleSet& examples, const std::vector<int>& training,
                               const FitOptions& options, const std::vector<double>& lambdas,
                               std::vector<SkinWeights>* weights, std::vector<Eigen::Matrix3Xd>* rest_positions,
                               std::vector<FitSummary>* summaries);

// The most prior strengths one shared first pass carries
// (FitWeightsForPriorStrengths).
constexpr int kMaxSharedPriorStrengths = 16;

// The same for several prior strengths (options.prior_strength is not read;
// each >= 0, at most kMaxSharedPriorStrengths): the first pass is shared,
// the prior rule and what follows it run per strength.
Status FitWeightsForPriorStrengths(const Rig& rig, const ExampleSet& examples, const std::vector<int>& training,
                                   const FitOptions& options, const std::vector<double>& strengths,
                                   std::vector<SkinWeights>* weights, std::vector<Eigen::Matrix3Xd>* rest_positions,
                                   std::vector<FitSummary>* summaries);

// The same on examples.TrainingIndices().
Status FitWeights(const Rig& rig, const ExampleSet& examples, const FitOptions& options, SkinWeights* weights,
                  Eigen::Matrix3Xd* rest_positions, FitSummary* summary);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_WEIGHT_FIT_H_
