// Helper bones: 10k vertices, 16 joints, 50 examples, 4 twist helpers, K = 4.
//   ./build/bench/bench --benchmark_filter=Helper
// BM_FitWeightsAndHelpers fits the 4 helpers given (from alpha 0.2);
// BM_HelperParameters and BM_WeightsWithHelpers time its two parts once each.
// BM_PlainFit / BM_PlainFitThenHelpersAuto: 6912 vertices, 49 joints, 24
// training examples made by dual quaternion skinning (no helper model) on a
// tree of triangulated tubes (MakeTubeTree), the plain fit
// as `skinfit fit` runs it (smoothness and prior strength chosen, weights)
// and the same with auto placement (4 helpers at most) added; their ratio is
// the cost of --helpers auto (second argument 1: every step keeps a helper,
// the most work placement does).
#include <benchmark/benchmark.h>

#include <array>
#include <cmath>

#include "solver/evaluation.h"
#include "solver/helper_fit.h"
#include "solver/option_choice.h"
#include "tests/solver/synthetic_rig.h"

namespace skinfit {
namespace {

struct HelperCase {
  Rig truth;
  ExampleSet examples;
  Rig start;  // helpers at alpha 0.2, no weights
};

HelperCase MakeCase() {
  testing::SyntheticSet s = testing::MakeSyntheticSet(16, 10000, 50, 0, 3, 1.0, 77);
  HelperCase c;
  c.truth = s.rig;
  Skeleton& sk = c.truth.skeleton;
  int added = 0;
  for (int j = 1; j < sk.size() && added < 4; ++j) {
    bool has_child = false;
    for (int k = j + 1; k < 16; ++k) has_child = has_child || sk.parents[k] == j;
    if (!has_child) continue;
    HelperBone h;
    h.type = HelperType::kTwist;
    h.joint = j;
    h.name = "twist" + std::to_string(j);
    h.axis = BoneAxis(sk, j);
    h.alpha = 0.5;
    AddHelperJoint(&h, &sk);
    c.truth.helpers.push_back(h);
    ++added;
  }
  Eigen::MatrixXd dense = s.rig.weights.ToDense(16);
  dense.conservativeResize(Eigen::NoChange, sk.size());
  dense.rightCols(sk.size() - 16).setZero();
  for (const HelperBone& h : c.truth.helpers) {
    dense.col(h.helper_joint) = dense.col(h.joint) / 3;
    dense.col(h.joint) -= dense.col(h.helper_joint);
  }
  c.truth.weights = SkinWeights::FromDense(dense, 4);
  c.examples = s.examples;
  for (int e = 0; e < c.examples.size(); ++e) {
    c.examples.Target(e) = Deform(c.truth, c.examples.examples[e].pose, Deformer::kLbs);
  }
  c.start = c.truth;
  c.start.weights = SkinWeights();
  for (HelperBone& h : c.start.helpers) h.alpha = 0.2;
  return c;
}

HelperCase& Case() {
  static HelperCase c = MakeCase();
  return c;
}

void BM_FitWeightsAndHelpers(benchmark::State& state) {
  HelperCase& c = Case();
  HelperFitOptions o;
  o.weights.threads = static_cast<int>(state.range(0));
  Rig rig;
  HelperFitSummary summary;
  for (auto _ : state) {
    rig = c.start;
    Status st = FitWeightsAndHelpers(&rig, c.examples, c.examples.TrainingIndices(), o, &summary);
    if (!st.ok()) state.SkipWithError(st.message().c_str());
  }
  ErrorMetrics m;
  Evaluate(rig, c.examples, c.examples.TrainingIndices(), Deformer::kLbs, 0, &m);
  state.counters["erms"] = m.erms;
  state.counters["alternations"] = summary.rounds;
  double alpha_error = 0;
  for (const HelperBone& h : rig.helpers) alpha_error = std::max(alpha_error, std::abs(h.alpha - 0.5));
  state.counters["max_alpha_error"] = alpha_error;
}
BENCHMARK(BM_FitWeightsAndHelpers)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

void BM_WeightsWithHelpers(benchmark::State& state) {
  HelperCase& c = Case();
  FitOptions o;
  o.threads = 2;
  SkinWeights w;
  for (auto _ : state) FitWeights(c.start, c.examples, o, &w, nullptr, nullptr);
}
BENCHMARK(BM_WeightsWithHelpers)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_HelperParameters(benchmark::State& state) {
  HelperCase& c = Case();
  Rig rig = c.start;
  rig.weights = c.truth.weights;
  HelperFitOptions o;
  for (auto _ : state) {
    for (size_t h = 0; h < rig.helpers.size(); ++h) {
      rig.helpers[h].alpha = 0.2;
      FitHelperParameters(&rig, static_cast<int>(h), c.examples, c.examples.TrainingIndices(), o);
    }
  }
}
BENCHMARK(BM_HelperParameters)->Unit(benchmark::kMillisecond)->UseRealTime();

struct PlacementCase {
  Rig rig;  // with its weights (the prior)
  ExampleSet examples;
};

// A character-sized rig with a surface: the 49-joint tree of the synthetic
// set, every bone (joint to child) a closed tube of 12 rings of 12 vertices
// (radius 0.12, triangulated), its vertices weighted between the bone's two
// joints linearly along it: 48 x 144 = 6912 vertices. Targets by dual
// quaternion skinning (no helper model) at the set's random poses (up to
// 0.8 rad at every joint): 24 training examples (every 4th validating
// inside the helper stage) and 4 held out.
PlacementCase MakeTubeTree() {
  testing::SyntheticSet s = testing::MakeSyntheticSet(49, 49, 24, 4, 1, 0.8, 78);
  PlacementCase p;
  p.rig = s.rig;
  const Skeleton& sk = p.rig.skeleton;
  std::vector<Eigen::Affine3d> g;
  ComputeGlobalTransforms(sk, RestPose(sk), &g);
  constexpr int kRings = 12, kSides = 12;
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3i> tris;
  std::vector<std::array<double, 3>> blend;  // parent joint, joint, weight on the joint
  for (int j = 1; j < sk.size(); ++j) {
    const Eigen::Vector3d a = g[sk.parents[j]].translation(), b = g[j].translation();
    const Eigen::Vector3d axis = (b - a).normalized(), x = axis.unitOrthogonal(), y = axis.cross(x);
    const int first = static_cast<int>(points.size());
    for (int r = 0; r < kRings; ++r) {
      const double t = (r + 0.5) / kRings;
      for (int k = 0; k < kSides; ++k) {
        const double phi = 2 * M_PI * k / kSides;
        points.push_back(a + t * (b - a) + 0.12 * (std::cos(phi) * x + std::sin(phi) * y));
        blend.push_back({static_cast<double>(sk.parents[j]), static_cast<double>(j), t});
      }
    }
    for (int r = 0; r + 1 < kRings; ++r) {
      for (int k = 0; k < kSides; ++k) {
        const int v00 = first + r * kSides + k, v01 = first + r * kSides + (k + 1) % kSides;
        tris.emplace_back(v00, v01, v00 + kSides);
        tris.emplace_back(v01, v01 + kSides, v00 + kSides);
      }
    }
  }
  const int v_count = static_cast<int>(points.size());
  p.rig.mesh = Mesh();
  p.rig.mesh.positions.resize(3, v_count);
  Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(v_count, sk.size());
  for (int v = 0; v < v_count; ++v) {
    p.rig.mesh.positions.col(v) = points[v];
    dense(v, static_cast<int>(blend[v][0])) = 1 - blend[v][2];
    dense(v, static_cast<int>(blend[v][1])) = blend[v][2];
  }
  p.rig.mesh.triangles.resize(3, static_cast<int>(tris.size()));
  for (size_t f = 0; f < tris.size(); ++f) p.rig.mesh.triangles.col(static_cast<int>(f)) = tris[f];
  p.rig.mesh.parts.push_back(MeshPart{"tubes", 0, v_count});
  p.rig.weights = SkinWeights::FromDense(dense, 4);
  p.examples = s.examples;
  p.examples.targets.resize(3 * p.examples.size(), v_count);
  for (int e = 0; e < p.examples.size(); ++e) {
    p.examples.Target(e) = Deform(p.rig, p.examples.examples[e].pose, Deformer::kDqs);
  }
  return p;
}

PlacementCase& Placement() {
  static PlacementCase c = MakeTubeTree();
  return c;
}

// What `skinfit fit` does before and after the helper stage.
Status PlainFit(const PlacementCase& c, int threads, FitOptions* chosen, SkinWeights* w) {
  FitOptions o;
  o.threads = threads;
  const std::vector<int> training = c.examples.TrainingIndices();
  OptionChoice smooth, prior;
  Status s = ChooseSmoothness(c.rig, c.examples, training, o, DefaultSmoothnessGrid(), &smooth);
  if (!s.ok()) return s;
  o.smoothness = smooth.value;
  s = ChoosePriorStrength(c.rig, c.examples, training, o, DefaultPriorStrengthGrid(), &prior);
  if (!s.ok()) return s;
  o.prior_strength = prior.value;
  *chosen = o;
  return FitWeights(c.rig, c.examples, training, o, w, nullptr, nullptr);
}

void BM_PlainFit(benchmark::State& state) {
  const PlacementCase& c = Placement();
  FitOptions chosen;
  SkinWeights w;
  for (auto _ : state) {
    Status s = PlainFit(c, static_cast<int>(state.range(0)), &chosen, &w);
    if (!s.ok()) state.SkipWithError(s.message().c_str());
  }
  Rig fitted = c.rig;
  fitted.weights = w;
  ErrorMetrics m;
  Evaluate(fitted, c.examples, c.examples.HoldoutIndices(), Deformer::kLbs, 0, &m);
  state.counters["held_erms"] = m.erms;
  state.counters["vertices"] = fitted.mesh.vertex_count();
}
BENCHMARK(BM_PlainFit)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

void BM_PlainFitThenHelpersAuto(benchmark::State& state) {
  const PlacementCase& c = Placement();
  HelperFitSummary summary;
  Rig rig;
  for (auto _ : state) {
    FitOptions chosen;
    SkinWeights w;
    Status s = PlainFit(c, static_cast<int>(state.range(0)), &chosen, &w);
    HelperFitOptions o;
    o.weights = chosen;
    // range(1) = 1: every step keeps its best helper (the most work placement
    // can do: 4 steps of screening and 3 full trials).
    if (state.range(1) == 1) o.keep_threshold = 1e-9;
    rig = c.rig;
    if (s.ok()) s = FitHelpersAuto(&rig, c.examples, c.examples.TrainingIndices(), o, &summary);
    if (!s.ok()) state.SkipWithError(s.message().c_str());
  }
  ErrorMetrics m;
  Evaluate(rig, c.examples, c.examples.HoldoutIndices(), Deformer::kLbs, 0, &m);
  state.counters["held_erms"] = m.erms;
  state.counters["helpers"] = static_cast<double>(rig.helpers.size());
  state.counters["trials_on_part"] = summary.trials_on_part;
  state.counters["trials"] = summary.trials;
  state.counters["alternations"] = summary.rounds;
  // Each part's share of the helper stage (the rest: the first alternation
  // and the final weights).
  double stage = 0;
  for (const auto& [name, seconds] : summary.timings) stage += seconds;
  state.counters["helper_s"] = stage;
  state.counters["screen%"] = 100 * summary.placement_seconds.screening / stage;
  state.counters["trials%"] = 100 * summary.placement_seconds.trials / stage;
  state.counters["blocks%"] = 100 * summary.placement_seconds.blocked_checks / stage;
  state.counters["refits%"] = 100 * summary.placement_seconds.kept_refits / stage;
}
BENCHMARK(BM_PlainFitThenHelpersAuto)
    ->Args({2, 0})
    ->Args({2, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);

}  // namespace
}  // namespace skinfit
