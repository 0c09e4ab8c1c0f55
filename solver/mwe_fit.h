// Fitting multi-weight enveloping coefficients (Wang & Phillips 2002).
//
// Per vertex and output row r the model is linear in the 4K coefficients
// W_k[r, :]: the three rows are independent least-squares problems. Each is
// regularized toward the LBS solution (W_k = w_k in every entry) by a ridge
// lambda and by truncation of ill-conditioned directions: in the eigenbasis
// of the normalized normal matrix G (sum_e S^T S / (s^2 E)), directions whose
// eigenvalue is below truncation * the largest stay at the LBS solution.
#ifndef SKINFIT_SOLVER_MWE_FIT_H_
#define SKINFIT_SOLVER_MWE_FIT_H_

#include <string>
#include <vector>

#include "model/example_set.h"
#include "model/mwe.h"
#include "model/rig.h"
#include "model/status.h"
#include "solver/stage_summary.h"

namespace skinfit {

struct MweFitOptions {
  // The ridge weights tried, in increasing order, each >= 0; the one with the
  // least validation error is kept (solver/validation.h: ties go to the
  // larger).
  std::vector<double> lambdas = {0, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1, 10, 100};
  // Relative eigenvalue below which a direction keeps the LBS value, >= 0.
  double truncation = 1e-8;
  // Worker threads; 0 = all cores. Results do not depend on it.
  int threads = 0;
  // Optional progress ("multi-weight enveloping") and cancellation.
  ProgressCallback progress;

  // True if every field is in range; otherwise false with *error naming the
  // field and its value.
  bool IsValid(std::string* error) const;
};

struct MweCurvePoint {
  double lambda = 0;
  double training_erms = 0;    // on the examples the trial fit used
  double validation_erms = 0;  // on the validation examples
};

// Filled whatever the outcome.
struct MweFitSummary : StageSummary {
  double lambda = 0;       // chosen
  std::string validation;  // the validation plan (solver/validation.h)
  std::vector<MweCurvePoint> curve;

  // A few lines for humans.
  std::string BriefReport() const;
};

// Coefficients for each lambda, fitted on the examples listed in `training`
// (indices into `examples`), on the support of rig.weights (the LBS fit).
// `progress` (may be empty) can cancel between vertex blocks.
Status FitMweForLambdas(const Rig& rig, const ExampleSet& examples, const std::vector<int>& training,
                        const std::vector<double>& lambdas, double truncation, int threads,
                        std::vector<MweWeights>* out, const ProgressCallback& progress = nullptr);

// Chooses lambda by validation inside `training` (solver/validation.h; never
// the held-out set), then fits on all of `training`. With fewer than two
// training examples nothing validates and the largest lambda is used.
Status FitMwe(const Rig& rig, const ExampleSet& examples, const std::vector<int>& training,
              const MweFitOptions& options, MweWeights* out, MweFitSummary* summary);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_MWE_FIT_H_
