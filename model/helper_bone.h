// Helper bones: extra deforming joints whose local transforms are
// deterministic functions of the pose (Mohr & Gleicher 2003; pose-driven
// helpers after Mukai 2015), so a rig with helpers works on any pose.
#ifndef SKINFIT_MODEL_HELPER_BONE_H_
#define SKINFIT_MODEL_HELPER_BONE_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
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
  // Free helpers found in the residual (solver/free_helper.h) take this form.
  kPoseDriven,
  // At joint j, child of j's parent: turns by swing^swing_fraction *
  // twist^alpha, the swing-twist split of a rotation about `axis` (j's frame,
  // its bone). Without a `driver` both parts are R_j's (the joint's own twist
  // spread down its segment: swing 1, twist 1/2 is the twist-distribution
  // joint of game rigs); with `driver` = a child c of j, the swing part is
  // slerp(I, R_j, swing_fraction) and the twist is c's about its bone (the
  // child's twist spread up j's segment). swing = twist = alpha is
  // kInterpolated, swing 0 is kTwist.
  kSwingTwist,
};

const char* HelperTypeName(HelperType type);
bool ParseHelperType(const std::string& name, HelperType* type);

struct HelperBone {
  HelperType type = HelperType::kInterpolated;
  std::string name;       // the helper joint's name in the skeleton
  int joint = -1;         // j (skeleton index)
  int helper_joint = -1;  // the helper's own skeleton index (set by AddHelperJoint)
  // kInterpolated, kTwist: the fraction alpha (any real; 0.5 typical);
  // kSwingTwist: the twist's fraction.
  double alpha = 0.5;
  // kSwingTwist: the swing's fraction.
  double swing_fraction = 1.0;
  // kTwist, kSwingTwist: the bone axis in j's frame (unit). kBulge: the scale
  // axis in j's frame (unit).
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();
  // kBulge: the joint whose bend theta drives the scale 1 + g(theta), g =
  // beta (1 - cos theta) + beta_linear u + beta_cubic u^3 with u = theta /
  // (pi / 2): monotone in the bend when the three share a sign (the fit keeps
  // them so). kSwingTwist: the child whose twist it takes (-1: j's own).
  int driver = -1;
  double beta = 0.0;
  double beta_linear = 0.0;
  double beta_cubic = 0.0;
  // kBulge: g takes theta no larger than this (radians): a gain fitted on
  // the bends the examples show is held beyond the largest of them, not
  // extrapolated (the helper fit sets it; infinity: no limit).
  double bend_limit = std::numeric_limits<double>::infinity();
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // in j's frame (kBulge, kPoseDriven)
  // kPoseDriven: 6 x (4 drivers) coefficients, rows translation (3) then
  // rotation vector (3); bias 6. Its rest sits at `offset` in j's frame.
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

// A kSwingTwist helper's two turns for a pose, as angle-axis pairs: the
// helper's rotation relative to j's rest is
// AngleAxis(swing_fraction * first.angle(), first.axis()) *
// AngleAxis(alpha * second.angle(), second.axis()).
void SwingTwistTurns(const HelperBone& helper, const Skeleton& skeleton, const Pose& pose, Eigen::AngleAxisd* first,
                     Eigen::AngleAxisd* second);

// A kPoseDriven helper's features for a pose: per driver, (x, y, z, w - 1)
// of its rotation relative to its rest, in the identity's hemisphere (all 0
// at the rest pose).
Eigen::VectorXd PoseDrivenFeatures(const Skeleton& skeleton, const Pose& pose, const std::vector<int>& drivers);

// A kBulge helper's scale gain g(min(theta, bend_limit)) for the driver's
// bend theta.
double BulgeGain(const HelperBone& helper, double theta);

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
