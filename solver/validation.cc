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

ValidationCurve::ValidationCurve(int values) : fit_(values), validation_(values) {}

void ValidationCurve::Add(int value, const ErrorMetrics& fit, const ErrorMetrics& validation) {
  auto add = [](Pool* p, const ErrorMetrics& m) {
    p->sum_squared_error += m.sum_squared_error;
    p->values += 3.0 * m.examples * m.vertices;
    p->diagonal = m.diagonal;
  };
  add(&fit_[value], fit);
  add(&validation_[value], validation);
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

}  // namespace skinfit
