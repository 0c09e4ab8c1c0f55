// Private to io/: the tinygltf model behind a GltfAsset and the accessor
// helpers the reader and the writer share. Nothing outside io/*.cc includes
// this header, so tinygltf stays an implementation detail of skinfit_io.
#ifndef SKINFIT_IO_GLTF_INTERNAL_H_
#define SKINFIT_IO_GLTF_INTERNAL_H_

#include <Eigen/Core>
#include <tiny_gltf.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "model/status.h"
#include "model/transform.h"

namespace skinfit {

struct GltfSourceModel {
  tinygltf::Model model;
};

namespace gltf_internal {

// The vertex attribute that records each vertex's DCC vertex (model/mesh.h
// Mesh::source_vertex): the Blender tool writes it, the FBX and Collada
// reader (io/assimp_mesh.h) too, the reader reads it and the writer keeps it.
constexpr char kSourceVertexAttribute[] = "_SKINFIT_VERTEX";

// Bytes of one element of an accessor, with the column padding glTF requires
// for 1- and 2-byte matrices. 0 for an unknown type or component type.
size_t ElementSize(int type, int component_type);

// What reading one file may materialize, in values (one component of one
// element, or one node visited per skinned mesh), in proportion to the bytes
// the file really holds: a sparse accessor without a bufferView can claim any
// count, and one large accessor can be referenced from thousands of channels
// or primitives, so without a bound a few kilobytes of JSON could make the
// reader allocate without limit. The bound is kBase values plus kPerByte per
// byte of JSON and buffers: a file read once needs at most about one value
// per byte (one per byte of u8 JOINTS, one per four of float data).
class ReadBudget {
 public:
  static constexpr size_t kBase = size_t(1) << 24;
  static constexpr size_t kPerByte = 2;
  // The budget for `model`, parsed from `json_bytes` of JSON (or GLB).
  static ReadBudget ForModel(const tinygltf::Model& model, size_t json_bytes);
  // Takes n values, or returns an error naming `what` when the file does not
  // hold enough data to justify them.
  Status Take(size_t n, const std::string& what);

 private:
  explicit ReadBudget(size_t input_bytes);
  size_t input_bytes_;
  size_t left_;
};

// Reads accessor `index` into count * components doubles (row per element),
// converting normalized integers to [0, 1] or [-1, 1] as glTF says, applying
// sparse substitution, and checking every offset against the buffers. `what`
// names the accessor's role in messages.
// Every value is taken from *budget (nullptr: a budget for this model alone).
Status ReadAccessor(const tinygltf::Model& model, int index, const std::string& what, std::vector<double>* values,
                    int* components, size_t* count, ReadBudget* budget);

// The raw bytes of every element of an accessor, densely packed (sparse
// substitution applied), for repacking. Checks bounds like ReadAccessor.
Status AccessorBytes(const tinygltf::Model& model, int index, std::vector<unsigned char>* bytes, ReadBudget* budget);

// "node 3 'Hips'" for messages.
std::string NodeLabel(const tinygltf::Model& model, int node);

// The node's local rest transform: its TRS, or its matrix decomposed into TRS
// (glTF requires node matrices to be decomposable; a matrix with shear gets a
// warning). Counts non-unit rotations in *non_unit when given. Errors name
// `file` and the node.
Status NodeRest(const tinygltf::Model& model, int node, const std::string& file, Trs* trs, Warnings* warnings,
                int* non_unit);

// Sets the node's TRS (no matrix), leaving out the parts that are the
// identity.
void SetNodeTrs(const Trs& t, tinygltf::Node* node);

// tinygltf values <-> JSON (for extras).
nlohmann::json ValueToJson(const tinygltf::Value& value);
tinygltf::Value JsonToValue(const nlohmann::json& json);

}  // namespace gltf_internal

struct GltfSkinnedMesh;

namespace gltf_internal {

// The primitives of the mesh of `out` (node `node_index`), as one mesh: its
// positions, normals (when every primitive has them), triangles and parts,
// and the skin as read (JOINTS_n / WEIGHTS_n, 4 per set, slots mapped to
// skeleton joints by slot_to_joint) into raw_joints / raw_weights
// (io/gltf_primitives.cc). Errors name the file, mesh, primitive and vertex.
Status ReadSkinnedPrimitives(const tinygltf::Model& m, const std::string& file, int node_index,
                             const std::vector<int>& slot_to_joint, GltfSkinnedMesh* out, Eigen::MatrixXi* raw_joints,
                             Eigen::MatrixXd* raw_weights, ReadBudget* budget, Warnings* warnings);

// Rebuilds buffers and bufferViews (io/gltf_repack.cc): one buffer, one view
// per accessor (and per image), unused accessors, buffers and images
// dropped: the output carries no byte that nothing in it references.
// BadInput when a mesh, skin or animation names an accessor that does not
// exist, or an image's view runs past its buffer.
Status Repack(tinygltf::Model* m);

}  // namespace gltf_internal
}  // namespace skinfit

#endif  // SKINFIT_IO_GLTF_INTERNAL_H_
