// The decomposition's pieces that its two files share (solver/decompose.cc,
// solver/decompose_init.cc): the start and the rigid motions of vertex
// clusters. Internal to the solver; the API is solver/decompose.h.
#ifndef SKINFIT_SOLVER_DECOMPOSE_INTERNAL_H_
#define SKINFIT_SOLVER_DECOMPOSE_INTERNAL_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "model/mesh.h"
#include "model/status.h"
#include "solver/decompose.h"

namespace skinfit {
namespace decompose_internal {

using skinfit::BoneMotion;

// The start on the first `frames` of `targets` (the training frames): bone
// centres (rest centroids of the clusters) and those frames' bone motions.
Status StartBones(const Mesh& rest, const std::vector<Eigen::Matrix3Xd>& targets, int frames,
                  const DecomposeOptions& options, std::vector<Eigen::Vector3d>* centres, BoneMotion* motion);

// Each bone's rigid motion from rest to the first motion->size() frames of
// `targets` over its `members` (unweighted Procrustes); a bone with fewer
// than three members keeps its motion.
void ClusterMotion(const Eigen::Matrix3Xd& rest, const std::vector<Eigen::Matrix3Xd>& targets,
                   const std::vector<std::vector<int>>& members, int threads, BoneMotion* motion);

// The `count` vertices nearest `seed` at rest (the seed first; ties to the
// lower index).
std::vector<int> NearestVertices(const Eigen::Matrix3Xd& rest, int seed, int count);

}  // namespace decompose_internal

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_DECOMPOSE_INTERNAL_H_
