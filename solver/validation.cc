#include "solver/validation.h"

#include <cmath>
#include <limits>

namespace skinfit {

std::string ValidationPlan::Description() const {
  switch (scheme) {
    case Scheme::kEveryNth:
      return "every " + std::to_string(kValidationEvery) + "th training example";
    case Scheme::kBlocks:
      return std::to_string(kValidationBlocks) + " contiguous blocks of the training examples";
    case Scheme::kLeaveOneOut:
      return "leave-one-out";
    case Scheme::kNone:
      break;
  }
  return "none";
}

ValidationPlan MakeValidationPlan(const std::vector<int>& training) {
  ValidationPlan plan;
  const int n = static_cast<int>(training.size());
  if (n >= kMinTrainingForSplit) {
    plan.scheme = ValidationPlan::Scheme::kEveryNth;
    ValidationFold fold;
    for (int i = 0; i < n; ++i) ((i + 1) % kValidationEvery == 0 ? fold.validation : fold.fit).push_back(training[i]);
    plan.folds.push_back(std::move(fold));
  } else if (n >= 2) {
    plan.scheme = ValidationPlan::Scheme::kLeaveOneOut;
    for (int held = 0; held < n; ++held) {
      ValidationFold fold;
      for (int i = 0; i < n; ++i) (i == held ? fold.validation : fold.fit).push_back(training[i]);
      plan.folds.push_back(std::move(fold));
    }
  }
  return plan;
}

ValidationPlan MakeBlockedValidationPlan(const std::vector<int>& training) {
  const int n = static_cast<int>(training.size());
  if (n < kMinTrainingForSplit) return MakeValidationPlan(training);
  ValidationPlan plan;
  plan.scheme = ValidationPlan::Scheme::kBlocks;
  for (int b = 0; b < kValidationBlocks; ++b) {
    const int b0 = b * n / kValidationBlocks, b1 = (b + 1) * n / kValidationBlocks;
    ValidationFold fold;
    for (int i = 0; i < n; ++i) (i >= b0 && i < b1 ? fold.validation : fold.fit).push_back(training[i]);
    plan.folds.push_back(std::move(fold));
  }
  return plan;
}

ValidationCurve::ValidationCurve(int values) : fit_(values), validation_(values), per_fold_(values) {}

void ValidationCurve::Add(int value, const ErrorMetrics& fit, const ErrorMetrics& validation) {
  auto add = [](Pool* p, const ErrorMetrics& m) {
    p->sum_squared_error += m.sum_squared_error;
    p->values += 3.0 * m.examples * m.vertices;
    p->diagonal = m.diagonal;
  };
  add(&fit_[value], fit);
  add(&validation_[value], validation);
  const double values = 3.0 * validation.examples * validation.vertices;
  per_fold_[value].push_back(values > 0 ? validation.sum_squared_error / values : 0.0);
}

double ValidationCurve::Pool::Erms() const {
  if (!(values > 0)) return std::numeric_limits<double>::infinity();
  // The formula of Evaluate(): one fold gives exactly its erms.
  return diagonal > 0 ? 1000 * std::sqrt(sum_squared_error) / (std::sqrt(values) * diagonal) : 0;
}

int ValidationCurve::Choose() const {
  int best = 0;
  for (int i = 1; i < size(); ++i) {
    if (ValidationErms(i) < ValidationErms(best)) best = i;
  }
  const double limit = ValidationErms(best) * (1 + kTieTolerance);
  int chosen = best;
  for (int i = best + 1; i < size(); ++i) {
    if (ValidationErms(i) <= limit) chosen = i;
  }
  return chosen;
}

std::vector<int> ValidationCurve::WithinOneStandardError() const {
  const int chosen = Choose();
  std::vector<int> allowed = {chosen};
  const size_t folds = per_fold_[chosen].size();
  if (folds < 2) return allowed;
  for (int i = chosen + 1; i < size(); ++i) {
    if (per_fold_[i].size() != folds) continue;
    double mean = 0;
    for (size_t f = 0; f < folds; ++f) mean += per_fold_[i][f] - per_fold_[chosen][f];
    mean /= folds;
    double var = 0;
    for (size_t f = 0; f < folds; ++f) {
      const double d = per_fold_[i][f] - per_fold_[chosen][f] - mean;
      var += d * d;
    }
    const double standard_error = std::sqrt(var / (folds - 1) / folds);
    if (mean <= standard_error) allowed.push_back(i);
  }
  return allowed;
}

int ValidationCurve::ChooseWithinOneStandardError() const { return WithinOneStandardError().back(); }

}  // namespace skinfit
