#include "model/rig.h"

namespace skinfit {

Status Rig::Validate() const {
  Status s = skeleton.Validate();
  if (!s.ok()) return s;
  s = mesh.Validate();
  if (!s.ok()) return s;
  if (!has_weights()) return Status::Ok();
  if (weights.vertex_count() != mesh.vertex_count()) {
    return Status::BadInput("skin weights for " +
                            std::to_string(weights.vertex_count()) +
                            " vertices, mesh has " +
                            std::to_string(mesh.vertex_count()));
  }
  s = weights.Validate(skeleton.size(), 1e-6);
  if (!s.ok()) return s;
  for (int v = 0; v < weights.vertex_count(); ++v) {
    for (int k = 0; k < weights.max_influences(); ++k) {
      if (weights.weights(k, v) > 0 && !skeleton.deforms[weights.joints(k, v)]) {
        return Status::BadInput(
            "vertex " + std::to_string(v) + " is weighted to joint '" +
            skeleton.names[weights.joints(k, v)] + "', which is not in the skin");
      }
    }
  }
  return Status::Ok();
}

}  // namespace skinfit
