// Targets held in glTF files: a DCC exports the posed (evaluated) mesh as a
// plain mesh node. The target is that node's mesh, its primitives' POSITION
// in order, in world space (the node's global transform applied). A morph
// target (blend shape) of a mesh is a target too: the mesh with that morph
// target at full weight.
#ifndef SKINFIT_IO_GLTF_TARGET_H_
#define SKINFIT_IO_GLTF_TARGET_H_

#include <Eigen/Core>
#include <string>

#include "io/uri_rule.h"
#include "model/status.h"

namespace skinfit {

struct GltfTargetQuery {
  // The mesh node named `wanted` (node or mesh name) if not empty, else the
  // one named like the rig's mesh (`rig_name`), else the only one with
  // `vertex_count` vertices (< 0: the only mesh node).
  std::string wanted;
  std::string rig_name;
  long long vertex_count = -1;
  // A morph target of that mesh, by name (the mesh's extras.targetNames, as
  // DCCs write them) or index; "" for the node's own positions.
  std::string morph;
  // The rule for the file's external buffers (io/uri_rule.h).
  ExternalUris uris = ExternalUris::kInsideAssetFolder;
};

struct GltfTarget {
  Eigen::Matrix3Xd positions;
  // The node is skinned and a morph target was read: positions are in the
  // skin's bind space (the mesh's own coordinates), to be posed by a skin;
  // otherwise they are in world space.
  bool bind_space = false;
};

// Errors name the file and list its mesh nodes with their vertex counts, or
// the mesh's morph targets.
Status ReadGltfTarget(const std::string& path, const GltfTargetQuery& query, GltfTarget* target, Warnings* warnings);

// The same on an asset already read (`path` names it in errors).
struct GltfAsset;
Status GltfTargetFromAsset(const GltfAsset& asset, const std::string& path, const GltfTargetQuery& query,
                           GltfTarget* target);

}  // namespace skinfit

#endif  // SKINFIT_IO_GLTF_TARGET_H_
