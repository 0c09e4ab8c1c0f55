// skinfit synth, fit and eval: flags -> options -> library call -> outputs.
#include <sys/stat.h>

#include <chrono>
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
#include "io/manifest.h"
#include "io/obj_io.h"
#include "io/rig_reader.h"
#include "io/text_util.h"
#include "pipeline/fit_job.h"
#include "pipeline/html_report.h"
#include "pipeline/job_pages.h"
#include "pipeline/report.h"
#include "solver/synthesis.h"

namespace skinfit {

namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

// --- synth ---------------------------------------------------------------

// synth --deform twist|bulge: LBS of the rig with one known helper.
bool WithKnownHelper(const SynthArgs& args) { return args.deform == "twist" || args.deform == "bulge"; }

// synth --deform spread-twist|muscle|arm: LBS of the rig plus deformations
// no helper models (solver/synthesis.h).
bool WithSegmentEffects(const SynthArgs& args) {
  return args.deform == "spread-twist" || args.deform == "muscle" || args.deform == "arm";
}

// The swell of synth's muscle at a right-angle bend.
constexpr double kSynthMuscle = 0.3;

// The deformer that makes the targets.
bool SynthDeformer(const SynthArgs& args, Deformer* deformer) {
  if (WithKnownHelper(args) || WithSegmentEffects(args)) {
    *deformer = Deformer::kLbs;
    return true;
  }
  return ParseDeformer(args.deform, deformer) && *deformer != Deformer::kMwe;
}

// Usage errors of `synth`, or "" when the flags make sense.
std::string SynthUsageError(const SynthArgs& args) {
  const int modes = (!args.clip.empty() ? 1 : 0) + (!args.bvh.empty() ? 1 : 0) + (args.random > 0 ? 1 : 0);
  if (modes != 1) return "give exactly one of --clip, --bvh or --random";
  Deformer deformer;
  if (!SynthDeformer(args, &deformer)) {
    return "--deform must be lbs, dqs, twist, bulge, spread-twist, muscle or arm, got '" + args.deform + "'";
  }
  if (!(args.noise >= 0)) return "--noise must be >= 0 (a fraction of the bounding-box diagonal)";
  if (args.count < 1) return "--count must be >= 1";
  if (args.holdout_every < 0) return "--holdout-every must be >= 0";
  if (!args.bvh.empty() && args.frames.empty()) return "--bvh needs --frames a:b";
  if (!args.holdout_clips.empty() && args.clip.empty()) return "--holdout-clips goes with --clip";
  if (args.out.empty()) return "--out DIR is required";
  return "";
}

// The deformer with the known answer: the rig itself, or with a helper.
Status KnownAnswerRig(const SynthArgs& args, const Rig& rig, Rig* truth) {
  *truth = rig;
  if (!WithKnownHelper(args)) return Status::Ok();
  int j = -1;
  if (!args.helper_joint.empty() && (j = rig.skeleton.Find(args.helper_joint)) < 0) {
    return Status::BadInput(args.rig + ": no joint '" + args.helper_joint + "'");
  }
  const Status s = AddKnownHelper(truth, args.deform == "twist" ? HelperType::kTwist : HelperType::kBulge, j);
  return s.WithPrefix(args.rig);
}

// `path` as the manifest in `out_abs` refers to it (relative when possible).
std::string RelativeTo(const std::string& path, const fs::path& out_abs) {
  std::error_code ec;
  const std::string rel = fs::relative(fs::absolute(path), out_abs, ec).string();
  return ec || rel.empty() ? fs::absolute(path).string() : rel;
}

std::string NumberedName(const char* format, int a, int b) {
  char name[64];
  std::snprintf(name, sizeof name, format, a, b);
  return name;
}

// The examples' poses and their manifest entries, from a clip, BVH frames or
// random rotations.
Status SynthPoses(const SynthArgs& args, const GltfAsset& asset, int smi, const fs::path& out_abs, Manifest* m,
                  std::vector<Pose>* poses, Warnings* warnings) {
  const GltfSkinnedMesh& sm = asset.skinned_meshes[smi];
  const Skeleton& sk = sm.rig.skeleton;
  if (!args.clip.empty()) {
    std::vector<std::string> clips = {args.clip};
    for (const std::string& c : SplitCommas(args.holdout_clips)) clips.push_back(c);
    for (size_t k = 0; k < clips.size(); ++k) {
      const int c = asset.FindClip(clips[k]);
      if (c < 0) return Status::BadInput(args.rig + ": no animation '" + clips[k] + "'" + asset.ClipList());
      if (k > 0) m->holdout.clips.push_back(std::to_string(c));
      const GltfClipInfo& info = asset.clips[c];
      for (int i = 0; i < args.count; ++i) {
        ManifestExample e;
        e.name = NumberedName("clip%d_%03d", c, i);
        e.clip = std::to_string(c);
        e.time = args.count == 1 ? info.start : info.start + (info.end - info.start) * i / (args.count - 1);
        m->examples.push_back(e);
        poses->push_back(PoseAt(sk, sm.clips[c], e.time));
      }
    }
    return Status::Ok();
  }
  if (!args.bvh.empty()) {
    Bvh bvh;
    Status s = ReadBvh(args.bvh, &bvh, warnings);
    if (!s.ok()) return s;
    int a = 0, b = 0;
    const size_t colon = args.frames.find(':');
    if (colon == std::string::npos || !ParseInt(args.frames.substr(0, colon), &a) ||
        !ParseInt(args.frames.substr(colon + 1), &b) || a < 0 || b > bvh.frame_count || a >= b) {
      return Status::BadInput(args.bvh + ": frames '" + args.frames +
                              "' are not a range within 0:" + std::to_string(bvh.frame_count));
    }
    const std::string source = RelativeTo(args.bvh, out_abs);
    for (int f = a; f < b; ++f) {
      ManifestExample e;
      e.name = "frame" + std::to_string(f);
      e.pose_source = source;
      e.frame = f;
      m->examples.push_back(e);
      poses->push_back(BvhFramePoseFor(bvh, f, sk, nullptr));
    }
    return Status::Ok();
  }
  *poses = RandomPoses(sk, args.random, args.max_angle, args.seed);
  for (int i = 0; i < args.random; ++i) {
    ManifestExample e;
    e.name = NumberedName("random_%03d", i, 0);
    for (int j = 0; j < sk.size(); ++j) {
      if (!sk.deforms[j]) continue;
      JointOverride o;
      o.rotation = (*poses)[i].local[j].rotation;
      e.pose[sk.names[j]] = o;
    }
    m->examples.push_back(e);
  }
  return Status::Ok();
}

// truth_weights.json: the known answer.
nlohmann::json TruthJson(const SynthArgs& args, const Rig& truth_rig, double sigma) {
  nlohmann::json truth;
  truth["skinfit_weights"] = 1;
  truth["joints"] = truth_rig.skeleton.names;
  truth["max_influences"] = truth_rig.weights.max_influences();
  nlohmann::json helpers = nlohmann::json::array();
  for (const HelperBone& h : truth_rig.helpers) helpers.push_back(HelperToJson(h, truth_rig.skeleton));
  truth["helpers"] = helpers;
  nlohmann::json idx = nlohmann::json::array(), wts = nlohmann::json::array();
  for (int v = 0; v < truth_rig.weights.vertex_count(); ++v) {
    nlohmann::json iv = nlohmann::json::array(), wv = nlohmann::json::array();
    for (int k = 0; k < truth_rig.weights.max_influences(); ++k) {
      if (truth_rig.weights.weights(k, v) <= 0) continue;
      iv.push_back(truth_rig.weights.joints(k, v));
      wv.push_back(truth_rig.weights.weights(k, v));
    }
    idx.push_back(iv);
    wts.push_back(wv);
  }
  truth["indices"] = idx;
  truth["weights"] = wts;
  truth["deformer"] = args.deform;
  truth["noise_sigma"] = sigma;
  return truth;
}

// Writes targets, truth and manifest into `stage` (a temporary folder).
Status WriteSynthFiles(const SynthArgs& args, const Rig& rig, const Rig& truth_rig, const std::vector<Pose>& poses,
                       const fs::path& stage, Manifest* m, ProgressPrinter* progress) {
  std::error_code ec;
  fs::create_directories(stage / "targets", ec);
  const double sigma = args.noise * rig.mesh.BoundingBoxDiagonal();
  SeededRandom random(args.seed ^ 0x5EEDull);
  Deformer deformer = Deformer::kLbs;
  SynthDeformer(args, &deformer);
  SegmentEffects effects;
  if (WithSegmentEffects(args)) {
    effects.joint = args.helper_joint.empty() ? -1 : rig.skeleton.Find(args.helper_joint);
    if (!args.helper_joint.empty() && effects.joint < 0) {
      return Status::BadInput(args.rig + ": no joint '" + args.helper_joint + "'");
    }
    effects.spread_twist = args.deform != "muscle";
    effects.muscle = args.deform != "spread-twist" ? kSynthMuscle : 0;
    Status s = PrepareSegmentEffects(rig, &effects);
    if (!s.ok()) return s.WithPrefix(args.rig);
  }
  for (size_t i = 0; i < m->examples.size(); ++i) {
    Eigen::Matrix3Xd target = SynthesizeTarget(truth_rig, poses[i], deformer, sigma, &random);
    if (WithSegmentEffects(args)) {
      const Eigen::Matrix3Xd noise = target - Deform(truth_rig, poses[i], deformer);
      target = SynthesizeSegmentEffects(rig, poses[i], effects) + noise;
    }
    m->examples[i].target = "targets/" + m->examples[i].name + ".obj";
    Status s =
        WriteObj((stage / m->examples[i].target).string(), target, Eigen::Matrix3Xd(3, 0), rig.mesh.triangles, 9);
    if (!s.ok()) return s;
    (*progress)("targets", static_cast<double>(i + 1) / m->examples.size());
  }
  progress->Finish();
  nlohmann::json mj = ManifestToJson(*m);
  mj["synth"] = {{"rig", args.rig},      {"deform", args.deform}, {"noise_fraction", args.noise},
                 {"noise_sigma", sigma}, {"seed", args.seed},     {"truth_weights", "truth_weights.json"}};
  if (WithSegmentEffects(args)) {
    mj["synth"]["effects"] = {{"joint", rig.skeleton.names[effects.joint]},
                              {"spread_twist", effects.spread_twist},
                              {"muscle", effects.muscle}};
  }
  Status s = WriteFileAtomically((stage / "truth_weights.json").string(), TruthJson(args, truth_rig, sigma).dump());
  if (s.ok()) s = WriteFileAtomically((stage / "manifest.json").string(), mj.dump(2));
  return s;
}

// --- fit -----------------------------------------------------------------

// The heatmap, coverage map, page and report (each when asked), staged next
// to the fitted glTF.
Status StageFitOutputs(const FitArgs& args, const FitJobResult& r, const LoadedExamples& input,
                       const nlohmann::json& report, OutputSet* outputs) {
  Status s = outputs->Add(args.out, r.gltf);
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
  if (s.ok() && !args.report.empty()) s = outputs->Add(args.report, report.dump(2));
  return s;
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
    out << "  helper " << h.name << " (" << HelperTypeName(h.type) << " at " << r.fitted.skeleton.names[h.joint]
        << ")\n";
  }
  if (r.metrics.has_mwe) {
    PrintMetricsRow("fitted MWE", r.metrics.mwe, out);
    out << "  MWE ridge " << r.mwe.lambda << " (chosen by " << r.mwe.validation << ")\n";
  }
  out << "  smoothness " << r.smoothness_used << (o.choose_smoothness ? " (chosen on a validation split)" : "") << "\n";
  if (r.has_range_of_motion) PrintRangeOfMotion(r.range_of_motion, r.fitted.skeleton, out);
  if (r.prior != PriorSource::kNone) {
    out << "  prior: " << PriorSourceName(r.prior) << ", strength " << r.prior_strength_used
        << (r.prior_strength.curve.empty() ? "" : " (chosen on contiguous blocks)");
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
  if (!IsGltfFile(args.out)) return "--out must end in .glb or .gltf";
  if (!args.report.empty() && KindOfFile(args.report) != FileKind::kJson) return "--report must end in .json";
  if (!args.heatmap.empty() && !IsGltfFile(args.heatmap)) return "--heatmap must end in .glb or .gltf";
  if (!args.coverage_map.empty() && !IsGltfFile(args.coverage_map)) return "--coverage-map must end in .glb or .gltf";
  if (!args.html.empty() && !IsHtmlFile(args.html)) return "--html must end in .html";
  if (args.html_embed_rig && args.html.empty()) return "--html-embed-rig needs --html";
  o->binary = KindOfFile(args.out) == FileKind::kGltfBinary;
  return ApplyFitOptions(args.options, args.shown ? args.shown : CommandLineSpelling, o);
}

int RunSynth(const SynthArgs& args, std::ostream& out, std::ostream& err) {
  const std::string usage = SynthUsageError(args);
  if (!usage.empty()) return Usage(usage, err);
  GltfAsset asset;
  Warnings warnings;
  Status s = ReadGltf(args.rig, &asset, &warnings, args.common.Uris());
  PrintWarnings(warnings, args.common, err);
  if (!s.ok()) return Fail(s, err);
  int code = kExitOk;
  const int smi = ChooseSkinnedMesh(args.rig, args.mesh, asset, &code, err);
  if (smi < 0) return code;
  const Rig& rig = asset.skinned_meshes[smi].rig;
  Rig truth_rig;
  s = KnownAnswerRig(args, rig, &truth_rig);
  if (!s.ok()) return Fail(s, err);
  // The output folder: built under a temporary name, renamed at the end.
  std::error_code ec;
  if (fs::exists(args.out, ec) && !(fs::is_directory(args.out, ec) && fs::is_empty(args.out, ec))) {
    return Fail(Status::WriteFailed(args.out + ": exists and is not an empty folder"), err);
  }
  fs::path out_abs = fs::absolute(args.out).lexically_normal();
  if (out_abs.filename().empty()) out_abs = out_abs.parent_path();  // "DIR/"
  Manifest m;
  m.rig_gltf = RelativeTo(args.rig, out_abs);
  if (!args.mesh.empty()) m.mesh = args.mesh;
  std::vector<Pose> poses;
  s = SynthPoses(args, asset, smi, out_abs, &m, &poses, &warnings);
  if (!s.ok()) return Fail(s, err);
  if (!m.holdout.clips.empty()) {
    m.holdout.kind = HoldoutRule::Kind::kClips;
  } else if (args.holdout_every > 0 && static_cast<int>(m.examples.size()) >= args.holdout_every) {
    m.holdout.kind = HoldoutRule::Kind::kEvery;
    m.holdout.every = args.holdout_every;
  }
  fs::create_directories(out_abs.parent_path(), ec);
  std::string stage_name;
  s = MakeTemporaryFolder(out_abs.string(), &stage_name);
  if (!s.ok()) return Fail(s, err);
  const fs::path stage(stage_name);
  ProgressPrinter progress(err, args.common.quiet);
  s = WriteSynthFiles(args, rig, truth_rig, poses, stage, &m, &progress);
  if (s.ok()) {
    if (fs::exists(out_abs, ec)) fs::remove(out_abs, ec);
    fs::rename(stage, out_abs, ec);
    if (ec) s = Status::WriteFailed(args.out + ": cannot move the examples into place (" + ec.message() + ")");
  }
  if (!s.ok()) {
    fs::remove_all(stage, ec);
    return Fail(s, err);
  }
  out << "wrote " << m.examples.size() << " examples (" << args.deform << ", noise " << args.noise
      << " of the diagonal) to " << args.out << "/manifest.json\n";
  return kExitOk;
}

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
  if (!s.ok()) return Fail(s, err);
  context.manifest = args.manifest;
  context.output = args.out;
  context.helpers_mode = GivenText(args.options, "helpers", "none");
  OutputSet outputs;
  outputs.AddInput(args.manifest);
  outputs.AddInputs(ManifestInputFiles(le.manifest));
  context.wall_seconds = SecondsSince(t_load);
  s = StageFitOutputs(args, result, le, FitReportJson(result, options, le, context), &outputs);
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
