// Helper bones: 10k vertices, 16 joints, 50 examples, 4 twist helpers, K = 4.
//   ./build/bench/bench --benchmark_filter=Helper
// BM_FitWeightsAndHelpers fits the 4 helpers given (from alpha 0.2);
// BM_HelperParameters and BM_WeightsWithHelpers time its two parts once each.
#include <benchmark/benchmark.h>

#include "solver/evaluation.h"
#include "solver/helper_fit.h"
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

}  // namespace
}  // namespace skinfit
