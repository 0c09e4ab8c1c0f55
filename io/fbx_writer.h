// A fitted rig as a binary FBX 7.4 file, for DCCs and engines that take FBX
// (Maya, MotionBuilder, Blender's FBX importer, Unreal, Unity).
//
// What it holds: the skinned mesh (its DCC vertices as control points when
// the mesh records them, model/mesh.h source_vertex, so a DCC reading the
// file back has its mesh vertex for vertex; else its vertices; triangles,
// normals per corner),
// its skeleton as LimbNode models with their rest transforms, a Skin deformer
// with one Cluster per influencing joint (its vertices and weights, Transform
// identity, TransformLink the joint's bind matrix), a BindPose, and one
// AnimationStack per clip: every joint's translation, rotation (Euler XYZ in
// degrees, unwrapped from key to key) and scale sampled at the clip's key
// times, linear between keys. Helper bones are joints with their motion baked
// per clip, as in the glTF. Y up, metres (UnitScaleFactor 100), 24 fps time
// mode; times in FBX ticks (46186158000 per second) from the clip's start.
//
// Not held: multi-weight enveloping (FBX has one weight per joint and vertex:
// refused), names of 1024 bytes or more or with a NUL byte (refused: FBX
// readers cut them), other meshes of the asset, materials, UVs and morph targets.
// Between keys FBX interpolates Euler angles linearly where glTF slerps
// quaternions; at the keys the two agree.
#ifndef SKINFIT_IO_FBX_WRITER_H_
#define SKINFIT_IO_FBX_WRITER_H_

#include <string>

#include "io/gltf_reader.h"
#include "model/status.h"

namespace skinfit {

// The FBX bytes of skinned mesh `skinned_mesh` of `asset` (as the glTF reader
// gives it: the written glTF read back). BadInput when the rig has MWE
// weights.
Status FbxBytes(const GltfAsset& asset, int skinned_mesh, std::string* bytes);

// The same from a written glTF (.glb or .gltf bytes): the fitted file as
// FBX. `mesh` picks the skinned mesh (its index in the file's order).
Status GltfBytesToFbx(const std::string& gltf, int skinned_mesh, std::string* fbx, Warnings* warnings);

}  // namespace skinfit

#endif  // SKINFIT_IO_FBX_WRITER_H_
