// skinfit fit: the options by the fit's table, then the manifest's fit
// from its file to its outputs (pipeline/manifest_fit.h) and the summary.
#include <filesystem>
#include <iomanip>
#include <ostream>

#include "cli/commands.h"
#include "cli/progress.h"
#include "io/file_kind.h"
#include "pipeline/fit_options.h"
#include "pipeline/manifest_fit.h"

namespace skinfit {

namespace {

namespace fs = std::filesystem;

void PrintFitSummary(const FitArgs& args, const FitJobOptions& o, const FitJobResult& r, double wall_seconds,
                     const ExampleSet& ex,
                     std::ostream& out) {
  out << "skinfit fit: " << r.weights.vertices << " vertices, " << r.weights.eligible_joints << " joints, "
      << ex.training << " training + " << ex.size() - ex.training
      << " held-out examples, K = " << o.weights.max_influences << "\n";
  PrintMetricsHeader(out);
  if (r.has_baseline) PrintMetricsRow("input weights", r.baseline, out);
  PrintMetricsRow(r.fitted.helpers.empty() ? "fitted" : "fitted+helpers", r.metrics.lbs, out);
  for (const HelperBone& h : r.fitted.helpers) {
    out << "  helper " << h.name << " (" << HelperTypeName(h.type) << " at " << r.fitted.skeleton.names[h.joint];
    for (const HelperFitSummary::Contribution& c : r.helpers.contributions) {
      if (c.name != h.name) continue;
      out << ", " << std::lround(100 * r.helpers.ShareOfErrorRemoved(c)) << "% of what the helpers removed"
          << (c.free ? ", found in the residual" : "");
    }
    out << ")\n";
  }
  if (r.metrics.has_mwe) {
    PrintMetricsRow("fitted MWE", r.metrics.mwe, out);
    out << "  MWE ridge " << r.mwe.lambda << " (chosen by " << r.mwe.validation << ")\n";
  }
  out << "  smoothness " << r.smoothness_used << (o.choose_smoothness ? " (chosen on a validation split)" : "") << "\n";
  if (r.has_range_of_motion) PrintRangeOfMotion(r.range_of_motion, r.fitted.skeleton, out);
  if (r.prior != PriorSource::kNone) {
    out << "  prior: " << PriorSourceName(r.prior) << ", strength " << r.prior_strength_used
        << (r.prior_strength.curve.empty()
                ? ""
                : " (chosen on contiguous blocks; decided by: " + r.prior_strength_rule + ")");
    if (r.weights.prior_rule) out << "; it pulls on " << r.weights.pulled_vertices << " vertices";
    out << "\n";
  }
  const OutputRequest& w = args.outputs;
  out << "  " << std::setprecision(3) << wall_seconds << " s (reading, fitting, evaluating, writing); wrote " << w.out;
  if (!w.report.empty()) out << ", " << w.report;
  if (!w.heatmap.empty()) out << ", " << w.heatmap;
  if (!w.coverage_map.empty()) out << ", " << w.coverage_map;
  out << "\n";
  if (!w.html.empty()) out << "  report page: " << fs::absolute(w.html).lexically_normal().string() << "\n";
}

// FitArgs -> FitJobOptions (the outputs' names checked, the options set
// from the table); "" or the usage error.
std::string FitJobOptionsFromArgs(const FitArgs& args, FitJobOptions* o) {
  if (const std::string p = args.outputs.Problem(); !p.empty()) return p;
  const std::string& out = args.outputs.out;
  o->binary = KindOfFile(out) != FileKind::kGltfText;  // .glb, or a .fbx made from one
  o->fbx = KindOfFile(out) == FileKind::kFbx;
  return FitOptionTable().Apply(args.options, [](const std::string& key) { return FitOptionTable().Spelling(key); }, o);
}

}  // namespace

int RunFit(const FitArgs& args, std::ostream& out, std::ostream& err) {
  ManifestFitRequest request;
  const std::string usage = FitJobOptionsFromArgs(args, &request.options);
  if (!usage.empty()) return Usage(usage, err);
  request.manifest = args.manifest;
  request.outputs = args.outputs;
  request.uris = args.common.Uris();
  request.helpers_mode = FitOptionTable().GivenText(args.options, "helpers", "none");
  ProgressPrinter progress(err, args.common.quiet);
  request.options.progress = [&](const std::string& stage, double f) { return progress(stage, f); };
  request.on_loaded = [&](const Warnings& w) { PrintWarnings(w, args.common, err); };
  request.on_fitted = [&](const FitJobResult& r) {
    progress.Finish();
    if (args.common.verbose && !args.common.quiet) {
      err << r.BriefReport();
    } else {
      if (r.with_helpers) PrintWarnings(r.helpers.warnings, args.common, err);
      PrintWarnings(r.warnings, args.common, err);  // the other stages', range of motion included
    }
  };
  ManifestFitResult result;
  const Status s = RunManifestFit(request, &result);
  if (!s.ok()) return Fail(s, err);
  PrintFitSummary(args, request.options, result.fit, result.seconds, result.input.examples, out);  // even with -q
  return kExitOk;
}

}  // namespace skinfit
