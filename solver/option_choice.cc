#include "solver/option_choice.h"

#include <chrono>
#include <cmath>
#include <functional>

#include "solver/evaluation.h"
#include "solver/validation.h"

namespace skinfit {

namespace {

struct OptionSpec {
  std::string name;  // "smoothness", "prior strength"
  std::function<void(FitOptions*, double)> set;
  double when_nothing_validates = 0;
  bool one_standard_error = false;  // ValidationCurve::ChooseWithinOneStandardError instead of Choose
  // The grid's fits on one fold, sharing their first pass
  // (FitWeightsForSmoothness, FitWeightsForPriorStrengths).
  std::function<Status(const Rig&, const ExampleSet&, const std::vector<int>&, const FitOptions&,
                       const std::vector<double>&, std::vector<SkinWeights>*, std::vector<Eigen::Matrix3Xd>*,
                       std::vector<FitSummary>*)>
      fit_grid;
};

Status ChooseOptionStages(const Rig& rig, const ExampleSet& ex, const ValidationPlan& plan, const FitOptions& options,
                          const std::vector<double>& grid, const OptionSpec& spec, OptionChoice* out) {
  for (size_t i = 0; i < grid.size(); ++i) {
    if (!(grid[i] >= 0) || !std::isfinite(grid[i]) || (i > 0 && !(grid[i] > grid[i - 1]))) {
      return Status::BadInput(spec.name + " grid must be increasing values >= 0, got " + NumberText(grid[i]) + " at " +
                              std::to_string(i));
    }
  }
  out->validation = plan.Description();
  out->value = spec.when_nothing_validates;
  if (plan.folds.empty() || grid.empty()) return Status::Ok();
  const int trials = static_cast<int>(plan.folds.size() * grid.size());
  const std::string stage = "choosing " + spec.name;
  ValidationCurve curve(static_cast<int>(grid.size()));
  int trial_index = 0;
  // A trial's errors: the curve pools sums of squared errors.
  const double diagonal = rig.mesh.BoundingBoxDiagonal();
  auto evaluate = [&](int i, const ValidationFold& fold, SkinWeights* w, Eigen::Matrix3Xd* rest) {
    Rig r = rig;
    r.weights = std::move(*w);
    r.mesh.positions = std::move(*rest);
    ErrorMetrics fit, val;
    fit.examples = static_cast<int>(fold.fit.size());
    val.examples = static_cast<int>(fold.validation.size());
    fit.vertices = val.vertices = r.mesh.vertex_count();
    fit.diagonal = val.diagonal = diagonal;
    Status s = SquaredError(r, ex, fold.fit, Deformer::kLbs, options.threads, &fit.sum_squared_error);
    if (s.ok()) s = SquaredError(r, ex, fold.validation, Deformer::kLbs, options.threads, &val.sum_squared_error);
    if (s.ok()) curve.Add(i, fit, val);
    return s;
  };
  // The trial fits sparsify by backward elimination: the exact support
  // search (FitOptions::exact_support) costs 2-5x on noisy data, and what
  // the trials compare is the regularization (measured: the same choices on
  // CesiumMan and Fox sets; on noisy synthetic sets, whose curves are flat to
  // the fifth digit, sometimes a neighbouring value).
  FitOptions trial = options;
  trial.exact_support = false;
  for (const ValidationFold& fold : plan.folds) {
    if (spec.fit_grid) {
      // One pass over the fold's targets for every value.
      FitOptions o = trial;
      const int fold_index = trial_index / static_cast<int>(grid.size());
      o.progress = [&](const std::string&, double f) {
        return !options.progress || options.progress(stage, (fold_index + f) / plan.folds.size());
      };
      std::vector<SkinWeights> w;
      std::vector<Eigen::Matrix3Xd> rest;
      Status s = spec.fit_grid(rig, ex, fold.fit, o, grid, &w, &rest, nullptr);
      for (size_t i = 0; i < grid.size() && s.ok(); ++i) s = evaluate(static_cast<int>(i), fold, &w[i], &rest[i]);
      if (!s.ok()) return s;
      trial_index += static_cast<int>(grid.size());
      continue;
    }
    for (size_t i = 0; i < grid.size(); ++i, ++trial_index) {
      FitOptions o = trial;
      spec.set(&o, grid[i]);
      o.progress = [&](const std::string&, double f) {
        return !options.progress || options.progress(stage, (trial_index + f) / trials);
      };
      SkinWeights w;
      Eigen::Matrix3Xd rest;
      Status s = FitWeights(rig, ex, fold.fit, o, &w, &rest, nullptr);
      if (s.ok()) s = evaluate(static_cast<int>(i), fold, &w, &rest);
      if (!s.ok()) return s;
    }
  }
  for (size_t i = 0; i < grid.size(); ++i) {
    out->curve.push_back({grid[i], curve.FitErms(static_cast<int>(i)), curve.ValidationErms(static_cast<int>(i))});
  }
  out->value = grid[spec.one_standard_error ? curve.ChooseWithinOneStandardError() : curve.Choose()];
  return Status::Ok();
}

Status ChooseOption(const Rig& rig, const ExampleSet& ex, const ValidationPlan& plan, const FitOptions& options,
                    const std::vector<double>& grid, const OptionSpec& spec, OptionChoice* choice) {
  const auto t0 = std::chrono::steady_clock::now();
  OptionChoice out;
  const Status s = ChooseOptionStages(rig, ex, plan, options, grid, spec, &out);
  out.timings.emplace_back("choose " + spec.name, SecondsSince(t0));
  out.Close(s);
  if (choice) *choice = std::move(out);
  return s;
}

}  // namespace

const std::vector<double>& DefaultSmoothnessGrid() {
  static const std::vector<double> grid = {0.0, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2};
  return grid;
}

// From the weakest pull the prior keeps (1e-3: a weight change may cost the
// range of motion about 30 times what it gains on the examples, in RMS) up.
const std::vector<double>& DefaultPriorStrengthGrid() {
  static const std::vector<double> grid = {1e-3, 3e-3, 1e-2, 3e-2, 1e-1};
  return grid;
}

Status ChooseSmoothness(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training,
                        const FitOptions& options, const std::vector<double>& grid, OptionChoice* choice) {
  const OptionSpec spec{"smoothness", [](FitOptions* o, double v) { o->smoothness = v; }, 0.0, false,
                        FitWeightsForSmoothness};
  return ChooseOption(rig, ex, MakeValidationPlan(training), options, grid, spec, choice);
}

Status ChoosePriorStrength(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training,
                           const FitOptions& options, const std::vector<double>& grid, OptionChoice* choice) {
  const OptionSpec spec{"prior strength", [](FitOptions* o, double v) { o->prior_strength = v; },
                        grid.empty() ? 0.0 : grid.back(), true, FitWeightsForPriorStrengths};
  if (!rig.has_weights()) {
    OptionChoice out;
    const Status s = Status::BadInput("choosing the prior strength needs input weights (the prior)");
    out.Close(s);
    if (choice) *choice = std::move(out);
    return s;
  }
  return ChooseOption(rig, ex, MakeBlockedValidationPlan(training), options, grid, spec, choice);
}

}  // namespace skinfit
