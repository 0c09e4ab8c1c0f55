#include "model/rig.h"

#include <algorithm>

namespace skinfit {

Pose Rig::CompletePose(const Pose& pose) const {
  Pose out = pose;
  for (int j = static_cast<int>(out.local.size()); j < skeleton.size(); ++j) out.local.push_back(skeleton.rest[j]);
  out.local.resize(skeleton.size());
  ApplyHelpers(helpers, skeleton, &out);
  return out;
}

Status Rig::Validate() const {
  Status s = skeleton.Validate();
  if (!s.ok()) return s;
  s = mesh.Validate();
  if (!s.ok()) return s;
  for (const HelperBone& h : helpers) {
    s = h.Validate(skeleton);
    if (!s.ok()) return s;
    if (h.helper_joint <= h.joint || h.helper_joint >= skeleton.size()) {
      return Status::BadInput("helper '" + h.name + "' has no joint of its own after its joint");
    }
  }
  if (!mwe.empty()) {
    if (mwe.vertex_count() != mesh.vertex_count())
      return Status::BadInput("multi-weight coefficients for another mesh");
    s = mwe.Validate(skeleton.size());
    if (!s.ok()) return s;
  }
  if (!has_weights()) return Status::Ok();
  if (weights.vertex_count() != mesh.vertex_count()) {
    return Status::BadInput("skin weights for " + std::to_string(weights.vertex_count()) + " vertices, mesh has " +
                            std::to_string(mesh.vertex_count()));
  }
  s = weights.Validate(skeleton.size(), 1e-6);
  if (!s.ok()) return s;
  for (int v = 0; v < weights.vertex_count(); ++v) {
    for (int k = 0; k < weights.max_influences(); ++k) {
      if (weights.weights(k, v) > 0 && !skeleton.deforms[weights.joints(k, v)]) {
        return Status::BadInput("vertex " + std::to_string(v) + " is weighted to joint '" +
                                skeleton.names[weights.joints(k, v)] + "', which is not in the skin");
      }
    }
  }
  return Status::Ok();
}

Rig RigOnVertices(const Rig& rig, const std::vector<int>& vertices) {
  const int n = static_cast<int>(vertices.size());
  std::vector<int> sub(rig.mesh.vertex_count(), -1);
  for (int i = 0; i < n; ++i) sub[vertices[i]] = i;
  Rig r;
  r.name = rig.name;
  r.skeleton = rig.skeleton;
  r.helpers = rig.helpers;
  auto columns = [&](const auto& m, auto* out) {
    out->resize(m.rows(), n);
    for (int i = 0; i < n; ++i) out->col(i) = m.col(vertices[i]);
  };
  columns(rig.mesh.positions, &r.mesh.positions);
  if (rig.mesh.has_normals()) columns(rig.mesh.normals, &r.mesh.normals);
  std::vector<Eigen::Vector3i> tris;
  const Eigen::Matrix3Xi& t = rig.mesh.triangles;
  for (int f = 0; f < t.cols(); ++f) {
    const Eigen::Vector3i m(sub[t(0, f)], sub[t(1, f)], sub[t(2, f)]);
    if (m.minCoeff() >= 0) tris.push_back(m);
  }
  r.mesh.triangles.resize(3, static_cast<int>(tris.size()));
  for (size_t f = 0; f < tris.size(); ++f) r.mesh.triangles.col(static_cast<int>(f)) = tris[f];
  if (rig.has_weights()) {
    columns(rig.weights.joints, &r.weights.joints);
    columns(rig.weights.weights, &r.weights.weights);
  }
  if (!rig.mwe.empty()) {
    columns(rig.mwe.joints, &r.mwe.joints);
    const size_t per = static_cast<size_t>(rig.mwe.max_influences()) * 12;
    r.mwe.coefficients.resize(per * n);
    for (int i = 0; i < n; ++i) {
      std::copy_n(rig.mwe.At(vertices[i], 0), per, &r.mwe.coefficients[per * i]);
    }
  }
  return r;
}

}  // namespace skinfit
