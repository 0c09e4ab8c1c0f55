#include "io/rig_reader.h"

#include "io/assimp_reader.h"
#include "io/file_kind.h"
#include "io/gltf_writer.h"
#include "io/obj_io.h"

namespace skinfit {

Status ReadRigAsset(const std::string& path, GltfAsset* asset, Warnings* warnings, ExternalUris uris) {
  if (IsAssimpFile(path)) return ReadAssimpAsset(path, asset, warnings);
  if (!IsGltfFile(path) && path.find('\0') == std::string::npos) {  // a NUL: the reader says so
    return Status::BadInput(
        path + ": not a rig file: a rig is a glTF (.gltf, .glb), FBX (.fbx) or Collada (.dae) file" +
        (KindOfFile(path) == FileKind::kBvh
             ? std::string("; a BVH is a skeleton without a mesh (`bind --skeleton F.bvh --rest MESH.obj` makes a rig "
                           "of it, and a manifest takes it as \"rig\": {\"skeleton\": BVH, \"mesh\": OBJ})")
             : std::string()));
  }
  return ReadGltf(path, asset, warnings, uris);
}

Status RigSource::Read(const std::string& file, const std::string& mesh, ExternalUris uris, Warnings* warnings,
                       const std::string& how_to_choose) {
  path = file;
  skinned_mesh = -1;
  auto read = std::make_shared<GltfAsset>();
  Status s = ReadRigAsset(file, read.get(), warnings, uris);
  if (s.ok()) s = ChooseSkinnedMesh(*read, mesh, file, &skinned_mesh, how_to_choose);
  asset = std::move(read);
  return s;
}

Status RigSource::FromRig(const Rig& rig, const std::string& label, RigSource* source) {
  source->path = label;
  source->skinned_mesh = 0;
  auto made = std::make_shared<GltfAsset>();
  Status s = MakeGltfAsset(rig, made.get());
  source->asset = std::move(made);
  return s;
}

Status RigSource::Validate() const {
  const size_t n = asset ? asset->skinned_meshes.size() : 0;
  if (skinned_mesh < 0 || skinned_mesh >= static_cast<int>(n)) {
    return Status::BadInput(path + ": no skinned mesh " + std::to_string(skinned_mesh) + " (it has " +
                            std::to_string(n) + ")");
  }
  return Status::Ok();
}

Rig MakeBvhObjRig(const Bvh& bvh, const Mesh& mesh, const std::string& name) {
  Rig rig;
  rig.name = name;
  rig.skeleton = bvh.skeleton;
  rig.mesh = mesh;
  return rig;
}

Status ReadBvhObjRig(const std::string& bvh_path, const std::string& obj_path, Rig* rig, Bvh* bvh, Warnings* warnings) {
  Status s = ReadBvh(bvh_path, bvh, warnings);
  if (!s.ok()) return s;
  Mesh mesh;
  s = ReadObj(obj_path, &mesh, warnings);
  if (!s.ok()) return s;
  if (mesh.vertex_count() == 0) return Status::BadInput(obj_path + ": has no vertices");
  *rig = MakeBvhObjRig(*bvh, mesh, mesh.parts.empty() ? obj_path : mesh.parts[0].name);
  return rig->Validate().WithPrefix(obj_path);
}

Pose BvhFramePoseFor(const Bvh& bvh, int frame, const Skeleton& skeleton, int* matched) {
  Pose pose = RestPose(skeleton);
  const Pose bp = bvh.FramePose(frame);
  int n = 0;
  const std::vector<int> to_skeleton = JointsByName(bvh.skeleton, skeleton);
  for (int j = 0; j < bvh.skeleton.size(); ++j) {
    const int rj = to_skeleton[j];
    if (rj < 0) continue;
    pose.local[rj].translation = bp.local[j].translation;
    pose.local[rj].rotation = bp.local[j].rotation;
    ++n;
  }
  if (matched) *matched = n;
  return pose;
}

}  // namespace skinfit
