#include "io/gltf_target.h"

#include <vector>

#include "io/gltf_internal.h"
#include "io/gltf_reader.h"
#include "io/target_pick.h"

namespace skinfit {

namespace {

using gltf_internal::NodeRest;
using gltf_internal::ReadAccessor;

struct MeshNode {
  int node = -1;
  std::string label;  // the node's name, else its mesh's
  Eigen::Affine3d global = Eigen::Affine3d::Identity();
  long long vertices = 0;  // as the accessors claim (for choosing and messages)
};

}  // namespace

Status ReadGltfTarget(const std::string& path, const std::string& wanted, const std::string& rig_name, int vertex_count,
                      Eigen::Matrix3Xd* positions, Warnings* warnings) {
  GltfAsset asset;
  Status s = ReadGltf(path, &asset, warnings);
  if (!s.ok()) return s;
  return GltfTargetFromAsset(asset, path, wanted, rig_name, vertex_count, positions);
}

Status GltfTargetFromAsset(const GltfAsset& asset, const std::string& path, const std::string& wanted,
                           const std::string& rig_name, int vertex_count, Eigen::Matrix3Xd* positions) {
  if (!asset.source) return Status::BadInput(path + ": not read from a glTF file");
  const tinygltf::Model& m = asset.source->model;
  Status s;
  // Global transforms, from the roots down (ReadGltf checked the node graph).
  std::vector<int> parent(m.nodes.size(), -1);
  for (size_t n = 0; n < m.nodes.size(); ++n)
    for (int c : m.nodes[n].children) parent[c] = static_cast<int>(n);
  std::vector<Eigen::Affine3d> global(m.nodes.size(), Eigen::Affine3d::Identity());
  std::vector<char> done(m.nodes.size(), 0);
  std::vector<MeshNode> meshes;
  for (size_t n = 0; n < m.nodes.size(); ++n) {
    std::vector<int> chain;
    for (int k = static_cast<int>(n); k >= 0 && !done[k]; k = parent[k]) chain.push_back(k);
    for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
      Trs trs;
      s = NodeRest(m, *it, path, &trs, nullptr, nullptr);
      if (!s.ok()) return s;
      global[*it] = (parent[*it] >= 0 ? global[parent[*it]] : Eigen::Affine3d::Identity()) * trs.ToAffine();
      done[*it] = 1;
    }
    const tinygltf::Node& node = m.nodes[n];
    if (node.mesh < 0 || node.mesh >= static_cast<int>(m.meshes.size())) continue;
    MeshNode mn;
    mn.node = static_cast<int>(n);
    mn.label = !node.name.empty() ? node.name : m.meshes[node.mesh].name;
    mn.global = global[n];
    for (const tinygltf::Primitive& p : m.meshes[node.mesh].primitives) {
      auto it = p.attributes.find("POSITION");
      if (it != p.attributes.end() && it->second >= 0 && it->second < static_cast<int>(m.accessors.size())) {
        mn.vertices += static_cast<long long>(m.accessors[it->second].count);
      }
    }
    meshes.push_back(mn);
  }
  std::vector<TargetPart> parts;
  for (const MeshNode& mn : meshes) {
    const tinygltf::Node& node = m.nodes[mn.node];
    parts.push_back(TargetPart{{mn.label, node.name, m.meshes[node.mesh].name}, mn.vertices});
  }
  const int chosen = PickTargetPart(parts, wanted, rig_name, vertex_count);
  if (chosen < 0) {
    const std::string list = TargetPartList(parts);
    return Status::BadInput(path + ": " +
                            (wanted.empty() ? "no mesh node named like the rig's mesh ('" + rig_name +
                                                  "') or alone with its " + std::to_string(vertex_count) + " vertices"
                                            : "no mesh node '" + wanted + "'") +
                            (list.empty() ? "; it has no mesh nodes" : "; it has " + list) +
                            ": set \"target_object\" in the manifest");
  }
  const MeshNode& mn = meshes[chosen];
  // Read (and so check) every primitive's positions before sizing the result:
  // accessor counts are not trusted until read.
  std::vector<std::vector<double>> primitives;
  size_t total = 0;
  for (const tinygltf::Primitive& p : m.meshes[m.nodes[mn.node].mesh].primitives) {
    auto it = p.attributes.find("POSITION");
    if (it == p.attributes.end()) continue;
    std::vector<double> values;
    int components = 0;
    size_t count = 0;
    s = ReadAccessor(m, it->second, "POSITION of node '" + mn.label + "'", &values, &components, &count, nullptr);
    if (!s.ok()) return s.WithPrefix(path);
    if (components != 3) return Status::BadInput(path + ": POSITION of node '" + mn.label + "' is not VEC3");
    total += count;
    primitives.push_back(std::move(values));
  }
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(total));
  Eigen::Index at = 0;
  for (const std::vector<double>& values : primitives) {
    for (size_t v = 0; 3 * v + 2 < values.size(); ++v, ++at) {
      out.col(at) = mn.global * Eigen::Vector3d(values[3 * v], values[3 * v + 1], values[3 * v + 2]);
    }
  }
  if (!out.allFinite()) return Status::BadInput(path + ": positions of node '" + mn.label + "' are not finite");
  *positions = std::move(out);
  return Status::Ok();
}

}  // namespace skinfit
