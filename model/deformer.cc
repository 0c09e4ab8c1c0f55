#include "model/deformer.h"

#include <cctype>

#include "model/dqs.h"
#include "model/lbs.h"
#include "model/mwe.h"

namespace skinfit {

const char* DeformerName(Deformer deformer) {
  switch (deformer) {
    case Deformer::kLbs:
      return "lbs";
    case Deformer::kDqs:
      return "dqs";
    case Deformer::kMwe:
      return "mwe";
  }
  return "lbs";
}

bool ParseDeformer(const std::string& name, Deformer* deformer) {
  std::string lower;
  for (unsigned char c : name) lower += static_cast<char>(std::tolower(c));
  for (Deformer d : {Deformer::kLbs, Deformer::kDqs, Deformer::kMwe}) {
    if (lower == DeformerName(d)) {
      *deformer = d;
      return true;
    }
  }
  return false;
}

Eigen::Matrix3Xd Deform(const Rig& rig, const Pose& pose, Deformer deformer) {
  const std::vector<Eigen::Affine3d> s = SkinningMatrices(rig.skeleton, rig.CompletePose(pose));
  Eigen::Matrix3Xd out;
  switch (deformer) {
    case Deformer::kDqs:
      SkinDqs(s, rig.weights, rig.mesh.positions, &out);
      break;
    case Deformer::kMwe:
      SkinMwe(s, rig.mwe, rig.mesh.positions, &out);
      break;
    case Deformer::kLbs:
      SkinLbs(s, rig.weights, rig.mesh.positions, &out);
      break;
  }
  return out;
}

}  // namespace skinfit
