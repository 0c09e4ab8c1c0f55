#include "io/sequence.h"

#include <algorithm>
#include <new>

#include "io/file_kind.h"
#include "io/gltf_target.h"
#include "io/input_files.h"
#include "io/load_examples.h"
#include "io/npy.h"
#include "io/obj_io.h"
#include "io/rig_reader.h"
#include "model/lbs.h"
#include "model/pose.h"

namespace skinfit {
namespace {

// The rest mesh from an OBJ: the whole file, or the object asked for.
Status ObjRest(const std::string& path, const std::string& object, Mesh* rest, std::string* name, Warnings* warnings) {
  Mesh mesh;
  std::vector<ObjObject> objects;
  Status s = ReadObj(path, &mesh, warnings, &objects);
  if (!s.ok()) return s;
  if (objects.size() <= 1 && object.empty()) {
    *rest = std::move(mesh);
    return Status::Ok();
  }
  Eigen::Matrix3Xd positions;
  s = ChooseObjObject(path, mesh, objects, object, "", -1, &positions);
  if (!s.ok()) return s.WithPrefix("rest");
  // The chosen object's vertices and the triangles among them.
  const auto it = std::find_if(objects.begin(), objects.end(), [&](const ObjObject& o) {
    return o.vertex_count == positions.cols() &&
           (o.vertex_count == 0 || mesh.positions.col(o.first_vertex) == positions.col(0));
  });
  if (it == objects.end()) return Status::BadInput(path + ": rest: the object's vertices were not found");
  Mesh out;
  out.positions = positions;
  if (mesh.has_normals()) out.normals = mesh.normals.middleCols(it->first_vertex, it->vertex_count);
  std::vector<int> kept;
  for (int t = 0; t < mesh.triangles.cols(); ++t) {
    const Eigen::Vector3i tri = mesh.triangles.col(t);
    if (tri.minCoeff() >= it->first_vertex && tri.maxCoeff() < it->first_vertex + it->vertex_count) kept.push_back(t);
  }
  out.triangles.resize(3, static_cast<int>(kept.size()));
  for (size_t i = 0; i < kept.size(); ++i) {
    out.triangles.col(static_cast<int>(i)) = mesh.triangles.col(kept[i]).array() - it->first_vertex;
  }
  *name = it->name;
  *rest = std::move(out);
  return Status::Ok();
}

// The rest mesh from a glTF, FBX or Collada file: a skinned mesh at its rest
// pose, or else a mesh node's positions.
Status AssetRest(const std::string& path, const std::string& object, Mesh* rest, std::string* name,
                 Warnings* warnings, ExternalUris uris) {
  GltfAsset asset;
  Status s = ReadRigAsset(path, &asset, warnings, uris);
  if (!s.ok()) return s;
  if (!asset.skinned_meshes.empty()) {
    int index = -1;
    s = ChooseSkinnedMesh(asset, object, path, &index, "say which with \"rest_object\"");
    if (!s.ok()) return s;
    const Rig& rig = asset.skinned_meshes[index].rig;
    *rest = rig.mesh;
    rest->parts.clear();
    const std::vector<Eigen::Affine3d> skinning = SkinningMatrices(rig.skeleton, rig.CompletePose(RestPose(rig.skeleton)));
    SkinLbs(skinning, rig.weights, rig.mesh.positions, &rest->positions);
    if (rig.mesh.has_normals()) SkinLbsNormals(skinning, rig.weights, rig.mesh.normals, &rest->normals);
    *name = rig.name;
    return Status::Ok();
  }
  GltfTargetQuery query;
  query.wanted = object;
  query.uris = uris;
  GltfTarget target;
  s = GltfTargetFromAsset(asset, path, query, &target);
  if (!s.ok()) return s;
  *rest = Mesh();
  rest->positions = target.positions;
  if (warnings) {
    warnings->push_back(path + ": the rest mesh is a mesh node read as points (no triangles): the weights are not "
                        "smoothed and the output has no faces");
  }
  return Status::Ok();
}

}  // namespace

Status LoadRestMesh(const SequenceFile& file, Mesh* rest, std::string* name, Warnings* warnings, ExternalUris uris) {
  const std::string path = file.frames.Resolve(file.rest);
  Status s;
  switch (KindOfFile(path)) {
    case FileKind::kObj:
      s = ObjRest(path, file.rest_object, rest, name, warnings);
      break;
    case FileKind::kNpy: {
      NpyArray array;
      s = ReadNpy(path, &array);
      if (s.ok() && array.targets() != 1) {
        s = Status::BadInput(path + ": a rest mesh .npy holds one (V, 3) array; this one holds " +
                             std::to_string(array.targets()));
      }
      *rest = Mesh();
      if (s.ok()) s = NpyTarget(array, path, 0, &rest->positions);
      if (s.ok() && warnings) {
        warnings->push_back(path + ": the rest mesh is points (no triangles): the weights are not smoothed and the "
                            "output has no faces");
      }
      break;
    }
    default:
      if (!IsRigFile(path)) {
        return Status::BadInput(file.frames.path + ": field 'rest' is " + file.rest +
                                ": the rest mesh is an OBJ, a glTF, FBX or Collada file, or a .npy");
      }
      s = AssetRest(path, file.rest_object, rest, name, warnings, uris);
  }
  if (!s.ok()) return s.WithPrefix(file.frames.path + ": rest");
  if (name->empty()) *name = "mesh";
  return CheckRestMesh(*rest).WithPrefix(file.frames.path + ": rest " + path);
}

Status LoadSequence(const std::string& path, LoadedSequence* out, Warnings* warnings, ExternalUris uris,
                    long long max_vertex_frames) {
  std::string text;
  Status s = ReadFileToString(path, &text);
  if (!s.ok()) return s;
  LoadedSequence q;
  s = ParseSequence(text, path, &q.file);
  if (!s.ok()) return s;
  s = LoadRestMesh(q.file, &q.rest, &q.name, warnings, uris);
  if (!s.ok()) return s;
  const long long frame_count = static_cast<long long>(q.file.frames.examples.size());
  const long long vertex_frames = frame_count * q.rest.vertex_count();
  if (vertex_frames > max_vertex_frames) {
    return Status::BadInput(path + ": " + std::to_string(frame_count) + " frames of " +
                            std::to_string(q.rest.vertex_count()) + " vertices are " + std::to_string(vertex_frames) +
                            " vertex-frames, more than the limit of " + std::to_string(max_vertex_frames) +
                            " (docs/reference.md, decompose): decompose fewer frames (every other one plays as "
                            "well in most sequences), or raise the limit with --max-vertex-frames if this machine has "
                            "the memory");
  }
  // The frames are the examples of a rig of one joint that never moves:
  // the manifest's target rules apply as they are.
  Rig still;
  still.name = q.name;
  still.mesh = q.rest;
  still.skeleton.AddJoint("root", -1, Trs());
  LoadedExamples le;
  try {
    s = LoadExamplesForRig(q.file.frames, still, "frame", &le, warnings, uris);
  } catch (const std::bad_alloc&) {
    return Status::FitFailed(path + ": out of memory reading the frames (" + std::to_string(frame_count) +
                             " frames of " + std::to_string(q.rest.vertex_count()) + " vertices)");
  }
  if (!s.ok()) return s;
  q.frames = std::move(le.examples);
  q.order = std::move(le.manifest_index);
  q.fps = q.file.frames.fps;
  *out = std::move(q);
  return Status::Ok();
}

}  // namespace skinfit
