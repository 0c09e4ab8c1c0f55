// How close a rig's skin comes to examples: the metrics of DESIGN.md, by a
// standard FK + LBS evaluation (or DQS, for comparison).
#ifndef SKINFIT_SOLVER_EVALUATION_H_
#define SKINFIT_SOLVER_EVALUATION_H_

#include <string>
#include <vector>

#include <Eigen/Core>

#include "model/example_set.h"
#include "model/rig.h"
#include "model/status.h"

namespace skinfit {

// With targets A and evaluated positions Â over E examples and V vertices,
// and d the diagonal of the rest mesh's bounding box:
struct ErrorMetrics {
  int examples = 0;
  int vertices = 0;
  double diagonal = 0;       // d
  double rmse = 0;           // sqrt(sum ||a - â||^2 / (E V)), scene units
  double erms = 0;           // 1000 ||A - Â||_F / (sqrt(3 E V) d)
  double max_error = 0;      // largest ||a - â||
  double max_error_relative = 0;  // max_error / d
  int max_example = -1;      // index into ExampleSet::examples
  int max_vertex = -1;
  // 100 ||A - Â||_F / ||A - mean_e(A)||_F (Karni & Gotsman); NaN when the
  // examples do not differ (e.g. a single example).
  double distortion_percent = 0;
  std::vector<double> per_example_rmse;  // one per evaluated example, in order
  Eigen::VectorXd per_vertex_rmse;       // V: RMS over the evaluated examples
};

// kMwe uses the rig's multi-weight coefficients (rig.mwe).
enum class Deformer { kLbs, kDqs, kMwe };

// Evaluates rig (its skeleton, rest mesh and weights) at the poses of the
// listed examples and compares with their targets. `threads` as in
// FitOptions; results do not depend on it. An empty list gives zero metrics.
Status Evaluate(const Rig& rig, const ExampleSet& examples, const std::vector<int>& which, Deformer deformer,
                int threads, ErrorMetrics* metrics);

// The positions the rig's skin gives for example e (3 x V, world space).
Eigen::Matrix3Xd Deform(const Rig& rig, const Pose& pose, Deformer deformer);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_EVALUATION_H_
