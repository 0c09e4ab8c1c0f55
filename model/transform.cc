#include "model/transform.h"

#include <algorithm>
#include <cmath>

namespace skinfit {

Eigen::Affine3d Trs::ToAffine() const {
  Eigen::Affine3d m = Eigen::Affine3d::Identity();
  m.linear() = rotation.toRotationMatrix() * scale.asDiagonal();
  m.translation() = translation;
  return m;
}

Trs Trs::FromAffine(const Eigen::Affine3d& m, double* residual) {
  Trs trs;
  trs.translation = m.translation();
  Eigen::Matrix3d a = m.linear();
  for (int c = 0; c < 3; ++c) trs.scale[c] = a.col(c).norm();
  if (a.determinant() < 0) trs.scale[0] = -trs.scale[0];
  Eigen::Matrix3d r = a;
  for (int c = 0; c < 3; ++c) {
    if (trs.scale[c] != 0) r.col(c) /= trs.scale[c];
  }
  // Project onto the nearest rotation so that a slightly non-orthogonal input
  // still gives a unit quaternion.
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(r, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d rot = svd.matrixU() * svd.matrixV().transpose();
  if (rot.determinant() < 0) {
    Eigen::Matrix3d u = svd.matrixU();
    u.col(2) = -u.col(2);
    rot = u * svd.matrixV().transpose();
  }
  trs.rotation = Eigen::Quaterniond(rot).normalized();
  if (residual) {
    Eigen::Matrix4d diff = trs.ToAffine().matrix() - m.matrix();
    *residual = diff.cwiseAbs().maxCoeff();
  }
  return trs;
}

Eigen::Quaterniond SlerpShortest(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b, double t) {
  double d = a.dot(b);
  Eigen::Vector4d bc = b.coeffs();
  if (d < 0) {
    d = -d;
    bc = -bc;
  }
  double wa, wb;
  if (d > 1.0 - 1e-12) {
    // Nearly parallel: linear interpolation is exact to rounding.
    wa = 1.0 - t;
    wb = t;
  } else {
    const double theta = std::acos(std::min(1.0, d));
    const double s = std::sin(theta);
    wa = std::sin((1.0 - t) * theta) / s;
    wb = std::sin(t * theta) / s;
  }
  Eigen::Quaterniond q;
  q.coeffs() = wa * a.coeffs() + wb * bc;
  return q.normalized();
}

}  // namespace skinfit
