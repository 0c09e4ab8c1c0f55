#include "solver/evaluation.h"

#include <cmath>
#include <limits>

#include "solver/parallel.h"

namespace skinfit {

Status Evaluate(const Rig& rig, const ExampleSet& ex, const std::vector<int>& which, Deformer deformer, int threads,
                ErrorMetrics* metrics) {
  ErrorMetrics m;
  const int v_count = rig.mesh.vertex_count();
  if (!rig.has_weights()) return Status::BadInput("the rig has no weights to evaluate");
  if (Status valid = rig.Validate(); !valid.ok()) return valid.WithPrefix("rig");
  if (deformer == Deformer::kMwe && rig.mwe.vertex_count() != v_count) {
    return Status::BadInput("the rig has no multi-weight coefficients to evaluate");
  }
  if (ex.vertex_count() != v_count) {
    return Status::BadInput("examples have " + std::to_string(ex.vertex_count()) + " vertices, the rig has " +
                            std::to_string(v_count));
  }
  for (int e : which) {
    if (e < 0 || e >= ex.size()) return Status::BadInput("example index out of range");
    if (static_cast<int>(ex.examples[e].pose.local.size()) > rig.skeleton.size()) {
      return Status::BadInput("example '" + ex.examples[e].name + "' has a pose for another skeleton");
    }
  }
  m.examples = static_cast<int>(which.size());
  m.vertices = v_count;
  m.diagonal = rig.mesh.BoundingBoxDiagonal();
  m.per_vertex_rmse = Eigen::VectorXd::Zero(v_count);
  if (which.empty()) {
    *metrics = m;
    return Status::Ok();
  }
  const int n = m.examples;
  // Per example: squared errors per vertex (kept to sum in a fixed order).
  Eigen::MatrixXd sq(v_count, n);
  std::vector<double> ex_max(n, 0.0);
  std::vector<int> ex_argmax(n, -1);
  ParallelFor(n, 1, threads, [&](int i0, int i1) {
    for (int i = i0; i < i1; ++i) {
      const int e = which[i];
      const Eigen::Matrix3Xd got = Deform(rig, ex.examples[e].pose, deformer);
      for (int v = 0; v < v_count; ++v) {
        const double d2 = (got.col(v) - ex.targets.block<3, 1>(3 * e, v)).squaredNorm();
        sq(v, i) = d2;
        if (d2 > ex_max[i]) {
          ex_max[i] = d2;
          ex_argmax[i] = v;
        }
      }
    }
  });
  const double total = sq.sum();
  m.sum_squared_error = total;
  m.rmse = std::sqrt(total / (static_cast<double>(n) * v_count));
  m.erms = m.diagonal > 0 ? 1000 * std::sqrt(total) / (std::sqrt(3.0 * n * v_count) * m.diagonal) : 0;
  for (int i = 0; i < n; ++i) {
    m.per_example_rmse.push_back(std::sqrt(sq.col(i).sum() / v_count));
    if (ex_argmax[i] >= 0 && std::sqrt(ex_max[i]) > m.max_error) {
      m.max_error = std::sqrt(ex_max[i]);
      m.max_example = which[i];
      m.max_vertex = ex_argmax[i];
    }
  }
  m.max_error_relative = m.diagonal > 0 ? m.max_error / m.diagonal : 0;
  m.per_vertex_rmse = (sq.rowwise().sum() / n).array().sqrt();
  // Distortion: against the deviation of the targets from their mean shape.
  Eigen::Matrix3Xd mean = Eigen::Matrix3Xd::Zero(3, v_count);
  for (int e : which) mean += ex.Target(e);
  mean /= n;
  double dev = 0;
  for (int e : which) dev += (ex.Target(e) - mean).squaredNorm();
  if (!(dev > 0)) {
    // One example (or all alike): their mean is themselves; measure against
    // the motion away from the rest mesh instead.
    dev = 0;
    for (int e : which) dev += (ex.Target(e) - rig.mesh.positions).squaredNorm();
  }
  m.distortion_percent = dev > 0 ? 100 * std::sqrt(total / dev) : std::numeric_limits<double>::quiet_NaN();
  *metrics = std::move(m);
  return Status::Ok();
}

Status SquaredError(const Rig& rig, const ExampleSet& ex, const std::vector<int>& which, Deformer deformer,
                    int threads, double* sum_squared_error) {
  const int v_count = rig.mesh.vertex_count();
  if (!rig.has_weights()) return Status::BadInput("the rig has no weights to evaluate");
  if (deformer == Deformer::kMwe && rig.mwe.vertex_count() != v_count) {
    return Status::BadInput("the rig has no multi-weight coefficients to evaluate");
  }
  if (ex.vertex_count() != v_count) return Status::BadInput("examples and rig differ in vertex count");
  for (int e : which) {
    if (e < 0 || e >= ex.size()) return Status::BadInput("example index out of range");
    if (static_cast<int>(ex.examples[e].pose.local.size()) > rig.skeleton.size()) {
      return Status::BadInput("example '" + ex.examples[e].name + "' has a pose for another skeleton");
    }
  }
  const int n = static_cast<int>(which.size());
  std::vector<double> per_example(n, 0.0);
  ParallelFor(n, 1, threads, [&](int i0, int i1) {
    for (int i = i0; i < i1; ++i) {
      const int e = which[i];
      per_example[i] = (Deform(rig, ex.examples[e].pose, deformer) - ex.Target(e)).squaredNorm();
    }
  });
  double total = 0;
  for (double x : per_example) total += x;
  *sum_squared_error = total;
  return Status::Ok();
}

Status EvaluateSets(const Rig& rig, const ExampleSet& ex, Deformer deformer, int threads, SetMetrics* metrics) {
  Status s = Evaluate(rig, ex, ex.TrainingIndices(), deformer, threads, &metrics->training);
  if (s.ok()) s = Evaluate(rig, ex, ex.HoldoutIndices(), deformer, threads, &metrics->holdout);
  return s;
}

Status EvaluateRig(const Rig& rig, const ExampleSet& ex, int threads, RigMetrics* metrics) {
  RigMetrics m;
  Status s = EvaluateSets(rig, ex, Deformer::kLbs, threads, &m.lbs);
  m.has_mwe = !rig.mwe.empty();
  if (s.ok() && m.has_mwe) s = EvaluateSets(rig, ex, Deformer::kMwe, threads, &m.mwe);
  if (s.ok()) *metrics = std::move(m);
  return s;
}

}  // namespace skinfit
