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
  if (Status valid = fitted.Validate(); !valid.ok()) return valid.WithPrefix("fitted rig");
  if (Status valid = reference.Validate(); !valid.ok()) return valid.WithPrefix("reference rig");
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
  // Where the rigs have the same rest position and LBS weights, on the same
  // joints, they agree in every pose: the poses are compared on the other
  // vertices only (exactly the same result, at a cost that grows with what
  // the fit changed).
  bool same_joints = true;
  for (int j = 0; j < sk.size() && same_joints; ++j) {
    same_joints = fitted.skeleton.parents[j] == sk.parents[j] &&
                  fitted.skeleton.inverse_bind[j].matrix() == sk.inverse_bind[j].matrix() &&
                  fitted.skeleton.rest[j].translation == sk.rest[j].translation &&
                  fitted.skeleton.rest[j].rotation.coeffs() == sk.rest[j].rotation.coeffs() &&
                  fitted.skeleton.rest[j].scale == sk.rest[j].scale;
  }
  std::vector<int> differ;
  for (int v = 0; v < reference.mesh.vertex_count(); ++v) {
    const bool same = same_joints && fitted.weights.max_influences() == reference.weights.max_influences() &&
                      fitted.weights.joints.col(v) == reference.weights.joints.col(v) &&
                      fitted.weights.weights.col(v) == reference.weights.weights.col(v) &&
                      fitted.mesh.positions.col(v) == reference.mesh.positions.col(v);
    if (!same) differ.push_back(v);
  }
  const bool all = static_cast<int>(differ.size()) == reference.mesh.vertex_count();
  Rig fitted_part, reference_part;
  if (!all) {
    fitted_part = RigOnVertices(fitted, differ);
    reference_part = RigOnVertices(reference, differ);
  }
  const Rig& fitted_on = all ? fitted : fitted_part;
  const Rig& reference_on = all ? reference : reference_part;
  auto vertex_of = [&](int i) { return i < 0 || all ? i : differ[i]; };
  // The poses: each deforming joint alone about each local axis (made one
  // at a time: 6J poses of J joints would take O(J^2) memory), then random.
  // Per joint its six poses in order, reduced in the task: the result does
  // not depend on the threads.
  RangeOfMotionReport r;
  std::vector<int> turned;
  for (int j = 0; j < sk.size(); ++j) {
    if (!sk.deforms[j]) continue;
    turned.push_back(j);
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
  ParallelFor(static_cast<int>(turned.size()), 1, options.threads, [&](int s0, int s1) {
    for (int s = s0; s < s1; ++s) {
      JointMotionCheck& c = r.joints[s];
      Pose pose = RestPose(sk);
      Eigen::Array<bool, Eigen::Dynamic, 1> over;
      for (int axis = 0; axis < 3; ++axis) {
        for (double sign : {-1.0, 1.0}) {
          pose.local[c.joint] = TurnedRestLocal(sk, c.joint, axis, sign, options.angle_degrees);
          const PoseResult res = Compare(fitted_on, reference_on, pose);
          const double rel = res.max_distance / diagonal;
          if (rel > c.max_relative) {
            c.max_relative = rel;
            c.vertex = vertex_of(res.vertex);
          }
          const Eigen::Array<bool, Eigen::Dynamic, 1> beyond = res.distance.array() > options.warn_relative * diagonal;
          over = over.size() ? (over || beyond).eval() : beyond;
        }
      }
      c.vertices_over = over.size() ? static_cast<int>(over.count()) : 0;
    }
  });
  const std::vector<Pose> random = RandomPoses(sk, options.random_poses, options.angle_degrees, options.seed);
  std::vector<PoseResult> random_results(random.size());
  ParallelFor(static_cast<int>(random.size()), 1, options.threads, [&](int i0, int i1) {
    for (int i = i0; i < i1; ++i) {
      random_results[i] = Compare(fitted_on, reference_on, random[i]);
      random_results[i].vertex = vertex_of(random_results[i].vertex);
      random_results[i].distance.resize(0);
    }
  });
  for (const JointMotionCheck& c : r.joints) r.max_relative = std::max(r.max_relative, c.max_relative);
  for (const PoseResult& res : random_results) {
    const double rel = res.max_distance / diagonal;
    r.max_relative = std::max(r.max_relative, rel);
    if (rel > r.random_max_relative) {
      r.random_max_relative = rel;
      r.random_vertex = res.vertex;
    }
  }
  for (size_t s = 0; s < r.joints.size(); ++s) {
    JointMotionCheck& c = r.joints[s];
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
