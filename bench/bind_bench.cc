// Binding by heat diffusion: a closed tube of 10k vertices (500 rings of 20)
// around a chain of 51 joints (50 bones and the leaf's point).
//
//   ./build/bench/bench --benchmark_filter=Bind
#include <benchmark/benchmark.h>

#include "solver/bind.h"
#include "tests/solver/tube_rig.h"

namespace skinfit {
namespace {

void BM_Bind(benchmark::State& state) {
  const Rig rig = testing::MakeTube(51, 500, 20, 0.2);
  SkinWeights w;
  BindSummary summary;
  for (auto _ : state) {
    if (!BindWeights(rig, BindOptions(), &w, &summary).ok()) state.SkipWithError(summary.message.c_str());
  }
  state.counters["vertices"] = summary.vertices;
  state.counters["bones"] = summary.bones;
}
BENCHMARK(BM_Bind)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace skinfit
