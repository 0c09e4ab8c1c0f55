// The whole `skinfit fit` job in process, the target readers and the lambda
// curves.
//
//   ./build/bench/bench --benchmark_filter='Job|ReadTargets|Curve'
//
// BM_FitJob: Fox with 100 random LBS examples (synthesised once), `fit` with
// its defaults (smoothness and prior strength chosen by validation) and with
// them fixed, wall time per job; the counter `stages_sum_over_wall` is the
// report's timings_seconds summed over its wall_seconds.
// BM_FitJobScaling: the job in process at 10k, 42k and 100k vertices.
// BM_ReadTargets: the 100 OBJ targets (7.6 MB) parsed, and the same as one
// float64 .npy array, in MB/s of file read.
// BM_SmoothnessCurve: the smoothness choice (6 values) over one fit with the
// chosen value; BM_MweCurve is in weight_fit_bench.cc.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli/commands.h"
#include "io/input_files.h"
#include "io/npy.h"
#include "io/obj_io.h"
#include "pipeline/fit_job.h"
#include "solver/option_choice.h"
#include "solver/weight_fit.h"
#include "tests/solver/synthetic_rig.h"

namespace skinfit {
namespace {

namespace fs = std::filesystem;

// Fox, 100 random poses, synthesised once per process into a temporary folder.
const std::string& FoxSet() {
  static const std::string dir = [] {
    const fs::path root = fs::temp_directory_path() / ("skinfit_bench_" + std::to_string(getpid()));
    fs::remove_all(root);
    fs::create_directories(root);
    SynthArgs a;
    a.rig = std::string(SKINFIT_SOURCE_DIR) + "/fixtures/gltf/Fox.glb";
    a.options.emplace_back("random", OptionValue::Integer(100));
    a.out = (root / "fox100").string();
    a.common.quiet = true;
    std::ostringstream out, err;
    if (RunSynth(a, out, err) != 0) std::fprintf(stderr, "synth failed: %s\n", err.str().c_str());
    return a.out;
  }();
  return dir;
}

// Args: threads, fixed (1: --smooth 0 --prior-strength 0.001, nothing
// chosen: the job without its choices, the ratio's denominator).
void BM_FitJob(benchmark::State& state) {
  FitArgs a;
  a.manifest = FoxSet() + "/manifest.json";
  a.outputs.out = FoxSet() + "/../fitted.glb";
  a.outputs.report = FoxSet() + "/../report.json";
  a.options.emplace_back("threads", OptionValue::Integer(state.range(0)));
  if (state.range(1) == 1) {
    a.options.emplace_back("smooth", OptionValue::Number(0));
    a.options.emplace_back("prior_strength", OptionValue::Number(0.001));
  }
  a.common.quiet = true;
  for (auto _ : state) {
    std::ostringstream out, err;
    if (RunFit(a, out, err) != 0) state.SkipWithError(err.str().c_str());
  }
  std::string text;
  if (ReadFileToString(a.outputs.report, &text).ok()) {
    const nlohmann::json r = nlohmann::json::parse(text);
    double sum = 0;
    for (const auto& [k, v] : r["timings_seconds"].items()) sum += v.get<double>();
    state.counters["stages_sum_over_wall"] = sum / r["wall_seconds"].get<double>();
    for (const auto& [k, v] : r["timings_seconds"].items()) state.counters[k + "_ms"] = 1e3 * v.get<double>();
  }
}
BENCHMARK(BM_FitJob)
    ->Args({2, 0})
    ->Args({2, 1})
    ->Args({1, 0})
    ->Args({1, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The job in process (no reading or writing files) on a synthetic rig of
// V vertices, 16 joints, 100 examples (80 training) with noise 1e-3 of the
// diagonal, its weights the prior. Args: V, mode: 0 defaults; 1 the values
// the defaults chose, given (the job without its choices: the ratio's
// denominator); 2 the full search (every vertex in the trials, the
// validation's own prior strength: the choices as they were before the
// vertex sample). Counters: each stage's share of the job's seconds.
void BM_FitJobScaling(benchmark::State& state) {
  const int v = static_cast<int>(state.range(0));
  const testing::SyntheticSet s = testing::MakeSyntheticSet(16, v, 100, 20, 4, 1.0, 42, 1e-3);
  LoadedExamples le;
  le.rig = s.rig;
  le.examples = s.examples;
  FitJobOptions o;
  o.threads = 2;
  FitJobResult r;
  if (state.range(1) == 1) {
    if (!RunFitJob(le, o, &r).ok()) state.SkipWithError(r.message.c_str());
    o.choose_smoothness = false;
    o.choose_prior_strength = false;
    o.weights.smoothness = r.smoothness_used;
    o.weights.prior_strength = r.prior_strength_used;
  } else if (state.range(1) == 2) {
    o.choice_sample = -1;
    o.vouch_prior_strength = false;
  }
  for (auto _ : state) {
    if (!RunFitJob(le, o, &r).ok()) state.SkipWithError(r.message.c_str());
  }
  double total = 0;
  for (const auto& [stage, sec] : r.timings) total += sec;
  for (const auto& [stage, sec] : r.timings) state.counters[stage + "_share"] = sec / total;
  state.counters["holdout_erms"] = r.metrics.lbs.holdout.erms;
}
BENCHMARK(BM_FitJobScaling)
    ->ArgsProduct({{10000, 42000, 100000}, {0, 1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);

void BM_ReadTargets(benchmark::State& state) {
  const bool npy = state.range(0) == 1;
  std::vector<std::string> files;
  for (int i = 0; i < 100; ++i) {
    char name[64];
    std::snprintf(name, sizeof name, "/targets/random_%03d.obj", i);
    files.push_back(FoxSet() + name);
  }
  const std::string npy_path = FoxSet() + "/../all.npy";
  if (npy) {
    std::vector<Eigen::Matrix3Xd> all;
    for (const std::string& f : files) {
      Mesh m;
      if (!ReadObj(f, &m, nullptr).ok()) state.SkipWithError(("cannot read " + f).c_str());
      all.push_back(m.positions);
    }
    std::ofstream(npy_path, std::ios::binary) << FormatNpy(all, false, true);
  }
  double bytes = 0;
  for (auto _ : state) {
    bytes = 0;
    if (npy) {
      NpyArray a;
      if (!ReadNpy(npy_path, &a).ok()) state.SkipWithError("npy");
      Eigen::Matrix3Xd p;
      for (long long i = 0; i < a.targets(); ++i) NpyTarget(a, npy_path, i, &p);
      bytes = static_cast<double>(a.bytes.size());
    } else {
      for (const std::string& f : files) {
        Mesh m;
        ReadObj(f, &m, nullptr);
        bytes += static_cast<double>(fs::file_size(f));
      }
    }
  }
  state.counters["MB_per_s"] = benchmark::Counter(bytes / 1e6, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_ReadTargets)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

// The smoothness choice (6 values, every 4th example validating) against
// one fit with a smoothness > 0; noisy DQS-like data so smoothing matters.
void BM_SmoothnessCurve(benchmark::State& state) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(16, 10000, 100, 0, 4, 1.0, 42, 1e-3);
  Rig rig = s.rig;
  rig.weights = SkinWeights();
  FitOptions o;
  o.threads = 2;
  for (auto _ : state) {
    if (state.range(0) == 0) {
      o.smoothness = 1e-4;
      SkinWeights w;
      FitWeights(rig, s.examples, o, &w, nullptr, nullptr);
    } else {
      OptionChoice c;
      ChooseSmoothness(rig, s.examples, s.examples.TrainingIndices(), o, DefaultSmoothnessGrid(), &c);
    }
  }
}
BENCHMARK(BM_SmoothnessCurve)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace skinfit
