// skinfit synth, fit and eval: flags -> options -> library call -> outputs.
#include <sys/stat.h>

#include <cmath>

#include <chrono>
#include <ctime>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <ostream>
#include <sstream>

#include "cli/commands.h"
#include "cli/progress.h"
#include "io/atomic_file.h"
#include "io/bvh_reader.h"
#include "io/file_kind.h"
#include "io/gltf_writer.h"
#include "io/helper_json.h"
#include "io/input_files.h"
#include "io/manifest.h"
#include "io/obj_io.h"
#include "io/rig_reader.h"
#include "pipeline/fit_job.h"
#include "pipeline/html_report.h"
#include "pipeline/job_pages.h"
#include "pipeline/manifest_fit.h"
#include "pipeline/report.h"
#include "pipeline/synth_job.h"

namespace skinfit {

namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

// --- synth ---------------------------------------------------------------

// `path` as the manifest in `out_abs` refers to it (relative when possible).
std::string RelativeTo(const std::string& path, const fs::path& out_abs) {
  std::error_code ec;
  const std::string rel = fs::relative(fs::absolute(path), out_abs, ec).string();
  return ec || rel.empty() ? fs::absolute(path).string() : rel;
}

// manifest.json, targets/*.obj and truth_weights.json into `stage`.
Status WriteSynthFiles(const SynthArgs& args, const Rig& rig, const SynthJobResult& r, const fs::path& stage) {
  std::error_code ec;
  fs::create_directories(stage / "targets", ec);
  for (size_t i = 0; i < r.targets.size(); ++i) {
    Status s = WriteObj((stage / r.manifest.examples[i].target).string(), r.targets[i], Eigen::Matrix3Xd(3, 0),
                        rig.mesh.triangles, 9);
    if (!s.ok()) return s;
  }
  Status s = WriteFileAtomically((stage / "truth_weights.json").string(), r.TruthJson(args.job.deform).dump());
  if (s.ok()) s = WriteFileAtomically((stage / "manifest.json").string(), r.ManifestJson().dump(2));
  return s;
}

// --- fit -----------------------------------------------------------------

// One line on the range-of-motion check.
void PrintRangeOfMotion(const RangeOfMotionReport& r, const Skeleton& sk, std::ostream& out) {
  int flagged = 0, worst = -1;
  for (size_t i = 0; i < r.joints.size(); ++i) {
    flagged += r.joints[i].flagged ? 1 : 0;
    if (worst < 0 || r.joints[i].max_relative > r.joints[worst].max_relative) worst = static_cast<int>(i);
  }
  out << "  range of motion (no ground truth): up to " << std::setprecision(3) << 100 * r.max_relative
      << "% of the diagonal from the input weights";
  if (worst >= 0) out << ", most at " << sk.names[r.joints[worst].joint];
  out << "; " << flagged << " joints flagged\n";
}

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

}  // namespace

std::string FitJobOptionsFromArgs(const FitArgs& args, FitJobOptions* o) {
  if (const std::string p = args.outputs.Problem(); !p.empty()) return p;
  const std::string& out = args.outputs.out;
  o->binary = KindOfFile(out) != FileKind::kGltfText;  // .glb, or a .fbx made from one
  o->fbx = KindOfFile(out) == FileKind::kFbx;
  return FitOptionTable().Apply(args.options, [](const std::string& key) { return FitOptionTable().Spelling(key); }, o);
}

int RunSynth(const SynthArgs& args, std::ostream& out, std::ostream& err) {
  const SynthJobOptions& options = args.job;
  std::string usage;
  // The options' fields as the flags spell them: holdout_every -> --holdout-every.
  auto flag = [](std::string field) {
    for (char& c : field)
      if (c == '_') c = '-';
    return "--" + field;
  };
  if (!options.IsValid(&usage, flag)) return Usage(usage, err);
  if (args.out.empty()) return Usage("--out DIR is required", err);
  RigSource rig;
  if (const int code = ReadRigSource(args.rig, args.mesh, args.common, &rig, err); code != kExitOk) return code;
  // The output folder: built under a temporary name, renamed at the end.
  std::error_code ec;
  if (fs::exists(args.out, ec) && !(fs::is_directory(args.out, ec) && fs::is_empty(args.out, ec))) {
    return Fail(Status::WriteFailed(args.out + ": exists and is not an empty folder"), err);
  }
  fs::path out_abs = fs::absolute(args.out).lexically_normal();
  if (out_abs.filename().empty()) out_abs = out_abs.parent_path();  // "DIR/"
  ProgressPrinter progress(err, args.common.quiet);
  SynthJobResult result;
  Status s = RunSynthJob(rig, RelativeTo(args.rig, out_abs), options.bvh.empty() ? "" : RelativeTo(options.bvh, out_abs),
                         options, &result, [&](const std::string& stage, double f) { return progress(stage, f); });
  progress.Finish();
  PrintWarnings(result.warnings, args.common, err);
  if (!s.ok()) return Fail(s, err);
  if (!args.mesh.empty()) result.manifest.mesh = args.mesh;
  fs::create_directories(out_abs.parent_path(), ec);
  std::string stage_name;
  s = MakeTemporaryFolder(out_abs.string(), &stage_name);
  if (!s.ok()) return Fail(s, err);
  const fs::path stage(stage_name);
  s = WriteSynthFiles(args, rig.rig(), result, stage);
  if (s.ok()) {
    if (fs::exists(out_abs, ec)) fs::remove(out_abs, ec);
    fs::rename(stage, out_abs, ec);
    if (ec) s = Status::WriteFailed(args.out + ": cannot move the examples into place (" + ec.message() + ")");
  }
  if (!s.ok()) {
    fs::remove_all(stage, ec);
    return Fail(s, err);
  }
  out << "wrote " << result.manifest.examples.size() << " examples (" << options.deform << ", noise " << options.noise
      << " of the diagonal) to " << args.out << "/manifest.json\n";
  return kExitOk;
}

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
