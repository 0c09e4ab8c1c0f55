// Reading rigs: the one reader of rig files (glTF, FBX, Collada), the rig
// a job takes (RigSource: the file, its asset and the skinned mesh chosen,
// read and checked in one place), and rigs that are not one file (a BVH
// skeleton with an OBJ rest mesh).
#ifndef SKINFIT_IO_RIG_READER_H_
#define SKINFIT_IO_RIG_READER_H_

#include <memory>
#include <string>

#include "io/bvh_reader.h"
#include "io/gltf_reader.h"
#include "io/uri_rule.h"
#include "model/mesh.h"
#include "model/rig.h"
#include "model/status.h"

namespace skinfit {

// The one reader of rig files: glTF (.gltf, .glb) by ReadGltf, FBX and
// Collada by ReadAssimpAsset (io/assimp_reader.h); any other extension (a
// .bvh, an .obj) is BadInput saying what a rig file is.
Status ReadRigAsset(const std::string& path, GltfAsset* asset, Warnings* warnings,
                    ExternalUris uris = ExternalUris::kInsideAssetFolder);

// A rig as every job takes it: the file it was read from (as given: it
// names the rig in messages and reports), the file's asset (the jobs'
// outputs extend a copy; shared, so a RigSource is cheap to pass on) and the
// skinned mesh of the asset that is the rig.
struct RigSource {
  std::string path;
  std::shared_ptr<const GltfAsset> asset;
  int skinned_mesh = -1;

  // Reads `path` (ReadRigAsset) and chooses its skinned mesh `mesh` (a node
  // name or an index; "" = the only one: ChooseSkinnedMesh, whose error
  // ends with `how_to_choose` when there are several).
  Status Read(const std::string& path, const std::string& mesh, ExternalUris uris, Warnings* warnings,
              const std::string& how_to_choose = "choose one with --mesh");
  // A rig not read from a rig file (a BVH skeleton with an OBJ rest mesh):
  // an asset made for it (MakeGltfAsset), `label` its name.
  static Status FromRig(const Rig& rig, const std::string& label, RigSource* source);
  // BadInput naming the file unless there is an asset and skinned_mesh is
  // one of its skinned meshes.
  Status Validate() const;
  // The skinned mesh and its rig (Validate first).
  const GltfSkinnedMesh& mesh() const { return asset->skinned_meshes[skinned_mesh]; }
  const Rig& rig() const { return mesh().rig; }
};

// A rig made of a BVH skeleton (its rest pose is the OFFSETs; every joint but
// the End Sites deforms, bound at rest) and a rest mesh in the same space and
// units as the BVH's rest pose. It has no weights yet. `name` names the rig.
Rig MakeBvhObjRig(const Bvh& bvh, const Mesh& mesh, const std::string& name);

// Reads the BVH and the OBJ and makes the rig. Errors name the file at fault.
Status ReadBvhObjRig(const std::string& bvh_path, const std::string& obj_path, Rig* rig, Bvh* bvh, Warnings* warnings);

// The pose of `skeleton` for BVH frame f: every joint named like a BVH joint
// takes that joint's local translation and rotation (position channels
// replace OFFSETs); the others keep their rest transform. *matched (if not
// null) receives the number of joints matched.
Pose BvhFramePoseFor(const Bvh& bvh, int frame, const Skeleton& skeleton, int* matched);

}  // namespace skinfit

#endif  // SKINFIT_IO_RIG_READER_H_
