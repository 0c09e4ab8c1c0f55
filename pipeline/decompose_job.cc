#include "pipeline/decompose_job.h"

#include "pipeline/decompose_options.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <new>
#include <sstream>


namespace skinfit {

std::vector<int> BoneGridUpTo(int max_bones) {
  std::vector<int> grid;
  for (int n : DecomposeJobOptions().bone_grid)
    if (n <= max_bones) grid.push_back(n);
  if (grid.empty() || grid.back() != max_bones) grid.push_back(max_bones);
  return grid;
}

bool DecomposeJobOptions::IsValid(std::string* error) const {
  std::ostringstream o;
  std::string e;
  if (!solve.IsValid(&e)) {
    o << e;
  } else if (solve.threads != 0 || solve.progress) {
    o << "the solve's threads and progress are the job's";
  } else if (threads < 0 || threads > kMaxThreads) {
    o << "threads is " << threads << "; it must be 0 to " << kMaxThreads;
  } else if (max_vertex_frames < 1 || max_vertex_frames > kMaxVertexFramesCeiling) {
    o << "max_vertex_frames is " << max_vertex_frames << "; it must be 1 to " << kMaxVertexFramesCeiling;
  } else if (choose_bones && bone_grid.empty()) {
    o << "the bone grid is empty";
  } else if (!(bone_gain >= 0 && bone_gain <= 1)) {
    o << "bone_gain is " << NumberText(bone_gain) << "; it must be 0 to 1";
  } else {
    for (size_t i = 0; i < bone_grid.size(); ++i) {
      if (bone_grid[i] < 1 || bone_grid[i] > kMaxDecomposeBones || (i > 0 && bone_grid[i] <= bone_grid[i - 1])) {
        o << "the bone grid must be ascending counts of 1 to " << kMaxDecomposeBones;
        break;
      }
    }
  }
  if (error) *error = o.str();
  return o.str().empty();
}

bool DecomposeRigJobOptions::IsValid(std::string* error) const {
  std::ostringstream o;
  std::string e;
  if (!fit.IsValid(&e)) {
    o << e;
  } else if (free_helpers < 0 || free_helpers > kMaxHelpers) {
    o << "free_helpers is " << free_helpers << "; it must be 0 to " << kMaxHelpers;
  } else if (threads < 0 || threads > kMaxThreads) {
    o << "threads is " << threads << "; it must be 0 to " << kMaxThreads;
  } else if (max_vertex_frames < 1 || max_vertex_frames > kMaxVertexFramesCeiling) {
    o << "max_vertex_frames is " << max_vertex_frames << "; it must be 1 to " << kMaxVertexFramesCeiling;
  }
  if (error) *error = o.str();
  return o.str().empty();
}

std::string DecomposeJobResult::BriefReport() const {
  std::ostringstream o;
  o << BriefCommon("decompose");
  o << "  bones: " << bones << " (" << bones_rule << ")";
  for (const BoneCountTrial& t : bone_curve) o << (&t == &bone_curve[0] ? "; tried " : ", ") << t.bones;
  o << "\n" << solve.BriefReport();
  return o.str();
}

namespace {

// The frames with every 5th training frame held out (for the bone choice
// of a sequence without held-out frames); the set itself otherwise.
ExampleSet ChoiceFrames(const ExampleSet& frames, int* held) {
  if (frames.training < frames.size() || frames.training < 3) {
    *held = frames.size() - frames.training;
    return frames;
  }
  ExampleSet c;
  std::vector<int> order;
  for (int f = 0; f < frames.size(); ++f)
    if ((f + 1) % 5 != 0) order.push_back(f);
  c.training = static_cast<int>(order.size());
  for (int f = 4; f < frames.size(); f += 5) order.push_back(f);
  c.targets.resize(frames.targets.rows(), frames.targets.cols());
  for (size_t i = 0; i < order.size(); ++i) {
    c.examples.push_back(frames.examples[order[i]]);
    c.examples.back().holdout = static_cast<int>(i) >= c.training;
    c.Target(static_cast<int>(i)) = frames.Target(order[i]);
  }
  *held = c.size() - c.training;
  return c;
}

// Poses as the clip "decomposed": joints [first, J) keyed per frame at (its
// index in the file) / fps.
Clip PoseClip(const std::vector<Pose>& poses, const LoadedSequence& in, int first, int joints) {
  const int f_count = static_cast<int>(poses.size());
  std::vector<int> by_time(f_count);
  for (int e = 0; e < f_count; ++e) by_time[in.order[e]] = e;
  std::vector<Pose> ordered;
  std::vector<double> times;
  for (int i = 0; i < f_count; ++i) {
    ordered.push_back(poses[by_time[i]]);
    times.push_back(i / in.fps);
  }
  return ClipFromPoses(kDecomposedClip, ordered, times, first, joints);
}

// The clip without the translation channels of joints that never leave
// their rest translation (every joint but the roots, on a skeleton whose
// bone lengths are kept): rotations, and the roots' translations, are what
// a DCC shows as the animation.
void DropRestTranslations(const Skeleton& skeleton, Clip* clip) {
  std::vector<Channel> kept;
  for (Channel& c : clip->channels) {
    bool at_rest = c.path == ChannelPath::kTranslation && skeleton.parents[c.joint] >= 0;
    const Eigen::Vector3d& rest = skeleton.rest[c.joint].translation;
    for (size_t i = 0; at_rest && i < c.values.size(); ++i) {
      at_rest = std::abs(c.values[i] - rest[i % 3]) <= 1e-12 * std::max(1.0, rest.cwiseAbs().maxCoeff());
    }
    if (!at_rest) kept.push_back(std::move(c));
  }
  clip->channels = std::move(kept);
}

double KeptTraining(const DecomposeSummary& s) {
  return s.best_iteration > 0 ? s.history[s.best_iteration - 1].training_rmse : std::nan("");
}

double KeptHoldout(const DecomposeSummary& s) {
  return s.best_iteration > 0 ? s.history[s.best_iteration - 1].holdout_rmse : std::nan("");
}

// The bone choice: counts of the grid in turn while each lowers the
// held-out error by bone_gain; *kept is the chosen count's decomposition
// when it was made on `frames` itself.
Status ChooseBones(const LoadedSequence& in, const DecomposeJobOptions& o, DecomposeOptions solve,
                   DecomposeJobResult* r, Decomposition* kept, DecomposeSummary* kept_summary, bool* reusable) {
  const ExampleSet choice = ChoiceFrames(in.frames, &r->validation_frames);
  *reusable = in.frames.training < in.frames.size();  // the choice ran on the sequence's own held-out frames
  if (r->validation_frames == 0) {
    return Status::BadInput("--bones auto: the sequence has " + std::to_string(in.frames.size()) +
                            " frames; choosing the bone count needs at least 3 to hold some out");
  }
  double best = std::numeric_limits<double>::infinity();
  bool by_training = false;
  for (int bones : o.bone_grid) {
    if (bones > in.rest.vertex_count()) break;
    solve.bones = bones;
    Decomposition d;
    DecomposeSummary sum;
    const auto start = std::chrono::steady_clock::now();
    Status s = Decompose(in.rest, choice, solve, &d, &sum);
    if (!s.ok()) return s;
    BoneCountTrial t;
    t.bones = bones;
    t.training_rmse = KeptTraining(sum);
    t.holdout_rmse = KeptHoldout(sum);
    t.seconds = SecondsSince(start);
    r->bone_curve.push_back(t);
    // Held-out frames that one bone already plays exactly (a loop's last
    // frame, the rest) tell the counts apart by nothing: then the training
    // error decides, for the whole curve.
    if (r->bone_curve.size() == 1) by_training = !(t.holdout_rmse > 1e-9 * in.rest.BoundingBoxDiagonal());
    const double watched = by_training ? t.training_rmse : t.holdout_rmse;
    if (!(watched < best * (1 - o.bone_gain))) break;
    best = watched;
    r->bones = bones;
    *kept = std::move(d);
    *kept_summary = sum;
  }
  r->bones_rule = by_training ? "training error (the held-out frames are played exactly by one bone)" : "validation";
  return Status::Ok();
}

// The job's stages; *stage names the one running (for an out-of-memory
// message).
Status DecomposeStages(const LoadedSequence& in, const DecomposeJobOptions& o, DecomposeJobResult* result,
                       std::string* stage) {
  DecomposeJobResult& r = *result;
  std::string error;
  Status s;
  if (!o.IsValid(&error)) s = Status::BadInput("decompose options: " + error);
  DecomposeOptions solve = o.solve;
  solve.threads = o.threads;
  solve.progress = o.progress;
  Decomposition d;
  bool have = false;
  auto clock = std::chrono::steady_clock::now();
  if (s.ok() && o.choose_bones) {
    *stage = "choose bones";
    s = ChooseBones(in, o, solve, &r, &d, &r.solve, &have);
    r.timings.emplace_back("choose bones", SecondsSince(clock));
    solve.bones = r.bones;
  } else {
    r.bones = solve.bones;
    r.bones_rule = "given";
  }
  if (s.ok() && !have) {
    *stage = "decompose";
    clock = std::chrono::steady_clock::now();
    s = Decompose(in.rest, in.frames, solve, &d, &r.solve);
    r.timings.emplace_back("decompose", SecondsSince(clock));
  }
  if (s.ok()) {
    *stage = "write";
    clock = std::chrono::steady_clock::now();
    d.rig.name = in.name;
    r.decomposition = d;
    r.clip = PoseClip(d.poses, in, 1, d.rig.skeleton.size());
    s = MakeGltfAsset(d.rig, &r.asset, {r.clip});
    Warnings w;
    if (s.ok()) s = WriteGltfToString(r.asset, o.binary, o.write, &r.gltf, &w);
    r.warnings.insert(r.warnings.end(), w.begin(), w.end());  // the writer's (u8 weights rounded, ...)
    GltfAsset back;
    if (s.ok()) s = ParseGltf(r.gltf, "decomposed.glb", "", &back, nullptr);
    if (s.ok() && (back.skinned_meshes.size() != 1 || back.skinned_meshes[0].clips.size() != 1)) {
      s = Status::FitFailed("the written glTF did not read back as one skinned mesh with one animation");
    }
    r.timings.emplace_back("write", SecondsSince(clock));
    if (s.ok()) {
      *stage = "evaluate";
      clock = std::chrono::steady_clock::now();
      r.stored = back.skinned_meshes[0].rig;
      const Clip& played = back.skinned_meshes[0].clips[0];
      r.frames = in.frames;
      for (int e = 0; e < r.frames.size(); ++e) {
        r.frames.examples[e].pose = PoseAt(r.stored.skeleton, played, in.order[e] / in.fps);
      }
      s = EvaluateRig(r.stored, r.frames, o.threads, &r.metrics);
      r.timings.emplace_back("evaluate", SecondsSince(clock));
    }
  }
  if (s.code() == StatusCode::kBadInput && s.message().rfind(in.file.frames.path, 0) != 0) {
    s = s.WithPrefix(in.file.frames.path);
  }
  return s;
}

}  // namespace

Status RunDecomposeJob(const LoadedSequence& in, const DecomposeJobOptions& o, DecomposeJobResult* result) {
  *result = DecomposeJobResult();
  // An allocation that fails ends this job, naming its stage, not the process.
  std::string stage = "setting up";
  Status s;
  try {
    s = DecomposeStages(in, o, result, &stage);
  } catch (const std::bad_alloc&) {
    *result = DecomposeJobResult();
    s = Status::FitFailed(in.file.frames.path + ": out of memory in the stage '" + stage + "' (" +
                          std::to_string(in.frames.size()) + " frames, " + std::to_string(in.rest.vertex_count()) +
                          " vertices, " + std::to_string(o.solve.bones) + " bones)");
  }
  result->Close(s);
  // The chosen solve stopped by its cap: the job says so too (still exit 0).
  if (s.ok() && result->solve.termination == FitTermination::kIterationLimit) {
    result->termination = FitTermination::kIterationLimit;
  }
  return s;
}

nlohmann::json DecomposeReportJson(const DecomposeJobResult& r, const DecomposeJobOptions& o,
                                   const LoadedSequence& in, const ReportContext& c) {
  ReportContext header = c;
  header.input_field = "sequence";
  nlohmann::json report = ReportHeader("decompose", header);
  report["output"] = c.output;
  const DecomposeOptions& so = o.solve;
  // The table's options as set, and the solve's fixed internals.
  report["options"] = DecomposeOptionTable().ReportJson(o);
  report["options"]["transform_sweeps"] = so.transform_sweeps;
  report["options"]["patience"] = so.patience;
  report["options"]["anchor_decay"] = so.anchor_decay;
  report["options"]["weld_tolerance"] = so.weld_tolerance;
  report["options"]["allow_external_uris"] = c.allow_external_uris;
  if (o.choose_bones) {
    report["options"]["bone_grid"] = o.bone_grid;
    report["options"]["bone_gain"] = o.bone_gain;
  }
  const DecomposeSummary& s = r.solve;
  report["summary"] = {{"termination", TerminationName(r.termination)},
                       {"message", r.message},
                       {"vertices", in.rest.vertex_count()},
                       {"triangles", in.rest.triangles.cols()},
                       {"frames", in.frames.size()},
                       {"training_frames", in.frames.training},
                       {"holdout_frames", in.frames.size() - in.frames.training},
                       {"fps", in.fps},
                       {"bones", r.bones},
                       {"bones_rule", r.bones_rule},
                       {"iterations", s.iterations},
                       {"best_iteration", s.best_iteration},
                       {"sample_vertices", s.sample_vertices},
                       {"sample_iterations", s.sample_iterations},
                       {"reseeded", s.reseeded}};
  report["normalization"] = kErmsNote;
  report["holdout_note"] =
      "held-out frames never shape the weights: their bone transforms are solved with the weights fixed, so their "
      "error is what the weights can do on frames they never saw";
  report["fitted"] = SetsJson(r.metrics.lbs, r.frames);
  if (o.choose_bones) {
    nlohmann::json curve = nlohmann::json::array();
    for (const BoneCountTrial& t : r.bone_curve) {
      curve.push_back({{"bones", t.bones},
                       {"training_rmse", t.training_rmse},
                       {"holdout_rmse", t.holdout_rmse},
                       {"seconds", t.seconds}});
    }
    report["bone_curve"] = curve;
    report["bone_validation_frames"] = r.validation_frames;
  }
  nlohmann::json its = nlohmann::json::array();
  for (size_t i = 0; i < s.history.size(); ++i) {
    const DecomposeIteration& h = s.history[i];
    its.push_back({{"iteration", i + 1},
                   {"on", static_cast<int>(i) < s.sample_iterations ? "sample" : "all"},
                   {"training_rmse", h.training_rmse},
                   {"holdout_rmse", std::isfinite(h.holdout_rmse) ? nlohmann::json(h.holdout_rmse) : nlohmann::json()}});
  }
  report["iterations"] = its;
  report["timings_seconds"] = TimingsJson(r, c);
  if (c.wall_seconds > 0) report["wall_seconds"] = c.wall_seconds;
  report["stages"] = {{"decompose", StageJson(s)}};
  report["stages"]["decompose"]["timings_seconds"] = StageTimingsJson(s);
  Warnings all = c.load_warnings;
  all.insert(all.end(), s.warnings.begin(), s.warnings.end());
  all.insert(all.end(), r.warnings.begin(), r.warnings.end());
  report["warnings"] = all;
  return report;
}


SkeletonPoseOptions JobPoseOptions(const SkeletonPoseOptions& base, int max_influences, int threads,
                                   const ProgressCallback& progress) {
  SkeletonPoseOptions po = base;
  po.weights.max_influences = max_influences;
  po.weights.prior_strength = 0;
  po.threads = threads;
  po.progress = progress;
  return po;
}

Status RunDecomposeRigJob(const LoadedSequence& in, const RigSource& source, const DecomposeRigJobOptions& o,
                          DecomposeRigJobResult* result) {
  DecomposeRigJobResult& r = *result;
  r = DecomposeRigJobResult();
  if (Status bad = source.Validate(); !bad.ok()) {
    r.Close(bad);
    return bad;
  }
  const GltfAsset& rig_asset = *source.asset;
  const int skinned_mesh = source.skinned_mesh;
  const std::string& rig_path = source.path;
  const Rig& rig = rig_asset.skinned_meshes[skinned_mesh].rig;
  Status s;
  if (rig.mesh.vertex_count() != in.rest.vertex_count()) {
    s = Status::BadInput(in.file.frames.path + ": the sequence has " + std::to_string(in.rest.vertex_count()) +
                         " vertices, the rig " + rig_path + " " + std::to_string(rig.mesh.vertex_count()));
  } else if (std::string e; !o.IsValid(&e)) {
    s = Status::BadInput("decomposition options: " + e);
  }
  auto clock = std::chrono::steady_clock::now();
  std::vector<Pose> poses;
  if (s.ok()) {
    const SkeletonPoseOptions po = JobPoseOptions(o.poses, o.fit.weights.max_influences, o.threads, o.progress);
    SkinWeights w;
    s = SolveSkeletonPoses(rig, in.frames, po, &poses, &w, &r.poses);
    if (!s.ok()) s = s.WithPrefix(in.file.frames.path + ": with the rig " + rig_path);
  }
  r.timings.emplace_back("skeleton poses", SecondsSince(clock));
  if (s.ok()) {
    r.clip = PoseClip(poses, in, 0, rig.skeleton.size());
    DropRestTranslations(rig.skeleton, &r.clip);
    auto asset = std::make_shared<GltfAsset>(rig_asset);
    s = AddClip(r.clip, skinned_mesh, asset.get());
    LoadedExamples& le = r.input;
    le.manifest = in.file.frames;
    le.manifest.rig_gltf = rig_path;
    le.rig = rig;
    le.asset = asset;
    le.skinned_mesh = skinned_mesh;
    le.examples = in.frames;
    for (int e = 0; e < le.examples.size(); ++e) le.examples.examples[e].pose = rig.CompletePose(poses[e]);
    le.manifest_index = in.order;
  }
  if (s.ok()) {
    FitJobOptions fo = o.fit;
    fo.threads = o.threads;
    fo.progress = o.progress;
    if (o.free_helpers > 0) {
      fo.auto_helpers = o.free_helpers;
      fo.helpers.types.clear();  // free helpers only
      fo.helpers.free_helpers = std::min(16, o.free_helpers + 1);
    }
    s = RunFitJob(r.input, fo, &r.fit);
    for (const auto& [stage, seconds] : r.fit.timings) r.timings.emplace_back(stage, seconds);
  }
  r.Close(s);
  return s;
}

nlohmann::json DecomposeRigReportJson(const DecomposeRigJobResult& r, const DecomposeRigJobOptions& o,
                                      const LoadedSequence& in, const ReportContext& c) {
  ReportContext as_decompose = c;
  as_decompose.command = "decompose";
  as_decompose.input_field = "sequence";
  nlohmann::json report = FitReportJson(r.fit, o.fit, r.input, as_decompose);
  report["rig"] = r.input.manifest.rig_gltf;
  report["free_helpers"] = o.free_helpers;
  nlohmann::json p = {{"iterations", r.poses.training_rmse.size()},
                      {"sweeps", o.poses.sweeps},
                      {"training_rmse", r.poses.training_rmse},
                      {"stage", StageJson(r.poses)}};
  nlohmann::json held = nlohmann::json::array();
  for (double x : r.poses.holdout_rmse) held.push_back(std::isfinite(x) ? nlohmann::json(x) : nlohmann::json());
  p["holdout_rmse"] = held;
  report["skeleton_poses"] = p;
  report["summary"]["frames"] = in.frames.size();
  report["timings_seconds"] = TimingsJson(r, c);
  return report;
}

}  // namespace skinfit
