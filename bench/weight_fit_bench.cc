// The weights-only fit on noise-free LBS data: 16 joints, K = 4.
//
//   ./build/bench/bench --benchmark_filter=FitWeights     the 10k x 100 case, 1 and 2 threads
//   ./build/bench/bench --scaling                         the V x E table (time, peak memory)
//
// The table runs each configuration in a child process so that its peak
// resident memory (getrusage) belongs to that configuration alone.
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>

#include "solver/evaluation.h"
#include "solver/mwe_fit.h"
#include "solver/weight_fit.h"
#include "tests/solver/synthetic_rig.h"

namespace skinfit {
namespace {

constexpr int kJoints = 16;

void BM_FitWeights(benchmark::State& state) {
  const int v_count = static_cast<int>(state.range(0));
  const int e_count = static_cast<int>(state.range(1));
  const int threads = static_cast<int>(state.range(2));
  testing::SyntheticSet s = testing::MakeSyntheticSet(kJoints, v_count, e_count, 0, 4, 1.0, 42);
  Rig rig = s.rig;
  rig.weights = SkinWeights();
  FitOptions options;
  options.threads = threads;
  SkinWeights w;
  for (auto _ : state) {
    Status st = FitWeights(rig, s.examples, options, &w, nullptr, nullptr);
    if (!st.ok()) state.SkipWithError(st.message().c_str());
    benchmark::DoNotOptimize(w.weights.data());
  }
  rig.weights = w;
  ErrorMetrics m;
  Evaluate(rig, s.examples, s.examples.TrainingIndices(), Deformer::kLbs, 0, &m);
  state.counters["rmse_over_diag"] = m.rmse / m.diagonal;
}

BENCHMARK(BM_FitWeights)->Args({10000, 100, 1})->Args({10000, 100, 2})->Unit(benchmark::kMillisecond)->UseRealTime();

// The same with input weights (the truth) as the prior and noisy targets, so
// that the prior rule runs at every vertex; the second argument 0 turns the
// rule off (the rule's cost is the ratio of the two).
void BM_FitWeightsWithPrior(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  testing::SyntheticSet s = testing::MakeSyntheticSet(kJoints, 10000, 100, 0, 4, 1.0, 42, 1e-3);
  FitOptions options;
  options.threads = threads;
  if (state.range(1) == 0) options.prior_strength = 0;
  SkinWeights w;
  FitSummary summary;
  for (auto _ : state) {
    Status st = FitWeights(s.rig, s.examples, options, &w, nullptr, &summary);
    if (!st.ok()) state.SkipWithError(st.message().c_str());
    benchmark::DoNotOptimize(w.weights.data());
  }
  state.counters["vertices_pulled"] = summary.pulled_vertices;
}
BENCHMARK(BM_FitWeightsWithPrior)
    ->Args({2, 0})
    ->Args({2, 1})
    ->Args({1, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// Multi-weight enveloping on the same data, 2 threads: one ridge value, and
// FitMwe as `fit --mode mwe` runs it (10 ridge values on a validation split,
// then the final fit).
void BM_FitMwe(benchmark::State& state) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(kJoints, 10000, 100, 0, 4, 1.0, 42);
  FitOptions fo;
  fo.threads = 2;
  Rig rig = s.rig;
  FitWeights(s.rig, s.examples, fo, &rig.weights, nullptr, nullptr);
  for (auto _ : state) {
    if (state.range(0) == 0) {
      std::vector<MweWeights> out;
      FitMweForLambdas(rig, s.examples, s.examples.TrainingIndices(), {1e-3}, 1e-8, 2, &out);
      benchmark::DoNotOptimize(out.data());
    } else {
      MweFitOptions mo;
      mo.threads = 2;
      FitMwe(rig, s.examples, s.examples.TrainingIndices(), mo, &rig.mwe, nullptr);
    }
  }
}
BENCHMARK(BM_FitMwe)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

long PeakRssKb() {
  rusage u;
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;
}

// One row of the table, in this (child) process.
void ScalingRow(int v_count, int e_count, int threads, FILE* out) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(kJoints, v_count, e_count, 0, 4, 1.0, 42);
  Rig rig = s.rig;
  rig.weights = SkinWeights();
  // Resident memory of everything the fit needs before it starts: the example
  // data dominates it.
  const double data_mb = s.examples.targets.size() * sizeof(double) / 1048576.0;
  const long before_kb = PeakRssKb();
  FitOptions options;
  options.threads = threads;
  SkinWeights w;
  double best = 1e300;
  for (int rep = 0; rep < 3; ++rep) {
    const auto t0 = std::chrono::steady_clock::now();
    FitWeights(rig, s.examples, options, &w, nullptr, nullptr);
    best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  const long peak_kb = PeakRssKb();
  rig.weights = w;
  ErrorMetrics m;
  Evaluate(rig, s.examples, s.examples.TrainingIndices(), Deformer::kLbs, threads, &m);
  std::fprintf(out, "%7d %4d %9.1f %10.1f %10.1f %8.2f %8.2f %10.3f %12.3g\n", v_count, e_count, data_mb,
               before_kb / 1024.0, peak_kb / 1024.0, (peak_kb - before_kb) / 1024.0 / data_mb,
               peak_kb / 1024.0 / data_mb, 1000 * best, m.rmse / m.diagonal);
}

int RunScaling(int threads) {
  std::printf("weights-only fit, %d joints, K = 4, noise-free LBS data, %d threads, best of 3\n", kJoints, threads);
  std::printf("%7s %4s %9s %10s %10s %8s %8s %10s %12s\n", "V", "E", "data MB", "before MB", "peak MB", "fit/data",
              "peak/data", "fit ms", "rmse/diag");
  std::fflush(stdout);
  for (int v : {1000, 10000, 100000}) {
    for (int e : {10, 100, 300}) {
      const pid_t pid = fork();
      if (pid == 0) {
        ScalingRow(v, e, threads, stdout);
        std::fflush(stdout);
        _exit(0);
      }
      int status = 0;
      waitpid(pid, &status, 0);
    }
  }
  return 0;
}

}  // namespace
}  // namespace skinfit

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--scaling") == 0) {
      const int threads = i + 1 < argc ? std::atoi(argv[i + 1]) : 2;
      return skinfit::RunScaling(threads > 0 ? threads : 2);
    }
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
