#include "pipeline/decompose_skeleton_job.h"

#include <chrono>
#include <cmath>

#include "io/rig_reader.h"
#include "pipeline/decompose_options.h"
#include "solver/stage_summary.h"

namespace skinfit {

bool DecomposeSkeletonJobOptions::IsValid(std::string* error) const {
  if (!flat.IsValid(error)) return false;
  if (!extract.IsValid(error)) return false;
  if (joint_rounds < 0 || joint_rounds > 100 || warm_iterations < 1 || warm_iterations > 100 || warm_sweeps < 1 ||
      warm_sweeps > 100 ||
      !(joint_ridge >= 0) || !std::isfinite(joint_ridge)) {
    *error = "joint_rounds must be 0 to 100, warm_iterations and warm_sweeps 1 to 100 and joint_ridge finite and >= 0";
    return false;
  }
  return skeleton.IsValid(error);
}

namespace {

// The rounds (DecomposeSkeletonJobOptions::joint_rounds) on r->skeleton's
// rig, into r->rig; *poses the last round's.
Status JointRounds(const LoadedSequence& in, const DecomposeSkeletonJobOptions& o, DecomposeSkeletonJobResult* r,
                   std::vector<Pose>* poses) {
  r->rig = r->skeleton.rig;
  for (int round = 0; round < o.joint_rounds; ++round) {
    SkeletonPoseOptions po = JobPoseOptions(o.skeleton.poses, o.flat.solve.max_influences, o.threads, o.progress);
    if (round > 0) {  // on from the round before
      po.start = poses;
      po.iterations = o.warm_iterations;
      po.sweeps = o.warm_sweeps;
    }
    std::vector<Pose> solved;
    SkinWeights w;
    SkeletonPoseSummary ps;
    JointRound jr;
    Status s = SolveSkeletonPoses(r->rig, in.frames, po, &solved, &w, &ps);
    for (const auto& [stage, seconds] : ps.timings) jr.pose_seconds += seconds;
    if (s.ok()) {
      r->rig.weights = w;
      *poses = std::move(solved);
      const auto clock = std::chrono::steady_clock::now();
      s = SolveJointPositions(in.frames, o.joint_ridge, &r->rig, poses, &jr.positions);
      jr.position_seconds = SecondsSince(clock);
      r->joint_rounds.push_back(jr);
    }
    if (!s.ok()) return s.WithPrefix(in.file.frames.path + ": on " + kExtractedSkeletonLabel);
  }
  return Status::Ok();
}

}  // namespace

Status RunDecomposeSkeletonJob(const LoadedSequence& in, const DecomposeSkeletonJobOptions& o,
                               DecomposeSkeletonJobResult* result) {
  DecomposeSkeletonJobResult& r = *result;
  r = DecomposeSkeletonJobResult();
  std::string error;
  if (!o.IsValid(&error)) {
    const Status bad = Status::BadInput("decompose --skeleton options: " + error);
    r.Close(bad);
    return bad;
  }
  DecomposeJobOptions flat = o.flat;
  flat.threads = o.threads;
  flat.progress = o.progress;
  Status s = RunDecomposeJob(in, flat, &r.flat);
  for (const auto& [stage, seconds] : r.flat.timings) r.timings.emplace_back("flat " + stage, seconds);
  auto clock = std::chrono::steady_clock::now();
  if (s.ok()) {
    s = ExtractSkeleton(r.flat.decomposition, in.frames.training, o.extract, &r.skeleton);
    if (!s.ok()) s = s.WithPrefix(in.file.frames.path);
  }
  r.timings.emplace_back("skeleton", SecondsSince(clock));
  clock = std::chrono::steady_clock::now();
  std::vector<Pose> poses;  // the last round's, which the last stage goes on from
  if (s.ok()) s = JointRounds(in, o, &r, &poses);
  r.timings.emplace_back("joint positions", SecondsSince(clock));
  RigSource source;
  if (s.ok()) s = RigSource::FromRig(r.rig, kExtractedSkeletonLabel, &source);
  if (s.ok()) {
    DecomposeRigJobOptions on = o.skeleton;
    on.fit.weights.max_influences = o.flat.solve.max_influences;
    on.fit.write = o.flat.write;
    on.fit.binary = o.flat.binary;
    on.max_vertex_frames = o.flat.max_vertex_frames;
    on.threads = o.threads;
    on.progress = o.progress;
    if (!poses.empty()) {
      on.poses.start = &poses;
      on.poses.iterations = o.warm_iterations;
      on.poses.sweeps = o.warm_sweeps;
    }
    s = RunDecomposeRigJob(in, source, on, &r.rigged);
    for (const auto& [stage, seconds] : r.rigged.timings) r.timings.emplace_back(stage, seconds);
  }
  r.Close(s);
  return s;
}

namespace {

nlohmann::json Vector(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

nlohmann::json SkeletonJson(const DecomposeSkeletonJobResult& r) {
  const ExtractedSkeleton& x = r.skeleton;
  const double diag = x.rig.mesh.BoundingBoxDiagonal();
  nlohmann::json joints = nlohmann::json::array();
  const Skeleton& sk = x.rig.skeleton;
  const Eigen::Matrix3Xd at = JointPositions(r.rig.skeleton);  // after the rounds
  for (int j = 0; j < sk.size(); ++j) {
    const ExtractedJoint& e = x.joints[j];
    joints.push_back({{"name", sk.names[j]},
                      {"parent", e.parent < 0 ? nlohmann::json() : nlohmann::json(sk.names[e.parent])},
                      {"flat_bone", e.bone},
                      {"position", Vector(at.col(j))},
                      {"pivot", Vector(e.position)},
                      {"pivot_disagreement", e.disagreement},
                      {"pivot_disagreement_relative", diag > 0 ? e.disagreement / diag : 0.0},
                      {"joined_by", e.boundary},
                      {"skin_share", e.share},
                      {"mean_turn_degrees", e.turn_degrees}});
  }
  nlohmann::json rounds = nlohmann::json::array();
  for (const JointRound& jr : r.joint_rounds) {
    rounds.push_back({{"training_rmse_before", jr.positions.before_rmse},
                      {"training_rmse_after", jr.positions.after_rmse},
                      {"largest_move", jr.positions.largest_move},
                      {"pose_seconds", jr.pose_seconds},
                      {"position_seconds", jr.position_seconds}});
  }
  return {{"joints", joints},
          {"joint_rounds", rounds},
          {"root", sk.names.empty() ? "" : sk.names[0]},
          {"root_rule", "the flat bone that turns least from the rest over the training frames"},
          {"depth", x.depth},
          {"neighbour_pairs", x.pairs},
          {"note",
           "each joint lies at the pivot its bone shares with its parent's: pivot_disagreement is how far apart "
           "the two flat bones carry that point, RMS over the training frames (0 where the sequence bends there "
           "as a joint); position is where the joint rounds (poses, then the positions re-solved for them) "
           "moved it"}};
}

}  // namespace

nlohmann::json DecomposeSkeletonReportJson(const DecomposeSkeletonJobResult& r, const DecomposeSkeletonJobOptions& o,
                                           const LoadedSequence& in, const ReportContext& c) {
  nlohmann::json report = DecomposeRigReportJson(r.rigged, o.skeleton, in, c);
  report["options"]["flat"] = DecomposeOptionTable().ReportJson(o.flat);
  report["options"]["skeleton"] = {
      {"boundary_pull", o.extract.boundary_pull}, {"joint_rounds", o.joint_rounds}, {"joint_ridge", o.joint_ridge},
      {"warm_iterations", o.warm_iterations}, {"warm_sweeps", o.warm_sweeps}};
  report["skeleton"] = SkeletonJson(r);
  const SetMetrics& m = r.flat.metrics.lbs;
  report["flat"] = {{"bones", r.flat.bones},
                    {"bones_rule", r.flat.bones_rule},
                    {"iterations", r.flat.solve.iterations},
                    {"training_erms", m.training.erms},
                    {"holdout_erms", m.holdout.examples > 0 ? nlohmann::json(m.holdout.erms) : nlohmann::json()},
                    {"note", "the flat decomposition the skeleton was made from (N bones under one root), as its "
                             "own glTF would play the frames"}};
  report["timings_seconds"] = TimingsJson(r, c);
  return report;
}

}  // namespace skinfit
