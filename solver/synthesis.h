// Example sets with known answers: poses and the targets a known deformer
// makes from them, for validation.
#ifndef SKINFIT_SOLVER_SYNTHESIS_H_
#define SKINFIT_SOLVER_SYNTHESIS_H_

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "model/helper_bone.h"
#include "model/pose.h"
#include "model/rig.h"
#include "model/status.h"
#include "solver/evaluation.h"

namespace skinfit {

// A seeded random source whose sequences are the same with every standard
// library (std::*_distribution are not).
class SeededRandom {
 public:
  explicit SeededRandom(uint64_t seed) : state_(seed * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull) {}
  uint64_t Next();    // splitmix64
  double Uniform();   // [0, 1)
  double Gaussian();  // standard normal (Box-Muller)
  Eigen::Vector3d UnitVector();

 private:
  uint64_t state_;
  bool have_spare_ = false;
  double spare_ = 0;
};

// `count` poses: every deforming joint's rest rotation composed with a turn
// about a uniformly random axis by an angle uniform in [0, max_angle_degrees].
std::vector<Pose> RandomPoses(const Skeleton& skeleton, int count, double max_angle_degrees, uint64_t seed);

// The target the deformer makes for `pose` with the rig's weights, plus
// Gaussian noise of standard deviation `noise` (scene units) per coordinate.
Eigen::Matrix3Xd SynthesizeTarget(const Rig& rig, const Pose& pose, Deformer deformer, double noise,
                                  SeededRandom* random);

// A known answer that LBS cannot reach: adds to `rig` a helper of `type`
// (kTwist: half the twist of `joint` about its bone; kBulge: scale by
// 1 + 0.5 (1 - cos theta) of the child's bend, across the bone at its middle)
// and moves part of the weight of `joint`'s vertices to it (twist: 0.6 (1 - t),
// bulge: 0.6 (1 - |2t - 1|), t the position along the bone from `joint` to its
// child). `joint` must deform and have a child. joint < 0 picks the
// deforming joint with a child that carries the most weight.
Status AddKnownHelper(Rig* rig, HelperType type, int joint);

// Deformations that no helper bone reproduces exactly, for measuring helpers
// the way real targets meet them (made on top of the rig's own LBS):
//  - spread twist: the twist of `joint`'s child c about the bone joint -> c
//    spreads continuously along the bone: `joint`'s share of a vertex at
//    fraction t of it (its bind position projected on the bone, clamped to
//    [0, 1]) turns about the bone by t times that twist, so the forearm
//    winds from elbow to wrist (a twist chain of n helpers approximates it
//    in n steps);
//  - muscle: the vertices of the segment from `joint`'s parent to `joint`
//    swell away from that bone, radially (both directions across it), by
//    `muscle` (1 - cos theta) sin(pi t) of their distance to it, times their
//    weight on the parent; theta is `joint`'s bend (a biceps driven by the
//    elbow).
//  - own twist (a 3-DOF elbow, as mocap skeletons have it): the twist of
//    `joint` itself about its bone to the child spreads down that bone:
//    `joint`'s share of a vertex at fraction t turns by t times the twist
//    (none at the joint, all of it at the child), not all of it;
//  - one-sided muscle: as muscle, but only on one side of the bone (the
//    radial direction's cosine to `muscle_side`, clamped at 0) and linear in
//    the bend angle (theta / (pi / 2)) instead of 1 - cos theta;
//  - slide: the skin around `joint` (within 0.4 of the parent bone's length
//    of it, fading quadratically) slides along the parent bone toward the
//    child by `slide` times that length times theta / (pi / 2), in the
//    parent's frame (the skin pulled over a bending elbow or knee).
struct SegmentEffects {
  int joint = -1;  // the "elbow": deforming, with a deforming parent and a child
  bool spread_twist = false;
  bool own_twist = false;
  double muscle = 0;  // swell at a right-angle bend (0 = none)
  bool muscle_one_sided = false;
  Eigen::Vector3d muscle_side = Eigen::Vector3d::Zero();  // bind space; zero: across the bone, the bend's side
  double slide = 0;
};

// Checks the joint (joint < 0: the deforming joint with a deforming parent
// and a child whose segment carries the most weight; set in *effects).
Status PrepareSegmentEffects(const Rig& rig, SegmentEffects* effects);

// The rig's LBS target for `pose` with the effects applied.
Eigen::Matrix3Xd SynthesizeSegmentEffects(const Rig& rig, const Pose& pose, const SegmentEffects& effects);

// A tube arm with a known artist's skin, where spread twist and muscle show
// plainly: joints shoulder (root, at the origin) -> elbow (1, 0, 0) -> wrist
// (2, 0, 0) -> hand (2.4, 0, 0, not weighted), the tube of radius 0.15 along
// +x from -0.1 to 2.4 (`rings` rings of `around` vertices), each vertex on
// its segment's joint with linear blends 0.2 wide at the elbow and the wrist.
Rig MakeTubeArm(int rings = 50, int around = 24);

// Poses of the tube arm: the shoulder turned about a random axis by up to 45
// degrees, the elbow bent about z by an angle uniform in
// [bend_degrees.x(), bend_degrees.y()], the wrist twisted about the forearm
// by up to +-twist_degrees and swung by up to 15 degrees. twist_at_elbow:
// the twist is the elbow's instead (a 3-DOF elbow: bend about z after the
// twist about the forearm), the wrist only swung.
std::vector<Pose> TubeArmPoses(const Skeleton& arm, int count, Eigen::Vector2d bend_degrees, double twist_degrees,
                               uint64_t seed, bool twist_at_elbow = false);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_SYNTHESIS_H_
