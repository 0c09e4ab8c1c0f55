// Mesh: the rest (bind space) surface a skin deforms.
#ifndef SKINFIT_MODEL_MESH_H_
#define SKINFIT_MODEL_MESH_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "model/status.h"

namespace skinfit {

// A contiguous range of the mesh's vertices that came from one source
// primitive (a glTF mesh primitive, or a whole OBJ file). The source indices are
// -1 when the part did not come from glTF.
struct MeshPart {
  std::string name;
  int first_vertex = 0;
  int vertex_count = 0;
  int source_node = -1;       // glTF node index of the skinned mesh node
  int source_mesh = -1;       // glTF mesh index
  int source_primitive = -1;  // primitive index within that mesh
};

// V vertices, parts concatenated in order. Triangles index the concatenated
// vertices.
struct Mesh {
  Eigen::Matrix3Xd positions;   // 3 x V, bind space
  Eigen::Matrix3Xd normals;     // 3 x V unit normals, or 3 x 0 when absent
  Eigen::Matrix3Xi triangles;   // 3 x T vertex indices
  std::vector<MeshPart> parts;  // cover [0, V) in order; may be empty
  // The DCC's vertex of each vertex, where the file says (docs/reference.md,
  // "Vertex identity"): an FBX or Collada control point, the Blender vertex
  // the Blender tool records (glTF attribute _SKINFIT_VERTEX). A target the
  // DCC exported has source_count() vertices in that order; split copies of
  // one DCC vertex (hard normals, UV seams) share it. Empty: none recorded.
  std::vector<int> source_vertex;

  int vertex_count() const { return static_cast<int>(positions.cols()); }
  // 1 + the largest source vertex (0 when none is recorded).
  int source_count() const;
  // True when source vertex i is vertex i for every vertex (no map needed).
  bool source_is_identity() const;
  bool has_normals() const { return normals.cols() == positions.cols() && normals.cols() > 0; }

  // Length of the diagonal of the axis-aligned box around the positions
  // (0 for an empty mesh).
  double BoundingBoxDiagonal() const;

  // Checks finite positions and normals, triangle indices in range, parts
  // that tile the vertices, and source vertices (none, or one of 0 or more
  // per vertex).
  Status Validate() const;
};

// The one check of a rest mesh to fit or decompose (the examples' loader,
// for fit and eval, and decompose's rest): some vertices, finite, coordinates within 1e12 (beyond,
// squared distances lose the precision a fit needs) and an extent (a
// bounding-box diagonal) of at least 1e-9, not all vertices at one point.
// Errors say what was found and how to fix it.
Status CheckRestMesh(const Mesh& mesh);

// Diagonal of the axis-aligned bounding box of 3 x N points (0 when N = 0).
double BoundingBoxDiagonal(const Eigen::Matrix3Xd& points);

// s^2, the rest scale of the fits' normalizations: the mean squared distance
// of the points from their centroid (0 for no points).
double MeanSquaredRadius(const Eigen::Matrix3Xd& points);

}  // namespace skinfit

#endif  // SKINFIT_MODEL_MESH_H_
