// The skinning decomposition (solver/decompose.h): 10k vertices x 100
// frames x 16 bones, K = 4, on an LBS-made sequence of a 16-joint rig, run
// with the default stop (to convergence, or the cap), with each stage's
// share of the time; then the same set at a fixed 20 iterations on 1 and on
// 2 threads in one run, for their ratio.
//
//   ./build/bench/bench --benchmark_filter=Decompose --benchmark_counters_tabular=true
//
// BM_Decompose/T/N: T threads, targets with Gaussian noise of N / 1000
// scene units (the rig's bones are about one unit long). Noise-free, the
// set is reproducible exactly and the alternation creeps toward it (2% per
// iteration at 200), so the tolerance never stops it before the cap: the
// counter `converged` says which stopped it.
#include <benchmark/benchmark.h>

#include <chrono>
#include <map>

#include "solver/decompose.h"
#include "tests/solver/synthetic_rig.h"

namespace skinfit {
namespace {

const testing::SyntheticSet& Set(int noise_thousandths) {
  static std::map<int, testing::SyntheticSet> sets;
  auto it = sets.find(noise_thousandths);
  if (it == sets.end()) {
    it = sets.emplace(noise_thousandths,
                      testing::MakeSyntheticSet(16, 10000, 100, 0, 4, 0.8, 42, noise_thousandths / 1000.0))
             .first;
  }
  return it->second;
}

void BM_Decompose(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  const testing::SyntheticSet& s = Set(static_cast<int>(state.range(1)));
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
  state.counters["converged"] = sum.termination == FitTermination::kSuccess ? 1 : 0;
  state.counters["ms_per_iteration"] = 1e3 * (total - sum.timings.front().second) / sum.iterations;
  state.counters["rmse_over_diag"] =
      sum.history[sum.best_iteration - 1].training_rmse / s.rig.mesh.BoundingBoxDiagonal();
}

BENCHMARK(BM_Decompose)
    ->Args({1, 0})
    ->Args({2, 0})
    ->Args({2, 3})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);

// 1 thread against 2 on the same work (20 iterations, the tolerance off),
// in one run: `speedup` is the 1-thread time over the 2-thread time.
void BM_DecomposeThreadRatio(benchmark::State& state) {
  const testing::SyntheticSet& s = Set(0);
  DecomposeOptions o;
  o.bones = 16;
  o.max_influences = 4;
  o.max_iterations = 20;
  o.tolerance = 0;
  double seconds[2] = {0, 0};
  for (auto _ : state) {
    for (int t = 1; t <= 2; ++t) {
      o.threads = t;
      Decomposition d;
      const auto start = std::chrono::steady_clock::now();
      Status st = Decompose(s.rig.mesh, s.examples, o, &d, nullptr);
      seconds[t - 1] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (!st.ok()) state.SkipWithError(st.message().c_str());
      benchmark::DoNotOptimize(d.rig.weights.weights.data());
    }
  }
  state.counters["one_thread_s"] = seconds[0];
  state.counters["two_threads_s"] = seconds[1];
  state.counters["speedup"] = seconds[0] / seconds[1];
}

BENCHMARK(BM_DecomposeThreadRatio)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

}  // namespace
}  // namespace skinfit
