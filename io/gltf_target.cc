#include "io/gltf_target.h"

#include <algorithm>
#include <vector>

#include "io/gltf_internal.h"
#include "io/rig_reader.h"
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

// The morph target of mesh `mesh` named (extras.targetNames) or numbered
// `morph`; -1 with the error in *why.
int FindMorphTarget(const tinygltf::Model& m, int mesh, const std::string& morph, std::string* why) {
  const tinygltf::Mesh& me = m.meshes[mesh];
  size_t count = 0;
  for (const tinygltf::Primitive& p : me.primitives) count = std::max(count, p.targets.size());
  std::vector<std::string> names;
  const tinygltf::Value& extras = me.extras;
  if (extras.IsObject() && extras.Has("targetNames") && extras.Get("targetNames").IsArray()) {
    const tinygltf::Value& list = extras.Get("targetNames");
    for (size_t i = 0; i < list.ArrayLen(); ++i)
      names.push_back(list.Get(static_cast<int>(i)).IsString() ? list.Get(static_cast<int>(i)).Get<std::string>() : "");
  }
  for (size_t i = 0; i < names.size() && i < count; ++i)
    if (names[i] == morph) return static_cast<int>(i);
  if (!morph.empty() && morph.find_first_not_of("0123456789") == std::string::npos && morph.size() < 9 &&
      std::stoul(morph) < count) {
    return static_cast<int>(std::stoul(morph));
  }
  std::string list;
  for (size_t i = 0; i < count; ++i)
    list += (i ? ", '" : "'") + (i < names.size() ? names[i] : std::to_string(i)) + "'";
  *why = "mesh '" + me.name + "' has no morph target '" + morph + "'" +
         (count == 0 ? " (it has no morph targets)" : " (it has " + list + ")");
  return -1;
}

}  // namespace

Status ReadGltfTarget(const std::string& path, const GltfTargetQuery& query, GltfTarget* target, Warnings* warnings) {
  GltfAsset asset;
  Status s = ReadRigAsset(path, &asset, warnings, query.uris);
  if (!s.ok()) return s;
  return GltfTargetFromAsset(asset, path, query, target);
}

Status GltfTargetFromAsset(const GltfAsset& asset, const std::string& path, const GltfTargetQuery& query,
                           GltfTarget* target) {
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
  const int chosen = PickTargetPart(parts, query.wanted, query.rig_name, query.vertex_count);
  if (chosen < 0) {
    const std::string list = TargetPartList(parts);
    const std::string count =
        query.vertex_count >= 0 ? "alone with its " + std::to_string(query.vertex_count) + " vertices" : "alone";
    return Status::BadInput(
        path + ": " +
        (query.wanted.empty() ? "no mesh node named like the rig's mesh ('" + query.rig_name + "') or " + count
                              : "no mesh node '" + query.wanted + "'") +
        (list.empty() ? "; it has no mesh nodes" : "; it has " + list) + ": set \"target_object\" in the manifest");
  }
  const MeshNode& mn = meshes[chosen];
  const tinygltf::Node& node = m.nodes[mn.node];
  int morph = -1;
  if (!query.morph.empty()) {
    std::string why;
    morph = FindMorphTarget(m, node.mesh, query.morph, &why);
    if (morph < 0) return Status::BadInput(path + ": node '" + mn.label + "': " + why);
  }
  // Read (and so check) every primitive's positions before sizing the result:
  // accessor counts are not trusted until read.
  std::vector<std::vector<double>> primitives;
  size_t total = 0;
  const std::string what = "POSITION of node '" + mn.label + "'";
  for (const tinygltf::Primitive& p : m.meshes[node.mesh].primitives) {
    auto it = p.attributes.find("POSITION");
    if (it == p.attributes.end()) continue;
    std::vector<double> values;
    int components = 0;
    size_t count = 0;
    s = ReadAccessor(m, it->second, what, &values, &components, &count, nullptr);
    if (!s.ok()) return s.WithPrefix(path);
    if (components != 3) return Status::BadInput(path + ": " + what + " is not VEC3");
    if (morph >= 0) {
      // A primitive without that target keeps its positions (glTF: every
      // primitive has the same number of targets; be lenient on reading).
      const bool has = static_cast<size_t>(morph) < p.targets.size() && p.targets[morph].count("POSITION");
      if (has) {
        const int accessor = p.targets[morph].at("POSITION");
        std::vector<double> delta;
        int delta_components = 0;
        size_t delta_count = 0;
        const std::string dwhat = "morph target " + std::to_string(morph) + " POSITION of node '" + mn.label + "'";
        s = ReadAccessor(m, accessor, dwhat, &delta, &delta_components, &delta_count, nullptr);
        if (!s.ok()) return s.WithPrefix(path);
        if (delta_components != 3 || delta_count != count) {
          return Status::BadInput(path + ": " + dwhat + " is not VEC3 with one value per vertex");
        }
        for (size_t i = 0; i < values.size(); ++i) values[i] += delta[i];
      }
    }
    total += count;
    primitives.push_back(std::move(values));
  }
  // A skinned node's morphed mesh is in bind space: the skin poses it.
  const bool bind_space = morph >= 0 && node.skin >= 0;
  const Eigen::Affine3d to_world = bind_space ? Eigen::Affine3d::Identity() : mn.global;
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(total));
  Eigen::Index at = 0;
  for (const std::vector<double>& values : primitives) {
    for (size_t v = 0; 3 * v + 2 < values.size(); ++v, ++at) {
      out.col(at) = to_world * Eigen::Vector3d(values[3 * v], values[3 * v + 1], values[3 * v + 2]);
    }
  }
  if (!out.allFinite()) return Status::BadInput(path + ": positions of node '" + mn.label + "' are not finite");
  target->positions = std::move(out);
  target->bind_space = bind_space;
  return Status::Ok();
}

}  // namespace skinfit
