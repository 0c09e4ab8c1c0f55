// A part of a rig's mesh that a weight fit solves alone, as the whole mesh's
// fit would solve it: the vertices' rest positions, triangles, prior weights
// and targets, and the rings of triangle neighbours that tell how far a
// change reaches through the smoothing passes. The option choices' trial
// sample (solver/option_choice.cc) and the helper placement's trial fits
// (solver/helper_placement.cc) are such parts.
#ifndef SKINFIT_SOLVER_VERTEX_PART_H_
#define SKINFIT_SOLVER_VERTEX_PART_H_

#include <vector>

#include "model/example_set.h"
#include "model/mesh.h"
#include "model/rig.h"
#include "solver/weight_fit.h"

namespace skinfit {

// The vertices that share a triangle with each vertex (CSR; a neighbour
// appears once per triangle they share).
struct VertexNeighbours {
  std::vector<int> start, nbr;
  explicit VertexNeighbours(const Mesh& mesh);
  template <typename Visit>
  void ForEach(int v, Visit visit) const {
    for (int i = start[v]; i < start[v + 1]; ++i) visit(nbr[i]);
  }
};

// The indices (into `vertices`, ascending) of the vertices whose `depth`
// rings of neighbours all lie in `vertices`.
std::vector<int> InteriorVertices(const VertexNeighbours& nb, const std::vector<int>& vertices, int depth);

// Grows the set `in` (one flag per vertex) by `rings` rings of triangle
// neighbours; a vertex joins with every vertex of its weld cell (`cell`:
// model/weld.h WeldRepresentatives, one per vertex), since the weight fit
// welds them into one solve and one smoothing neighbourhood. Returns the
// set's vertices, ascending.
std::vector<int> GrowRings(const VertexNeighbours& nb, const std::vector<int>& cell, int rings, std::vector<char>* in);

// The rig and examples on `vertices` (ascending indices of rig's mesh): rest
// positions, normals, the triangles with all three corners among them,
// rig's weights and every example's targets, and the locked vertices among
// them (FitOptions::locked_vertices renumbered).
struct RigPart {
  std::vector<int> vertices;
  Rig rig;
  ExampleSet examples;
  std::vector<int> locked;
};
Status MakeRigPart(const Rig& rig, const ExampleSet& ex, const std::vector<int>& locked_vertices,
                   std::vector<int> vertices, RigPart* out);

// `options` for a fit of `part` that means what the whole mesh's fit means:
// the whole rest mesh's normalization and weld unit, the part's locked
// vertices.
FitOptions PartFitOptions(const FitOptions& options, const Mesh& whole, const RigPart& part);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_VERTEX_PART_H_
