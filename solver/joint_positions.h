// A skeleton's rest joint positions re-solved from a mesh sequence, with
// its poses' rotations and its weights fixed (the joint step of Le & Deng
// 2014's rigging from mesh sequences).
//
// For a skeleton bound at rest without rest rotations (each joint's bind
// is the translation to its rest position p_j), frame f's skin is
//
//   y_if = t_f + sum_j w_ij (Q_jf (u_i - p_j) + g_jf(p) - t_f),
//
// Q_jf the joint's world rotation, t_f the root's translation and g_jf(p)
// the joint's world position: t_f plus the chain of rotated bone vectors
// Q_parent(k),f (p_k - p_parent(k)) above it. That is linear in the
// positions p and the translations t, so they are one least-squares
// problem over the training frames (t_f eliminated frame by frame), with a
// small pull to the current positions (ridge): it fixes what the motion
// leaves open (the root's own position, which the translations absorb; a
// hinge's place along its axis). The bone lengths are then these
// positions'; every frame's root translation is re-solved with them.
#ifndef SKINFIT_SOLVER_JOINT_POSITIONS_H_
#define SKINFIT_SOLVER_JOINT_POSITIONS_H_

#include <vector>

#include "model/example_set.h"
#include "model/pose.h"
#include "model/rig.h"
#include "model/status.h"

namespace skinfit {

struct JointPositionSummary {
  double before_rmse = 0;  // training frames, scene units
  double after_rmse = 0;
  double largest_move = 0;  // of a joint, scene units
};

// Re-solves rig->skeleton's rest positions (its rest translations and
// inverse binds) and the roots' translations in *poses (one per frame of
// `frames`, training first) for fixed rotations and rig->weights. `ridge`
// (>= 0) scales the pull to the current positions relative to the data's
// mean curvature. Refused (kBadInput): rest rotations or scales, binds that
// are not the rest, more than one root, sizes that differ.
Status SolveJointPositions(const ExampleSet& frames, double ridge, Rig* rig, std::vector<Pose>* poses,
                           JointPositionSummary* summary);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_JOINT_POSITIONS_H_
