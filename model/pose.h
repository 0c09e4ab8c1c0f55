// Pose: one local transform per joint, and forward kinematics.
#ifndef SKINFIT_MODEL_POSE_H_
#define SKINFIT_MODEL_POSE_H_

#include <Eigen/Geometry>
#include <vector>

#include "model/skeleton.h"
#include "model/transform.h"

namespace skinfit {

// Local (parent space) transforms of all J joints of a skeleton.
struct Pose {
  std::vector<Trs> local;  // J entries
};

// The skeleton's rest pose (its rest local transforms).
Pose RestPose(const Skeleton& skeleton);

// Joint j's rest local transform turned by sign * angle about its local
// axis (0 x, 1 y, 2 z): the one joint a joint-turn pose changes.
Trs TurnedRestLocal(const Skeleton& skeleton, int joint, int axis, double sign, double angle_degrees);

// Poses that turn one joint at a time: for each joint j with turn[j] set,
// the rest pose with j's local rotation turned by -angle and +angle about its
// local x, y and z axes (six poses, in that order). *pose_joint (if not
// null) receives the turned joint of each pose. 6J poses of J joints each:
// O(J^2) memory; the fit and the range-of-motion check make them one at a
// time (TurnedRestLocal).
std::vector<Pose> JointTurnPoses(const Skeleton& skeleton, const std::vector<bool>& turn, double angle_degrees,
                                 std::vector<int>* pose_joint);

// Forward kinematics: global[j] = global[parent(j)] * local[j], roots in world
// space. `global` is resized to J. pose.local must have J entries.
void ComputeGlobalTransforms(const Skeleton& skeleton, const Pose& pose, std::vector<Eigen::Affine3d>* global);

// Skinning matrices S_j = global[j] * inverse_bind[j] for every joint (identity
// bind for non-deforming joints): they map bind-space (rest mesh) positions to
// posed world positions.
void ComputeSkinningMatrices(const Skeleton& skeleton, const std::vector<Eigen::Affine3d>& global,
                             std::vector<Eigen::Affine3d>* skinning);

// ComputeGlobalTransforms followed by ComputeSkinningMatrices.
std::vector<Eigen::Affine3d> SkinningMatrices(const Skeleton& skeleton, const Pose& pose);

}  // namespace skinfit

#endif  // SKINFIT_MODEL_POSE_H_
