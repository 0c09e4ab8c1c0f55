// Helper bones: extra deforming joints whose local transforms are
// deterministic functions of the pose (Mohr & Gleicher 2003; pose-driven
// helpers after Mukai 2015), so a rig with helpers works on any pose.
#ifndef SKINFIT_MODEL_HELPER_BONE_H_
#define SKINFIT_MODEL_HELPER_BONE_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "model/pose.h"
#include "model/skeleton.h"
#include "model/status.h"

namespace skinfit {

enum class HelperType {
  // At joint j, child of j's parent: turns by slerp(I, R_j, alpha), R_j being
  // j's rotation relative to its rest rotation. Fixes joint collapse.
  kInterpolated,
  // At joint j, child of j's parent: turns by alpha times the twist of R_j
  // about the bone axis (swing-twist decomposition), and not by the swing.
  // Fixes the candy wrapper.
  kTwist,
  // Child of joint j, at `offset` in j's frame: scales by
  // 1 + beta (1 - cos theta) along `axis` (j's frame), theta the rotation
  // angle of the driver joint relative to its rest. Muscle bulge.
  kBulge,
  // Child of joint j: local translation and rotation (axis-angle) relative to
  // the rest are coefficients x features + bias, the features being
  // (x, y, z, w - 1) of each driver joint's rotation relative to its rest.
  kPoseDriven,
};

const char* HelperTypeName(HelperType type);
bool ParseHelperType(const std::string& name, HelperType* type);

struct HelperBone {
  HelperType type = HelperType::kInterpolated;
  std::string name;       // the helper joint's name in the skeleton
  int joint = -1;         // j (skeleton index)
  int helper_joint = -1;  // the helper's own skeleton index (set by AddHelperJoint)
  // kInterpolated, kTwist: the fraction alpha (any real; 0.5 typical).
  double alpha = 0.5;
  // kTwist: the bone axis in j's frame (unit). kBulge: the scale axis in j's
  // frame (unit).
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();
  // kBulge.
  int driver = -1;  // the joint whose bend drives the scale
  double beta = 0.0;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // in j's frame
  // kPoseDriven: 6 x (4 drivers) coefficients, rows translation (3) then
  // rotation vector (3); bias 6.
  std::vector<int> drivers;
  Eigen::MatrixXd coefficients;
  Eigen::Matrix<double, 6, 1> bias = Eigen::Matrix<double, 6, 1>::Zero();

  // Checks indices against the skeleton and the parameters' shapes.
  Status Validate(const Skeleton& skeleton) const;
};

// The rotation of joint j relative to its rest rotation, R0_j^-1 R_j.
Eigen::Quaterniond RelativeRotation(const Skeleton& skeleton, const Pose& pose, int j);

// Splits q = swing * twist with twist a rotation about `axis` (unit).
void SwingTwist(const Eigen::Quaterniond& q, const Eigen::Vector3d& axis, Eigen::Quaterniond* swing,
                Eigen::Quaterniond* twist);

// The twist angle of q about axis (radians, in (-pi, pi]).
double TwistAngle(const Eigen::Quaterniond& q, const Eigen::Vector3d& axis);

// The default bone axis of joint j: the direction of its first child's rest
// offset in j's frame, or +x when it has none.
Eigen::Vector3d BoneAxis(const Skeleton& skeleton, int j);

// Adds the helper's joint to the skeleton (a deforming joint with its rest
// transform and bind matrix, bound where j is bound) and sets helper_joint.
// The helper's parameters decide its rest transform only for kBulge (offset,
// axis); call UpdateHelperRest after changing those.
Status AddHelperJoint(HelperBone* helper, Skeleton* skeleton);

// Recomputes a kBulge helper's rest transform and bind matrix from offset and
// axis (no-op for the other types).
void UpdateHelperRest(const HelperBone& helper, Skeleton* skeleton);

// The helper's local transform for a pose of the skeleton (the pose's entries
// for the helper joints themselves are ignored).
Trs HelperLocal(const HelperBone& helper, const Skeleton& skeleton, const Pose& pose);

// Writes every helper's local transform into *pose (helpers are applied in
// order; a helper never drives another).
void ApplyHelpers(const std::vector<HelperBone>& helpers, const Skeleton& skeleton, Pose* pose);

}  // namespace skinfit

#endif  // SKINFIT_MODEL_HELPER_BONE_H_
