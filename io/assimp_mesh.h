// Internal to io/: the glTF model the FBX and Collada reader builds
// (io/assimp_reader.cc), and the stage that turns assimp's meshes into its
// primitives: vertices by control point (io/control_points.h) or, failing
// that, by distinct corner; skin sets; triangles.
#ifndef SKINFIT_IO_ASSIMP_MESH_H_
#define SKINFIT_IO_ASSIMP_MESH_H_

// assimp's scene.h first: its other headers need its types.
#include <assimp/scene.h>

#include <Eigen/Geometry>
#include <string>
#include <utility>
#include <vector>

#include "io/control_points.h"
#include "io/gltf_internal.h"
#include "model/status.h"

namespace skinfit {
namespace assimp_internal {

constexpr int kMaxInfluences = 8;  // JOINTS_0 and JOINTS_1
using gltf_internal::kSourceVertexAttribute;

// The glTF model being made, with its one buffer.
class ModelBuilder {
 public:
  tinygltf::Model model;

  ModelBuilder() {
    model.asset.version = "2.0";
    model.asset.generator = "skinfit (from FBX / Collada)";
    model.buffers.emplace_back();
  }

  int Add(const void* data, size_t bytes, int component_type, int type, size_t count) {
    std::vector<unsigned char>& buf = model.buffers[0].data;
    while (buf.size() % 4) buf.push_back(0);
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = buf.size();
    view.byteLength = bytes;
    const unsigned char* b = static_cast<const unsigned char*>(data);
    buf.insert(buf.end(), b, b + bytes);
    model.bufferViews.push_back(view);
    tinygltf::Accessor acc;
    acc.bufferView = static_cast<int>(model.bufferViews.size()) - 1;
    acc.componentType = component_type;
    acc.type = type;
    acc.count = count;
    model.accessors.push_back(acc);
    return static_cast<int>(model.accessors.size()) - 1;
  }
  int Floats(const std::vector<float>& v, int type, int components) {
    return Add(v.data(), v.size() * sizeof(float), TINYGLTF_COMPONENT_TYPE_FLOAT, type, v.size() / components);
  }
};

// Per corner of an aiMesh: its (weight, skin slot) pairs, largest first.
using Influences = std::vector<std::vector<std::pair<float, int>>>;

// The primitive of one aiMesh when its corners are not known as control
// points: corners with the same position, normal and weights become one
// vertex (first corner first), with the skin sets and the triangles.
Status AddCornerPrimitive(const aiMesh* m, const Influences& influences, const std::string& where,
                          const Eigen::Affine3d& mesh_to_world, ModelBuilder* b, tinygltf::Primitive* prim);

// The control point of each vertex (corner) of each of `meshes`, when they
// are the corners of polygons of `g` in its order (assimp emits a mesh's
// corners polygon by polygon, each material's polygons in file order), the
// positions agreeing. False when they are not.
bool MatchCorners(const ControlPointMesh& g, const std::vector<const aiMesh*>& meshes,
                  std::vector<std::vector<int>>* corner_point);

// The meshes of one node as one primitive whose vertices are the control
// points: vertex i is control point i while no control point is split or
// unused; corners of one control point with other normals are further
// vertices after them, each recording its control point (_SKINFIT_VERTEX).
Status AddControlPointPrimitive(const std::vector<const aiMesh*>& meshes, const std::vector<Influences>& influences,
                                const std::vector<std::vector<int>>& corner_point, int point_count,
                                const std::string& where, const Eigen::Affine3d& mesh_to_world, ModelBuilder* b,
                                tinygltf::Primitive* prim);

}  // namespace assimp_internal
}  // namespace skinfit

#endif  // SKINFIT_IO_ASSIMP_MESH_H_
