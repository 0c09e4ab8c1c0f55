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
#include "io/fbx_reader.h"
#include "io/file_kind.h"
#include "io/gltf_writer.h"
#include "io/helper_json.h"
#include "io/manifest.h"
#include "io/obj_io.h"
#include "io/rig_reader.h"
#include "io/text_util.h"
#include "pipeline/fit_job.h"
#include "pipeline/html_report.h"
#include "pipeline/job_pages.h"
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

// The heatmap, coverage map, page and report (each when asked), staged next
// to the fitted glTF.
Status StageFitOutputs(const FitArgs& args, const FitJobResult& r, const LoadedExamples& input,
                       const nlohmann::json& report, OutputSet* outputs) {
  Status s = outputs->Add(args.out, KindOfFile(args.out) == FileKind::kFbx ? r.fbx : r.gltf);
  if (s.ok() && !args.heatmap.empty()) {
    std::string bytes;
    s = MakeHeatmap(r.asset, r.skinned_mesh, r.metrics.lbs, KindOfFile(args.heatmap) == FileKind::kGltfBinary, &bytes);
    s = s.ok() ? outputs->Add(args.heatmap, bytes) : s.WithPrefix(args.heatmap);
  }
  if (s.ok() && !args.coverage_map.empty()) {
    if (!r.weights.prior_rule) {
      s = Status::BadInput(args.coverage_map +
                           ": no coverage map: the prior rule did not run (no prior, or strength 0)");
    } else {
      std::string bytes;
      s = MakeCoverageMap(r.asset, r.skinned_mesh, r.weights.determined,
                          KindOfFile(args.coverage_map) == FileKind::kGltfBinary, &bytes);
      s = s.ok() ? outputs->Add(args.coverage_map, bytes) : s.WithPrefix(args.coverage_map);
    }
  }
  if (s.ok() && !args.html.empty()) {
    std::string html;
    s = MakeFitPage(r, input, report, args.html, args.out, args.html_embed_rig, &html);
    s = s.ok() ? outputs->Add(args.html, html) : s.WithPrefix(args.html);
  }
  return s;  // the report is the caller's to add
}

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
  out << "  " << std::setprecision(3) << wall_seconds << " s (reading, fitting, evaluating, writing); wrote " << args.out;
  if (!args.report.empty()) out << ", " << args.report;
  if (!args.heatmap.empty()) out << ", " << args.heatmap;
  if (!args.coverage_map.empty()) out << ", " << args.coverage_map;
  out << "\n";
  if (!args.html.empty()) out << "  report page: " << fs::absolute(args.html).lexically_normal().string() << "\n";
}

}  // namespace

std::string FitJobOptionsFromArgs(const FitArgs& args, FitJobOptions* o) {
  if (!RigOutputProblem(args.out).empty()) return RigOutputProblem(args.out);
  if (!args.report.empty() && KindOfFile(args.report) != FileKind::kJson) return "--report must end in .json";
  if (!args.heatmap.empty() && !IsGltfFile(args.heatmap)) return "--heatmap must end in .glb or .gltf";
  if (!args.coverage_map.empty() && !IsGltfFile(args.coverage_map)) return "--coverage-map must end in .glb or .gltf";
  if (!args.html.empty() && !IsHtmlFile(args.html)) return "--html must end in .html";
  if (args.html_embed_rig && args.html.empty()) return "--html-embed-rig needs --html";
  o->binary = KindOfFile(args.out) != FileKind::kGltfText;  // .glb, or a .fbx made from one
  o->fbx = KindOfFile(args.out) == FileKind::kFbx;
  if (args.shown) return FitOptionTable().Apply(args.options, args.shown, o);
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
  GltfAsset asset;
  int smi = -1;
  if (const int code = ReadRigMesh(args.rig, args.mesh, args.common, &asset, &smi, err); code != kExitOk) return code;
  // The output folder: built under a temporary name, renamed at the end.
  std::error_code ec;
  if (fs::exists(args.out, ec) && !(fs::is_directory(args.out, ec) && fs::is_empty(args.out, ec))) {
    return Fail(Status::WriteFailed(args.out + ": exists and is not an empty folder"), err);
  }
  fs::path out_abs = fs::absolute(args.out).lexically_normal();
  if (out_abs.filename().empty()) out_abs = out_abs.parent_path();  // "DIR/"
  ProgressPrinter progress(err, args.common.quiet);
  SynthJobResult result;
  Status s = RunSynthJob(asset, smi, RelativeTo(args.rig, out_abs), args.rig,
                  options.bvh.empty() ? "" : RelativeTo(options.bvh, out_abs), options, &result,
                  [&](const std::string& stage, double f) { return progress(stage, f); });
  progress.Finish();
  PrintWarnings(result.warnings, args.common, err);
  if (!s.ok()) return Fail(s, err);
  if (!args.mesh.empty()) result.manifest.mesh = args.mesh;
  fs::create_directories(out_abs.parent_path(), ec);
  std::string stage_name;
  s = MakeTemporaryFolder(out_abs.string(), &stage_name);
  if (!s.ok()) return Fail(s, err);
  const fs::path stage(stage_name);
  s = WriteSynthFiles(args, asset.skinned_meshes[smi].rig, result, stage);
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

namespace {
double start_up_seconds = 0;
}  // namespace

void NoteStartUp() {
  timespec t{};
  start_up_seconds = clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t) == 0 ? t.tv_sec + 1e-9 * t.tv_nsec : 0.0;
}

double StartUpSeconds() { return start_up_seconds; }

int RunFit(const FitArgs& args, std::ostream& out, std::ostream& err) {
  FitJobOptions options;
  const std::string usage = FitJobOptionsFromArgs(args, &options);
  if (!usage.empty()) return Usage(usage, err);
  const auto t_load = Clock::now();
  LoadedExamples le;
  ReportContext context;
  Status s = LoadExamples(args.manifest, "", &le, &context.load_warnings, args.common.Uris());
  context.allow_external_uris = args.common.allow_external_uris;
  PrintWarnings(context.load_warnings, args.common, err);
  if (!s.ok()) return Fail(s, err);
  context.load_seconds = SecondsSince(t_load);
  ProgressPrinter progress(err, args.common.quiet);
  options.progress = [&](const std::string& stage, double f) { return progress(stage, f); };
  FitJobResult result;
  s = RunFitJob(le, options, &result);
  progress.Finish();
  if (args.common.verbose && !args.common.quiet) {
    err << result.BriefReport();
  } else {
    if (result.with_helpers) PrintWarnings(result.helpers.warnings, args.common, err);
    PrintWarnings(result.warnings, args.common, err);  // the other stages', range of motion included
  }
  if (!s.ok() && options.fbx && s.message().rfind("FBX output", 0) == 0) s = s.WithPrefix(args.out);
  if (!s.ok()) return Fail(s, err);
  context.manifest = args.manifest;
  context.output = args.out;
  context.helpers_mode = FitOptionTable().GivenText(args.options, "helpers", "none");
  OutputSet outputs;
  outputs.AddInput(args.manifest);
  outputs.AddInputs(ManifestInputFiles(le.manifest));
  context.wall_seconds = SecondsSince(t_load);
  nlohmann::json report = FitReportJson(result, options, le, context);
  // The outputs but the report, then the report with their time and the
  // process's start-up as stages (what remains unmeasured: writing the
  // report and the process's exit).
  const auto t_write = Clock::now();
  s = StageFitOutputs(args, result, le, report, &outputs);
  nlohmann::json& timings = report["timings_seconds"];
  timings["write_outputs"] = SecondsSince(t_write);
  if (StartUpSeconds() > 0) timings["start_up"] = StartUpSeconds();
  report["wall_seconds"] = StartUpSeconds() + SecondsSince(t_load);
  if (s.ok() && !args.report.empty()) s = outputs.Add(args.report, report.dump(2));
  if (s.ok()) s = outputs.Commit();
  if (!s.ok()) return Fail(s, err);
  PrintFitSummary(args, options, result, SecondsSince(t_load), le.examples, out);  // on stdout even with -q
  return kExitOk;
}

int RunEval(const EvalArgs& args, std::ostream& out, std::ostream& err) {
  if (!args.report.empty() && KindOfFile(args.report) != FileKind::kJson)
    return Usage("--report must end in .json", err);
  if (!args.heatmap.empty() && !IsGltfFile(args.heatmap)) return Usage("--heatmap must end in .glb or .gltf", err);
  if (!args.html.empty() && !IsHtmlFile(args.html)) return Usage("--html must end in .html", err);
  if (args.html_embed_rig && args.html.empty()) return Usage("--html-embed-rig needs --html", err);
  LoadedExamples le;
  ReportContext context;
  Status s = LoadExamples(args.manifest, args.rig, &le, &context.load_warnings, args.common.Uris());
  context.allow_external_uris = args.common.allow_external_uris;
  PrintWarnings(context.load_warnings, args.common, err);
  if (!s.ok()) return Fail(s, err);
  if (!le.rig.has_weights()) return Fail(Status::BadInput(args.rig + ": the skinned mesh has no weights"), err);
  EvalJobResult result;
  EvalJobOptions eval_options;
  eval_options.threads = args.threads;
  eval_options.check_range_of_motion = args.rom;
  s = RunEvalJob(le, eval_options, &result);
  if (s.ok()) PrintWarnings(result.warnings, args.common, err);
  if (s.ok() && args.common.verbose && !args.common.quiet) err << result.BriefReport();
  if (!s.ok()) return Fail(s, err);
  OutputSet outputs;
  outputs.AddInput(args.manifest);
  outputs.AddInput(args.rig);
  outputs.AddInputs(ManifestInputFiles(le.manifest));
  if (!args.heatmap.empty()) {
    std::string bytes;
    s = MakeHeatmap(*le.asset, le.skinned_mesh, result.metrics.lbs, KindOfFile(args.heatmap) == FileKind::kGltfBinary,
                    &bytes);
    s = s.ok() ? outputs.Add(args.heatmap, bytes) : s.WithPrefix(args.heatmap);
  }
  context.manifest = args.manifest;
  context.output = args.rig;
  const nlohmann::json report = EvalReportJson(result, eval_options, le, context);
  if (s.ok() && !args.html.empty()) {
    std::string rig_bytes, html;
    if (args.html_embed_rig) s = ReadFileToString(args.rig, &rig_bytes);
    if (s.ok()) {
      s = MakeEvalPage(result, le, report, args.html, args.rig, args.html_embed_rig ? &rig_bytes : nullptr, &html);
    }
    s = s.ok() ? outputs.Add(args.html, html) : s.WithPrefix(args.html);
  }
  if (s.ok() && !args.report.empty()) s = outputs.Add(args.report, report.dump(2));
  if (s.ok()) s = outputs.Commit();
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
    if (!args.html.empty()) out << "  report page: " << fs::absolute(args.html).lexically_normal().string() << "\n";
  }
  return kExitOk;
}

}  // namespace skinfit
