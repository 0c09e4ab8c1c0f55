// skinfit synth, fit and eval.
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <filesystem>
#include <iomanip>
#include <ostream>
#include <sstream>

#include "cli/commands.h"
#include "cli/report.h"
#include "io/atomic_file.h"
#include "io/bvh_reader.h"
#include "io/gltf_writer.h"
#include "io/helper_json.h"
#include "solver/helper_fit.h"
#include "solver/mwe_fit.h"
#include "io/manifest.h"
#include "io/obj_io.h"
#include "io/rig_reader.h"
#include "io/text_util.h"
#include "solver/evaluation.h"
#include "solver/synthesis.h"
#include "solver/weight_fit.h"

namespace skinfit {

namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

double Seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }

bool EndsWith(const std::string& s, const char* suffix) {
  const std::string x(suffix);
  return s.size() >= x.size() && s.compare(s.size() - x.size(), x.size(), x) == 0;
}

bool IsGltfOut(const std::string& p) { return EndsWith(p, ".glb") || EndsWith(p, ".gltf"); }

std::vector<std::string> SplitCommas(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

// Two paths that name the same file (both must exist to compare by inode).
bool SameFile(const std::string& a, const std::string& b) {
  struct stat sa, sb;
  if (stat(a.c_str(), &sa) != 0 || stat(b.c_str(), &sb) != 0) return false;
  return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

// The fitted asset: the input glTF with new weights (and rest positions), or
// a new glTF for a BVH + OBJ rig.
Status FittedAsset(const LoadedExamples& le, const Rig& fitted, GltfAsset* asset) {
  if (le.asset) {
    *asset = *le.asset;
    GltfSkinnedMesh& sm = asset->skinned_meshes[le.skinned_mesh];
    sm.rig.skeleton = fitted.skeleton;  // with any helper joints (new nodes)
    sm.rig.helpers = fitted.helpers;
    sm.rig.weights = fitted.weights;
    sm.rig.mwe = fitted.mwe;
    sm.rig.mesh.positions = fitted.mesh.positions;
    return Status::Ok();
  }
  return MakeGltfAsset(fitted, asset);
}

// Stages the heatmap of per-vertex errors (3 x V colours from `errors`) for
// `path` in `outputs`.
Status StageHeatmap(const GltfAsset& fitted, int skinned_mesh, const Eigen::VectorXd& errors, double diagonal,
                    const std::string& quantity, const std::string& path, OutputSet* outputs) {
  GltfAsset heat = fitted;
  GltfSkinnedMesh& sm = heat.skinned_meshes[skinned_mesh];
  const double saturation = 0.01 * diagonal;
  sm.vertex_colors.resize(3, errors.size());
  for (int v = 0; v < errors.size(); ++v) sm.vertex_colors.col(v) = HeatmapColor(errors[v] / saturation);
  GltfWriteOptions options;
  options.extras = {{"heatmap",
                     {{"quantity", quantity},
                      {"colors", "COLOR_0 = ramp(error / saturation): 0 blue, 0.25 cyan, 0.5 green, 0.75 yellow, 1 red"},
                      {"saturation", saturation},
                      {"saturation_relative_to_diagonal", 0.01},
                      {"max_error", errors.size() ? errors.maxCoeff() : 0.0}}}};
  std::string bytes;
  Status s = WriteGltfToString(heat, EndsWith(path, ".glb"), options, &bytes, nullptr);
  if (!s.ok()) return s.WithPrefix(path);
  return outputs->Add(path, bytes);
}

void PrintMetricsTable(const std::string& label, const ErrorMetrics& train, const ErrorMetrics& held, std::ostream& out) {
  auto cell = [](const ErrorMetrics& m, double x) {
    std::ostringstream ss;
    if (m.examples == 0) {
      ss << "-";
    } else {
      ss << std::setprecision(4) << x;
    }
    return ss.str();
  };
  out << "  " << std::left << std::setw(16) << label << std::right << std::setw(14) << cell(train, train.erms)
      << std::setw(14) << cell(held, held.erms) << std::setw(16) << cell(held, held.max_error_relative)
      << std::setw(14) << cell(held, held.distortion_percent) << "\n";
}

void PrintMetricsHeader(std::ostream& out) {
  out << "  " << std::left << std::setw(16) << "" << std::right << std::setw(14) << "train erms" << std::setw(14)
      << "held-out erms" << std::setw(16) << "held max/diag" << std::setw(14) << "held dist %" << "\n";
}

nlohmann::json SetsJson(const ErrorMetrics& train, const ErrorMetrics& held, const ExampleSet& ex) {
  return {{"training", MetricsJson(train, ex, ex.TrainingIndices())},
          {"holdout", MetricsJson(held, ex, ex.HoldoutIndices())}};
}

const char* kErmsNote =
    "erms = 1000 * ||A - A_fit||_F / (sqrt(3 E V) * d), d = the full diagonal of the rest mesh's bounding box; "
    "rmse = sqrt(sum ||a - a_fit||^2 / (E V)) in scene units";

// --smooth auto: fits with each lambda_s of a grid on 3/4 of the training
// examples, measures the error on the other quarter (every 4th training
// example; never the held-out set), and keeps the best (the smaller on ties).
// With fewer than 4 training examples it keeps 0.
Status ChooseSmoothness(LoadedExamples& le, FitOptions* options, nlohmann::json* curve, ProgressPrinter* progress) {
  ExampleSet& ex = le.examples;
  options->smoothness = 0;
  if (ex.training < 4) return Status::Ok();
  std::vector<int> validation;
  for (int e = 3; e < ex.training; e += 4) validation.push_back(e);
  const std::vector<int> perm = ex.MoveToEndOfTraining(validation);
  const int all_training = ex.training;
  ex.training = all_training - static_cast<int>(validation.size());
  std::vector<int> val_indices;
  for (int e = ex.training; e < all_training; ++e) val_indices.push_back(e);
  double best = std::numeric_limits<double>::infinity();
  Status s;
  for (double lambda : {0.0, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2}) {
    FitOptions o = *options;
    o.smoothness = lambda;
    o.progress = [&](const std::string& stage, double f) { (void)stage;
      return (*progress)("choosing smoothness", f); };
    Rig r = le.rig;
    s = FitWeights(le.rig, ex, o, &r.weights, &r.mesh.positions, nullptr);
    if (!s.ok()) break;
    ErrorMetrics fit_part, val;
    s = Evaluate(r, ex, ex.TrainingIndices(), Deformer::kLbs, o.threads, &fit_part);
    if (s.ok()) s = Evaluate(r, ex, val_indices, Deformer::kLbs, o.threads, &val);
    if (!s.ok()) break;
    curve->push_back({{"smoothness", lambda}, {"fit_erms", fit_part.erms}, {"validation_erms", val.erms}});
    if (val.erms < best * (1 - 1e-9)) {
      best = val.erms;
      options->smoothness = lambda;
    }
  }
  ex.training = all_training;
  ex.RestoreOrder(perm);
  return s;
}

}  // namespace

int RunSynth(const SynthArgs& args, std::ostream& out, std::ostream& err) {
  const int modes = (!args.clip.empty() ? 1 : 0) + (!args.bvh.empty() ? 1 : 0) + (args.random > 0 ? 1 : 0);
  if (modes != 1) return Usage("give exactly one of --clip, --bvh or --random", err);
  if (args.deform != "lbs" && args.deform != "dqs" && args.deform != "twist" && args.deform != "bulge") {
    return Usage("--deform must be lbs, dqs, twist or bulge", err);
  }
  if (!(args.noise >= 0)) return Usage("--noise must be >= 0 (a fraction of the bounding-box diagonal)", err);
  if (args.count < 1) return Usage("--count must be >= 1", err);
  if (args.holdout_every < 0) return Usage("--holdout-every must be >= 0", err);
  if (!args.bvh.empty() && args.frames.empty()) return Usage("--bvh needs --frames a:b", err);
  if (args.out.empty()) return Usage("--out DIR is required", err);
  GltfAsset asset;
  Warnings warnings;
  Status s = ReadGltf(args.rig, &asset, &warnings);
  PrintWarnings(warnings, args.common, err);
  if (!s.ok()) return Fail(s, err);
  if (asset.skinned_meshes.empty()) return Fail(Status::BadInput(args.rig + ": has no skinned mesh"), err);
  int smi = 0;
  if (!args.mesh.empty()) {
    smi = -1;
    for (size_t i = 0; i < asset.skinned_meshes.size(); ++i)
      if (asset.skinned_meshes[i].rig.name == args.mesh) smi = static_cast<int>(i);
    if (smi < 0 && (!ParseInt(args.mesh, &smi) || smi < 0 || smi >= static_cast<int>(asset.skinned_meshes.size()))) {
      return Fail(Status::BadInput(args.rig + ": no skinned mesh '" + args.mesh + "'"), err);
    }
  } else if (asset.skinned_meshes.size() > 1) {
    return Usage(args.rig + " has several skinned meshes; choose one with --mesh", err);
  }
  const GltfSkinnedMesh& sm = asset.skinned_meshes[smi];
  const Rig& rig = sm.rig;
  // The deformer with the known answer: the rig itself, or with a helper.
  Rig truth_rig = rig;
  if (args.deform == "twist" || args.deform == "bulge") {
    int j = -1;
    if (!args.helper_joint.empty() && (j = rig.skeleton.Find(args.helper_joint)) < 0) {
      return Fail(Status::BadInput(args.rig + ": no joint '" + args.helper_joint + "'"), err);
    }
    s = AddKnownHelper(&truth_rig, args.deform == "twist" ? HelperType::kTwist : HelperType::kBulge, j);
    if (!s.ok()) return Fail(s.WithPrefix(args.rig), err);
  }
  // Output folder: built under a temporary name, renamed at the end.
  std::error_code ec;
  if (fs::exists(args.out, ec) && !(fs::is_directory(args.out, ec) && fs::is_empty(args.out, ec))) {
    return Fail(Status::WriteFailed(args.out + ": exists and is not an empty folder"), err);
  }
  fs::path out_abs = fs::absolute(args.out).lexically_normal();
  if (out_abs.filename().empty()) out_abs = out_abs.parent_path();  // "DIR/"
  const fs::path parent = out_abs.parent_path();
  fs::create_directories(parent, ec);
  std::string stage_name;
  s = MakeTemporaryFolder(out_abs.string(), &stage_name);
  if (!s.ok()) return Fail(s, err);
  const fs::path stage(stage_name);
  auto cleanup = [&]() { fs::remove_all(stage, ec); };
  fs::create_directories(stage / "targets", ec);

  Manifest m;
  m.rig_gltf = fs::relative(fs::absolute(args.rig), out_abs, ec).string();
  if (ec || m.rig_gltf.empty()) m.rig_gltf = fs::absolute(args.rig).string();
  if (!args.mesh.empty()) m.mesh = args.mesh;
  std::vector<Pose> poses;
  std::vector<std::string> names;
  if (!args.clip.empty()) {
    const int c = asset.FindClip(args.clip);
    if (c < 0) {
      cleanup();
      return Fail(Status::BadInput(args.rig + ": no animation '" + args.clip + "'"), err);
    }
    const GltfClipInfo& info = asset.clips[c];
    for (int i = 0; i < args.count; ++i) {
      const double t = args.count == 1 ? info.start : info.start + (info.end - info.start) * i / (args.count - 1);
      ManifestExample e;
      char name[64];
      std::snprintf(name, sizeof name, "clip%d_%03d", c, i);
      e.name = name;
      e.clip = std::to_string(c);
      e.time = t;
      m.examples.push_back(e);
      poses.push_back(PoseAt(rig.skeleton, sm.clips[c], t));
    }
  } else if (!args.bvh.empty()) {
    Bvh bvh;
    s = ReadBvh(args.bvh, &bvh, &warnings);
    if (!s.ok()) {
      cleanup();
      return Fail(s, err);
    }
    int a = 0, b = 0;
    const size_t colon = args.frames.find(':');
    if (colon == std::string::npos || !ParseInt(args.frames.substr(0, colon), &a) ||
        !ParseInt(args.frames.substr(colon + 1), &b) || a < 0 || b > bvh.frame_count || a >= b) {
      cleanup();
      return Fail(Status::BadInput(args.bvh + ": frames '" + args.frames + "' are not a range within 0:" +
                                   std::to_string(bvh.frame_count)),
                  err);
    }
    const std::string rel = fs::relative(fs::absolute(args.bvh), out_abs, ec).string();
    for (int f = a; f < b; ++f) {
      ManifestExample e;
      e.name = "frame" + std::to_string(f);
      e.pose_source = ec || rel.empty() ? fs::absolute(args.bvh).string() : rel;
      e.frame = f;
      m.examples.push_back(e);
      poses.push_back(BvhFramePoseFor(bvh, f, rig.skeleton, nullptr));
    }
  } else {
    poses = RandomPoses(rig.skeleton, args.random, args.max_angle, args.seed);
    for (int i = 0; i < args.random; ++i) {
      ManifestExample e;
      char name[64];
      std::snprintf(name, sizeof name, "random_%03d", i);
      e.name = name;
      for (int j = 0; j < rig.skeleton.size(); ++j) {
        if (!rig.skeleton.deforms[j]) continue;
        JointOverride o;
        o.rotation = poses[i].local[j].rotation;
        e.pose[rig.skeleton.names[j]] = o;
      }
      m.examples.push_back(e);
    }
  }
  if (args.holdout_every > 0 && static_cast<int>(m.examples.size()) >= args.holdout_every) {
    m.holdout.kind = HoldoutRule::Kind::kEvery;
    m.holdout.every = args.holdout_every;
  }
  const double sigma = args.noise * rig.mesh.BoundingBoxDiagonal();
  SeededRandom random(args.seed ^ 0x5EEDull);
  const Deformer deformer = args.deform == "dqs" ? Deformer::kDqs : Deformer::kLbs;
  ProgressPrinter progress(err, args.common.quiet);
  for (size_t i = 0; i < m.examples.size(); ++i) {
    const Eigen::Matrix3Xd target = SynthesizeTarget(truth_rig, poses[i], deformer, sigma, &random);
    m.examples[i].target = "targets/" + m.examples[i].name + ".obj";
    s = WriteObj((stage / m.examples[i].target).string(), target, Eigen::Matrix3Xd(3, 0), rig.mesh.triangles, 9);
    if (!s.ok()) {
      cleanup();
      return Fail(s, err);
    }
    progress("targets", static_cast<double>(i + 1) / m.examples.size());
  }
  progress.Finish();
  // The known answer.
  nlohmann::json truth;
  truth["skinfit_weights"] = 1;
  truth["joints"] = truth_rig.skeleton.names;
  truth["max_influences"] = truth_rig.weights.max_influences();
  nlohmann::json truth_helpers = nlohmann::json::array();
  for (const HelperBone& h : truth_rig.helpers) truth_helpers.push_back(HelperToJson(h, truth_rig.skeleton));
  truth["helpers"] = truth_helpers;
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
  nlohmann::json mj = ManifestToJson(m);
  mj["synth"] = {{"rig", args.rig}, {"deform", args.deform}, {"noise_fraction", args.noise}, {"noise_sigma", sigma},
                 {"seed", args.seed}, {"truth_weights", "truth_weights.json"}};
  s = WriteFileAtomically((stage / "truth_weights.json").string(), truth.dump());
  if (s.ok()) s = WriteFileAtomically((stage / "manifest.json").string(), mj.dump(2));
  if (!s.ok()) {
    cleanup();
    return Fail(s, err);
  }
  if (fs::exists(out_abs, ec)) fs::remove(out_abs, ec);
  fs::rename(stage, out_abs, ec);
  if (ec) {
    cleanup();
    return Fail(Status::WriteFailed(args.out + ": cannot move the examples into place (" + ec.message() + ")"), err);
  }
  if (!args.common.quiet) {
    out << "wrote " << m.examples.size() << " examples (" << args.deform << ", noise " << args.noise
        << " of the diagonal) to " << args.out << "/manifest.json\n";
  }
  return kExitOk;
}

int RunFit(const FitArgs& args, std::ostream& out, std::ostream& err) {
  if (!IsGltfOut(args.out)) return Usage("--out must end in .glb or .gltf", err);
  if (!args.report.empty() && !EndsWith(args.report, ".json")) return Usage("--report must end in .json", err);
  if (!args.heatmap.empty() && !IsGltfOut(args.heatmap)) return Usage("--heatmap must end in .glb or .gltf", err);
  if (args.mode != "lbs" && args.mode != "mwe") return Usage("--mode must be lbs or mwe", err);
  GltfWriteOptions write_options;
  if (args.weights_format == "float") {
    write_options.weights_format = WeightsFormat::kFloat;
  } else if (args.weights_format == "u16") {
    write_options.weights_format = WeightsFormat::kUnsignedShort;
  } else if (args.weights_format == "u8") {
    write_options.weights_format = WeightsFormat::kUnsignedByte;
  } else {
    return Usage("--weights-format must be float, u16 or u8", err);
  }
  FitOptions options;
  options.max_influences = args.max_influences;
  const bool auto_smooth = args.smooth == "auto";
  if (!auto_smooth) {
    std::vector<std::string_view> tok = SplitWhitespace(args.smooth);
    if (tok.size() != 1 || !ParseDouble(tok[0], &options.smoothness)) {
      return Usage("--smooth must be a number >= 0 or 'auto', got '" + args.smooth + "'", err);
    }
  }
  if (args.smoothing_passes >= 0) options.smoothing_passes = args.smoothing_passes;
  options.candidates = args.candidates;
  options.rest_refinement_iterations = args.refine_rest;
  options.locked_joints = SplitCommas(args.lock_joints);
  for (const std::string& v : SplitCommas(args.lock_vertices)) {
    int i = -1;
    if (!ParseInt(v, &i) || i < 0) return Usage("--lock-vertices must be vertex indices, got '" + v + "'", err);
    options.locked_vertices.push_back(i);
  }
  options.threads = args.threads;
  std::string error;
  if (!options.IsValid(&error)) return Usage(error, err);
  // Inputs.
  auto t_load = Clock::now();
  LoadedExamples le;
  Warnings warnings;
  Status s = LoadExamples(args.manifest, "", &le, &warnings);
  PrintWarnings(warnings, args.common, err);
  if (!s.ok()) return Fail(s, err);
  for (const std::string& o : {args.out, args.report, args.heatmap}) {
    if (o.empty()) continue;
    if (SameFile(o, args.manifest) || (!le.manifest.rig_gltf.empty() && SameFile(o, le.manifest.Resolve(le.manifest.rig_gltf)))) {
      return Fail(Status::WriteFailed(o + ": is an input of this fit; choose another output"), err);
    }
  }
  const double load_seconds = Seconds(t_load);
  // Fit.
  ProgressPrinter progress(err, args.common.quiet);
  options.progress = [&](const std::string& stage, double f) { return progress(stage, f); };
  SkinWeights weights;
  Eigen::Matrix3Xd rest;
  FitSummary summary;
  nlohmann::json smoothing_curve = nlohmann::json::array();
  if (auto_smooth) {
    s = ChooseSmoothness(le, &options, &smoothing_curve, &progress);
    if (!s.ok()) return Fail(s, err);
  }
  // Helpers: the manifest's own, plus automatic placement when asked.
  int max_auto = 0;
  if (args.helpers == "auto") {
    max_auto = 4;
  } else if (args.helpers != "none" && (!ParseInt(args.helpers, &max_auto) || max_auto < 0)) {
    return Usage("--helpers must be none, auto or a count, got '" + args.helpers + "'", err);
  }
  Rig fitted = le.rig;
  for (size_t i = 0; i < le.manifest.helpers.size(); ++i) {
    HelperBone h;
    s = HelperFromJson(le.manifest.helpers[i], fitted.skeleton, args.manifest + ": helpers[" + std::to_string(i) + "]", &h);
    if (s.ok()) s = AddHelperJoint(&h, &fitted.skeleton);
    if (!s.ok()) return Fail(s, err);
    fitted.helpers.push_back(h);
  }
  HelperFitSummary helper_summary;
  const bool with_helpers = max_auto > 0 || !fitted.helpers.empty();
  if (with_helpers) {
    HelperFitOptions ho;
    ho.weights = options;
    ho.weights.progress = nullptr;
    ho.max_helpers = max_auto;
    progress("helpers", 0.0);
    s = max_auto > 0 ? FitHelpersAuto(&fitted, &le.examples, ho, &helper_summary)
                     : FitWeightsAndHelpers(&fitted, &le.examples, ho, &helper_summary);
    progress("helpers", 1.0);
    if (!s.ok()) return Fail(s, err);
  }
  // The final weights (with the helpers fixed, when there are any).
  s = FitWeights(fitted, le.examples, options, &weights, &rest, &summary);
  progress.Finish();
  if (!s.ok()) return Fail(s, err);
  if (args.common.verbose && !args.common.quiet) {
    err << summary.BriefReport();
  } else {
    for (const std::string& w : summary.warnings) {
      if (!args.common.quiet) err << "warning: " << w << "\n";
    }
  }
  // Write to memory, read back, and evaluate what was written.
  auto t_write = Clock::now();
  fitted.weights = weights;
  fitted.mesh.positions = rest;
  MweFitSummary mwe_summary;
  if (args.mode == "mwe") {
    MweFitOptions mo;
    mo.threads = args.threads;
    progress("multi-weight enveloping", 0.0);
    s = FitMwe(fitted, &le.examples, mo, &fitted.mwe, &mwe_summary);
    progress("multi-weight enveloping", 1.0);
    progress.Finish();
    if (!s.ok()) return Fail(s, err);
  }
  GltfAsset asset;
  s = FittedAsset(le, fitted, &asset);
  if (!s.ok()) return Fail(s, err);
  const bool binary = EndsWith(args.out, ".glb");
  std::string bytes;
  Warnings write_warnings;
  s = WriteGltfToString(asset, binary, write_options, &bytes, &write_warnings);
  if (!s.ok()) return Fail(s, err);
  GltfAsset written;
  s = ParseGltf(bytes, args.out, ".", &written, nullptr);
  if (!s.ok()) return Fail(Status::FitFailed("the written glTF does not read back: " + s.message()), err);
  const int smi = le.asset ? le.skinned_mesh : 0;
  // Evaluate the rig as the file holds it (float weights, bind matrices and
  // positions), so that `skinfit eval` on the output reports the same numbers.
  // The file may leave out structural joints (BVH End Sites): map by name.
  const Rig& back = written.skinned_meshes[smi].rig;
  Rig stored = fitted;
  stored.mesh.positions = back.mesh.positions;
  std::vector<int> to_rig(back.skeleton.size(), -1);
  for (int j = 0; j < back.skeleton.size(); ++j) {
    const int rj = stored.skeleton.Find(back.skeleton.names[j]);
    if (rj < 0) return Fail(Status::FitFailed("the written glTF has a joint the rig lacks: " + back.skeleton.names[j]), err);
    to_rig[j] = rj;
    stored.skeleton.inverse_bind[rj] = back.skeleton.inverse_bind[j];
    stored.skeleton.rest[rj] = back.skeleton.rest[j];
  }
  stored.weights = back.weights;
  for (int v = 0; v < stored.weights.vertex_count(); ++v)
    for (int k = 0; k < stored.weights.max_influences(); ++k) stored.weights.joints(k, v) = to_rig[stored.weights.joints(k, v)];
  stored.mwe = back.mwe;
  for (int v = 0; v < stored.mwe.vertex_count(); ++v)
    for (int k = 0; k < stored.mwe.max_influences(); ++k) stored.mwe.joints(k, v) = to_rig[stored.mwe.joints(k, v)];
  const double write_seconds = Seconds(t_write);
  auto t_eval = Clock::now();
  ErrorMetrics train, held, base_train, base_held;
  const ExampleSet& ex = le.examples;
  s = Evaluate(stored, ex, ex.TrainingIndices(), Deformer::kLbs, args.threads, &train);
  if (s.ok()) s = Evaluate(stored, ex, ex.HoldoutIndices(), Deformer::kLbs, args.threads, &held);
  ErrorMetrics mwe_train, mwe_held;
  if (s.ok() && !stored.mwe.empty()) {
    s = Evaluate(stored, ex, ex.TrainingIndices(), Deformer::kMwe, args.threads, &mwe_train);
    if (s.ok()) s = Evaluate(stored, ex, ex.HoldoutIndices(), Deformer::kMwe, args.threads, &mwe_held);
  }
  if (s.ok() && le.rig.has_weights()) {
    s = Evaluate(le.rig, ex, ex.TrainingIndices(), Deformer::kLbs, args.threads, &base_train);
    if (s.ok()) s = Evaluate(le.rig, ex, ex.HoldoutIndices(), Deformer::kLbs, args.threads, &base_held);
  }
  if (!s.ok()) return Fail(s, err);
  const double eval_seconds = Seconds(t_eval);
  // Outputs: staged together, renamed into place once all are written.
  OutputSet outputs;
  s = outputs.Add(args.out, bytes);
  if (!s.ok()) return Fail(s, err);
  if (!args.heatmap.empty()) {
    const bool use_held = held.examples > 0;
    s = StageHeatmap(asset, smi, use_held ? held.per_vertex_rmse : train.per_vertex_rmse, train.diagonal,
                     use_held ? "per-vertex RMS error over the held-out examples" : "per-vertex RMS error over the training examples",
                     args.heatmap, &outputs);
    if (!s.ok()) return Fail(s, err);
  }
  nlohmann::json report;
  report["skinfit_report"] = 1;
  report["command"] = "fit";
  report["manifest"] = args.manifest;
  report["output"] = args.out;
  report["options"] = {{"max_influences", options.max_influences},
                       {"candidates", summary.candidates},
                       {"smoothness", options.smoothness},
                       {"smoothness_chosen_by", auto_smooth ? "validation" : "user"},
                       {"smoothing_passes", options.smoothing_passes},
                       {"rigidity_strain", options.rigidity_strain},
                       {"rest_refinement_iterations", options.rest_refinement_iterations},
                       {"locked_joints", options.locked_joints},
                       {"locked_vertices", options.locked_vertices.size()},
                       {"weights_format", args.weights_format},
                       {"threads", args.threads}};
  report["summary"] = {{"termination", "success"},
                       {"vertices", summary.vertices},
                       {"solved_vertices", summary.solved_vertices},
                       {"training_examples", summary.training_examples},
                       {"holdout_examples", ex.size() - ex.training},
                       {"eligible_joints", summary.eligible_joints},
                       {"undetermined_vertices", summary.undetermined_vertices},
                       {"initial_cost", summary.initial_cost},
                       {"final_cost", summary.final_cost}};
  report["normalization"] = kErmsNote;
  report["fitted"] = SetsJson(train, held, ex);
  if (le.rig.has_weights()) report["baseline_input_weights"] = SetsJson(base_train, base_held, ex);
  if (auto_smooth) report["smoothness_curve"] = smoothing_curve;
  if (!stored.mwe.empty()) {
    report["fitted_mwe"] = SetsJson(mwe_train, mwe_held, ex);
    nlohmann::json curve = nlohmann::json::array();
    for (const MweCurvePoint& c : mwe_summary.curve) {
      curve.push_back({{"lambda", c.lambda}, {"training_erms", c.training_erms}, {"validation_erms", c.validation_erms}});
    }
    report["mwe"] = {{"lambda", mwe_summary.lambda}, {"validation", mwe_summary.validation}, {"curve", curve},
                     {"seconds", mwe_summary.seconds}};
  }
  nlohmann::json timings = {{"load", load_seconds}, {"write", write_seconds}, {"evaluate", eval_seconds}};
  for (const auto& [stage, sec] : summary.timings) timings["fit_" + stage] = sec;
  report["timings_seconds"] = timings;
  if (with_helpers) {
    nlohmann::json hj = nlohmann::json::array();
    for (const HelperBone& h : fitted.helpers) hj.push_back(HelperToJson(h, fitted.skeleton));
    report["helpers"] = {{"mode", args.helpers},
                         {"fitted", hj},
                         {"validation_erms_before", helper_summary.validation_erms_before},
                         {"validation_erms_after", helper_summary.validation_erms_after},
                         {"alternations", helper_summary.rounds},
                         {"log", helper_summary.log}};
  }
  Warnings all = warnings;
  all.insert(all.end(), summary.warnings.begin(), summary.warnings.end());
  all.insert(all.end(), write_warnings.begin(), write_warnings.end());
  report["warnings"] = all;
  if (!args.report.empty()) {
    s = outputs.Add(args.report, report.dump(2));
    if (!s.ok()) return Fail(s, err);
  }
  s = outputs.Commit();
  if (!s.ok()) return Fail(s, err);
  if (!args.common.quiet) {
    out << "skinfit fit: " << summary.vertices << " vertices, " << summary.eligible_joints << " joints, "
        << ex.training << " training + " << ex.size() - ex.training << " held-out examples, K = "
        << options.max_influences << "\n";
    PrintMetricsHeader(out);
    if (le.rig.has_weights()) PrintMetricsTable("input weights", base_train, base_held, out);
    PrintMetricsTable(fitted.helpers.empty() ? "fitted" : "fitted+helpers", train, held, out);
    for (const HelperBone& h : fitted.helpers) {
      out << "  helper " << h.name << " (" << HelperTypeName(h.type) << " at " << fitted.skeleton.names[h.joint] << ")\n";
    }
    if (!stored.mwe.empty()) {
      PrintMetricsTable("fitted MWE", mwe_train, mwe_held, out);
      out << "  MWE ridge " << mwe_summary.lambda << " (chosen by " << mwe_summary.validation << ")\n";
    }
    out << "  smoothness " << options.smoothness << (auto_smooth ? " (chosen on a validation split)" : "") << "\n";
    double fit_seconds = 0;
    for (const auto& t : summary.timings) fit_seconds += t.second;
    out << "  fit " << std::setprecision(3) << fit_seconds << " s; wrote " << args.out;
    if (!args.report.empty()) out << ", " << args.report;
    if (!args.heatmap.empty()) out << ", " << args.heatmap;
    out << "\n";
  }
  return kExitOk;
}

int RunEval(const EvalArgs& args, std::ostream& out, std::ostream& err) {
  if (!args.report.empty() && !EndsWith(args.report, ".json")) return Usage("--report must end in .json", err);
  if (!args.heatmap.empty() && !IsGltfOut(args.heatmap)) return Usage("--heatmap must end in .glb or .gltf", err);
  LoadedExamples le;
  Warnings warnings;
  Status s = LoadExamples(args.manifest, args.rig, &le, &warnings);
  PrintWarnings(warnings, args.common, err);
  if (!s.ok()) return Fail(s, err);
  if (!le.rig.has_weights()) return Fail(Status::BadInput(args.rig + ": the skinned mesh has no weights"), err);
  const ExampleSet& ex = le.examples;
  ErrorMetrics train, held;
  s = Evaluate(le.rig, ex, ex.TrainingIndices(), Deformer::kLbs, args.threads, &train);
  if (s.ok()) s = Evaluate(le.rig, ex, ex.HoldoutIndices(), Deformer::kLbs, args.threads, &held);
  ErrorMetrics mwe_train, mwe_held;
  if (s.ok() && !le.rig.mwe.empty()) {
    s = Evaluate(le.rig, ex, ex.TrainingIndices(), Deformer::kMwe, args.threads, &mwe_train);
    if (s.ok()) s = Evaluate(le.rig, ex, ex.HoldoutIndices(), Deformer::kMwe, args.threads, &mwe_held);
  }
  if (!s.ok()) return Fail(s, err);
  // Baseline: the manifest's own rig, when it is a glTF with weights and the
  // same skeleton (the poses then apply unchanged).
  ErrorMetrics base_train, base_held;
  bool have_base = false;
  if (!le.manifest.rig_gltf.empty()) {
    GltfAsset original;
    if (ReadGltf(le.manifest.Resolve(le.manifest.rig_gltf), &original, nullptr).ok()) {
      for (const GltfSkinnedMesh& sm : original.skinned_meshes) {
        if (sm.rig.skeleton.names == le.rig.skeleton.names && sm.rig.mesh.vertex_count() == le.rig.mesh.vertex_count() &&
            (le.manifest.mesh.empty() || sm.rig.name == le.manifest.mesh || original.skinned_meshes.size() == 1)) {
          have_base = Evaluate(sm.rig, ex, ex.TrainingIndices(), Deformer::kLbs, args.threads, &base_train).ok() &&
                      Evaluate(sm.rig, ex, ex.HoldoutIndices(), Deformer::kLbs, args.threads, &base_held).ok();
          break;
        }
      }
    }
  }
  OutputSet outputs;
  if (!args.heatmap.empty()) {
    const bool use_held = held.examples > 0;
    s = StageHeatmap(*le.asset, le.skinned_mesh, use_held ? held.per_vertex_rmse : train.per_vertex_rmse, train.diagonal,
                     use_held ? "per-vertex RMS error over the held-out examples" : "per-vertex RMS error over the training examples",
                     args.heatmap, &outputs);
    if (!s.ok()) return Fail(s, err);
  }
  if (!args.report.empty()) {
    nlohmann::json report;
    report["skinfit_report"] = 1;
    report["command"] = "eval";
    report["manifest"] = args.manifest;
    report["rig"] = args.rig;
    report["normalization"] = kErmsNote;
    report["fitted"] = SetsJson(train, held, ex);
    if (!le.rig.mwe.empty()) report["fitted_mwe"] = SetsJson(mwe_train, mwe_held, ex);
    if (have_base) report["baseline_input_weights"] = SetsJson(base_train, base_held, ex);
    report["warnings"] = warnings;
    s = outputs.Add(args.report, report.dump(2));
    if (!s.ok()) return Fail(s, err);
  }
  s = outputs.Commit();
  if (!s.ok()) return Fail(s, err);
  if (!args.common.quiet) {
    out << "skinfit eval: " << le.rig.mesh.vertex_count() << " vertices, " << ex.training << " training + "
        << ex.size() - ex.training << " held-out examples\n";
    PrintMetricsHeader(out);
    if (have_base) PrintMetricsTable("input weights", base_train, base_held, out);
    PrintMetricsTable(args.rig, train, held, out);
    if (!le.rig.mwe.empty()) PrintMetricsTable("  as MWE", mwe_train, mwe_held, out);
  }
  return kExitOk;
}

}  // namespace skinfit
