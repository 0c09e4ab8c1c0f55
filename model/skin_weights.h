// SkinWeights: a fixed number K of (joint, weight) influences per vertex.
#ifndef SKINFIT_MODEL_SKIN_WEIGHTS_H_
#define SKINFIT_MODEL_SKIN_WEIGHTS_H_

#include <Eigen/Core>
#include <vector>

#include "model/status.h"

namespace skinfit {

using MatrixXi = Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic>;

// K x V joint indices and weights. Column v holds vertex v's influences sorted
// by descending weight; unused slots have weight 0 and joint 0. Weights are
// >= 0 and each column sums to 1. Joint indices refer to Skeleton joints.
// K = 4 maps onto glTF JOINTS_0/WEIGHTS_0; K = 8 adds JOINTS_1/WEIGHTS_1.
struct SkinWeights {
  MatrixXi joints;          // K x V
  Eigen::MatrixXd weights;  // K x V

  int max_influences() const { return static_cast<int>(weights.rows()); }
  int vertex_count() const { return static_cast<int>(weights.cols()); }
  bool empty() const { return weights.size() == 0; }

  // Number of non-zero influences of vertex v.
  int InfluenceCount(int v) const;

  // Checks shapes, joint range [0, joint_count), non-negative finite weights
  // sorted by descending weight, and column sums within `tolerance` of 1.
  Status Validate(int joint_count, double tolerance = 1e-9) const;

  // Dense V x J matrix (a test oracle; never used on hot paths).
  Eigen::MatrixXd ToDense(int joint_count) const;

  // From a dense V x J matrix: keeps the K largest weights of each row (ties go
  // to the lower joint index), clamps negatives to 0 and renormalizes. A row
  // with no positive weight gets weight 1 on joint 0.
  static SkinWeights FromDense(const Eigen::MatrixXd& dense, int max_influences);
};

// Joint indices of another skeleton moved onto this one: joints(k, v) ->
// to[joints(k, v)] (`to` from JointsByName, model/skeleton.h; every index
// used must map to a joint).
void RemapJoints(const std::vector<int>& to, MatrixXi* joints);

// What normalizing raw input weights did, for the warnings of the reader.
struct WeightNormalizationStats {
  int rows_rescaled = 0;   // rows whose sum differed from 1 by more than 1e-6
  int zero_rows = 0;       // rows with no positive weight
  int rows_truncated = 0;  // rows with more than K non-zero influences
  double min_sum = 0;      // smallest raw row sum (before normalization)
  double max_sum = 0;      // largest raw row sum
};

// Builds SkinWeights from raw per-vertex slots (S x V joints and weights, as
// read from JOINTS_n/WEIGHTS_n): repeated joints in a row are merged, zero
// weights dropped, influences sorted, the K largest kept (K = max_influences)
// and the row divided by its sum. A row with no positive weight gets weight 1
// on its first slot's joint (what three.js does). Raw weights must be finite
// and >= 0 (callers reject the rest with a message naming the file).
SkinWeights NormalizeRawWeights(const MatrixXi& raw_joints, const Eigen::MatrixXd& raw_weights, int max_influences,
                                WeightNormalizationStats* stats);

}  // namespace skinfit

#endif  // SKINFIT_MODEL_SKIN_WEIGHTS_H_
