// Validation inside the training set: how a fit measures a choice (a
// smoothness, a ridge, a helper) on training examples it did not fit, never
// on the held-out examples, and how it picks a value from the resulting curve.
// Every stage that chooses something uses this module, so the split and the
// tie rule are defined here and only here.
#ifndef SKINFIT_SOLVER_VALIDATION_H_
#define SKINFIT_SOLVER_VALIDATION_H_

#include <string>
#include <vector>

#include "solver/evaluation.h"

namespace skinfit {

// Every kValidationEvery-th training example (the 4th, 8th, ...) validates
// when there are at least kMinTrainingForSplit training examples; with 2 to
// kMinTrainingForSplit - 1, leave-one-out; with fewer, nothing validates.
constexpr int kValidationEvery = 4;
constexpr int kMinTrainingForSplit = 8;

// One fit / validation partition of the training examples (indices into the
// ExampleSet, in their order there).
struct ValidationFold {
  std::vector<int> fit;
  std::vector<int> validation;
};

struct ValidationPlan {
  enum class Scheme { kNone, kEveryNth, kBlocks, kLeaveOneOut };
  Scheme scheme = Scheme::kNone;
  // One for kEveryNth, kValidationBlocks for kBlocks, one per example for
  // kLeaveOneOut.
  std::vector<ValidationFold> folds;

  // "every 4th training example", "4 contiguous blocks", "leave-one-out", "none".
  std::string Description() const;
};

// The plan for these training examples (see above).
ValidationPlan MakeValidationPlan(const std::vector<int>& training);

// Blocked validation, for choices about poses the fit has not seen: with at
// least kMinTrainingForSplit training examples, kValidationBlocks folds, each
// validating one contiguous block (in training order: by clip and time for
// clip-made examples) with the fit on the rest; below that, as
// MakeValidationPlan.
constexpr int kValidationBlocks = 4;
ValidationPlan MakeBlockedValidationPlan(const std::vector<int>& training);

// The curve of a choice: for each candidate value, the errors of the fits
// made with it, pooled over the folds of a plan (squared errors summed, then
// expressed as erms over all the examples they cover).
class ValidationCurve {
 public:
  explicit ValidationCurve(int values);
  // Adds one fold's result for candidate `value`: the error on the examples
  // the fit used and on the fold's validation examples.
  void Add(int value, const ErrorMetrics& fit, const ErrorMetrics& validation);
  int size() const { return static_cast<int>(fit_.size()); }
  double FitErms(int value) const { return fit_[value].Erms(); }
  double ValidationErms(int value) const { return validation_[value].Erms(); }
  // The tie rule: the candidate with the least validation erms; candidates
  // within a relative kTieTolerance of the least are ties, and a tie goes to
  // the candidate listed last. Candidates are listed from the weakest to the
  // strongest regularization, so a tie goes to the stronger one: the choice
  // the data cannot tell apart is the one that trusts the examples less.
  int Choose() const;
  // The paired one-standard-error rule, for plans whose folds differ more
  // than the candidates do (blocked validation): from Choose()'s candidate,
  // the last listed (stronger) candidate whose per-fold validation errors
  // exceed the chosen one's, on average, by at most the standard error of
  // those paired differences. Every candidate must have seen the same folds;
  // with fewer than 2 folds this is Choose().
  int ChooseWithinOneStandardError() const;
  // The candidates that rule allows: Choose()'s and the stronger ones within
  // one standard error of it, in increasing order (the rule takes the last).
  std::vector<int> WithinOneStandardError() const;

  static constexpr double kTieTolerance = 1e-9;

 private:
  struct Pool {
    double sum_squared_error = 0;
    double values = 0;  // 3 E V
    double diagonal = 0;
    double Erms() const;
  };
  std::vector<Pool> fit_, validation_;
  std::vector<std::vector<double>> per_fold_;  // per candidate: each fold's validation mean squared error
};

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_VALIDATION_H_
