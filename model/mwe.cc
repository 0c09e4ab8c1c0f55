#include "model/mwe.h"

#include <cmath>

namespace skinfit {

MweWeights MweWeights::FromLbs(const SkinWeights& w) {
  MweWeights m;
  m.joints = w.joints;
  m.coefficients.assign(static_cast<size_t>(w.vertex_count()) * w.max_influences() * 12, 0.0);
  for (int v = 0; v < w.vertex_count(); ++v)
    for (int k = 0; k < w.max_influences(); ++k)
      for (int i = 0; i < 12; ++i) m.At(v, k)[i] = w.weights(k, v);
  return m;
}

Status MweWeights::Validate(int joint_count) const {
  if (coefficients.size() != static_cast<size_t>(vertex_count()) * max_influences() * 12) {
    return Status::BadInput("multi-weight coefficients: wrong count");
  }
  for (double c : coefficients)
    if (!std::isfinite(c)) return Status::BadInput("multi-weight coefficients are not finite");
  for (int v = 0; v < vertex_count(); ++v)
    for (int k = 0; k < max_influences(); ++k)
      if (joints(k, v) < 0 || joints(k, v) >= joint_count) {
        return Status::BadInput("multi-weight influence of vertex " + std::to_string(v) + " refers to a missing joint");
      }
  return Status::Ok();
}

void SkinMwe(const std::vector<Eigen::Affine3d>& skinning, const MweWeights& mwe, const Eigen::Matrix3Xd& rest,
             Eigen::Matrix3Xd* out) {
  out->resize(3, rest.cols());
  for (int v = 0; v < rest.cols(); ++v) {
    const Eigen::Vector4d u(rest(0, v), rest(1, v), rest(2, v), 1.0);
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (int k = 0; k < mwe.max_influences(); ++k) {
      const double* w = mwe.At(v, k);
      const Eigen::Matrix4d& s = skinning[mwe.joints(k, v)].matrix();
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c) p[r] += w[4 * r + c] * s(r, c) * u[c];
    }
    out->col(v) = p;
  }
}

}  // namespace skinfit
