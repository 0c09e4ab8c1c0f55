#include "io/rig_reader.h"

#include "io/obj_io.h"

namespace skinfit {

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
