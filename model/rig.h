// Rig: a skeleton, the rest mesh it deforms and (optionally) its skin weights.
#ifndef SKINFIT_MODEL_RIG_H_
#define SKINFIT_MODEL_RIG_H_

#include <string>

#include "model/helper_bone.h"
#include "model/mesh.h"
#include "model/mwe.h"
#include "model/skeleton.h"
#include "model/skin_weights.h"

namespace skinfit {

struct Rig {
  std::string name;
  Skeleton skeleton;
  Mesh mesh;            // bind space rest mesh
  SkinWeights weights;  // K x V, or empty when the rig has no weights yet
  // Helper bones; their joints are in the skeleton (after the joints they
  // depend on) and their local transforms are functions of the pose.
  std::vector<HelperBone> helpers;
  // Multi-weight enveloping coefficients (empty unless fitted with MWE).
  MweWeights mwe;

  bool has_weights() const { return !weights.empty(); }

  // The pose of the whole skeleton for `pose`, which may cover only the
  // joints before the helpers (missing joints take their rest transform):
  // the helpers' local transforms are computed from it.
  Pose CompletePose(const Pose& pose) const;

  // Validates the parts and their agreement: weight count equals vertex count,
  // weights refer only to deforming joints.
  Status Validate() const;
};

// The rig on some of its vertices (`vertices`, each in range, ascending):
// their rest positions, normals, weights and MWE coefficients, the triangles
// whose three corners are among them, no parts; the skeleton and helpers as
// they are. For work that only some vertices need (the option choices'
// sample, the range-of-motion check where two rigs differ).
Rig RigOnVertices(const Rig& rig, const std::vector<int>& vertices);

}  // namespace skinfit

#endif  // SKINFIT_MODEL_RIG_H_
