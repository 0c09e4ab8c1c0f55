// FBX (binary 7.x and ASCII) and Collada (.dae) rigs, read through assimp
// into the same GltfAsset the glTF reader gives, so that every command that
// takes a glTF rig takes them too.
//
// The file's scene is turned into a glTF scene and read by the glTF reader
// (io/gltf_reader.h), so every rule of that reader holds: one skinned mesh per
// mesh node (its meshes, one per material, are its primitives), its skeleton
// the skin's joints and their ancestors, inverse bind matrices from the bind
// pose, clips retargeted by node, weights normalized with a warning.
//
// What the conversion does (docs/user_guide.md, "Maya and FBX"):
// - FBX pre/post rotations, pivots and offsets are folded into each node's
//   local transform (assimp's pivot-preserving helper nodes are off).
// - The file's axes (FBX UpAxis, FrontAxis, CoordAxis and their signs;
//   Collada's up_axis through assimp's root node) and unit (FBX
//   UnitScaleFactor, centimetres per file unit; Collada's unit) become
//   skinfit's: Y up, metres. The conversion, a rotation and a uniform scale,
//   is folded into the top nodes' rest transforms and animation keys; a
//   mirror (left-handed axes) or a non-uniform root scale is refused.
// - The skinned mesh's vertices are put in their world place at bind time
//   (the mesh node's transform applied; glTF ignores a skinned mesh node's
//   transform) and the inverse binds adjusted to match, so that the rest
//   mesh is where the file shows it.
// - Vertices: the file's control points, in its order (io/control_points.h
//   reads them from the file): vertex i is control point i, as the DCC's OBJ
//   export numbers it, while no control point is split or unused. A control
//   point whose corners carry other normals becomes several vertices (the
//   further ones after the control points), each recording its control
//   point (Mesh::source_vertex, glTF attribute _SKINFIT_VERTEX), so targets
//   the DCC exported map onto them. The meshes of one node (one per
//   material) are one primitive. Control points no polygon uses are left
//   out. When the corners assimp gives are not a mesh of the file's (a
//   geometric transform baked in, say), vertices are one per distinct
//   corner, numbered by corner, with a warning.
// - Animations: one clip per animation stack, times in seconds from the
//   stack's start (the file's ticks per second; 25 when it says none), linear
//   keys. In an FBX, a joint the bind pose moved and a clip does not animate
//   is held at the file's transform in that clip, as the file plays.
// - Up to 8 influences per vertex, the largest kept (a warning says how many
//   vertices had more). Morph targets, cameras, lights, materials and
//   textures are not read (a texture file that is missing is no error).
#ifndef SKINFIT_IO_ASSIMP_READER_H_
#define SKINFIT_IO_ASSIMP_READER_H_

#include <string>

#include "io/gltf_reader.h"
#include "io/isolated_call.h"
#include "io/uri_rule.h"
#include "model/status.h"

namespace skinfit {

// .fbx or .dae (case-insensitive).
bool IsAssimpFile(const std::string& path);

// Reads an FBX or Collada file. Errors (BadInput) name the file and the node,
// mesh or bone at fault; assimp's own parse errors are passed on after the
// file's name. asset->conversion says what was converted.
Status ReadAssimpAsset(const std::string& path, GltfAsset* asset, Warnings* warnings);

// The same from the file's bytes (FBX, or Collada when !fbx); `path` names
// it in errors and is where relative references would be looked up. *bytes is
// released once parsed. `isolated`: assimp runs in a child process within
// AssimpLimits (what ReadAssimpAsset does); false runs it here (the fuzzer
// does both: the child, then this process under the sanitizers).
Status ParseAssimp(std::string* bytes, const std::string& path, bool fbx, GltfAsset* asset, Warnings* warnings,
                   bool isolated);

// What assimp may use on a file of `file_bytes`: 2 GiB of memory plus 64
// bytes per byte of the file, and 60 s of CPU plus 10 s per MiB.
IsolationLimits AssimpLimits(size_t file_bytes);

}  // namespace skinfit

#endif  // SKINFIT_IO_ASSIMP_READER_H_
