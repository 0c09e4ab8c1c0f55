#include "solver/procrustes.h"

#include <Eigen/SVD>

namespace skinfit {

Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) d(2, 2) = -1;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

Eigen::Affine3d ProcrustesMoments::Solve(const Eigen::Vector3d& ox, const Eigen::Vector3d& oy,
                                         const Eigen::Affine3d& fallback) const {
  if (!(w > 0)) return fallback;
  const Eigen::Vector3d cx = x / w, cy = y / w;
  const Eigen::Matrix3d cov = yx - w * cy * cx.transpose();
  Eigen::Affine3d t = Eigen::Affine3d::Identity();
  t.linear() = NearestRotation(cov);
  // y - oy = R (x - ox) + (cy - R cx).
  t.translation() = oy + cy - t.linear() * (cx + ox);
  return t;
}

Eigen::Matrix3d ProcrustesMoments::RotationAboutOrigins() const {
  if (!(w > 0)) return Eigen::Matrix3d::Identity();
  return NearestRotation(yx);
}

Eigen::Affine3d WeightedProcrustes(const Eigen::Matrix3Xd& x, const Eigen::Matrix3Xd& y, const Eigen::VectorXd& w) {
  const double total = w.sum();
  if (!(total > 0)) return Eigen::Affine3d::Identity();
  // About the centroids: the moments then hold no large offsets.
  const Eigen::Vector3d ox = x * w / total, oy = y * w / total;
  ProcrustesMoments m;
  for (int i = 0; i < x.cols(); ++i) m.Add(w[i], x.col(i) - ox, y.col(i) - oy);
  return m.Solve(ox, oy, Eigen::Affine3d::Identity());
}

}  // namespace skinfit
