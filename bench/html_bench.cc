// The HTML report of a 10k-vertex rig with 100 examples: the time to write
// the page and its size. bench/page_open.sh also opens the page it writes
// (SKINFIT_BENCH_PAGE=PATH) in headless Chromium and times that.
//
//   ./build/bench/bench --benchmark_filter=HtmlReport
//
// The rig: the tube arm (417 rings of 24 vertices, 10008 vertices, 4 joints),
// 100 poses made by dual quaternion skinning, the last 20 held out, fitted
// with `fit`'s defaults.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <fstream>

#include "pipeline/fit_job.h"
#include "pipeline/html_report.h"
#include "pipeline/report.h"
#include "solver/synthesis.h"

namespace skinfit {
namespace {

struct PageInput {
  LoadedExamples input;
  FitJobOptions options;
  FitJobResult result;
  nlohmann::json report;
};

const PageInput& TubeArmFit() {
  static const PageInput* page = [] {
    auto* p = new PageInput;
    Rig arm = MakeTubeArm(417, 24);
    const std::vector<Pose> poses = TubeArmPoses(arm.skeleton, 100, Eigen::Vector2d(0, 120), 60, 5);
    ExampleSet& ex = p->input.examples;
    ex.targets.resize(3 * static_cast<Eigen::Index>(poses.size()), arm.mesh.vertex_count());
    SeededRandom random(3);
    for (size_t i = 0; i < poses.size(); ++i) {
      Example e;
      e.name = "pose_" + std::to_string(i);
      e.pose = poses[i];
      e.holdout = i >= 80;
      ex.examples.push_back(e);
      ex.Target(static_cast<int>(i)) = SynthesizeTarget(arm, poses[i], Deformer::kDqs, 0, &random);
    }
    ex.training = 80;
    p->input.rig = arm;
    Status s = RunFitJob(p->input, p->options, &p->result);
    if (!s.ok()) std::fprintf(stderr, "fit failed: %s\n", s.message().c_str());
    ReportContext context;
    context.manifest = "tube arm (in memory)";
    context.output = "tube_arm.glb";
    p->report = FitReportJson(p->result, p->options, p->input, context);
    return p;
  }();
  return *page;
}

void BM_HtmlReport(benchmark::State& state) {
  const PageInput& p = TubeArmFit();
  HtmlReportInput in;
  in.title = "tube_arm.glb";
  in.report = &p.report;
  in.rig = &p.result.stored;
  in.examples = &p.input.examples;
  in.metrics = &p.result.metrics;
  in.baseline = p.result.has_baseline ? &p.result.baseline : nullptr;
  in.determined = p.result.weights.prior_rule ? &p.result.weights.determined : nullptr;
  in.gltf_link = "tube_arm.glb";
  std::string html;
  for (auto _ : state) {
    Status s = MakeHtmlReport(in, &html);
    if (!s.ok()) state.SkipWithError(s.message().c_str());
    benchmark::DoNotOptimize(html.data());
  }
  state.counters["page_MB"] = html.size() / 1e6;
  state.counters["vertices"] = p.result.stored.mesh.vertex_count();
  state.counters["examples"] = p.input.examples.size();
  if (const char* path = std::getenv("SKINFIT_BENCH_PAGE")) std::ofstream(path, std::ios::binary) << html;
}
BENCHMARK(BM_HtmlReport)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace skinfit
