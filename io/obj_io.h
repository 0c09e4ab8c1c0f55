// Wavefront OBJ: positions (in file order), faces and optional normals.
#ifndef SKINFIT_IO_OBJ_IO_H_
#define SKINFIT_IO_OBJ_IO_H_

#include <Eigen/Core>
#include <string>
#include <string_view>
#include <vector>

#include "model/mesh.h"
#include "model/status.h"

namespace skinfit {

// Parses OBJ text into a one-part mesh: one vertex per `v` line in file
// order (referenced by a face or not), faces fan-triangulated, negative
// (relative) indices resolved. Per-vertex normals are kept when every vertex
// gets exactly one `vn` through the faces; otherwise the mesh has none (with a
// warning when some but not all were given). Other statements (vt, g, o, s,
// usemtl, mtllib, l, p) are accepted and ignored, but `o NAME` lines start
// objects: *objects (if not null) receives them, each with the range of `v`
// lines it holds (vertices before the first `o` form an object named "").
// Errors name the line.
struct ObjObject {
  std::string name;
  int first_vertex = 0;
  int vertex_count = 0;
};
Status ParseObj(std::string_view text, const std::string& name, Mesh* mesh, Warnings* warnings,
                std::vector<ObjObject>* objects = nullptr);

// Reads and parses an OBJ file.
Status ReadObj(const std::string& path, Mesh* mesh, Warnings* warnings, std::vector<ObjObject>* objects = nullptr);

// The positions of one object of a multi-object OBJ (what DCC exporters
// write when the scene has other objects): `wanted` by name if not empty,
// else the object named `rig_name`, else the only object with
// `vertex_count` vertices. A file with one object (or none) is returned
// whole. Errors name the file and list its objects with their vertex counts.
Status ChooseObjObject(const std::string& path, const Mesh& mesh, const std::vector<ObjObject>& objects,
                       const std::string& wanted, const std::string& rig_name, int vertex_count,
                       Eigen::Matrix3Xd* positions);

// OBJ text for 3 x V positions, optional 3 x V normals (may be 3 x 0) and
// 3 x T triangles (may be 3 x 0), numbers with `digits` significant digits.
std::string FormatObj(const Eigen::Matrix3Xd& positions, const Eigen::Matrix3Xd& normals,
                      const Eigen::Matrix3Xi& triangles, int digits = 9);

// Writes FormatObj's text atomically.
Status WriteObj(const std::string& path, const Eigen::Matrix3Xd& positions, const Eigen::Matrix3Xd& normals,
                const Eigen::Matrix3Xi& triangles, int digits = 9);

}  // namespace skinfit

#endif  // SKINFIT_IO_OBJ_IO_H_
