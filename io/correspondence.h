// Whether a target is the rig's mesh vertex for vertex: a target of the same
// vertex count in another order (a DCC's own numbering, a shuffled export)
// or of another mesh fits to a wrong rig with no other sign. The test is
// on edges: along the rig's triangle edges, a pose of the same mesh keeps
// each edge's length within a small factor (skinning, sculpts, smoothing and
// simulation all do); a target in another order joins unrelated vertices.
#ifndef SKINFIT_IO_CORRESPONDENCE_H_
#define SKINFIT_IO_CORRESPONDENCE_H_

#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

#include "model/mesh.h"

namespace skinfit {

struct Correspondence {
  long long edges = 0;        // distinct triangle edges of the rig with some length
  long long torn = 0;         // of them, the edges whose length the target changes by more than
                              // twice their own plus 1% of the diagonal
  double torn_fraction() const { return edges > 0 ? static_cast<double>(torn) / static_cast<double>(edges) : 0; }
};

// A target is refused when more than this fraction of the edges tear (a
// region a sculpt moves by 20% of the diagonal tears along its border
// only; a shuffled order tears nearly all).
constexpr double kMaxTornFraction = 0.25;

// The distinct edges (a < b) of triangles.
std::vector<std::pair<int, int>> MeshEdges(const Eigen::Matrix3Xi& triangles);

// The torn edges of `target` against `reference` (the rig's mesh posed as
// the example says, or its rest), both 3 x V, along `edges` (MeshEdges of
// the rig's triangles). `diagonal`: the reference's size.
Correspondence MeasureCorrespondence(const std::vector<std::pair<int, int>>& edges, const Eigen::Matrix3Xd& reference,
                                     const Eigen::Matrix3Xd& target, double diagonal);

// What a refusal says after "target X is not the rig's mesh vertex for
// vertex: ": the torn edges and, on a sample of up to 256 vertices, how
// often the nearest reference vertex of target vertex i is vertex i.
std::string CorrespondenceFinding(const Correspondence& c, const Eigen::Matrix3Xd& reference,
                                  const Eigen::Matrix3Xd& target);

}  // namespace skinfit

#endif  // SKINFIT_IO_CORRESPONDENCE_H_
