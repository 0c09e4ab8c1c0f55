// Deformer: how a rig's skin moves its rest mesh for a pose. One enum, one
// name <-> value mapping and one evaluation used by every command and stage.
#ifndef SKINFIT_MODEL_DEFORMER_H_
#define SKINFIT_MODEL_DEFORMER_H_

#include <Eigen/Core>
#include <string>

#include "model/pose.h"
#include "model/rig.h"

namespace skinfit {

enum class Deformer {
  kLbs,  // linear blend skinning of rig.weights
  kDqs,  // dual quaternion skinning of rig.weights (Kavan et al. 2008)
  kMwe,  // multi-weight enveloping of rig.mwe (Wang & Phillips 2002)
};

// "lbs", "dqs", "mwe".
const char* DeformerName(Deformer deformer);

// Parses a deformer name, case-insensitively. False for anything else.
bool ParseDeformer(const std::string& name, Deformer* deformer);

// The 3 x V world-space positions the rig's skin gives for `pose` (local
// transforms of the skeleton's joints; helper bones follow their drivers,
// whatever the pose says of them). kMwe needs rig.mwe, the others rig.weights.
Eigen::Matrix3Xd Deform(const Rig& rig, const Pose& pose, Deformer deformer);

}  // namespace skinfit

#endif  // SKINFIT_MODEL_DEFORMER_H_
