// Wavefront OBJ: positions (in file order), faces and optional normals.
#ifndef SKINFIT_IO_OBJ_IO_H_
#define SKINFIT_IO_OBJ_IO_H_

#include <Eigen/Core>
#include <string>
#include <string_view>

#include "model/mesh.h"
#include "model/status.h"

namespace skinfit {

// Parses OBJ text into a one-part mesh: one vertex per `v` line in file
// order (referenced by a face or not), faces fan-triangulated, negative
// (relative) indices resolved. Per-vertex normals are kept when every vertex
// gets exactly one `vn` through the faces; otherwise the mesh has none (with a
// warning when some but not all were given). Other statements (vt, g, o, s,
// usemtl, mtllib, l, p) are accepted and ignored. Errors name the line.
Status ParseObj(std::string_view text, const std::string& name, Mesh* mesh, Warnings* warnings);

// Reads and parses an OBJ file.
Status ReadObj(const std::string& path, Mesh* mesh, Warnings* warnings);

// OBJ text for 3 x V positions, optional 3 x V normals (may be 3 x 0) and
// 3 x T triangles (may be 3 x 0), numbers with `digits` significant digits.
std::string FormatObj(const Eigen::Matrix3Xd& positions, const Eigen::Matrix3Xd& normals,
                      const Eigen::Matrix3Xi& triangles, int digits = 9);

// Writes FormatObj's text atomically.
Status WriteObj(const std::string& path, const Eigen::Matrix3Xd& positions, const Eigen::Matrix3Xd& normals,
                const Eigen::Matrix3Xi& triangles, int digits = 9);

}  // namespace skinfit

#endif  // SKINFIT_IO_OBJ_IO_H_
