// Choosing the smoothness lambda_s of the weight fit by validation inside the
// training set (solver/validation.h): a fit per candidate value on each
// fold's fit examples, its error on the fold's validation examples.
#ifndef SKINFIT_SOLVER_SMOOTHNESS_H_
#define SKINFIT_SOLVER_SMOOTHNESS_H_

#include <string>
#include <vector>

#include "model/example_set.h"
#include "model/rig.h"
#include "model/status.h"
#include "solver/weight_fit.h"

namespace skinfit {

struct SmoothnessPoint {
  double smoothness = 0;
  double fit_erms = 0;         // on the examples the trial fits used
  double validation_erms = 0;  // on the validation examples
};

// Filled whatever the outcome.
struct SmoothnessChoice : StageSummary {
  double smoothness = 0;   // chosen (0 when nothing validates)
  std::string validation;  // the validation plan
  std::vector<SmoothnessPoint> curve;
};

// The candidate values, from the weakest to the strongest smoothing.
const std::vector<double>& DefaultSmoothnessGrid();

// Fits the weights with options.smoothness set to each value of `grid`
// (increasing, each >= 0) on every validation fold of `training`, and keeps
// the value with the least pooled validation erms (ties: the larger). With
// fewer than two training examples it keeps 0. Progress is reported as
// "choosing smoothness" through options.progress.
Status ChooseSmoothness(const Rig& rig, const ExampleSet& examples, const std::vector<int>& training,
                        const FitOptions& options, const std::vector<double>& grid, SmoothnessChoice* choice);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_SMOOTHNESS_H_
