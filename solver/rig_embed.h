// Automatic rigging, first half: a template skeleton embedded into a closed
// mesh of one piece (`skinfit rig`; the weights then come from bind,
// solver/bind.h).
//
// The mesh is welded (coincident positions are one vertex) and checked:
// every edge shared by exactly two triangles and one connected piece, else
// BadInput saying what was found. The embedding, in the mesh's own frame
// (lateral = the axis of the mesh's best reflection symmetry; up and front
// given, or chosen among the 8 frames with that lateral axis as the one
// whose steps 1 and 2 put the largest fraction of the joints inside the
// mesh and the chains' tips nearest the template's: score = fraction
// inside - 2 x mean tip miss / box diagonal +- 0.05 as the feet (the lowest
// 4%) lie in front of or behind the shins (10% to 20% of the height)):
//   1. the template's joints, in coordinates normalized to the mesh's box
//      (x lateral across [-1/2, 1/2], y up across [0, 1], z front across
//      [-1/2, 1/2]), are mapped onto the mesh's box; a leg (a chain with a
//      split height) and its parent move up or down so that the leg meets
//      the body where the mesh's legs do (the first surface a ray up the
//      mirror plane from below meets at the leg's front coordinate);
//   2. each limb chain (from the joint after a branch to a leaf) is turned
//      and scaled as one so that its tip (the template's surface point
//      beyond the leaf) lands on the mesh's farthest vertex in the chain's
//      direction (within a cone of 35 degrees, on the tip's side; less half
//      its distance from the chain's line); a chain within 37 degrees of
//      vertical (a leg) is instead stretched along up to that vertex and
//      moved across with it;
//   2b. a joint the template marks with a feature (the biped's neck, head
//      and feet) is placed from the mesh's cross-sections along up (ray
//      casts in +z at its lateral coordinate, then across in x): the neck
//      where, going down from the narrowest section (area = width x depth)
//      between its parent's height and the head's widest section (in the
//      upper half of that range), the area first exceeds 1.25 x the least;
//      the head where, going up, it reaches 2 x; an ankle where, going down
//      from the narrowest front-back extent of the leg above a quarter of
//      the knee's height, the extent first exceeds 1.2 x the least, at the
//      front-back middle of that narrowest section; such a joint skips
//      step 3 when inside;
//   3. each joint moves to the centre of the mesh's cross-section
//      perpendicular to its bone (ray casts, both sides within 12% of the
//      diagonal, a step kept only if it stays inside), a joint outside the
//      mesh (ray parity) first to the middle of the nearest inside interval
//      along 16 directions across its bone (else 26 around it);
//   4. left / right joints are made exact mirror images across the mirror
//      plane, midline joints lie on it.
// No joint of the asset is used: only the template and the mesh's surface.
#ifndef SKINFIT_SOLVER_RIG_EMBED_H_
#define SKINFIT_SOLVER_RIG_EMBED_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "model/mesh.h"
#include "model/rig.h"
#include "model/skeleton.h"
#include "model/status.h"
#include "solver/stage_summary.h"

namespace skinfit {

// A joint placed at a feature of the mesh's surface along its bone rather
// than by the template's proportions (step 2b of EmbedTemplate).
enum class RigFeature { kNone, kNeck, kHead, kAnkle };

// A skeleton's shape to embed: joints parents-before-children, positions in
// box-normalized coordinates (above), and per leaf joint the surface point
// beyond it (a fingertip, the top of the head; NaN for other joints).
struct RigTemplate {
  std::string name;
  std::vector<std::string> names;
  std::vector<int> parents;
  Eigen::Matrix3Xd joints;  // 3 x J, normalized
  Eigen::Matrix3Xd tips;    // 3 x J, normalized; NaN columns but for leaves
  // J: for the first joint of a hanging chain (a leg), the normalized height
  // where its limb meets the body (the crotch); NaN for the others.
  Eigen::VectorXd split;
  // Empty, or J: the feature that places each joint (kNone: proportions).
  std::vector<RigFeature> features;
  int size() const { return static_cast<int>(names.size()); }
  Status Validate() const;
};

// The built-in templates: a generic human (T-pose-free: arms 30 degrees
// below horizontal) and a generic four-legged animal with a tail, written
// from general proportions.
RigTemplate BipedTemplate();
RigTemplate QuadrupedTemplate();

// The template a skinned rig's skeleton makes (its deforming joints' bind
// positions, names, hierarchy), normalized by its own mesh's box in the
// frame `up` / `front` ("+y", "-z", ...; the lateral axis is the third,
// left-handed as glTF's: left = up x front). Leaf tips are the rig mesh's
// farthest vertices beyond the leaves (as step 2 above).
Status TemplateFromRig(const Rig& rig, const std::string& up, const std::string& front, RigTemplate* out);

struct EmbedOptions {
  std::string up = "auto";     // the mesh's up axis: auto, +x, -x, +y, -y, +z, -z
  std::string front = "auto";  // the way it faces: auto or an axis as up
  // Rest positions closer than this, relative to the diagonal, are one
  // vertex for the topology checks, 0 to 0.01.
  double weld_tolerance = 1e-7;
  bool IsValid(std::string* error) const;
};

// What the welded mesh is: the checks' findings.
struct MeshTopology {
  int vertices = 0;
  int welded_vertices = 0;
  int triangles = 0;
  int boundary_edges = 0;  // used by one triangle
  int holes = 0;           // loops of boundary edges (connected pieces of them)
  int overshared_edges = 0;  // used by more than two
  std::vector<int> piece_sizes;  // welded vertices per connected piece, largest first
};

// The welded mesh's topology; Ok when closed and one piece, else BadInput
// saying what was found.
Status CheckClosedOnePiece(const Mesh& mesh, double weld_tolerance, MeshTopology* topology);

struct EmbedSummary : StageSummary {
  MeshTopology topology;
  std::string lateral, up, front;  // the frame used ("+y", ...)
  int joints = 0;
  int outside_before = 0;  // joints outside the mesh before step 3
  int outside_after = 0;   // after (0 unless the mesh is too thin)
  int mirror_pairs = 0;
  double symmetry_error = 0;  // mesh reflection error / diagonal (the mirror plane's fit)
  std::string BriefReport() const;
};

// The template embedded in `mesh`: a skeleton (joint names and hierarchy
// the template's, rest translations only, every joint deforming, bound at
// rest).
Status EmbedTemplate(const Mesh& mesh, const RigTemplate& tmpl, const EmbedOptions& options, Skeleton* skeleton,
                     EmbedSummary* summary);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_RIG_EMBED_H_
