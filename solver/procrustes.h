// Rigid transforms fitted to weighted point pairs (Kabsch): the transform
// step of the skinning decomposition (solver/decompose.h) and of the free
// helpers (solver/free_helper.h).
#ifndef SKINFIT_SOLVER_PROCRUSTES_H_
#define SKINFIT_SOLVER_PROCRUSTES_H_

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace skinfit {

// The weighted first and second moments of point pairs (x_i, y_i), taken
// about fixed origins ox, oy (points near the data keep the sums well
// conditioned): what a rigid fit needs, gathered one pair at a time.
struct ProcrustesMoments {
  double w = 0;                                    // sum w_i
  Eigen::Vector3d x = Eigen::Vector3d::Zero();     // sum w_i (x_i - ox)
  Eigen::Vector3d y = Eigen::Vector3d::Zero();     // sum w_i (y_i - oy)
  Eigen::Matrix3d yx = Eigen::Matrix3d::Zero();    // sum w_i (y_i - oy)(x_i - ox)^T

  // Adds a pair given relative to the origins (dx = x - ox, dy = y - oy).
  void Add(double weight, const Eigen::Vector3d& dx, const Eigen::Vector3d& dy) {
    w += weight;
    x += weight * dx;
    y += weight * dy;
    yx += (weight * dy) * dx.transpose();
  }

  // The rigid T (rotation, no reflection, and translation) minimizing
  // sum w_i |T x_i - y_i|^2, in absolute coordinates; `fallback` when the
  // weights sum to zero.
  Eigen::Affine3d Solve(const Eigen::Vector3d& ox, const Eigen::Vector3d& oy, const Eigen::Affine3d& fallback) const;

  // The rotation R minimizing sum w_i |R (x_i - ox) + oy - y_i|^2: the
  // transform turns about a pivot ox that it carries to oy (a joint whose
  // parent fixes where it is). Identity when the weights sum to zero.
  Eigen::Matrix3d RotationAboutOrigins() const;
};

// The rotation nearest (Frobenius) to m with a positive determinant.
Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m);

// The rigid transform T minimizing sum_i w_i |T x_i - y_i|^2 (Kabsch, no
// reflection); identity when the weights are all zero.
Eigen::Affine3d WeightedProcrustes(const Eigen::Matrix3Xd& x, const Eigen::Matrix3Xd& y, const Eigen::VectorXd& w);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_PROCRUSTES_H_
