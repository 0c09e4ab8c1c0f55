// Targets held in glTF files: a DCC exports the posed (evaluated) mesh as a
// plain mesh node. The target is that node's mesh, its primitives' POSITION
// in order, in world space (the node's global transform applied).
#ifndef SKINFIT_IO_GLTF_TARGET_H_
#define SKINFIT_IO_GLTF_TARGET_H_

#include <Eigen/Core>
#include <string>

#include "model/status.h"

namespace skinfit {

// The mesh node named `wanted` (node or mesh name) if not empty, else the one
// named like the rig's mesh (`rig_name`), else the only one with
// `vertex_count` vertices. Errors name the file and list its mesh nodes
// with their vertex counts.
Status ReadGltfTarget(const std::string& path, const std::string& wanted, const std::string& rig_name, int vertex_count,
                      Eigen::Matrix3Xd* positions, Warnings* warnings);

// The same on an asset already read (`path` names it in errors).
struct GltfAsset;
Status GltfTargetFromAsset(const GltfAsset& asset, const std::string& path, const std::string& wanted,
                           const std::string& rig_name, int vertex_count, Eigen::Matrix3Xd* positions);

}  // namespace skinfit

#endif  // SKINFIT_IO_GLTF_TARGET_H_
