// Binding: initial skin weights from the skeleton and the rest mesh alone,
// by heat diffusion (Baran & Popovic 2007, "bone heat"): for each joint j,
//
//   (L + M H) w_j = M H p_j
//
// over the welded mesh, with L the cotangent stiffness matrix (cotangents
// clamped at 0, so weights stay in [0, 1]), M the lumped vertex areas, H the
// diagonal heat 1 / d_i^2 (d_i the distance from vertex i to its nearest
// bone, a segment from a deforming joint to each of its children) and p_j
// the indicator of the vertices whose nearest bone is j's (split equally
// between equally near bones). The weights then keep their K largest and are
// normalized. Coincident vertices (seams) are bound as one; each connected
// piece diffuses on its own; vertices no triangle uses take their nearest
// bone.
#ifndef SKINFIT_SOLVER_BIND_H_
#define SKINFIT_SOLVER_BIND_H_

#include <string>

#include "model/rig.h"
#include "model/skin_weights.h"
#include "model/status.h"
#include "solver/stage_summary.h"

namespace skinfit {

struct BindOptions {
  // K: the most influences a vertex keeps, 1 to 8.
  int max_influences = 4;
  // The heat constant c of H = c / d^2, > 0 (Baran & Popovic use 1). Larger
  // binds each vertex more to its nearest bone.
  double heat = 1.0;
  // Rest positions closer than this, relative to the bounding-box diagonal,
  // are one vertex for the diffusion, 0 to 0.01 (0: identical positions only).
  double weld_tolerance = 1e-7;

  // True if every field is in range; otherwise false with *error naming the
  // field and its value.
  bool IsValid(std::string* error) const;
};

// Filled whatever the outcome.
struct BindSummary : StageSummary {
  int vertices = 0;
  int welded_vertices = 0;        // after welding coincident vertices
  int pieces = 0;                 // connected pieces of the welded mesh
  int unreferenced_vertices = 0;  // used by no triangle: bound to the nearest bone
  int bones = 0;                  // segments (a deforming joint to a child, or a leaf joint's point)

  std::string BriefReport() const;
};

// Weights for rig.mesh on the deforming joints of rig.skeleton (rig.weights
// are ignored). *weights is K x V, non-negative, each column summing to one.
Status BindWeights(const Rig& rig, const BindOptions& options, SkinWeights* weights, BindSummary* summary);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_BIND_H_
