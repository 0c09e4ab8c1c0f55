// Welding: which points of a point set coincide within a tolerance, and the
// grid of cells that finds the points near a point. One rule for every place
// that welds (the weight fit's seams, bind's welded mesh, the welded-target
// hint) and one grid for every place that looks up neighbours (the weld, the
// map of targets of another topology through their rest mesh).
#ifndef SKINFIT_MODEL_WELD_H_
#define SKINFIT_MODEL_WELD_H_

#include <Eigen/Core>
#include <array>
#include <utility>
#include <vector>

namespace skinfit {

// Points bucketed on a grid of cubic cells of one size, anchored at a
// corner: the points within that size of any point p lie in the 27 cells
// around p's. Cell numbers are clamped to +-2^52, so a point far outside
// the grid finds nothing rather than overflowing.
class PointGrid {
 public:
  using Cell = std::array<long long, 3>;

  // The points `which` of `points` (finite ones), on cells of `size` > 0
  // whose corner is `origin`.
  PointGrid(const Eigen::Matrix3Xd& points, const std::vector<int>& which, double size,
            const Eigen::Vector3d& origin);

  Cell CellOf(const Eigen::Vector3d& p) const;

  // Calls visit(index) for every point of the grid in the 27 cells around
  // p's cell, cell by cell in lexicographic order, points in index order.
  template <typename Visit>
  void ForNeighbours(const Eigen::Vector3d& p, Visit visit) const {
    const Cell c = CellOf(p);
    for (long long dx = -1; dx <= 1; ++dx)
      for (long long dy = -1; dy <= 1; ++dy)
        for (long long dz = -1; dz <= 1; ++dz) {
          const Cell nc = {c[0] + dx, c[1] + dy, c[2] + dz};
          for (auto it = First(nc); it != keyed_.end() && it->first == nc; ++it) visit(it->second);
        }
  }

 private:
  std::vector<std::pair<Cell, int>>::const_iterator First(const Cell& c) const;

  double size_;
  Eigen::Vector3d origin_;
  std::vector<std::pair<Cell, int>> keyed_;  // sorted by cell, then index
};

// Per point, the representative of its weld group: the lowest index among
// the points it is joined to, where two points within `tolerance`
// (Euclidean) are joined, transitively. tolerance <= 0 joins only identical
// points. Points within the tolerance are found on a grid of cells of that
// size, searching the 27 cells around each point, so two points on either
// side of a cell boundary are joined too. Cost O(V log V) plus the pairs
// within one cell's reach; identical points are merged before that, so a
// seam of many copies of one position costs no more than one copy.
// Non-finite points are never joined.
std::vector<int> WeldRepresentatives(const Eigen::Matrix3Xd& points, double tolerance);

}  // namespace skinfit

#endif  // SKINFIT_MODEL_WELD_H_
