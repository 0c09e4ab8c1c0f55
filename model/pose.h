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
