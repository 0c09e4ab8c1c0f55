#include "solver/smoothness.h"

#include <chrono>
#include <cmath>

#include "solver/evaluation.h"
#include "solver/validation.h"

namespace skinfit {

namespace {

Status ChooseSmoothnessStages(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training,
                              const FitOptions& options, const std::vector<double>& grid, SmoothnessChoice* out) {
  for (size_t i = 0; i < grid.size(); ++i) {
    if (!(grid[i] >= 0) || !std::isfinite(grid[i]) || (i > 0 && !(grid[i] > grid[i - 1]))) {
      return Status::BadInput("smoothness grid must be increasing values >= 0, got " + NumberText(grid[i]) + " at " +
                              std::to_string(i));
    }
  }
  const ValidationPlan plan = MakeValidationPlan(training);
  out->validation = plan.Description();
  out->smoothness = 0;
  if (plan.folds.empty() || grid.empty()) return Status::Ok();
  const int trials = static_cast<int>(plan.folds.size() * grid.size());
  ValidationCurve curve(static_cast<int>(grid.size()));
  int trial = 0;
  for (const ValidationFold& fold : plan.folds) {
    for (size_t i = 0; i < grid.size(); ++i, ++trial) {
      FitOptions o = options;
      o.smoothness = grid[i];
      o.progress = [&](const std::string&, double f) {
        return !options.progress || options.progress("choosing smoothness", (trial + f) / trials);
      };
      Rig r = rig;
      Status s = FitWeights(rig, ex, fold.fit, o, &r.weights, &r.mesh.positions, nullptr);
      ErrorMetrics fit, val;
      if (s.ok()) s = Evaluate(r, ex, fold.fit, Deformer::kLbs, o.threads, &fit);
      if (s.ok()) s = Evaluate(r, ex, fold.validation, Deformer::kLbs, o.threads, &val);
      if (!s.ok()) return s;
      curve.Add(static_cast<int>(i), fit, val);
    }
  }
  for (size_t i = 0; i < grid.size(); ++i) {
    out->curve.push_back({grid[i], curve.FitErms(static_cast<int>(i)), curve.ValidationErms(static_cast<int>(i))});
  }
  out->smoothness = grid[curve.Choose()];
  return Status::Ok();
}

}  // namespace

const std::vector<double>& DefaultSmoothnessGrid() {
  static const std::vector<double> grid = {0.0, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2};
  return grid;
}

Status ChooseSmoothness(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training,
                        const FitOptions& options, const std::vector<double>& grid, SmoothnessChoice* choice) {
  const auto t0 = std::chrono::steady_clock::now();
  SmoothnessChoice out;
  const Status s = ChooseSmoothnessStages(rig, ex, training, options, grid, &out);
  out.timings.emplace_back("choose smoothness", SecondsSince(t0));
  out.Close(s);
  if (choice) *choice = std::move(out);
  return s;
}

}  // namespace skinfit
