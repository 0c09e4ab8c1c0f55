#include "io/correspondence.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <vector>

namespace skinfit {

std::vector<std::pair<int, int>> MeshEdges(const Eigen::Matrix3Xi& triangles) {
  std::vector<std::pair<int, int>> edges;
  edges.reserve(3 * static_cast<size_t>(triangles.cols()));
  for (Eigen::Index t = 0; t < triangles.cols(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const int a = triangles(k, t), b = triangles((k + 1) % 3, t);
      if (a != b) edges.emplace_back(std::min(a, b), std::max(a, b));
    }
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  return edges;
}

Correspondence MeasureCorrespondence(const std::vector<std::pair<int, int>>& edges, const Eigen::Matrix3Xd& reference,
                                     const Eigen::Matrix3Xd& target, double diagonal) {
  Correspondence c;
  const double slack = 0.01 * diagonal;
  for (const auto& [a, b] : edges) {
    const double rest = (reference.col(a) - reference.col(b)).norm();
    if (!(rest > 0)) continue;  // coincident (seam) vertices joined by no length
    ++c.edges;
    const double now = (target.col(a) - target.col(b)).norm();
    if (std::abs(now - rest) > 2 * rest + slack) ++c.torn;
  }
  return c;
}

std::string CorrespondenceFinding(const Correspondence& c, const Eigen::Matrix3Xd& reference,
                                  const Eigen::Matrix3Xd& target) {
  const Eigen::Index v_count = reference.cols();
  const Eigen::Index n = std::min<Eigen::Index>(v_count, 256);
  long long self = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Index v = i * v_count / n;
    Eigen::Index nearest = 0;
    (reference.colwise() - target.col(v)).colwise().squaredNorm().minCoeff(&nearest);
    // A coincident copy of v (a seam duplicate) counts as v.
    if (nearest == v || (reference.col(nearest) - reference.col(v)).squaredNorm() == 0) ++self;
  }
  std::ostringstream o;
  o.precision(3);
  o << 100.0 * c.torn_fraction() << "% of its " << c.edges
    << " edges change length more than threefold, and the nearest posed vertex of target vertex i is vertex i for "
    << (n > 0 ? 100.0 * static_cast<double>(self) / static_cast<double>(n) : 0.0) << "% of " << n
    << " sampled vertices";
  return o.str();
}

}  // namespace skinfit
