// Welding: which points of a point set coincide within a tolerance. One
// rule for every place that welds (the weight fit's seams, bind's welded
// mesh, the welded-target hint).
#ifndef SKINFIT_MODEL_WELD_H_
#define SKINFIT_MODEL_WELD_H_

#include <Eigen/Core>
#include <vector>

namespace skinfit {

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
