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

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_SYNTHESIS_H_
