// Skinning decomposition: bones and LBS weights from a mesh sequence without
// a skeleton (smooth skinning decomposition with rigid bones, after Le & Deng
// 2012; the problem Dem Bones solves).
//
// Given the rest mesh u (3 x V) and F frames y_f (3 x V), find N rigid bone
// transforms S_jf (rotation and translation) per frame and K-sparse convex
// weights w_i per vertex minimizing
//
//   sum_f sum_i | sum_j w_ij S_jf [u_i; 1] - y_if |^2
//
// by alternation, from a start that clusters the vertices' trajectories:
//   1. by default one cluster split where its rigid motion carries its
//      vertices worst, until N (DecomposeStart::kSplit; or k-means on the
//      vertices' paths, kKMeans), each cluster's rigid motion per frame
//      (Procrustes), then a few rounds of giving each vertex to the bone
//      whose motion carries it best;
//   2. then, until the validation error stops falling (converged:
//      termination "success"; DecomposeOptions::tolerance) or the iteration
//      cap stops it first ("iteration limit", the result still returned):
//      the weights with the
//      transforms fixed (the weight fit, solver/weight_fit.h: exact
//      per-vertex simplex QP with at most K joints, smoothness and welding
//      as in `fit`); bones left with no vertex re-seeded where the residual
//      is largest; the transforms with the weights fixed (per frame and
//      bone, in turn, the closed-form weighted Procrustes on what the other
//      bones leave: sum_i w_ij^2 |S u_i - q_i / w_ij|^2).
// Held-out frames never shape the weights: their transforms are solved with
// the weights fixed (a held-out frame is matched as well as the weights
// allow), and their error is the validation error.
#ifndef SKINFIT_SOLVER_DECOMPOSE_H_
#define SKINFIT_SOLVER_DECOMPOSE_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "model/example_set.h"
#include "model/mesh.h"
#include "model/rig.h"
#include "model/status.h"
#include "solver/stage_summary.h"

namespace skinfit {

// The most bones a decomposition solves (the weight fit's memory grows with
// their square).
constexpr int kMaxDecomposeBones = 256;

// How the bones start (solver/decompose_init.cc).
enum class DecomposeStart {
  kSplit,   // one cluster, split where its motion carries its vertices worst, until N
  kKMeans,  // k-means on the vertices' paths
};

struct DecomposeOptions {
  // N: bones, 1 to kMaxDecomposeBones (and at most the vertex count).
  int bones = 16;
  // K: the most bones a vertex follows, 1 to 8.
  int max_influences = 4;
  // Alternations (weights, then transforms) at most, 1 to 1000. A cap, not
  // the stop: the tolerance below stops every sequence measured well before
  // it (docs/measured.md: 33 to 147 iterations; one synthetic set that
  // creeps toward exact recovery for 400 is the exception).
  int max_iterations = 200;
  // Passes over the bones per frame in each transform step, >= 1.
  int transform_sweeps = 2;
  // The alternation stops (converged: termination "success") when the
  // error it watches (held-out frames' when there are any, else the
  // training frames') has not fallen below (1 - tolerance) times its best
  // for `patience` iterations in a row; the best iteration is kept.
  // Measured on six sequences (docs/measured.md): 1e-3 with patience 3
  // ends at or below the error of 100 iterations of the old rule on every
  // one; patience 2 stopped on the short plateaus some pass through (Fox:
  // 8% higher), smaller tolerances cost up to 3x the iterations for 1%.
  // tolerance >= 0, patience >= 1.
  double tolerance = 1e-3;
  int patience = 3;
  // When the error stops falling: this many times, the bone carrying the
  // least weight starts again where the residual is largest (from the best
  // iteration), and the alternation goes on. >= 0.
  int restarts = 0;
  // The anchor: in the transform step each bone also fits, rigidly, the
  // vertices it carries most (weights w^4), this many times as strongly as
  // its share of the data at the first iteration, fading by anchor_decay per
  // iteration (then a last transform step without it). It holds the bones to
  // the parts they move while the weights are still rough: on a bending
  // cylinder (two bones) the error after 30 iterations fell from 5e-4 to
  // 2e-6 of the diagonal. anchor >= 0 (0: off); anchor_decay in [0, 1].
  double anchor = 10;
  double anchor_decay = 0.5;
  // The weight fit's smoothness (lambda_s, solver/weight_fit.h) and weld
  // tolerance.
  double smoothness = 0;
  double weld_tolerance = 1e-7;
  DecomposeStart start = DecomposeStart::kSplit;
  // A given start instead: per vertex its bone (0 to bones - 1), every bone
  // with at least three vertices (for example the largest weight of a rig's
  // skin). Empty: `start`.
  std::vector<int> start_labels;
  // The alternation runs first on a sample of the vertices, every
  // (V / sample_vertices)-th, when the mesh has at least twice as many: the
  // bones' motions it converges to start the alternation on every vertex,
  // which then converges from there (far fewer of its costlier
  // iterations). 0: every vertex from the start. 0 to 100000000.
  int sample_vertices = 2048;
  // The k-means start's random choices (results are a function of it).
  unsigned seed = 1;
  // Worker threads; 0 = all cores. Results do not depend on it.
  int threads = 0;
  ProgressCallback progress;

  bool IsValid(std::string* error) const;
};

struct DecomposeIteration {
  double training_rmse = 0;  // scene units
  double holdout_rmse = 0;   // NaN without held-out frames
};

struct DecomposeSummary : StageSummary {
  int vertices = 0;
  int bones = 0;
  int training_frames = 0;
  int holdout_frames = 0;
  int iterations = 0;       // alternations run (the sample's first, DecomposeOptions::sample_vertices)
  int sample_vertices = 0;    // the sample's vertices (0: no sample)
  int sample_iterations = 0;  // of the iterations, those on the sample
  int best_iteration = 0;   // the one kept (1-based; 0: the start)
  int reseeded = 0;         // bones re-seeded at the residual
  double start_rmse = 0;    // training rmse after the start
  std::vector<DecomposeIteration> history;
  // Seconds per stage, summed over the iterations (in `timings`): "start",
  // "weights", "transforms", "validation", then "polish".
  std::string BriefReport() const;
};

// The result: a rig whose skeleton is a root joint ("root", at the origin,
// no weights) with the N bones ("bone_00", ...) as its children, each bound
// at its cluster's rest centroid without rotation; the rest mesh skinned to
// them; and per frame (the input's order, training first) the pose of every
// joint (root at rest, bones' local transforms rigid).
struct Decomposition {
  Rig rig;
  std::vector<Pose> poses;  // one per frame of the input ExampleSet
};

// Decomposes `frames` (targets and names; training first, as an ExampleSet
// holds them; their poses are not read) over `rest` (positions; its
// triangles, when it has them, give the weight fit's smoothing neighbours).
// Errors: kBadInput for bad options or inputs, kCancelled.
Status Decompose(const Mesh& rest, const ExampleSet& frames, const DecomposeOptions& options, Decomposition* out,
                 DecomposeSummary* summary);

// The sample's stride for a mesh of `vertices` (1: no sample).
int DecomposeSampleStride(int vertices, int sample_vertices);

// Bone transforms per frame: s[f][j] maps rest positions to frame f.
using BoneMotion = std::vector<std::vector<Eigen::Affine3d>>;

// The decomposition's transform step alone from scratch: per frame, every
// bone's rigid motion (rest to frame) for fixed `weights` (joint j of the
// weights is bone j, 0 to bones - 1), each bone started from its vertices
// and then `sweeps` passes. A bone with no vertex keeps the identity. (The
// skeleton pose solve starts from it: solver/skeleton_poses.h.)
BoneMotion FreeMotions(const Eigen::Matrix3Xd& rest, const SkinWeights& weights, int bones,
                       const std::vector<Eigen::Matrix3Xd>& targets, int sweeps, int threads);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_DECOMPOSE_H_
