#include "model/rig.h"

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

}  // namespace skinfit
