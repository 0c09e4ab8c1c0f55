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

namespace skinfit {

struct MweFitOptions {
  // The ridge weights tried, each >= 0; the one with the least validation
  // error is kept (ties: the larger).
  std::vector<double> lambdas = {0, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1, 10, 100};
  // Relative eigenvalue below which a direction keeps the LBS value, >= 0.
  double truncation = 1e-8;
  int threads = 0;
  bool IsValid(std::string* error) const;
};

struct MweCurvePoint {
  double lambda = 0;
  double training_erms = 0;    // on the examples the trial fit used
  double validation_erms = 0;  // on the validation examples
};

struct MweFitSummary {
  double lambda = 0;            // chosen
  std::string validation;       // "every 4th training example" or "leave-one-out"
  std::vector<MweCurvePoint> curve;
  double seconds = 0;
};

// Coefficients for each lambda, fitted on training examples [0, training) of
// `examples`, on the support of rig.weights (the LBS fit).
Status FitMweForLambdas(const Rig& rig, const ExampleSet& examples, const std::vector<double>& lambdas,
                        double truncation, int threads, std::vector<MweWeights>* out);

// Chooses lambda by the error on every 4th training example (leave-one-out
// cross-validation below 8 training examples; never the held-out set), then
// fits on all training examples. `examples` is reordered and restored.
Status FitMwe(const Rig& rig, ExampleSet* examples, const MweFitOptions& options, MweWeights* out,
              MweFitSummary* summary);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_MWE_FIT_H_
