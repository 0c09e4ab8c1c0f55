// Dual quaternion skinning (Kavan, Collins, Zara, O'Sullivan 2008).
#ifndef SKINFIT_MODEL_DQS_H_
#define SKINFIT_MODEL_DQS_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "model/skin_weights.h"

namespace skinfit {

// A unit dual quaternion q = real + eps * dual for a rigid transform
// x -> R x + t: real is the rotation, dual = 0.5 * (0, t) * real.
struct DualQuaternion {
  Eigen::Quaterniond real = Eigen::Quaterniond::Identity();
  Eigen::Quaterniond dual = Eigen::Quaterniond(0, 0, 0, 0);

  static DualQuaternion FromRigid(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation);
  Eigen::Vector3d Translation() const;  // of a unit dual quaternion
};

// A skinning matrix split as S x = R (K x) + t, with R a rotation and K the
// symmetric scale/shear factor of the polar decomposition of S's 3 x 3 part.
struct DqsJointTransform {
  DualQuaternion rigid;                                   // (R, t)
  Eigen::Matrix3d stretch = Eigen::Matrix3d::Identity();  // K
};

// Splits each skinning matrix into its rigid part and its stretch.
std::vector<DqsJointTransform> DecomposeForDqs(const std::vector<Eigen::Affine3d>& skinning);

// Dual quaternion skinning of 3 x V bind-space positions. The rigid parts are
// blended as dual quaternions (each aligned with the vertex's heaviest
// influence: the antipodality fix) and normalized; scale and shear are handled
// as Kavan et al. propose, by blending the stretch matrices K linearly and
// applying them before the blended rigid transform. Where every joint is
// rigid this is plain DQS; where a vertex has one influence it equals LBS.
void SkinDqs(const std::vector<Eigen::Affine3d>& skinning, const SkinWeights& weights, const Eigen::Matrix3Xd& rest,
             Eigen::Matrix3Xd* out);

}  // namespace skinfit

#endif  // SKINFIT_MODEL_DQS_H_
