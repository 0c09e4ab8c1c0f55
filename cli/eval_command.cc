// skinfit eval: a fitted rig evaluated on a manifest's examples
// (pipeline/fit_job.h RunEvalJob), next to the input weights.
#include <filesystem>
#include <ostream>

#include "cli/commands.h"
#include "cli/progress.h"
#include "io/file_kind.h"
#include "io/input_files.h"
#include "io/load_examples.h"
#include "io/manifest.h"
#include "pipeline/fit_options.h"
#include "pipeline/job_outputs.h"
#include "pipeline/job_pages.h"
#include "pipeline/report.h"

namespace skinfit {

namespace fs = std::filesystem;

int RunEval(const EvalArgs& args, std::ostream& out, std::ostream& err) {
  const OutputRequest& w = args.outputs;
  if (const std::string p = w.Problem(); !p.empty()) return Usage(p, err);
  EvalJobOptions eval_options;
  const std::string usage = EvalOptionTable().Apply(
      args.options, [](const std::string& key) { return EvalOptionTable().Spelling(key); }, &eval_options);
  if (!usage.empty()) return Usage(usage, err);
  const auto t_load = JobOutputs::Clock::now();
  LoadedExamples le;
  ReportContext context;
  Status s = LoadExamples(args.manifest, args.rig, &le, &context.load_warnings, args.common.Uris());
  context.allow_external_uris = args.common.allow_external_uris;
  PrintWarnings(context.load_warnings, args.common, err);
  if (!s.ok()) return Fail(s, err);
  if (!le.rig.has_weights()) return Fail(Status::BadInput(args.rig + ": the skinned mesh has no weights"), err);
  EvalJobResult result;
  s = RunEvalJob(le, eval_options, &result);
  if (s.ok()) PrintWarnings(result.warnings, args.common, err);
  if (s.ok() && args.common.verbose && !args.common.quiet) err << result.BriefReport();
  if (!s.ok()) return Fail(s, err);
  JobOutputs outputs(w, t_load);
  outputs.AddInput(args.manifest);
  outputs.AddInput(args.rig);
  outputs.AddInputs(ManifestInputFiles(le.manifest));
  s = outputs.AddIfAsked(w.heatmap, [&](std::string* bytes) {
    return MakeHeatmap(*le.asset, le.skinned_mesh, result.metrics.lbs, KindOfFile(w.heatmap) == FileKind::kGltfBinary,
                       bytes);
  });
  context.manifest = args.manifest;
  context.output = args.rig;
  nlohmann::json report = EvalReportJson(result, eval_options, le, context);
  if (s.ok()) {
    s = outputs.AddIfAsked(w.html, [&](std::string* html) {
      std::string rig_bytes;
      Status r = w.html_embed_rig ? ReadFileToString(args.rig, &rig_bytes) : Status::Ok();
      if (!r.ok()) return r;
      return MakeEvalPage(result, le, report, w.html, args.rig, w.html_embed_rig ? &rig_bytes : nullptr, html);
    });
  }
  if (s.ok()) s = outputs.Commit(&report);
  if (!s.ok()) return Fail(s, err);
  {
    const ExampleSet& ex = le.examples;
    out << "skinfit eval: " << le.rig.mesh.vertex_count() << " vertices, " << ex.training << " training + "
        << ex.size() - ex.training << " held-out examples\n";
    PrintMetricsHeader(out);
    if (result.has_baseline) PrintMetricsRow("input weights", result.baseline, out);
    PrintMetricsRow(args.rig, result.metrics.lbs, out);
    if (result.metrics.has_mwe) PrintMetricsRow("  as MWE", result.metrics.mwe, out);
    if (result.has_range_of_motion) PrintRangeOfMotion(result.range_of_motion, le.rig.skeleton, out);
    if (!w.html.empty()) out << "  report page: " << fs::absolute(w.html).lexically_normal().string() << "\n";
  }
  return kExitOk;
}

}  // namespace skinfit
