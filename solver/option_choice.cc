#include "solver/option_choice.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <numeric>

#include "model/weld.h"
#include "solver/evaluation.h"
#include "solver/validation.h"
#include "solver/vertex_part.h"

namespace skinfit {

namespace {

struct OptionSpec {
  std::string name;  // "smoothness", "prior strength"
  double when_nothing_validates = 0;
  bool one_standard_error = false;  // ValidationCurve::ChooseWithinOneStandardError instead of Choose
  // The grid's fits on one fold, sharing their first pass
  // (FitWeightsForSmoothness, FitWeightsForPriorStrengths).
  std::function<Status(const Rig&, const ExampleSet&, const std::vector<int>&, const FitOptions&,
                       const std::vector<double>&, std::vector<SkinWeights>*, std::vector<Eigen::Matrix3Xd>*,
                       std::vector<FitSummary>*)>
      fit_grid;
};

// Vertices per patch of the trial sample.
constexpr int kSamplePatch = 128;

// The part of the rig the trial fits solve (see ChoiceSampleVertices): the
// patches' vertices (solver/vertex_part.h), and the vertices scored
// (indices into the sample): those whose smoothing neighbourhood, as deep as
// the smoothing passes reach, lies in the sample, so that the trial gives
// them the whole mesh's fit exactly; and their targets.
struct TrialRig {
  RigPart part;
  std::vector<int> scored;
  ExampleSet scored_examples;
};

// Whole patches: a seed every V / patches vertices, each grown breadth first
// over the triangles (and onto the vertices that share its rest position)
// until it holds kSamplePatch vertices no other patch took.
std::vector<int> SamplePatches(const Rig& rig, const VertexNeighbours& nb, int wanted, double weld_tolerance) {
  const int v_count = rig.mesh.vertex_count();
  // Rest-coincident vertices (a seam) go in together.
  const std::vector<int> cell = WeldRepresentatives(rig.mesh.positions, weld_tolerance);
  std::vector<std::vector<int>> members(v_count);
  for (int v = 0; v < v_count; ++v)
    if (cell[v] != v) members[cell[v]].push_back(v);
  std::vector<char> taken(v_count, 0);
  std::vector<int> visit(v_count, -1);  // the patch that queued the vertex
  std::vector<int> out, queue;
  // Patches that cannot grow (few triangles) leave room: later rounds seed
  // twice as many, between the earlier seeds.
  const int patches = std::max(1, (wanted + kSamplePatch - 1) / kSamplePatch);
  int seeds = 0;
  for (int round = 0; static_cast<int>(out.size()) < wanted && round < 31; ++round) {
    const long long count = std::min<long long>(static_cast<long long>(patches) << round, v_count);
    for (long long k = 0; k < count && static_cast<int>(out.size()) < wanted; ++k) {
      const int seed = static_cast<int>((k + 0.5) * v_count / count);
      if (taken[seed]) continue;
      const int stamp = seeds++;
      queue.assign(1, seed);
      visit[seed] = stamp;
      int got = 0;
      for (size_t q = 0; q < queue.size() && got < kSamplePatch; ++q) {
        const int root = cell[queue[q]];
        auto add = [&](int v) {
          if (!taken[v]) {
            taken[v] = 1;
            out.push_back(v);
            ++got;
          }
          nb.ForEach(v, [&](int n) {
            if (visit[n] == stamp) return;
            visit[n] = stamp;
            queue.push_back(n);
          });
        };
        add(root);
        for (int v : members[root]) add(v);
      }
    }
    if (count == v_count) break;
  }
  std::sort(out.begin(), out.end());
  return out;
}

Status MakeTrialRig(const Rig& rig, const ExampleSet& ex, const FitOptions& options, const VertexNeighbours& nb,
                    const std::vector<int>& vertices, TrialRig* out) {
  Status s = MakeRigPart(rig, ex, options.locked_vertices, vertices, &out->part);
  if (!s.ok()) return s;
  const int n = static_cast<int>(vertices.size());
  out->scored = InteriorVertices(nb, vertices, std::max(options.smoothing_passes, 1));
  if (out->scored.empty()) {
    out->scored.resize(n);
    std::iota(out->scored.begin(), out->scored.end(), 0);
  }
  out->scored_examples.examples = ex.examples;
  out->scored_examples.training = ex.training;
  out->scored_examples.targets.resize(ex.targets.rows(), static_cast<int>(out->scored.size()));
  for (size_t i = 0; i < out->scored.size(); ++i) {
    out->scored_examples.targets.col(static_cast<int>(i)) = out->part.examples.targets.col(out->scored[i]);
  }
  return Status::Ok();
}

Status ChooseOptionStages(const Rig& full_rig, const ExampleSet& full_ex, const ValidationPlan& plan,
                          const FitOptions& options, const std::vector<double>& grid, const OptionSpec& spec,
                          int sample_vertices, OptionChoice* out) {
  for (size_t i = 0; i < grid.size(); ++i) {
    if (!(grid[i] >= 0) || !std::isfinite(grid[i]) || (i > 0 && !(grid[i] > grid[i - 1]))) {
      return Status::BadInput(spec.name + " grid must be increasing values >= 0, got " + NumberText(grid[i]) + " at " +
                              std::to_string(i));
    }
  }
  out->validation = plan.Description();
  out->value = spec.when_nothing_validates;
  out->sample_vertices = out->scored_vertices = full_rig.mesh.vertex_count();
  if (plan.folds.empty() || grid.empty()) return Status::Ok();
  // The trial fits sparsify by backward elimination: the exact support
  // search (FitOptions::exact_support) costs 2-5x on noisy data, and what
  // the trials compare is the regularization (measured: the same choices on
  // CesiumMan and Fox sets; on noisy synthetic sets, whose curves are flat to
  // the fifth digit, sometimes a neighbouring value).
  FitOptions trial = options;
  trial.exact_support = false;
  // The trials on a sample of the mesh, normalized as the whole mesh is.
  const double diagonal = full_rig.mesh.BoundingBoxDiagonal();
  const int wanted = ChoiceSampleVertices(full_rig.mesh.vertex_count(), sample_vertices);
  TrialRig sampled;
  const Rig* rig_ptr = &full_rig;
  const ExampleSet* ex_ptr = &full_ex;
  if (wanted < full_rig.mesh.vertex_count()) {
    const VertexNeighbours nb(full_rig.mesh);
    const std::vector<int> vertices = SamplePatches(full_rig, nb, wanted, options.weld_tolerance * diagonal);
    if (static_cast<int>(vertices.size()) < full_rig.mesh.vertex_count()) {
      Status s = MakeTrialRig(full_rig, full_ex, options, nb, vertices, &sampled);
      if (!s.ok()) return s;
      trial = PartFitOptions(trial, full_rig.mesh, sampled.part);
      rig_ptr = &sampled.part.rig;
      ex_ptr = &sampled.part.examples;
      out->sample_vertices = static_cast<int>(vertices.size());
      out->scored_vertices = static_cast<int>(sampled.scored.size());
    }
  }
  const Rig& rig = *rig_ptr;
  const ExampleSet& ex = *ex_ptr;
  const std::string stage = "choosing " + spec.name;
  ValidationCurve curve(static_cast<int>(grid.size()));
  // A trial's errors: the curve pools sums of squared errors. Equal weights
  // give equal errors (strengths the prior rule does not tell apart).
  Rig r = rig;
  ErrorMetrics last_fit, last_val;
  SkinWeights last_w;
  auto evaluate = [&](int i, const ValidationFold& fold, SkinWeights* w, Eigen::Matrix3Xd* rest) {
    ErrorMetrics fit, val;
    if (i > 0 && w->joints == last_w.joints && w->weights == last_w.weights && *rest == r.mesh.positions) {
      curve.Add(i, last_fit, last_val);
      return Status::Ok();
    }
    r.weights = std::move(*w);
    r.mesh.positions = std::move(*rest);
    const bool part = !sampled.scored.empty();
    const Rig scored = part ? RigOnVertices(r, sampled.scored) : Rig();
    const Rig& on = part ? scored : r;
    const ExampleSet& targets = part ? sampled.scored_examples : ex;
    fit.examples = static_cast<int>(fold.fit.size());
    val.examples = static_cast<int>(fold.validation.size());
    fit.vertices = val.vertices = on.mesh.vertex_count();
    fit.diagonal = val.diagonal = diagonal;
    Status s = SquaredError(on, targets, fold.fit, Deformer::kLbs, options.threads, &fit.sum_squared_error);
    if (s.ok()) s = SquaredError(on, targets, fold.validation, Deformer::kLbs, options.threads, &val.sum_squared_error);
    if (s.ok()) curve.Add(i, fit, val);
    last_w = r.weights;
    last_fit = fit;
    last_val = val;
    return s;
  };
  for (size_t f = 0; f < plan.folds.size(); ++f) {
    const ValidationFold& fold = plan.folds[f];
    // One pass over the fold's targets for every value.
    FitOptions o = trial;
    o.progress = [&](const std::string&, double x) {
      return !options.progress || options.progress(stage, (f + x) / plan.folds.size());
    };
    std::vector<SkinWeights> w;
    std::vector<Eigen::Matrix3Xd> rest;
    Status s = spec.fit_grid(rig, ex, fold.fit, o, grid, &w, &rest, nullptr);
    for (size_t i = 0; i < grid.size() && s.ok(); ++i) s = evaluate(static_cast<int>(i), fold, &w[i], &rest[i]);
    if (!s.ok()) return s;
  }
  for (size_t i = 0; i < grid.size(); ++i) {
    out->curve.push_back({grid[i], curve.FitErms(static_cast<int>(i)), curve.ValidationErms(static_cast<int>(i))});
  }
  if (spec.one_standard_error) {
    for (int i : curve.WithinOneStandardError()) out->allowed.push_back(grid[i]);
  } else {
    out->allowed = {grid[curve.Choose()]};
  }
  out->value = out->allowed.back();
  return Status::Ok();
}

Status ChooseOption(const Rig& rig, const ExampleSet& ex, const ValidationPlan& plan, const FitOptions& options,
                    const std::vector<double>& grid, const OptionSpec& spec, int sample_vertices,
                    OptionChoice* choice) {
  const auto t0 = std::chrono::steady_clock::now();
  OptionChoice out;
  const Status s = ChooseOptionStages(rig, ex, plan, options, grid, spec, sample_vertices, &out);
  out.timings.emplace_back("choose " + spec.name, SecondsSince(t0));
  out.Close(s);
  if (choice) *choice = std::move(out);
  return s;
}

}  // namespace

int ChoiceSampleVertices(int vertices, int requested) {
  if (requested < 0) return vertices;
  const int automatic = std::max(kMinChoiceSample, std::min(vertices / 8, kMaxChoiceSample));
  return std::min(vertices, requested > 0 ? requested : automatic);
}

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
                        const FitOptions& options, const std::vector<double>& grid, OptionChoice* choice,
                        int sample_vertices) {
  const OptionSpec spec{"smoothness", 0.0, false, FitWeightsForSmoothness};
  return ChooseOption(rig, ex, MakeValidationPlan(training), options, grid, spec, sample_vertices, choice);
}

Status ChoosePriorStrength(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training,
                           const FitOptions& options, const std::vector<double>& grid, OptionChoice* choice,
                           int sample_vertices) {
  const OptionSpec spec{"prior strength", grid.empty() ? 0.0 : grid.back(), true, FitWeightsForPriorStrengths};
  if (!rig.has_weights()) {
    OptionChoice out;
    const Status s = Status::BadInput("choosing the prior strength needs input weights (the prior)");
    out.Close(s);
    if (choice) *choice = std::move(out);
    return s;
  }
  return ChooseOption(rig, ex, MakeBlockedValidationPlan(training), options, grid, spec, sample_vertices, choice);
}

}  // namespace skinfit
