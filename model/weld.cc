#include "model/weld.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <tuple>

namespace skinfit {

namespace {

int Root(std::vector<int>* parent, int v) {
  while ((*parent)[v] != v) v = (*parent)[v] = (*parent)[(*parent)[v]];
  return v;
}

void Join(std::vector<int>* parent, int a, int b) {
  a = Root(parent, a);
  b = Root(parent, b);
  if (a == b) return;
  if (a < b) std::swap(a, b);
  (*parent)[a] = b;  // the lower index is the root
}

}  // namespace

PointGrid::PointGrid(const Eigen::Matrix3Xd& points, const std::vector<int>& which, double size,
                     const Eigen::Vector3d& origin)
    : size_(size), origin_(origin) {
  keyed_.reserve(which.size());
  for (int v : which) keyed_.push_back({CellOf(points.col(v)), v});
  std::sort(keyed_.begin(), keyed_.end());
}

PointGrid::Cell PointGrid::CellOf(const Eigen::Vector3d& p) const {
  constexpr double kLimit = 4503599627370496.0;  // 2^52
  Cell c;
  for (int k = 0; k < 3; ++k) {
    const double f = std::floor((p[k] - origin_[k]) / size_);
    c[k] = static_cast<long long>(std::clamp(f, -kLimit, kLimit));
  }
  return c;
}

std::vector<std::pair<PointGrid::Cell, int>>::const_iterator PointGrid::First(const Cell& c) const {
  return std::lower_bound(keyed_.begin(), keyed_.end(), std::make_pair(c, -1));
}

std::vector<int> WeldRepresentatives(const Eigen::Matrix3Xd& x, double tolerance) {
  const int n = static_cast<int>(x.cols());
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  // 1. Identical points, by sorting on the coordinates.
  std::vector<int> order;
  order.reserve(n);
  for (int v = 0; v < n; ++v)
    if (x.col(v).allFinite()) order.push_back(v);
  auto less = [&](int a, int b) {
    return std::make_tuple(x(0, a), x(1, a), x(2, a), a) < std::make_tuple(x(0, b), x(1, b), x(2, b), b);
  };
  std::sort(order.begin(), order.end(), less);
  std::vector<int> distinct;
  for (size_t i = 0; i < order.size(); ++i) {
    if (i > 0 && x.col(order[i]) == x.col(order[i - 1])) {
      Join(&parent, order[i], order[i - 1]);
    } else {
      distinct.push_back(order[i]);
    }
  }
  if (tolerance > 0 && distinct.size() > 1) {
    // 2. Distinct points within the tolerance, on a grid of cells of that
    // size anchored at the box's corner (so cell numbers stay small).
    Eigen::Vector3d lo = x.col(distinct[0]), hi = lo;
    for (int v : distinct) {
      lo = lo.cwiseMin(x.col(v));
      hi = hi.cwiseMax(x.col(v));
    }
    // A cell no smaller than 1e-12 of the extent keeps the numbers in range.
    const double size = std::max(tolerance, 1e-12 * (hi - lo).maxCoeff());
    const PointGrid grid(x, distinct, size, lo);
    const double tol2 = tolerance * tolerance;
    for (int v : distinct) {
      grid.ForNeighbours(x.col(v), [&](int u) {
        // Each pair once: from the lower index.
        if (u > v && (x.col(u) - x.col(v)).squaredNorm() <= tol2) Join(&parent, v, u);
      });
    }
  }
  std::vector<int> rep(n);
  for (int v = 0; v < n; ++v) rep[v] = Root(&parent, v);
  return rep;
}

}  // namespace skinfit
