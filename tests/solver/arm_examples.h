// Example sets on a rig from poses and a target law: the training poses, then
// the held-out ones, each example's target made by `target`.
#ifndef SKINFIT_TESTS_SOLVER_ARM_EXAMPLES_H_
#define SKINFIT_TESTS_SOLVER_ARM_EXAMPLES_H_

#include <functional>
#include <string>
#include <vector>

#include "model/example_set.h"
#include "model/rig.h"

namespace skinfit {
namespace testing {

using TargetLaw = std::function<Eigen::Matrix3Xd(const Rig&, const Pose&)>;

inline ExampleSet ExamplesOf(const Rig& rig, const std::vector<Pose>& train, const std::vector<Pose>& held,
                             const TargetLaw& target) {
  ExampleSet ex;
  ex.targets.resize(3 * (train.size() + held.size()), rig.mesh.vertex_count());
  int e = 0;
  for (const auto* poses : {&train, &held}) {
    for (const Pose& p : *poses) {
      Example x;
      x.name = "pose" + std::to_string(e);
      x.pose = p;
      x.holdout = poses == &held;
      ex.Target(e++) = target(rig, p);
      ex.examples.push_back(x);
    }
  }
  ex.training = static_cast<int>(train.size());
  return ex;
}

}  // namespace testing
}  // namespace skinfit

#endif  // SKINFIT_TESTS_SOLVER_ARM_EXAMPLES_H_
