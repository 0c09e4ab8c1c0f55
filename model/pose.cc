#include "model/pose.h"

#include <cassert>
#include <cmath>

namespace skinfit {

Pose RestPose(const Skeleton& skeleton) { return Pose{skeleton.rest}; }

Trs TurnedRestLocal(const Skeleton& skeleton, int joint, int axis, double sign, double angle_degrees) {
  Trs t = skeleton.rest[joint];
  t.rotation = (skeleton.rest[joint].rotation *
                Eigen::Quaterniond(Eigen::AngleAxisd(sign * angle_degrees * M_PI / 180, Eigen::Vector3d::Unit(axis))))
                   .normalized();
  return t;
}

std::vector<Pose> JointTurnPoses(const Skeleton& skeleton, const std::vector<bool>& turn, double angle_degrees,
                                 std::vector<int>* pose_joint) {
  std::vector<Pose> poses;
  if (pose_joint) pose_joint->clear();
  for (int j = 0; j < skeleton.size(); ++j) {
    if (!turn[j]) continue;
    for (int axis = 0; axis < 3; ++axis) {
      for (double sign : {-1.0, 1.0}) {
        Pose p = RestPose(skeleton);
        p.local[j] = TurnedRestLocal(skeleton, j, axis, sign, angle_degrees);
        poses.push_back(std::move(p));
        if (pose_joint) pose_joint->push_back(j);
      }
    }
  }
  return poses;
}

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
