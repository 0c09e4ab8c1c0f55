// Targets whose topology differs from the rig's: welded seams (a DCC merges
// the vertices a glTF splits at UV and normal seams), reordered or split
// otherwise. Given the target topology's rest mesh (the manifest's
// "target_rest"), each rig vertex takes the target vertex whose rest position
// coincides with its own, so seam duplicates of the rig share one target
// position.
#ifndef SKINFIT_IO_TARGET_MAP_H_
#define SKINFIT_IO_TARGET_MAP_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "model/status.h"

namespace skinfit {

struct TargetMap {
  int target_vertices = 0;
  std::vector<int> rig_to_target;  // per rig vertex: its target vertex
  // Target vertices at one rest position (they must move together).
  std::vector<std::vector<int>> coincident;
  double tolerance = 0;

  // The rig's V positions from a target of the target topology (3 x
  // target_vertices). Errors (naming `name`) when coincident target vertices
  // do not move together: the match would be ambiguous.
  Status Apply(const Eigen::Matrix3Xd& target, const std::string& name, Eigen::Matrix3Xd* rig_positions) const;
};

// The distance within which a target vertex's rest position is the rig
// vertex's: 1e-5 of the rig's bounding-box diagonal (at least 2e-6, what a
// DCC's 6-decimal OBJ export keeps).
double TargetMatchTolerance(double diagonal);

// Matches rig rest positions to `target_rest` within `tolerance` (scene
// units). Errors name `name` and say which rig vertices found no target
// vertex, and how far the nearest is.
Status MakeTargetMap(const Eigen::Matrix3Xd& rig_rest, const Eigen::Matrix3Xd& target_rest, double tolerance,
                     const std::string& name, TargetMap* map);

}  // namespace skinfit

#endif  // SKINFIT_IO_TARGET_MAP_H_
