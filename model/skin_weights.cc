#include "model/skin_weights.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

namespace skinfit {

namespace {

// Sorts influences by descending weight (ties: lower joint first), keeps the
// first k and writes them, normalized, into column v.
void StoreSorted(std::vector<std::pair<int, double>>* inf, int k, int v, SkinWeights* out) {
  std::sort(inf->begin(), inf->end(), [](const auto& a, const auto& b) {
    if (a.second != b.second) return a.second > b.second;
    return a.first < b.first;
  });
  const int n = std::min<int>(k, static_cast<int>(inf->size()));
  double sum = 0;
  for (int s = 0; s < n; ++s) sum += (*inf)[s].second;
  for (int s = 0; s < k; ++s) {
    if (s < n) {
      out->joints(s, v) = (*inf)[s].first;
      out->weights(s, v) = (*inf)[s].second / sum;
    } else {
      out->joints(s, v) = 0;
      out->weights(s, v) = 0;
    }
  }
}

}  // namespace

int SkinWeights::InfluenceCount(int v) const {
  int n = 0;
  for (int s = 0; s < max_influences(); ++s) n += weights(s, v) > 0 ? 1 : 0;
  return n;
}

Status SkinWeights::Validate(int joint_count, double tolerance) const {
  if (joints.rows() != weights.rows() || joints.cols() != weights.cols()) {
    return Status::BadInput("skin weights: joint and weight arrays differ in shape");
  }
  for (int v = 0; v < vertex_count(); ++v) {
    double sum = 0;
    for (int s = 0; s < max_influences(); ++s) {
      const double w = weights(s, v);
      const int j = joints(s, v);
      if (!std::isfinite(w) || w < 0) {
        return Status::BadInput("vertex " + std::to_string(v) + " has an invalid weight");
      }
      if (j < 0 || j >= joint_count) {
        return Status::BadInput("vertex " + std::to_string(v) + " refers to joint " + std::to_string(j) + " of " +
                                std::to_string(joint_count));
      }
      if (s > 0 && w > weights(s - 1, v)) {
        return Status::BadInput("vertex " + std::to_string(v) + " has influences out of order");
      }
      sum += w;
    }
    if (std::abs(sum - 1.0) > tolerance) {
      return Status::BadInput("vertex " + std::to_string(v) + " has weights summing to " + std::to_string(sum));
    }
  }
  return Status::Ok();
}

Eigen::MatrixXd SkinWeights::ToDense(int joint_count) const {
  Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(vertex_count(), joint_count);
  for (int v = 0; v < vertex_count(); ++v) {
    for (int s = 0; s < max_influences(); ++s) {
      dense(v, joints(s, v)) += weights(s, v);
    }
  }
  return dense;
}

SkinWeights SkinWeights::FromDense(const Eigen::MatrixXd& dense, int max_influences) {
  SkinWeights out;
  const int v_count = static_cast<int>(dense.rows());
  out.joints.setZero(max_influences, v_count);
  out.weights.setZero(max_influences, v_count);
  std::vector<std::pair<int, double>> inf;
  for (int v = 0; v < v_count; ++v) {
    inf.clear();
    for (int j = 0; j < dense.cols(); ++j) {
      if (dense(v, j) > 0) inf.emplace_back(j, dense(v, j));
    }
    if (inf.empty()) inf.emplace_back(0, 1.0);
    StoreSorted(&inf, max_influences, v, &out);
  }
  return out;
}

SkinWeights NormalizeRawWeights(const MatrixXi& raw_joints, const Eigen::MatrixXd& raw_weights, int max_influences,
                                WeightNormalizationStats* stats) {
  SkinWeights out;
  const int v_count = static_cast<int>(raw_weights.cols());
  const int slots = static_cast<int>(raw_weights.rows());
  out.joints.setZero(max_influences, v_count);
  out.weights.setZero(max_influences, v_count);
  WeightNormalizationStats st;
  st.min_sum = v_count ? std::numeric_limits<double>::infinity() : 0;
  st.max_sum = v_count ? -std::numeric_limits<double>::infinity() : 0;
  std::vector<std::pair<int, double>> inf;
  for (int v = 0; v < v_count; ++v) {
    inf.clear();
    double sum = 0;
    for (int s = 0; s < slots; ++s) {
      const double w = raw_weights(s, v);
      sum += w;
      if (!(w > 0)) continue;
      const int j = raw_joints(s, v);
      auto it = std::find_if(inf.begin(), inf.end(), [j](const auto& p) { return p.first == j; });
      if (it != inf.end()) {
        it->second += w;
      } else {
        inf.emplace_back(j, w);
      }
    }
    st.min_sum = std::min(st.min_sum, sum);
    st.max_sum = std::max(st.max_sum, sum);
    if (inf.empty()) {
      ++st.zero_rows;
      inf.emplace_back(slots > 0 ? raw_joints(0, v) : 0, 1.0);
    } else if (std::abs(sum - 1.0) > 1e-6) {
      ++st.rows_rescaled;
    }
    if (static_cast<int>(inf.size()) > max_influences) ++st.rows_truncated;
    StoreSorted(&inf, max_influences, v, &out);
  }
  if (stats) *stats = st;
  return out;
}

void RemapJoints(const std::vector<int>& to, MatrixXi* joints) {
  for (int v = 0; v < joints->cols(); ++v)
    for (int k = 0; k < joints->rows(); ++k) (*joints)(k, v) = to[(*joints)(k, v)];
}

}  // namespace skinfit
