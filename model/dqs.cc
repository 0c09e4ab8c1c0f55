#include "model/dqs.h"

#include <cassert>

namespace skinfit {

DualQuaternion DualQuaternion::FromRigid(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation) {
  DualQuaternion dq;
  dq.real = rotation;
  const Eigen::Quaterniond t(0, translation.x(), translation.y(), translation.z());
  dq.dual.coeffs() = 0.5 * (t * rotation).coeffs();
  return dq;
}

Eigen::Vector3d DualQuaternion::Translation() const {
  const Eigen::Quaterniond t = dual * real.conjugate();
  return 2.0 * t.vec();
}

std::vector<DqsJointTransform> DecomposeForDqs(const std::vector<Eigen::Affine3d>& skinning) {
  std::vector<DqsJointTransform> out(skinning.size());
  for (size_t j = 0; j < skinning.size(); ++j) {
    const Eigen::Matrix3d a = skinning[j].linear();
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(a, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d u = svd.matrixU();
    const Eigen::Matrix3d v = svd.matrixV();
    if ((u * v.transpose()).determinant() < 0) u.col(2) = -u.col(2);
    const Eigen::Matrix3d r = u * v.transpose();
    out[j].stretch = r.transpose() * a;  // symmetric: V S' V^T
    out[j].rigid = DualQuaternion::FromRigid(Eigen::Quaterniond(r).normalized(), skinning[j].translation());
  }
  return out;
}

void SkinDqs(const std::vector<Eigen::Affine3d>& skinning, const SkinWeights& weights, const Eigen::Matrix3Xd& rest,
             Eigen::Matrix3Xd* out) {
  assert(weights.vertex_count() == rest.cols());
  const std::vector<DqsJointTransform> joints = DecomposeForDqs(skinning);
  out->resize(3, rest.cols());
  for (int v = 0; v < rest.cols(); ++v) {
    // Slot 0 holds the heaviest influence: align every other one with it.
    const Eigen::Quaterniond& pivot = joints[weights.joints(0, v)].rigid.real;
    Eigen::Vector4d real = Eigen::Vector4d::Zero(), dual = Eigen::Vector4d::Zero();
    Eigen::Matrix3d stretch = Eigen::Matrix3d::Zero();
    for (int k = 0; k < weights.max_influences(); ++k) {
      const double w = weights.weights(k, v);
      if (w == 0) continue;
      const DqsJointTransform& jt = joints[weights.joints(k, v)];
      const double sign = jt.rigid.real.dot(pivot) < 0 ? -1.0 : 1.0;
      real += sign * w * jt.rigid.real.coeffs();
      dual += sign * w * jt.rigid.dual.coeffs();
      stretch += w * jt.stretch;
    }
    const double len = real.norm();
    DualQuaternion b;
    b.real.coeffs() = real / len;
    b.dual.coeffs() = dual / len;
    // Remove the part of the dual that is not orthogonal to the real part, so
    // the result is a unit dual quaternion (the rigid transform it denotes).
    b.dual.coeffs() -= b.real.coeffs().dot(b.dual.coeffs()) * b.real.coeffs();
    out->col(v) = b.real * (stretch * rest.col(v)) + b.Translation();
  }
}

}  // namespace skinfit
