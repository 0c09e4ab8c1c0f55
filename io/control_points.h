// The control points of the meshes of an FBX or Collada file, read from the
// file itself. assimp gives one vertex per polygon corner and no way back to
// the file's vertex a corner uses; a DCC's OBJ and .npy exports write that
// vertex (FBX's control point, Collada's <vertices> position) as their i-th
// vertex, so skinfit keeps it (docs/reference.md, "Vertex identity").
//
// Only what identity needs is read: per mesh, the control points (file
// units, mesh space) and each polygon's corners as control point indices,
// polygons in file order. The Collada scan also checks what assimp does not:
// accessors against their arrays, the up axis, animation key times.
#ifndef SKINFIT_IO_CONTROL_POINTS_H_
#define SKINFIT_IO_CONTROL_POINTS_H_

#include <string>
#include <vector>

#include "model/status.h"

namespace skinfit {

struct ControlPointMesh {
  std::string name;                  // FBX: the Geometry's name; Collada: the <geometry> id
  std::vector<double> points;        // 3 x N, x y z per control point
  std::vector<int> polygon_sizes;    // corners of each polygon, in file order
  std::vector<int> corners;          // control point of each corner, polygons in order

  int point_count() const { return static_cast<int>(points.size() / 3); }
};

// FBX, binary (6.x and 7.x records) or ASCII (7.x "*N { a: ... }" arrays
// and plain lists): every Geometry with Vertices and PolygonVertexIndex.
// Errors (BadInput) name `path` and the record at fault: an array that reads
// past its record, a polygon index outside the control points, a
// decompression that fails.
Status ReadFbxControlPoints(const std::string& bytes, const std::string& path, std::vector<ControlPointMesh>* out);

// Collada (.dae): every <geometry>'s <mesh> (triangles, polylist, polygons,
// tristrips left out), its <vertices>' POSITION source as the control points.
// Checks every <accessor> against its array (count x stride + offset within
// the array, the array's count that of its text, a stride of at least 1),
// <up_axis> (X_UP, Y_UP or Z_UP), <vertex_weights> joint indices (0 or more)
// and animation input arrays (finite). Errors name the file and the element.
Status ReadColladaControlPoints(const std::string& bytes, const std::string& path, std::vector<ControlPointMesh>* out);

}  // namespace skinfit

#endif  // SKINFIT_IO_CONTROL_POINTS_H_
