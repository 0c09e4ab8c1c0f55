// The pieces solver/rig_embed.cc and solver/rig_templates.cc share: the
// mesh's frame, ray casts against its triangles, the template's chains.
#ifndef SKINFIT_SOLVER_RIG_EMBED_INTERNAL_H_
#define SKINFIT_SOLVER_RIG_EMBED_INTERNAL_H_

#include <Eigen/Core>
#include <string>
#include <vector>

namespace skinfit::rig_internal {

// Which of the mesh's axes is lateral, up and front, each with a sign
// (lateral = up x front).
struct Frame {
  int axis[3] = {0, 1, 2};  // lateral, up, front
  int sign[3] = {1, 1, 1};
  std::string Name(int k) const;  // "+y"
};

// "+x" .. "-z" into axis and sign; false otherwise.
bool ParseAxis(const std::string& text, int* axis, int* sign);
// The frame with this up and front (the lateral made from them); false
// unless both parse and differ in axis.
bool ParseFrame(const std::string& up, const std::string& front, Frame* frame);
// The frame with lateral axis `lateral` and these up / front axes, signs.
Frame MakeFrame(int up_axis, int up_sign, int front_axis, int front_sign);

// Points in a frame: aligned = rows of R (x - origin), origin the box's
// centre laterally and in front, its bottom in up; normalized = aligned /
// the box's extents.
struct Aligned {
  Eigen::Matrix3d r;
  Eigen::Vector3d origin, extent;
  Eigen::Vector3d ToAligned(const Eigen::Vector3d& x) const { return r * (x - origin); }
  Eigen::Vector3d FromAligned(const Eigen::Vector3d& a) const { return origin + r.transpose() * a; }
  Eigen::Vector3d Normalize(const Eigen::Vector3d& a) const { return a.cwiseQuotient(extent); }
  Eigen::Vector3d Denormalize(const Eigen::Vector3d& n) const { return n.cwiseProduct(extent); }
};
Aligned Align(const Eigen::Matrix3Xd& points, const Frame& frame);

bool IsLeaf(const std::vector<int>& parents, int j);
// The first joint of j's chain: walking up from j while the parent has
// one child and is not the root.
int ChainStart(const std::vector<int>& parents, int j);
// The point of `points` within 35 degrees of `direction` from `start` (and
// with x of the sign `side`, unless 0) farthest along it, less half its
// distance from the line; `fallback` when none is.
Eigen::Vector3d FarthestInCone(const Eigen::Matrix3Xd& points, const Eigen::Vector3d& start,
                               const Eigen::Vector3d& direction, const Eigen::Vector3d& fallback, int side);

// The first height (aligned) at which a ray up the mirror plane from below
// the mesh at front coordinate z meets `mesh`, or NaN.
double SplitHeight(const Eigen::Matrix3Xd& positions, const Eigen::Matrix3Xi& triangles, const Aligned& al, double z);

}  // namespace skinfit::rig_internal

#endif  // SKINFIT_SOLVER_RIG_EMBED_INTERNAL_H_
