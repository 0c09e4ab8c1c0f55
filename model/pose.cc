#include "model/pose.h"

#include <cassert>

namespace skinfit {

Pose RestPose(const Skeleton& skeleton) { return Pose{skeleton.rest}; }

void ComputeGlobalTransforms(const Skeleton& skeleton, const Pose& pose, std::vector<Eigen::Affine3d>* global) {
  assert(static_cast<int>(pose.local.size()) == skeleton.size());
  global->resize(skeleton.size());
  for (int j = 0; j < skeleton.size(); ++j) {
    const Eigen::Affine3d local = pose.local[j].ToAffine();
    const int p = skeleton.parents[j];
    (*global)[j] = p < 0 ? local : (*global)[p] * local;
  }
}

void ComputeSkinningMatrices(const Skeleton& skeleton, const std::vector<Eigen::Affine3d>& global,
                             std::vector<Eigen::Affine3d>* skinning) {
  skinning->resize(skeleton.size());
  for (int j = 0; j < skeleton.size(); ++j) {
    (*skinning)[j] = global[j] * skeleton.inverse_bind[j];
  }
}

std::vector<Eigen::Affine3d> SkinningMatrices(const Skeleton& skeleton, const Pose& pose) {
  std::vector<Eigen::Affine3d> global, skinning;
  ComputeGlobalTransforms(skeleton, pose, &global);
  ComputeSkinningMatrices(skeleton, global, &skinning);
  return skinning;
}

}  // namespace skinfit
