// A skeleton from a flat skinning decomposition (after Le & Deng 2014,
// "Robust and accurate skeletal rigging from mesh sequences"): the N free
// bones of solver/decompose.h become N joints with a hierarchy.
//
//   1. Neighbours: bones a and b are neighbours where the skin joins them:
//      vertices weighted to both (min(w_a, w_b) each) and mesh edges whose
//      two ends follow a and b most (1 each). The boundary is those
//      vertices' rest centroid, weighted alike.
//   2. Pivots: for each neighbouring pair, the rest point p the two bones'
//      motions S_af, S_bf carry to the same place best over the training
//      frames, with a soft pull to the boundary c_ab (a hinge's motion says
//      nothing along its axis):
//        min_p  sum_f |S_af p - S_bf p|^2 + lambda |p - c_ab|^2,
//      lambda = boundary_pull x (trace of the data term / 3). The pair's
//      disagreement is the RMS over the frames of |S_af p - S_bf p|: how far
//      apart the two bones carry their shared joint (0 for a true joint of an
//      LBS-made sequence).
//   3. The tree: the spanning tree of the neighbours with the least total
//      disagreement (Kruskal; pieces the skin never joins are linked by
//      their pair of least disagreement), rooted at the bone that turns
//      least from the rest over the frames (the mean of its rotation angles;
//      ties to the larger share of the skin).
//   4. The skeleton: one joint per bone, parents first (breadth first from
//      the root), each at the pivot it shares with its parent (the root at
//      its bone's weighted rest centroid), without rotation, bound at rest;
//      the skin's weights carried over bone for bone.
#ifndef SKINFIT_SOLVER_SKELETON_EXTRACT_H_
#define SKINFIT_SOLVER_SKELETON_EXTRACT_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "model/rig.h"
#include "model/status.h"
#include "solver/decompose.h"

namespace skinfit {

struct SkeletonExtractOptions {
  // lambda's scale (above), >= 0. 0.01 moves a pivot the motion fixes by
  // about 1% of its distance to the boundary.
  double boundary_pull = 0.01;

  bool IsValid(std::string* error) const;
};

// One joint of the extracted skeleton, in its order.
struct ExtractedJoint {
  int bone = 0;           // the decomposition's bone (0-based: its joint bone + 1)
  int parent = -1;        // in the skeleton; -1 for the root
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // at rest
  double disagreement = 0;  // with the parent's bone, RMS over the training frames (scene units; 0 for the root)
  double boundary = 0;      // how much skin joins it to its parent (vertex weights and edges; 0 for the root, or if never joined)
  double share = 0;         // its bone's share of the skin's weight
  double turn_degrees = 0;  // its bone's mean rotation from the rest over the training frames
};

struct ExtractedSkeleton {
  Rig rig;  // the rest mesh, the skeleton (joints named joint_00, ...), the decomposition's weights on it
  std::vector<ExtractedJoint> joints;  // per joint of rig.skeleton
  int depth = 0;                       // the most joints on a path from the root
  int pairs = 0;                       // neighbouring bone pairs considered
};

// From a flat decomposition (its rig: "root" and the bones under it) and
// its poses of the first `training_frames` frames. Errors: kBadInput (not
// a flat decomposition, no training frame, bad options).
Status ExtractSkeleton(const Decomposition& flat, int training_frames, const SkeletonExtractOptions& options,
                       ExtractedSkeleton* out);

// The most joints on a path from a root to a leaf, counting only the joints
// that deform (a structural joint between two deforming ones counts none).
int DeformingDepth(const Skeleton& skeleton);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_SKELETON_EXTRACT_H_
