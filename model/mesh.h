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

  int vertex_count() const { return static_cast<int>(positions.cols()); }
  bool has_normals() const { return normals.cols() == positions.cols() && normals.cols() > 0; }

  // Length of the diagonal of the axis-aligned box around the positions
  // (0 for an empty mesh).
  double BoundingBoxDiagonal() const;

  // Checks finite positions and normals, triangle indices in range, and parts
  // that tile the vertices.
  Status Validate() const;
};

// Diagonal of the axis-aligned bounding box of 3 x N points (0 when N = 0).
double BoundingBoxDiagonal(const Eigen::Matrix3Xd& points);

// s^2, the rest scale of the fits' normalizations: the mean squared distance
// of the points from their centroid (0 for no points).
double MeanSquaredRadius(const Eigen::Matrix3Xd& points);

}  // namespace skinfit

#endif  // SKINFIT_MODEL_MESH_H_
