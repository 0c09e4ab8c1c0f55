// ExampleSet: poses of a rig's skeleton with the mesh the character should
// have in each.
#ifndef SKINFIT_MODEL_EXAMPLE_SET_H_
#define SKINFIT_MODEL_EXAMPLE_SET_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "model/pose.h"

namespace skinfit {

struct Example {
  std::string name;      // unique within the set
  Pose pose;             // local transforms of every skeleton joint
  double weight = 1.0;   // scales the example's residuals in the fit; > 0
  bool holdout = false;  // never used for fitting, only for evaluation
};

// E examples of a V-vertex rig. The targets of all examples are one 3E x V
// matrix: rows 3e..3e+2 are example e's world positions (the space `skinfit
// pose` writes), so that the fit reads each vertex's 3E numbers from one
// contiguous column. Training examples come first: examples [0, training)
// are used by the fit, [training, E) are held out.
struct ExampleSet {
  std::vector<Example> examples;
  Eigen::MatrixXd targets;  // 3E x V
  int training = 0;         // number of training examples

  int size() const { return static_cast<int>(examples.size()); }
  int vertex_count() const { return static_cast<int>(targets.cols()); }
  // Example e's 3 x V target positions.
  auto Target(int e) const { return targets.middleRows(3 * e, 3); }
  auto Target(int e) { return targets.middleRows(3 * e, 3); }
  // Indices of the training / held-out examples.
  std::vector<int> TrainingIndices() const;
  std::vector<int> HoldoutIndices() const;
};

}  // namespace skinfit

#endif  // SKINFIT_MODEL_EXAMPLE_SET_H_
