// The pieces of the helper fit that its parameter fit (solver/helper_fit.cc)
// and its placement (solver/helper_placement.cc) share. Internal to the
// solver: not an API.
#ifndef SKINFIT_SOLVER_HELPER_FIT_INTERNAL_H_
#define SKINFIT_SOLVER_HELPER_FIT_INTERNAL_H_

#include <chrono>
#include <vector>

#include "model/example_set.h"
#include "model/rig.h"
#include "solver/helper_fit.h"
#include "solver/stage_summary.h"
#include "solver/validation.h"

namespace skinfit {
namespace helper_fit_internal {

// The current fit on the fit examples, for screening candidates: skinning
// matrices and the residual (target minus LBS), weighted by sqrt(example
// weight).
struct ScreenData {
  std::vector<std::vector<Eigen::Affine3d>> skin;
  Eigen::MatrixXd residual;  // 3 x fit examples rows, V columns
  std::vector<double> scale;
  // Per joint: its largest turn from rest over the fit examples (degrees).
  std::vector<double> max_turn_degrees;
};
ScreenData MakeScreenData(const Rig& current, const ExampleSet& ex, const std::vector<int>& fit);

// Checks the options and makes the validation split of `training`.
Status HelperSplit(const HelperFitOptions& o, const std::vector<int>& training, ValidationFold* fold,
                   HelperFitSummary* sum);

// The LBS erms of `rig` on the examples `val` (infinity if it cannot be evaluated).
double ValidationErms(const Rig& rig, const ExampleSet& ex, const std::vector<int>& val, int threads);

// The weight fit of `rig` (its skeleton and helpers) with the stage's input
// weights as the prior: the weights the fit starts from stay the prior in
// every round (the fitted ones would drift it), and helper joints have none.
Status FitTowardPrior(const Rig& rig, const SkinWeights& prior, const ExampleSet& ex, const std::vector<int>& which,
                      const FitOptions& options, SkinWeights* out);

// Alternation on an already split set: weights, then every helper's
// parameters, while the validation erms improves. Leaves the best state.
Status Alternate(Rig* rig, const SkinWeights& prior, const ExampleSet& ex, const ValidationFold& fold,
                 const HelperFitOptions& o, int* rounds, double* best_erms, std::vector<double>* trace = nullptr);

// The weights of `fitted` (helpers fixed) refitted on all training examples.
Status FinishOnAllTraining(const Rig& fitted, const SkinWeights& prior, const ExampleSet& ex,
                           const std::vector<int>& training, const HelperFitOptions& o, Rig* rig);

// A helper fit: the validation split of `training`, then `body(fold, prior, sum,
// &fitted)` (which alternates and places helpers on the split), then the
// weights of `fitted` refitted on all training examples into *rig, and the
// summary closed with the outcome and the time. *rig changes only on success.
template <typename Fn>
Status RunHelperStage(const ExampleSet& ex, const std::vector<int>& training, const HelperFitOptions& o, Rig* rig,
                      HelperFitSummary* summary, Fn body) {
  const auto t0 = std::chrono::steady_clock::now();
  HelperFitSummary sum;
  ValidationFold fold;
  Rig fitted = *rig;
  const SkinWeights prior = rig->weights;  // the stage's input weights: every weight fit's prior
  Status s = HelperSplit(o, training, &fold, &sum);
  if (s.ok()) s = ReportProgress(o.progress, "helpers", 0.0);
  if (s.ok()) s = body(fold, prior, &sum, &fitted);
  if (s.ok()) s = ReportProgress(o.progress, "helpers", 0.95);
  if (s.ok()) s = FinishOnAllTraining(fitted, prior, ex, training, o, rig);
  if (s.ok()) s = ReportProgress(o.progress, "helpers", 1.0);
  sum.timings.emplace_back("helpers", SecondsSince(t0));
  sum.Close(s);
  if (summary) *summary = std::move(sum);
  return s;
}

}  // namespace helper_fit_internal
}  // namespace skinfit

#endif  // SKINFIT_SOLVER_HELPER_FIT_INTERNAL_H_
