#include "model/weld.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>

namespace skinfit {
namespace {

Eigen::Matrix3Xd Points(std::initializer_list<Eigen::Vector3d> ps) {
  Eigen::Matrix3Xd x(3, ps.size());
  int i = 0;
  for (const Eigen::Vector3d& p : ps) x.col(i++) = p;
  return x;
}

// Two points within the tolerance on either side of a grid cell's boundary
// (the grid is anchored at the box's corner, cells of the tolerance's size).
TEST(WeldTest, JoinsPointsAcrossACellBoundary) {
  const double tol = 0.1;
  const Eigen::Matrix3Xd x = Points({{0, 0, 0}, {0.1999, 0, 0}, {0.2001, 0, 0}, {1, 1, 1}});
  const std::vector<int> rep = WeldRepresentatives(x, tol);
  EXPECT_EQ(rep[1], 1);
  EXPECT_EQ(rep[2], 1);  // 0.0002 apart, in cells 1 and 2
  EXPECT_EQ(rep[0], 0);  // 0.1999 from point 1: beyond the tolerance
  EXPECT_EQ(rep[3], 3);
  // Every direction of the 27 cells, on a diagonal too.
  const Eigen::Matrix3Xd d = Points({{0, 0, 0}, {0.29995, 0.29995, 0.29995}, {0.30005, 0.30005, 0.30005}});
  EXPECT_EQ(WeldRepresentatives(d, tol)[2], 1);
}

TEST(WeldTest, JoinsTransitivelyToTheLowestIndex) {
  const Eigen::Matrix3Xd x = Points({{5, 0, 0}, {0.08, 0, 0}, {0, 0, 0}, {0.16, 0, 0}});
  const std::vector<int> rep = WeldRepresentatives(x, 0.1);
  EXPECT_EQ(rep, (std::vector<int>{0, 1, 1, 1}));  // 2 - 1 - 3 chained, 0.16 apart end to end
}

TEST(WeldTest, ZeroToleranceJoinsIdenticalPointsOnly) {
  const Eigen::Matrix3Xd x = Points({{1, 2, 3}, {1, 2, 3 + 1e-15}, {1, 2, 3}});
  EXPECT_EQ(WeldRepresentatives(x, 0), (std::vector<int>{0, 1, 0}));
}

// Many copies of one position (a seam of a thousand faces) and far-off
// coordinates with a tiny tolerance: no overflow of the cell numbers, every
// copy joined.
TEST(WeldTest, ManyCopiesAndLargeCoordinates) {
  Eigen::Matrix3Xd x(3, 2001);
  for (int i = 0; i < 1000; ++i) x.col(i) = Eigen::Vector3d(1e12, -1e12, 3);
  for (int i = 1000; i < 2000; ++i) x.col(i) = Eigen::Vector3d(1e12 + 1e-3, -1e12, 3);
  x.col(2000) = Eigen::Vector3d(-1e12, 1e12, 0);
  const std::vector<int> rep = WeldRepresentatives(x, 1e-9);
  for (int i = 0; i < 1000; ++i) EXPECT_EQ(rep[i], 0);
  for (int i = 1000; i < 2000; ++i) EXPECT_EQ(rep[i], 1000);
  EXPECT_EQ(rep[2000], 2000);
}

TEST(WeldTest, NonFinitePointsAreNeverJoined) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Eigen::Matrix3Xd x = Points({{nan, 0, 0}, {nan, 0, 0}, {0, 0, 0}});
  EXPECT_EQ(WeldRepresentatives(x, 0.1), (std::vector<int>{0, 1, 2}));
}

// The grid's neighbours hold every point within its cell size of a query,
// against a brute-force search, wherever the query lies (outside the grid,
// on cell boundaries, far away).
TEST(PointGridTest, NeighboursHoldEveryPointWithinTheCellSize) {
  std::srand(5);
  Eigen::Matrix3Xd x = Eigen::Matrix3Xd::Random(3, 400);
  x.col(7) = Eigen::Vector3d(0.2, 0.2, 0.2);  // on cell boundaries of 0.2 from -1
  std::vector<int> all(400);
  for (int i = 0; i < 400; ++i) all[i] = i;
  const double size = 0.2;
  const PointGrid grid(x, all, size, Eigen::Vector3d::Constant(-1));
  Eigen::Matrix3Xd queries = 1.2 * Eigen::Matrix3Xd::Random(3, 300);
  queries.col(0) = x.col(7) + Eigen::Vector3d(size, 0, 0);
  int found_total = 0;
  for (int q = 0; q < queries.cols(); ++q) {
    std::vector<int> visited;
    grid.ForNeighbours(queries.col(q), [&](int v) { visited.push_back(v); });
    for (int v = 0; v < 400; ++v) {
      if ((x.col(v) - queries.col(q)).norm() > size) continue;
      EXPECT_NE(std::find(visited.begin(), visited.end(), v), visited.end()) << "query " << q << ", point " << v;
      ++found_total;
    }
  }
  EXPECT_GT(found_total, 200);  // the check saw many points near the queries
  int far = 0;
  grid.ForNeighbours(Eigen::Vector3d(1e300, -1e300, 0), [&](int) { ++far; });
  EXPECT_EQ(far, 0);
}

}  // namespace
}  // namespace skinfit
