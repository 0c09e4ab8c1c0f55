// Local transforms in glTF TRS form and the quaternion helpers the evaluator
// needs.
//
// Quaternions are Eigen::Quaterniond, whose coeffs() are stored (x, y, z, w), the
// same order as glTF. Ceres' rotation.h uses (w, x, y, z): convert explicitly at
// that boundary.
#ifndef SKINFIT_MODEL_TRANSFORM_H_
#define SKINFIT_MODEL_TRANSFORM_H_

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace skinfit {

// A local transform L = T * R * S (glTF node semantics).
struct Trs {
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();  // unit
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();

  // The 4 x 4 affine matrix T * R * S.
  Eigen::Affine3d ToAffine() const;

  // Decomposes an affine matrix into T * R * S. glTF requires node matrices to
  // be decomposable (no shear); `residual`, when given, receives the largest
  // absolute entry of (recomposed - m) so that callers can reject shear. A
  // negative determinant is carried by a negative x scale.
  static Trs FromAffine(const Eigen::Affine3d& m, double* residual = nullptr);

  bool operator==(const Trs& o) const {
    return translation == o.translation && rotation.coeffs() == o.rotation.coeffs() && scale == o.scale;
  }
};

// Spherical linear interpolation along the shorter arc (the glTF LINEAR rule
// for rotations). a and b must be unit; the result is unit. t in [0, 1].
Eigen::Quaterniond SlerpShortest(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b, double t);

}  // namespace skinfit

#endif  // SKINFIT_MODEL_TRANSFORM_H_
