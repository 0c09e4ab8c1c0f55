// How close a rig's skin comes to examples: the metrics of docs/architecture.md ("Metrics"), by a
// standard FK + LBS evaluation (or DQS, for comparison).
#ifndef SKINFIT_SOLVER_EVALUATION_H_
#define SKINFIT_SOLVER_EVALUATION_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "model/deformer.h"
#include "model/example_set.h"
#include "model/rig.h"
#include "model/status.h"

namespace skinfit {

// With targets A and evaluated positions Â over E examples and V vertices,
// and d the diagonal of the rest mesh's bounding box:
struct ErrorMetrics {
  int examples = 0;
  int vertices = 0;
  double diagonal = 0;            // d
  double rmse = 0;                // sqrt(sum ||a - â||^2 / (E V)), scene units
  double erms = 0;                // 1000 ||A - Â||_F / (sqrt(3 E V) d)
  double max_error = 0;           // largest ||a - â||
  double max_error_relative = 0;  // max_error / d
  int max_example = -1;           // index into ExampleSet::examples
  int max_vertex = -1;
  // 100 ||A - Â||_F / ||A - mean_e(A)||_F (Karni & Gotsman); when the
  // examples do not differ (a single example), 100 ||A - Â||_F / ||A - R||_F
  // with R the rest mesh; NaN when they do not move from it either.
  double distortion_percent = 0;
  double sum_squared_error = 0;          // sum ||a - â||^2 (pools errors across validation folds)
  std::vector<double> per_example_rmse;  // one per evaluated example, in order
  Eigen::VectorXd per_vertex_rmse;       // V: RMS over the evaluated examples
};

// Evaluates rig (its skeleton, rest mesh and weights) at the poses of the
// listed examples and compares with their targets. `threads` as in
// FitOptions; results do not depend on it. An empty list gives zero metrics.
Status Evaluate(const Rig& rig, const ExampleSet& examples, const std::vector<int>& which, Deformer deformer,
                int threads, ErrorMetrics* metrics);

// Only the sum of squared errors, sum ||a - â||^2 over the listed examples
// and every vertex (Evaluate's sum_squared_error up to rounding), at the
// cost of deforming the mesh: what choosing an option by validation needs.
// `threads` as in FitOptions; results do not depend on it.
Status SquaredError(const Rig& rig, const ExampleSet& examples, const std::vector<int>& which, Deformer deformer,
                    int threads, double* sum_squared_error);

// The metrics of one deformer on the training and on the held-out examples.
struct SetMetrics {
  ErrorMetrics training;
  ErrorMetrics holdout;
};

// What a fitted rig scores: LBS always, MWE when the rig has coefficients.
struct RigMetrics {
  SetMetrics lbs;
  bool has_mwe = false;
  SetMetrics mwe;
};

// Evaluate() on examples.TrainingIndices() and examples.HoldoutIndices().
Status EvaluateSets(const Rig& rig, const ExampleSet& examples, Deformer deformer, int threads, SetMetrics* metrics);

// EvaluateSets() with LBS, and with MWE when rig.mwe is not empty: what `fit`
// reports for the rig it wrote and what `eval` reports for a rig it reads.
Status EvaluateRig(const Rig& rig, const ExampleSet& examples, int threads, RigMetrics* metrics);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_EVALUATION_H_
