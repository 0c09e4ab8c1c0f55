#include "io/target_map.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <sstream>
#include <tuple>

#include "model/weld.h"

namespace skinfit {

namespace {

std::string Point(const Eigen::Vector3d& p) {
  std::ostringstream s;
  s << "(" << p.x() << ", " << p.y() << ", " << p.z() << ")";
  return s.str();
}

}  // namespace

double TargetMatchTolerance(double diagonal) { return std::max(1e-5 * diagonal, 2e-6); }

Status MakeTargetMap(const Eigen::Matrix3Xd& rig_rest, const Eigen::Matrix3Xd& target_rest, double tolerance,
                     const std::string& name, TargetMap* out) {
  TargetMap map;
  map.tolerance = tolerance;
  map.target_vertices = static_cast<int>(target_rest.cols());
  if (!(tolerance > 0) || !target_rest.allFinite()) return Status::BadInput(name + ": positions are not finite");
  std::vector<int> all(target_rest.cols());
  std::iota(all.begin(), all.end(), 0);
  const Eigen::Vector3d origin = target_rest.cols() > 0 ? Eigen::Vector3d(target_rest.rowwise().minCoeff())
                                                        : Eigen::Vector3d::Zero();
  const PointGrid grid(target_rest, all, tolerance, origin);
  // Target vertices within the tolerance of `p`, nearest first.
  auto near = [&](const Eigen::Vector3d& p, std::vector<int>* found) {
    found->clear();
    std::vector<std::pair<double, int>> hits;
    grid.ForNeighbours(p, [&](int t) {
      const double d = (target_rest.col(t) - p).norm();
      if (d <= tolerance) hits.emplace_back(d, t);
    });
    std::sort(hits.begin(), hits.end());
    for (const auto& h : hits) found->push_back(h.second);
  };
  map.rig_to_target.assign(rig_rest.cols(), -1);
  std::vector<int> found, missing;
  std::map<int, int> group_of;  // target vertex -> its coincident group
  for (int v = 0; v < rig_rest.cols(); ++v) {
    near(rig_rest.col(v), &found);
    if (found.empty()) {
      missing.push_back(v);
      continue;
    }
    map.rig_to_target[v] = found[0];
    if (found.size() > 1 && !group_of.count(found[0])) {
      for (int t : found) group_of[t] = static_cast<int>(map.coincident.size());
      map.coincident.push_back(found);
    }
  }
  if (!missing.empty()) {
    const int v = missing[0];
    double nearest = INFINITY;
    for (int t = 0; t < target_rest.cols(); ++t)
      nearest = std::min(nearest, (target_rest.col(t) - rig_rest.col(v)).norm());
    return Status::BadInput(name + ": " + std::to_string(missing.size()) + " of the rig's " +
                            std::to_string(rig_rest.cols()) + " rest vertices have no vertex within " +
                            std::to_string(tolerance) + " in it (the first: vertex " + std::to_string(v) + " at " +
                            Point(rig_rest.col(v)) + ", the nearest " + std::to_string(nearest) +
                            " away): is it the rest mesh of the targets' topology, in the rig's space?");
  }
  *out = std::move(map);
  return Status::Ok();
}

Status TargetMap::Apply(const Eigen::Matrix3Xd& target, const std::string& name,
                        Eigen::Matrix3Xd* rig_positions) const {
  if (target.cols() != target_vertices) {
    return Status::BadInput(name + ": has " + std::to_string(target.cols()) + " vertices, the target rest mesh has " +
                            std::to_string(target_vertices) +
                            ": every target must have the rest mesh's vertices (an exporter that splits vertices "
                            "where normals differ writes another mesh for every pose: export without normals)");
  }
  for (const std::vector<int>& group : coincident) {
    for (size_t i = 1; i < group.size(); ++i) {
      const double d = (target.col(group[i]) - target.col(group[0])).norm();
      if (d > 10 * tolerance) {
        return Status::BadInput(name + ": vertices " + std::to_string(group[0]) + " and " + std::to_string(group[i]) +
                                " share a rest position but are " + std::to_string(d) +
                                " apart here, so which rig vertex follows which is ambiguous: weld them in the "
                                "target rest mesh and the targets alike");
      }
    }
  }
  rig_positions->resize(3, static_cast<int>(rig_to_target.size()));
  for (size_t v = 0; v < rig_to_target.size(); ++v) rig_positions->col(v) = target.col(rig_to_target[v]);
  return Status::Ok();
}

}  // namespace skinfit
