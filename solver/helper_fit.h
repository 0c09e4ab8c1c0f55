// Fitting helper bones to examples: each helper's parameters with Ceres (the
// weights fixed), alternating with the weight fit (helpers are candidate
// joints there), and greedy placement of helpers where the residual is largest.
#ifndef SKINFIT_SOLVER_HELPER_FIT_H_
#define SKINFIT_SOLVER_HELPER_FIT_H_

#include <string>
#include <vector>

#include "model/example_set.h"
#include "model/helper_bone.h"
#include "model/rig.h"
#include "model/status.h"
#include "solver/weight_fit.h"

namespace skinfit {

struct HelperFitOptions {
  // The weight fit used in every alternation.
  FitOptions weights;
  // Alternations of weights and helper parameters, >= 1.
  int max_rounds = 20;
  // An alternation counts as progress when the validation erms drops by more
  // than this fraction, > 0 ...
  double tolerance = 1e-3;
  // ... and the fit stops after this many rounds without progress, >= 1.
  int patience = 1;
  // Ceres iterations per helper and round, >= 1.
  int ceres_iterations = 30;
  // Ridge weight on pose-driven helpers' coefficients, >= 0.
  double ridge = 1e-3;
  // Placement (FitHelpersAuto): at most this many helpers, >= 0 ...
  int max_helpers = 4;
  // ... each kept only if the validation erms drops by this fraction, > 0.
  double keep_threshold = 0.02;
  // Placement screens every candidate (type, joint, starting parameter) by
  // how much of the residual its linearised motion can take, then fully
  // fits this many of the best per step, >= 1.
  int screen_keep = 3;
  // Interpolated and twist helpers' alpha stays in this range (low <= high).
  double alpha_range[2] = {0.0, 1.0};
  // A helper whose transform varies less than this over the training poses
  // (radians, or relative scale) does not move and is not kept, > 0.
  double min_motion = 1e-3;
  // Placement also screens this many free helpers per step, each from its
  // own cluster of the residual (solver/free_helper.h), 0 to 16.
  int free_helpers = 2;
  // Which helper types placement tries.
  std::vector<HelperType> types = {HelperType::kInterpolated, HelperType::kTwist, HelperType::kSwingTwist,
                                   HelperType::kBulge};
  // The stage's last step: the weights refitted on all of `training` with
  // the helpers fixed. false leaves the weights of the validation split's
  // fit part, for a caller that refits them itself (the fit job's final
  // weight stage, which also applies the range-of-motion check).
  bool final_weights = true;
  // Optional progress ("helpers") and cancellation, checked between
  // alternations and placement trials. (weights.progress is not used.)
  ProgressCallback progress;

  // True if every field is in range; otherwise false with *error naming the
  // field and its value.
  bool IsValid(std::string* error) const;
};

// Filled whatever the outcome.
struct HelperFitSummary : StageSummary {
  int rounds = 0;
  // Validation erms (solver/validation.h) before helpers and at the end.
  double validation_erms_before = 0;
  double validation_erms_after = 0;
  std::string validation;        // the validation plan
  std::vector<std::string> log;  // one line per placement trial / round
  // FitWeightsAndHelpers: the erms on the split's fit part after each weight
  // fit and after each round of helper parameters (the alternation's
  // objective, to check that no step raises it).
  std::vector<double> fit_erms_trace;
  // FitHelpersAuto: what each kept helper gained, in the order kept: the
  // validation erms before and after it, and on the contiguous blocks (0
  // when there were too few examples for blocks).
  struct Contribution {
    std::string name;
    HelperType type = HelperType::kInterpolated;
    bool free = false;  // a free helper from a cluster of the residual (solver/free_helper.h)
    double validation_before = 0, validation_after = 0;
    double blocks_before = 0, blocks_after = 0;
  };
  std::vector<Contribution> contributions;
  // FitHelpersAuto: where placement's time went (seconds): screening the
  // candidates, their trial fits (on the part of the mesh each candidate can
  // change), the winners' checks on contiguous blocks, the kept helpers'
  // weights refitted on every vertex (the rest of "helpers" is the first
  // alternation, its blocked check and the final weights).
  struct PlacementSeconds {
    double screening = 0, trials = 0, blocked_checks = 0, kept_refits = 0;
  } placement_seconds;
  // FitHelpersAuto: trial fits run, and of them those that solved part of
  // the mesh (the vertices the candidate can change), with the vertices
  // those parts solved, summed.
  int trials = 0, trials_on_part = 0;
  long long trial_part_vertices = 0;
  // What c removed of the validation error, as a share of what the kept
  // helpers removed together (kept one after another, the shares add up to
  // 1); 0 when they removed nothing.
  double ShareOfErrorRemoved(const Contribution& c) const;

  // A few lines for humans.
  std::string BriefReport() const;
};

// Fits the parameters of helper `index` of rig->helpers with the weights
// fixed (Ceres, Levenberg-Marquardt, automatic derivatives), on the examples
// listed in `training`. Updates the helper (and, for kBulge, its rest and
// bind matrix).
Status FitHelperParameters(Rig* rig, int index, const ExampleSet& examples, const std::vector<int>& training,
                           const HelperFitOptions& options);

// Alternates the weight fit and the helpers' parameters on the fit part of
// the validation split of `training` (solver/validation.h; never the
// held-out set; it needs kMinTrainingForSplit training examples) until the
// validation erms stops improving; then fits the weights on all of
// `training`. rig->helpers (with their joints in the skeleton) are the
// helpers to fit; rig->weights are the input weights (may be empty).
Status FitWeightsAndHelpers(Rig* rig, const ExampleSet& examples, const std::vector<int>& training,
                            const HelperFitOptions& options, HelperFitSummary* summary);

// Greedy placement: every step screens helpers of options.types at every
// deforming joint (several starting parameters each; several helpers of one
// type per joint, uniquely named) by their linearised gain on the residual,
// fits the options.screen_keep best fully (weights and parameters
// alternating), and keeps the best only if it moves and the validation erms
// drops by options.keep_threshold; up to options.max_helpers. The rig gets
// the kept helpers and the final weights.
Status FitHelpersAuto(Rig* rig, const ExampleSet& examples, const std::vector<int>& training,
                      const HelperFitOptions& options, HelperFitSummary* summary);

// How far a helper's local transform moves over the listed examples' poses:
// the largest rotation (radians), relative scale change, or translation
// relative to its joint's bone, against its transform at the rest pose.
double HelperMotion(const Rig& rig, const HelperBone& helper, const ExampleSet& examples,
                    const std::vector<int>& which);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_HELPER_FIT_H_
