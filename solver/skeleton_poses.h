// A skeleton's poses from a mesh sequence: skinning decomposition with the
// skeleton given (after Le & Deng 2014): the joints' hierarchy and bone
// lengths are the rig's, each frame's joint rotations (and the roots'
// translations) are solved, alternated with the weights.
//
// Per frame, with the weights fixed, joints are visited parents first: the
// joint's subtree turns about the joint (its position is its parent's
// business) by the rotation that best carries the subtree's share of each
// vertex to what the rest of the skin leaves of the target (closed form, a
// Procrustes problem about a fixed pivot); a root also moves. Then the
// weights are fitted to those poses (solver/weight_fit.h), and again.
#ifndef SKINFIT_SOLVER_SKELETON_POSES_H_
#define SKINFIT_SOLVER_SKELETON_POSES_H_

#include <vector>

#include "model/example_set.h"
#include "model/pose.h"
#include "model/rig.h"
#include "model/status.h"
#include "solver/stage_summary.h"
#include "solver/weight_fit.h"

namespace skinfit {

struct SkeletonPoseOptions {
  // Alternations of poses and weights, >= 1 (the last one leaves the
  // weights of the one before: poses are what this solve is for).
  int iterations = 6;
  // Passes over the joints per frame and alternation, >= 1.
  int sweeps = 20;
  // The weight fit between the pose solves (its threads are these).
  FitOptions weights;
  // Poses to start from, one per frame (a solve that goes on from an
  // earlier one); null: each joint's free motion projected onto the
  // skeleton.
  const std::vector<Pose>* start = nullptr;
  int threads = 0;
  ProgressCallback progress;
};

struct SkeletonPoseSummary : StageSummary {
  // Per alternation, the RMS error over the training frames after the
  // poses were solved, and over the held-out frames.
  std::vector<double> training_rmse, holdout_rmse;
};

// Solves every frame's pose of rig's skeleton (helpers are not posed: a rig
// with helpers is refused) from `frames`' targets (training first; poses
// not read), starting from the rig's weights (it must have them). *poses:
// one per frame; *weights: the last weights fitted (on training frames).
Status SolveSkeletonPoses(const Rig& rig, const ExampleSet& frames, const SkeletonPoseOptions& options,
                          std::vector<Pose>* poses, SkinWeights* weights, SkeletonPoseSummary* summary);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_SKELETON_POSES_H_
