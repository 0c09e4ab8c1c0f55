// A range-of-motion check: how far a fitted rig departs from a reference rig
// (its prior: the input weights) in poses the examples may never show. Each
// deforming joint alone turns by +-angle about each of its local axes, and
// random poses turn every joint at once. There is no ground truth in these
// poses: the check is a guard that finds where a fit has moved weights the
// examples did not determine, not a score.
#ifndef SKINFIT_SOLVER_RANGE_OF_MOTION_H_
#define SKINFIT_SOLVER_RANGE_OF_MOTION_H_

#include <cstdint>
#include <string>
#include <vector>

#include "model/example_set.h"
#include "model/rig.h"
#include "model/status.h"

namespace skinfit {

struct RangeOfMotionOptions {
  // Each joint alone turns by +-this many degrees about its local x, y, z, > 0.
  double angle_degrees = 45;
  // Random poses turning every joint by up to angle_degrees at once, >= 0.
  int random_poses = 20;
  uint64_t seed = 1;
  // A joint is flagged when the rigs differ by more than this fraction of the
  // bounding-box diagonal in its poses, and the training examples never turn
  // it as far as angle_degrees (so those poses are outside what they cover).
  double warn_relative = 0.01;
  int threads = 0;

  bool IsValid(std::string* error) const;
};

struct JointMotionCheck {
  int joint = -1;              // in the reference rig's skeleton
  double max_relative = 0;     // largest vertex distance between the rigs / diagonal
  int vertex = -1;             // where
  int vertices_over = 0;       // vertices beyond warn_relative in some pose of this joint
  double trained_degrees = 0;  // the largest turn from rest of the joint in the training examples
  bool flagged = false;        // max_relative > warn_relative and trained_degrees < angle_degrees
};

struct RangeOfMotionReport {
  std::vector<JointMotionCheck> joints;  // the deforming joints, in skeleton order
  double random_max_relative = 0;        // over the random poses
  int random_vertex = -1;
  double max_relative = 0;            // over every pose
  std::vector<std::string> warnings;  // one per flagged joint
};

// Compares `fitted` with `reference` (the same joints first, in the same
// order; `fitted` may add helper joints after them) by LBS in the poses
// above, built on reference.skeleton; the training examples of `examples`
// (may be empty) say how far each joint was covered.
Status CheckRangeOfMotion(const Rig& fitted, const Rig& reference, const ExampleSet& examples,
                          const RangeOfMotionOptions& options, RangeOfMotionReport* report);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_RANGE_OF_MOTION_H_
