#include "solver/range_of_motion.h"

#include <cmath>
#include <iomanip>
#include <sstream>

#include "model/deformer.h"
#include "solver/parallel.h"
#include "solver/stage_summary.h"
#include "solver/synthesis.h"

namespace skinfit {

namespace {

// "4.28": a percentage or an angle with three significant digits.
std::string Short(double x) {
  std::ostringstream ss;
  ss << std::setprecision(3) << x;
  return ss.str();
}

struct PoseResult {
  double max_distance = 0;
  int vertex = -1;
  Eigen::VectorXd distance;  // per vertex
};

PoseResult Compare(const Rig& fitted, const Rig& reference, const Pose& pose) {
  const Eigen::Matrix3Xd a = Deform(fitted, pose, Deformer::kLbs);
  const Eigen::Matrix3Xd b = Deform(reference, pose, Deformer::kLbs);
  PoseResult r;
  r.distance = (a - b).colwise().norm().transpose();
  if (r.distance.size() > 0) r.max_distance = r.distance.maxCoeff(&r.vertex);
  return r;
}

double TurnDegrees(const Eigen::Quaterniond& rest, const Eigen::Quaterniond& q) {
  const Eigen::Quaterniond d = rest.conjugate() * q;
  return 2 * std::acos(std::min(1.0, std::abs(d.w()))) * 180 / M_PI;
}

}  // namespace

bool RangeOfMotionOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (!(angle_degrees > 0) || !std::isfinite(angle_degrees)) {
    return fail("angle_degrees must be > 0, got " + NumberText(angle_degrees));
  }
  if (random_poses < 0) return fail("random_poses must be >= 0, got " + std::to_string(random_poses));
  if (!(warn_relative > 0) || !std::isfinite(warn_relative)) {
    return fail("warn_relative must be > 0, got " + NumberText(warn_relative));
  }
  if (threads < 0) return fail("threads must be >= 0, got " + std::to_string(threads));
  return true;
}

Status CheckRangeOfMotion(const Rig& fitted, const Rig& reference, const ExampleSet& examples,
                          const RangeOfMotionOptions& options, RangeOfMotionReport* report) {
  std::string error;
  if (!options.IsValid(&error)) return Status::BadInput("range of motion options: " + error);
  const Skeleton& sk = reference.skeleton;
  if (!fitted.has_weights() || !reference.has_weights()) return Status::BadInput("both rigs need weights");
  if (fitted.mesh.vertex_count() != reference.mesh.vertex_count()) {
    return Status::BadInput("the rigs have different vertex counts");
  }
  if (fitted.skeleton.size() < sk.size()) return Status::BadInput("the fitted rig has fewer joints than the reference");
  for (int j = 0; j < sk.size(); ++j) {
    if (fitted.skeleton.names[j] != sk.names[j]) {
      return Status::BadInput("joint " + std::to_string(j) + " is '" + fitted.skeleton.names[j] +
                              "' in the fitted rig and '" + sk.names[j] + "' in the reference");
    }
  }
  const double diagonal = std::max(reference.mesh.BoundingBoxDiagonal(), 1e-300);
  // The poses: each deforming joint alone about each local axis, then random.
  std::vector<int> pose_joint;
  std::vector<Pose> poses = JointTurnPoses(sk, sk.deforms, options.angle_degrees, &pose_joint);
  for (Pose& p : RandomPoses(sk, options.random_poses, options.angle_degrees, options.seed)) {
    poses.push_back(std::move(p));
    pose_joint.push_back(-1);
  }
  std::vector<PoseResult> results(poses.size());
  ParallelFor(static_cast<int>(poses.size()), 1, options.threads, [&](int i0, int i1) {
    for (int i = i0; i < i1; ++i) results[i] = Compare(fitted, reference, poses[i]);
  });
  RangeOfMotionReport r;
  std::vector<int> slot(sk.size(), -1);
  for (int j = 0; j < sk.size(); ++j) {
    if (!sk.deforms[j]) continue;
    slot[j] = static_cast<int>(r.joints.size());
    JointMotionCheck c;
    c.joint = j;
    for (int e : examples.TrainingIndices()) {
      if (j < static_cast<int>(examples.examples[e].pose.local.size())) {
        c.trained_degrees =
            std::max(c.trained_degrees, TurnDegrees(sk.rest[j].rotation, examples.examples[e].pose.local[j].rotation));
      }
    }
    r.joints.push_back(c);
  }
  std::vector<Eigen::Array<bool, Eigen::Dynamic, 1>> over(r.joints.size());
  for (size_t i = 0; i < poses.size(); ++i) {
    const double rel = results[i].max_distance / diagonal;
    r.max_relative = std::max(r.max_relative, rel);
    if (pose_joint[i] < 0) {
      if (rel > r.random_max_relative) {
        r.random_max_relative = rel;
        r.random_vertex = results[i].vertex;
      }
      continue;
    }
    const int s = slot[pose_joint[i]];
    JointMotionCheck& c = r.joints[s];
    if (rel > c.max_relative) {
      c.max_relative = rel;
      c.vertex = results[i].vertex;
    }
    const Eigen::Array<bool, Eigen::Dynamic, 1> beyond = results[i].distance.array() > options.warn_relative * diagonal;
    over[s] = over[s].size() ? (over[s] || beyond).eval() : beyond;
  }
  for (size_t s = 0; s < r.joints.size(); ++s) {
    JointMotionCheck& c = r.joints[s];
    c.vertices_over = over[s].size() ? static_cast<int>(over[s].count()) : 0;
    c.flagged = c.max_relative > options.warn_relative && c.trained_degrees < options.angle_degrees;
    if (!c.flagged) continue;
    r.warnings.push_back("range of motion: turning " + sk.names[c.joint] + " by " + Short(options.angle_degrees) +
                         " degrees, the fitted rig departs from the input weights by " + Short(100 * c.max_relative) +
                         "% of the diagonal (vertex " + std::to_string(c.vertex) + ", " +
                         std::to_string(c.vertices_over) + " vertices beyond " + Short(100 * options.warn_relative) +
                         "%), yet no training example turns it more than " + Short(c.trained_degrees) +
                         " degrees: its weights there are not determined by the examples");
  }
  *report = std::move(r);
  return Status::Ok();
}

}  // namespace skinfit
