// skinfit decompose: bones and LBS weights from a mesh sequence
// (pipeline/decompose_job.h); the outputs staged and written together.
#include <chrono>
#include <filesystem>
#include <functional>
#include <iostream>

#include "cli/commands.h"
#include "cli/progress.h"
#include "io/file_kind.h"
#include "io/rig_reader.h"
#include "io/sequence.h"
#include "io/text_util.h"
#include "pipeline/decompose_job.h"
#include "pipeline/decompose_options.h"
#include "pipeline/decompose_skeleton_job.h"
#include "pipeline/job_pages.h"

namespace skinfit {
namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

// The outputs staged and written together (none over an input of the run),
// the report last with the time they took.
Status WriteOutputs(const DecomposeArgs& args, const LoadedSequence& seq, const std::string& rig_bytes,
                    const std::function<Status(std::string*)>& page, Clock::time_point t_load,
                    nlohmann::json* report) {
  JobOutputs outputs(args.outputs, t_load);
  outputs.AddInput(args.sequence);
  if (!args.rig.empty()) outputs.AddInput(args.rig);
  outputs.AddInput(seq.file.frames.Resolve(seq.file.rest));
  outputs.AddInputs(ManifestInputFiles(seq.file.frames));
  Status s = outputs.Add(args.outputs.out, rig_bytes);
  if (s.ok()) s = outputs.AddIfAsked(args.outputs.html, page);
  if (s.ok()) s = outputs.Commit(report);
  return s;
}

// The options given, by the form's table (a flag of the other form is
// refused, naming it), onto *o; "" or the usage error.
template <typename O>
std::string OptionsFromArgs(const DecomposeArgs& a, const OptionTable<O>& table, O* o) {
  if (const std::string p = a.outputs.Problem(); !p.empty()) return p;
  for (const auto& [key, value] : a.options) {
    if (table.Find(key)) continue;
    std::vector<std::string> flags;
    for (const auto& option : table.options()) flags.push_back(option.LongFlag());
    const std::string list = JoinText(flags, ", ");
    return a.rig.empty() ? DecomposeRigOptionTable().Spelling(key) + " needs --rig (the flat decomposition takes " + list + ")"
                         : DecomposeOptionTable().Spelling(key) + " does not apply with --rig (on a skeleton: " +
                               list + ")";
  }
  return table.Apply(a.options, [&](const std::string& key) { return table.Spelling(key); }, o);
}

// `decompose --rig R`: the skeleton's poses solved, then fit on them.
int RunDecomposeOnRig(const DecomposeArgs& args, std::ostream& out, std::ostream& err) {
  const OutputRequest& out_ = args.outputs;
  DecomposeRigJobOptions options;
  const std::string usage = OptionsFromArgs(args, DecomposeRigOptionTable(), &options);
  if (!usage.empty()) return Usage(usage, err);
  options.fit.binary = KindOfFile(out_.out) != FileKind::kGltfText;
  options.fit.fbx = KindOfFile(out_.out) == FileKind::kFbx;  // its report is then of the FBX as read back
  const auto t_load = Clock::now();
  LoadedSequence seq;
  ReportContext context;
  Status s = LoadSequence(args.sequence, &seq, &context.load_warnings, args.common.Uris(), options.max_vertex_frames);
  RigSource rig;
  if (s.ok()) s = rig.Read(args.rig, args.mesh, args.common.Uris(), &context.load_warnings);
  context.allow_external_uris = args.common.allow_external_uris;
  PrintWarnings(context.load_warnings, args.common, err);
  if (!s.ok()) return Fail(s, err);
  context.load_seconds = SecondsSince(t_load);
  ProgressPrinter progress(err, args.common.quiet);
  options.progress = [&](const std::string& stage, double f) { return progress(stage, f); };
  DecomposeRigJobResult result;
  s = RunDecomposeRigJob(seq, rig, options, &result);
  progress.Finish();
  if (args.common.verbose && !args.common.quiet) err << result.fit.BriefReport();
  PrintWarnings(result.fit.warnings, args.common, err);
  if (!s.ok()) return Fail(s, err);
  context.manifest = args.sequence;
  context.output = out_.out;
  context.helpers_mode = std::to_string(options.free_helpers);
  context.wall_seconds = SecondsSince(t_load);
  nlohmann::json report = DecomposeRigReportJson(result, options, seq, context);
  s = WriteOutputs(args, seq, options.fit.fbx ? result.fit.fbx : result.fit.gltf,
                   [&](std::string* html) {
                     return MakeFitPage(result.fit, result.input, report, out_.html, out_.out, out_.html_embed_rig,
                                        html);
                   },
                   t_load, &report);
  if (!s.ok()) return Fail(s, err);
  const ExampleSet& f = result.input.examples;
  out << "skinfit decompose: " << seq.rest.vertex_count() << " vertices, " << f.training << " training + "
      << f.size() - f.training << " held-out frames on the skeleton of " << args.rig << " ("
      << rig.rig().skeleton.size() << " joints), poses solved to a training rmse of "
      << result.poses.training_rmse.back() << "; " << SecondsSince(t_load) << " s\n";
  PrintMetricsHeader(out);
  PrintMetricsRow(out_.out, result.fit.metrics.lbs, out);
  return kExitOk;
}

// Reads the sequence (its warnings printed, the load time in *context);
// false: the exit code is in *code.
bool LoadForDecompose(const DecomposeArgs& args, long long max_vertex_frames, Clock::time_point t_load,
                      LoadedSequence* seq, ReportContext* context, std::ostream& err, int* code) {
  Status s = LoadSequence(args.sequence, seq, &context->load_warnings, args.common.Uris(), max_vertex_frames);
  context->allow_external_uris = args.common.allow_external_uris;
  PrintWarnings(context->load_warnings, args.common, err);
  if (!s.ok()) {
    *code = Fail(s, err);
    return false;
  }
  context->load_seconds = SecondsSince(t_load);
  return true;
}

// `decompose --skeleton`: the flat decomposition, its skeleton, then the
// skeleton form's stages on it.
int RunDecomposeSkeleton(const DecomposeArgs& args, std::ostream& out, std::ostream& err) {
  const OutputRequest& out_ = args.outputs;
  DecomposeSkeletonJobOptions options;
  const std::string usage = OptionsFromArgs(args, DecomposeOptionTable(), &options.flat);
  if (!usage.empty()) return Usage(usage, err);
  options.flat.binary = KindOfFile(out_.out) != FileKind::kGltfText;
  options.skeleton.fit.fbx = KindOfFile(out_.out) == FileKind::kFbx;
  const auto t_load = Clock::now();
  LoadedSequence seq;
  ReportContext context;
  int code = 0;
  if (!LoadForDecompose(args, options.flat.max_vertex_frames, t_load, &seq, &context, err, &code)) return code;
  ProgressPrinter progress(err, args.common.quiet);
  options.progress = [&](const std::string& stage, double f) { return progress(stage, f); };
  DecomposeSkeletonJobResult result;
  Status s = RunDecomposeSkeletonJob(seq, options, &result);
  progress.Finish();
  const FitJobResult& fit = result.rigged.fit;
  if (args.common.verbose && !args.common.quiet) err << result.flat.BriefReport() << fit.BriefReport();
  PrintWarnings(result.flat.solve.warnings, args.common, err);
  PrintWarnings(fit.warnings, args.common, err);
  if (!s.ok()) return Fail(s, err);
  context.manifest = args.sequence;
  context.output = out_.out;
  context.helpers_mode = "0";
  context.wall_seconds = SecondsSince(t_load);
  nlohmann::json report = DecomposeSkeletonReportJson(result, options, seq, context);
  s = WriteOutputs(args, seq, options.skeleton.fit.fbx ? fit.fbx : fit.gltf,
                   [&](std::string* html) {
                     return MakeFitPage(fit, result.rigged.input, report, out_.html, out_.out, out_.html_embed_rig,
                                        html);
                   },
                   t_load, &report);
  if (!s.ok()) return Fail(s, err);
  const ExampleSet& f = result.rigged.input.examples;
  const ExtractedSkeleton& x = result.skeleton;
  out << "skinfit decompose --skeleton: " << seq.rest.vertex_count() << " vertices, " << f.training << " training + "
      << f.size() - f.training << " held-out frames -> " << result.flat.bones << " bones"
      << (options.flat.choose_bones ? " (chosen on held-out frames)" : "") << " -> a skeleton of "
      << x.rig.skeleton.size() << " joints, depth " << x.depth << ", rooted at " << x.rig.skeleton.names[0]
      << "; the flat decomposition's held-out erms " << result.flat.metrics.lbs.holdout.erms << "; "
      << SecondsSince(t_load) << " s\n";
  PrintMetricsHeader(out);
  PrintMetricsRow(out_.out, fit.metrics.lbs, out);
  if (!out_.html.empty()) out << "  report page: " << fs::absolute(out_.html).lexically_normal().string() << "\n";
  return kExitOk;
}

}  // namespace

int RunDecompose(const DecomposeArgs& args, std::ostream& out, std::ostream& err) {
  const OutputRequest& out_ = args.outputs;
  if (!args.rig.empty()) return RunDecomposeOnRig(args, out, err);
  if (args.skeleton) return RunDecomposeSkeleton(args, out, err);
  DecomposeJobOptions options;
  const std::string usage = OptionsFromArgs(args, DecomposeOptionTable(), &options);
  if (!usage.empty()) return Usage(usage, err);
  options.binary = KindOfFile(out_.out) != FileKind::kGltfText;
  const auto t_load = Clock::now();
  LoadedSequence seq;
  ReportContext context;
  int code = 0;
  if (!LoadForDecompose(args, options.max_vertex_frames, t_load, &seq, &context, err, &code)) return code;
  ProgressPrinter progress(err, args.common.quiet);
  options.progress = [&](const std::string& stage, double f) { return progress(stage, f); };
  DecomposeJobResult result;
  Status s = RunDecomposeJob(seq, options, &result);
  progress.Finish();
  if (args.common.verbose && !args.common.quiet) err << result.BriefReport();
  PrintWarnings(result.solve.warnings, args.common, err);
  PrintWarnings(result.warnings, args.common, err);  // the writer's among them
  if (!s.ok()) return Fail(s, err);
  context.manifest = args.sequence;
  context.output = out_.out;
  context.wall_seconds = SecondsSince(t_load);
  nlohmann::json report = DecomposeReportJson(result, options, seq, context);
  std::string bytes;
  s = RigFileBytes(out_.out, result.gltf, 0, &bytes);
  if (s.ok()) {
    s = WriteOutputs(args, seq, bytes,
                     [&](std::string* html) {
                       return MakeDecomposePage(result, report, out_.html, out_.out, out_.html_embed_rig, html);
                     },
                     t_load, &report);
  }
  if (!s.ok()) return Fail(s, err);
  const ExampleSet& f = result.frames;
  out << "skinfit decompose: " << seq.rest.vertex_count() << " vertices, " << f.training << " training + "
      << f.size() - f.training << " held-out frames -> " << result.bones << " bones"
      << (options.choose_bones ? " (chosen on held-out frames)" : "") << ", K = " << options.solve.max_influences
      << ", " << result.solve.iterations << " iterations"
      << (result.solve.sample_iterations > 0
              ? " (" + std::to_string(result.solve.sample_iterations) + " of them on every " +
                    std::to_string(DecomposeSampleStride(seq.rest.vertex_count(), options.solve.sample_vertices)) +
                    "th vertex)"
              : "")
      << (result.termination == FitTermination::kIterationLimit ? " (the iteration limit: still improving)"
                                                                  : " (converged)")
      << ", " << SecondsSince(t_load) << " s\n";
  PrintMetricsHeader(out);
  PrintMetricsRow(out_.out, result.metrics.lbs, out);
  if (!out_.html.empty()) out << "  report page: " << fs::absolute(out_.html).lexically_normal().string() << "\n";
  return kExitOk;
}

}  // namespace skinfit
