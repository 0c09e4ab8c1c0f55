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
    using Cell = std::array<long long, 3>;
    auto cell_of = [&](int v) {
      Cell c;
      for (int k = 0; k < 3; ++k) c[k] = static_cast<long long>(std::floor((x(k, v) - lo[k]) / size));
      return c;
    };
    std::vector<std::pair<Cell, int>> keyed;
    keyed.reserve(distinct.size());
    for (int v : distinct) keyed.push_back({cell_of(v), v});
    std::sort(keyed.begin(), keyed.end());
    const double tol2 = tolerance * tolerance;
    for (const auto& [c, v] : keyed) {
      for (long long dx = -1; dx <= 1; ++dx)
        for (long long dy = -1; dy <= 1; ++dy)
          for (long long dz = -1; dz <= 1; ++dz) {
            const Cell nc = {c[0] + dx, c[1] + dy, c[2] + dz};
            auto it = std::lower_bound(keyed.begin(), keyed.end(), std::make_pair(nc, -1));
            for (; it != keyed.end() && it->first == nc; ++it) {
              // Each pair once: from the lower index.
              if (it->second > v && (x.col(it->second) - x.col(v)).squaredNorm() <= tol2) Join(&parent, v, it->second);
            }
          }
    }
  }
  std::vector<int> rep(n);
  for (int v = 0; v < n; ++v) rep[v] = Root(&parent, v);
  return rep;
}

}  // namespace skinfit
