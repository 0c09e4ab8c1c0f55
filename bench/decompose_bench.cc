// The skinning decomposition (solver/decompose.h): 10k vertices x 100
// frames x 16 bones, K = 4, on an LBS-made sequence of a 16-joint rig, on
// 1 and 2 threads, with each stage's share of the time.
//
//   ./build/bench/bench --benchmark_filter=Decompose
#include <benchmark/benchmark.h>

#include "solver/decompose.h"
#include "tests/solver/synthetic_rig.h"

namespace skinfit {
namespace {

void BM_Decompose(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  static const testing::SyntheticSet s = testing::MakeSyntheticSet(16, 10000, 100, 0, 4, 0.8, 42);
  DecomposeOptions o;
  o.bones = 16;
  o.max_influences = 4;
  o.threads = threads;
  DecomposeSummary sum;
  for (auto _ : state) {
    Decomposition d;
    Status st = Decompose(s.rig.mesh, s.examples, o, &d, &sum);
    if (!st.ok()) state.SkipWithError(st.message().c_str());
    benchmark::DoNotOptimize(d.rig.weights.weights.data());
  }
  const double total = sum.TotalSeconds();
  for (const auto& [stage, seconds] : sum.timings) state.counters[stage + "_share"] = seconds / total;
  state.counters["iterations"] = sum.iterations;
  state.counters["rmse_over_diag"] =
      sum.history[sum.best_iteration - 1].training_rmse / s.rig.mesh.BoundingBoxDiagonal();
}

BENCHMARK(BM_Decompose)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

}  // namespace
}  // namespace skinfit
