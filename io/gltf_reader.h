// glTF 2.0 (.gltf, embedded .gltf, .glb) reading: skinned meshes as Rigs, and
// animations as Clips retargeted to each rig's skeleton.
#ifndef SKINFIT_IO_GLTF_READER_H_
#define SKINFIT_IO_GLTF_READER_H_

#include <memory>
#include <string>
#include <vector>

#include "model/animation.h"
#include "model/rig.h"
#include "io/uri_rule.h"
#include "model/status.h"

namespace skinfit {

struct GltfSourceModel;  // the parsed file, kept for the writer (io/ only)

// One skinned mesh node of the default scene.
//
// Its skeleton holds the skin's joints and every ancestor node of them (so the
// transforms of nodes above the skeleton root apply, as the glTF spec says),
// parents before children in depth-first order of the scene. Joints that are
// in skin.joints deform; the ancestors are structural. The skinned mesh node's
// own transform is ignored. The mesh is the node's primitives concatenated in
// order, in the mesh's (bind) space.
struct GltfSkinnedMesh {
  Rig rig;
  int node = -1;                 // glTF node index of the skinned mesh node
  int mesh = -1;                 // glTF mesh index
  int skin = -1;                 // glTF skin index
  std::vector<int> joint_nodes;  // J: glTF node of each skeleton joint
  std::vector<int> skin_slot;    // J: index in skin.joints, or -1
  std::vector<Clip> clips;       // one per glTF animation (possibly empty)
  int source_influences = 0;     // 4 x number of JOINTS_n sets read
  WeightNormalizationStats weight_stats;
  bool has_morph_targets = false;  // morph targets are not applied
  // Written as COLOR_0 (linear RGB in [0, 1], 3 x V) with a plain white
  // material so that the colours show, when not empty (heatmaps).
  Eigen::Matrix3Xd vertex_colors;
};

// Summary of one glTF animation.
struct GltfClipInfo {
  std::string name;       // the animation's name (may be empty)
  double start = 0;       // earliest key time, seconds
  double end = 0;         // latest key time
  int channel_count = 0;  // translation / rotation / scale channels
  int max_keys = 0;       // largest key count of a channel
};

struct GltfAsset {
  std::string path;
  std::vector<GltfSkinnedMesh> skinned_meshes;
  std::vector<GltfClipInfo> clips;
  int node_count = 0;
  int mesh_count = 0;
  int skin_count = 0;
  int scene = -1;  // the scene read
  // Every node of the file, for use as a pose source by name: its unique
  // joint name (as used in rigs), its rest transform, and the animations with
  // each channel's `joint` being a node index.
  std::vector<std::string> node_names;
  std::vector<Trs> node_rest;
  std::vector<Clip> node_clips;
  std::shared_ptr<const GltfSourceModel> source;
  // What reading converted, for files that are not glTF (io/assimp_reader.h):
  // "FBX: Y up, Z front, 1 cm per unit -> Y up, metres (scale 0.01, ...)".
  std::string conversion;

  // The clip named `name`, or with that index if `name` is a number; -1 if
  // there is none.
  int FindClip(const std::string& name) const;
  // " (has 'Survey', 'Walk', 'Run')", an unnamed clip by its index, or " (it
  // has no animations)": what a message about a missing clip ends with.
  // `lead` replaces "has " ("the rig has ").
  std::string ClipList(const std::string& lead = "has ") const;
};

// Chooses a skinned mesh of `asset` (read from `file`), the one rule of every
// front end: "" the only one; else a node (rig) name, or an index.
// BadInput naming `file` and listing the meshes when there is none, or when
// "" leaves several (then ending with how_to_choose: "say which with \"mesh\"",
// "choose one with --mesh", ...).
Status ChooseSkinnedMesh(const GltfAsset& asset, const std::string& selector, const std::string& file, int* index,
                         const std::string& how_to_choose = "say which with \"mesh\"");

// Reads a .gltf or .glb file (external buffers are resolved relative to it).
// Errors name the file and the node, mesh, primitive, accessor, skin or
// animation at fault. Warnings report normalized weights and quaternions,
// renamed joints and ignored features.
// External buffers and images must lie inside the file's folder
// (io/uri_rule.h) unless `uris` is ExternalUris::kAllow.
Status ReadGltf(const std::string& path, GltfAsset* asset, Warnings* warnings,
                ExternalUris uris = ExternalUris::kInsideAssetFolder);

// Parses glTF or GLB bytes; `name` is used in messages and `base_dir` to
// resolve external buffers (and as the folder they must lie in).
Status ParseGltf(const std::string& data, const std::string& name, const std::string& base_dir, GltfAsset* asset,
                 Warnings* warnings, ExternalUris uris = ExternalUris::kInsideAssetFolder);

}  // namespace skinfit

#endif  // SKINFIT_IO_GLTF_READER_H_
