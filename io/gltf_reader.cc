#include "io/gltf_reader.h"

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <set>

#include "io/gltf_internal.h"
#include "io/gltf_schema.h"
#include "io/helper_json.h"
#include "io/input_files.h"
#include "io/text_util.h"

namespace skinfit {

using gltf_internal::NodeLabel;
using gltf_internal::NodeRest;
using gltf_internal::ReadAccessor;
using gltf_internal::ReadBudget;
using gltf_internal::ReadSkinnedPrimitives;

namespace {

// Keeps image bytes as they are (skinfit never decodes images). `model` is
// the model being loaded: tinygltf hands over an image's bufferView bytes
// without checking that the view lies inside its buffer (it has checked that
// the view and the buffer exist), so that is checked here before reading.
bool KeepImageBytes(tinygltf::Image* image, const int index, std::string* err, std::string*, int, int,
                    const unsigned char* bytes, int size, void* model) {
  const tinygltf::Model& m = *static_cast<const tinygltf::Model*>(model);
  bool inside = size >= 0;
  if (image->bufferView >= 0) {
    const tinygltf::BufferView& view = m.bufferViews[image->bufferView];
    const size_t n = m.buffers[view.buffer].data.size();
    inside = inside && view.byteOffset <= n && view.byteLength <= n - view.byteOffset &&
             static_cast<size_t>(size) == view.byteLength;
  }
  if (!inside) {
    if (err) *err += "image " + std::to_string(index) + ": its bufferView runs past the end of its buffer";
    return false;
  }
  image->image.assign(bytes, bytes + size);
  image->as_is = true;
  return true;
}

// External buffers: regular files only. tinygltf opens whatever a uri names,
// and a FIFO or a device there would block the read or never end.
// (tinygltf's own existence check opens the file, which blocks on a FIFO.)
bool Exists(const std::string& path, void*) {
  struct stat st;
  return stat(path.c_str(), &st) == 0;
}

bool ReadRegularFile(std::vector<unsigned char>* out, std::string* err, const std::string& path, void*) {
  const Status regular = RequireRegularFile(path);
  if (!regular.ok()) {
    if (err) *err += regular.message() + "\n";
    return false;
  }
  return tinygltf::ReadWholeFile(out, err, path, nullptr);
}

bool RefuseToWrite(std::string* err, const std::string& path, const std::vector<unsigned char>&, void*) {
  if (err) *err += path + ": the reader does not write\n";
  return false;
}

// An animation channel in node terms, read once and retargeted to each rig.
struct NodeChannel {
  int node;
  Channel channel;  // channel.joint unused here
};

Status ReadAnimations(const tinygltf::Model& m, const std::string& file, std::vector<std::vector<NodeChannel>>* out,
                      std::vector<GltfClipInfo>* infos, ReadBudget* budget, Warnings* warnings) {
  int non_unit_keys = 0;
  double worst_norm_error = 0;
  out->resize(m.animations.size());
  infos->resize(m.animations.size());
  for (size_t a = 0; a < m.animations.size(); ++a) {
    const tinygltf::Animation& anim = m.animations[a];
    const std::string label =
        file + ": animation " + std::to_string(a) + (anim.name.empty() ? "" : " '" + anim.name + "'");
    Clip summary;
    summary.name = anim.name;
    for (size_t c = 0; c < anim.channels.size(); ++c) {
      const tinygltf::AnimationChannel& ch = anim.channels[c];
      const std::string where = label + " channel " + std::to_string(c);
      ChannelPath path;
      if (ch.target_path == "translation") {
        path = ChannelPath::kTranslation;
      } else if (ch.target_path == "rotation") {
        path = ChannelPath::kRotation;
      } else if (ch.target_path == "scale") {
        path = ChannelPath::kScale;
      } else if (ch.target_path == "weights") {
        continue;  // morph target weights: not applied
      } else {
        if (warnings) warnings->push_back(where + ": unknown target path '" + ch.target_path + "' ignored");
        continue;
      }
      if (ch.target_node < 0) continue;  // targets an extension object
      if (ch.target_node >= static_cast<int>(m.nodes.size())) {
        return Status::BadInput(where + ": target node " + std::to_string(ch.target_node) + " does not exist");
      }
      if (ch.sampler < 0 || ch.sampler >= static_cast<int>(anim.samplers.size())) {
        return Status::BadInput(where + ": sampler " + std::to_string(ch.sampler) + " does not exist");
      }
      const tinygltf::AnimationSampler& sampler = anim.samplers[ch.sampler];
      NodeChannel nc;
      nc.node = ch.target_node;
      nc.channel.path = path;
      if (sampler.interpolation.empty() || sampler.interpolation == "LINEAR") {
        nc.channel.interpolation = Interpolation::kLinear;
      } else if (sampler.interpolation == "STEP") {
        nc.channel.interpolation = Interpolation::kStep;
      } else if (sampler.interpolation == "CUBICSPLINE") {
        nc.channel.interpolation = Interpolation::kCubicSpline;
      } else {
        return Status::BadInput(where + ": unknown interpolation '" + sampler.interpolation + "'");
      }
      std::vector<double> times;
      int comps = 0;
      size_t n = 0;
      Status s = ReadAccessor(m, sampler.input, where + " input", &times, &comps, &n, budget);
      if (!s.ok()) return s;
      if (comps != 1) return Status::BadInput(where + ": input accessor is not SCALAR");
      if (n == 0) return Status::BadInput(where + ": has no keys");
      for (size_t k = 0; k < n; ++k) {
        if (!std::isfinite(times[k])) {
          return Status::BadInput(where + ": key time " + std::to_string(k) + " is not finite");
        }
        if (k > 0 && times[k] < times[k - 1]) {
          return Status::BadInput(where + ": key times decrease at key " + std::to_string(k));
        }
      }
      std::vector<double> values;
      size_t nv = 0;
      s = ReadAccessor(m, sampler.output, where + " output", &values, &comps, &nv, budget);
      if (!s.ok()) return s;
      const int want = path == ChannelPath::kRotation ? 4 : 3;
      if (comps != want) {
        return Status::BadInput(where + ": output accessor has " + std::to_string(comps) + " components, " +
                                ch.target_path + " needs " + std::to_string(want));
      }
      const size_t groups = nc.channel.interpolation == Interpolation::kCubicSpline ? 3 : 1;
      if (nv != groups * n) {
        return Status::BadInput(where + ": " + std::to_string(nv) + " output values for " + std::to_string(n) +
                                " keys" + (groups == 3 ? " (CUBICSPLINE needs 3 per key)" : ""));
      }
      for (double v : values) {
        if (!std::isfinite(v)) return Status::BadInput(where + ": an output value is not finite");
      }
      if (path == ChannelPath::kRotation) {
        const size_t stride = 4 * groups, off = groups == 3 ? 4 : 0;
        for (size_t k = 0; k < n; ++k) {
          double* q = values.data() + k * stride + off;
          const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
          if (!(norm > 0)) {
            return Status::BadInput(where + ": rotation key " + std::to_string(k) + " is zero");
          }
          if (std::abs(norm - 1) > 1e-6) {
            ++non_unit_keys;
            worst_norm_error = std::max(worst_norm_error, std::abs(norm - 1));
          }
          for (int i = 0; i < 4; ++i) q[i] /= norm;
        }
      }
      nc.channel.times = std::move(times);
      nc.channel.values = std::move(values);
      summary.channels.push_back(nc.channel);
      (*out)[a].push_back(std::move(nc));
    }
    (*infos)[a].name = anim.name;
    (*infos)[a].start = summary.StartTime();
    (*infos)[a].end = summary.EndTime();
    (*infos)[a].channel_count = static_cast<int>(summary.channels.size());
    (*infos)[a].max_keys = summary.MaxKeyCount();
  }
  if (non_unit_keys > 0 && warnings) {
    warnings->push_back(file + ": " + std::to_string(non_unit_keys) +
                        " rotation keys were not unit quaternions (largest |norm - 1| = " +
                        std::to_string(worst_norm_error) + "); normalized");
  }
  return Status::Ok();
}

// Reads the primitives of a skinned mesh into rig.mesh and raw weights.
}  // namespace

int GltfAsset::FindClip(const std::string& name) const {
  for (size_t i = 0; i < clips.size(); ++i) {
    if (clips[i].name == name) return static_cast<int>(i);
  }
  int index = -1;
  if (ParseInt(name, &index) && index >= 0 && index < static_cast<int>(clips.size())) return index;
  return -1;
}

std::string GltfAsset::ClipList(const std::string& lead) const {
  if (clips.empty()) return " (it has no animations)";
  std::string names;
  for (size_t i = 0; i < clips.size(); ++i) {
    const std::string& name = clips[i].name;
    names += (i ? ", " : " (" + lead) + (name.empty() ? std::to_string(i) + " (unnamed)" : "'" + name + "'");
  }
  return names + ")";
}

namespace {

// " (has 'Body', 'Hat')": the asset's skinned meshes, for messages.
std::string ListSkinnedMeshes(const GltfAsset& asset) {
  std::string names;
  for (const auto& sm : asset.skinned_meshes) names += (names.empty() ? " (has '" : ", '") + sm.rig.name + "'";
  return names + ")";
}

}  // namespace

Status ChooseSkinnedMesh(const GltfAsset& asset, const std::string& selector, const std::string& file, int* index,
                         const std::string& how_to_choose) {
  if (asset.skinned_meshes.empty()) return Status::BadInput(file + ": has no skinned mesh");
  if (selector.empty()) {
    if (asset.skinned_meshes.size() > 1) {
      return Status::BadInput(file + ": has " + std::to_string(asset.skinned_meshes.size()) +
                              " skinned meshes" + ListSkinnedMeshes(asset) + "; " + how_to_choose);
    }
    *index = 0;
    return Status::Ok();
  }
  for (size_t i = 0; i < asset.skinned_meshes.size(); ++i) {
    if (asset.skinned_meshes[i].rig.name == selector) {
      *index = static_cast<int>(i);
      return Status::Ok();
    }
  }
  int n = -1;
  if (ParseInt(selector, &n) && n >= 0 && n < static_cast<int>(asset.skinned_meshes.size())) {
    *index = n;
    return Status::Ok();
  }
  return Status::BadInput(file + ": no skinned mesh '" + selector + "'" + ListSkinnedMeshes(asset));
}

namespace {

// Stage 1: tinygltf parses the bytes (external buffers through skinfit's
// file-system callbacks).
Status LoadModel(const std::string& data, const std::string& name, const std::string& base_dir, tinygltf::Model* m,
                 Warnings* warnings, ExternalUris uris) {
  // glTF cannot address 4 GiB (GLB lengths are 32-bit) and tinygltf takes
  // the size as a 32-bit count: refuse rather than read a truncated prefix.
  if (data.size() >= (uint64_t(1) << 32)) {
    return Status::BadInput(name + ": " + std::to_string(data.size()) + " bytes is more than glTF allows (4 GiB)");
  }
  // The uri rule, before tinygltf opens anything: on the .gltf text, or on
  // a GLB's JSON chunk (header 12 bytes, then its length and type).
  {
    const std::string json = GltfJsonText(data);
    Status rule = CheckGltfUris(json, name, base_dir, uris);
    if (rule.ok()) rule = CheckGltfJson(json, name);
    if (!rule.ok()) return rule;
  }
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&KeepImageBytes, m);
  loader.SetFsCallbacks({&Exists, &tinygltf::ExpandFilePath, &ReadRegularFile, &RefuseToWrite, nullptr});
  std::string err, warn;
  bool ok;
  const bool binary = data.size() >= 4 && data.compare(0, 4, "glTF") == 0;
  if (binary) {
    ok = loader.LoadBinaryFromMemory(m, &err, &warn, reinterpret_cast<const unsigned char*>(data.data()),
                                     static_cast<unsigned int>(data.size()), base_dir);
  } else {
    ok = loader.LoadASCIIFromString(m, &err, &warn, data.data(), static_cast<unsigned int>(data.size()), base_dir);
  }
  while (!err.empty() && (err.back() == '\n' || err.back() == ' ')) err.pop_back();
  if (!ok) return Status::BadInput(name + ": not a valid glTF file: " + (err.empty() ? "parse error" : err));
  if (!warn.empty() && warnings) {
    while (!warn.empty() && warn.back() == '\n') warn.pop_back();
    warnings->push_back(name + ": " + warn);
  }
  return Status::Ok();
}

// The node graph as the skinned meshes need it.
struct NodeGraph {
  std::vector<int> parent;              // per node, -1 for roots
  std::vector<int> order;               // the scene's nodes, depth first, parents before children
  std::vector<Trs> rest;                // per node
  std::vector<std::string> joint_name;  // per node, unique
};

// Stage 2: parents (checking that the nodes form a forest), the scene read
// (the default scene, else scene 0, else all roots) in depth-first order.
Status ReadHierarchy(const tinygltf::Model& m, const std::string& name, int* scene, NodeGraph* g) {
  const int node_count = static_cast<int>(m.nodes.size());
  std::vector<int>& parent = g->parent;
  parent.assign(node_count, -1);
  for (int n = 0; n < node_count; ++n) {
    for (int c : m.nodes[n].children) {
      if (c < 0 || c >= node_count) {
        return Status::BadInput(name + ": " + NodeLabel(m, n) + " has child " + std::to_string(c) +
                                ", which does not exist");
      }
      if (parent[c] >= 0 || c == n)
        return Status::BadInput(name + ": " + NodeLabel(m, c) + " has more than one parent");
      parent[c] = n;
    }
  }
  for (int n = 0; n < node_count; ++n) {
    int steps = 0;
    for (int p = parent[n]; p >= 0; p = parent[p]) {
      if (++steps > node_count)
        return Status::BadInput(name + ": the node hierarchy has a cycle at " + NodeLabel(m, n));
    }
  }
  std::vector<int> roots;
  if (!m.scenes.empty()) {
    *scene = m.defaultScene >= 0 && m.defaultScene < static_cast<int>(m.scenes.size()) ? m.defaultScene : 0;
    for (int r : m.scenes[*scene].nodes) {
      if (r < 0 || r >= node_count) {
        return Status::BadInput(name + ": scene " + std::to_string(*scene) + " refers to node " + std::to_string(r) +
                                ", which does not exist");
      }
      if (parent[r] >= 0) {
        return Status::BadInput(name + ": scene " + std::to_string(*scene) + " lists " + NodeLabel(m, r) +
                                ", which is not a root");
      }
      roots.push_back(r);
    }
  } else {
    for (int n = 0; n < node_count; ++n)
      if (parent[n] < 0) roots.push_back(n);
  }
  std::vector<int> stack(roots.rbegin(), roots.rend());
  while (!stack.empty()) {
    const int n = stack.back();
    stack.pop_back();
    g->order.push_back(n);
    const std::vector<int>& ch = m.nodes[n].children;
    for (auto it = ch.rbegin(); it != ch.rend(); ++it) stack.push_back(*it);
  }
  return Status::Ok();
}

// Unique joint names: the node's name, or "node<i>" when empty, NAME#INDEX
// when taken.
std::vector<std::string> UniqueJointNames(const tinygltf::Model& m, const std::string& name, Warnings* warnings) {
  const int node_count = static_cast<int>(m.nodes.size());
  std::vector<std::string> joint_name(node_count);
  std::map<std::string, int> uses;
  for (int n = 0; n < node_count; ++n) uses[m.nodes[n].name]++;
  int renamed = 0;
  std::set<std::string> taken;
  for (int n = 0; n < node_count; ++n) {
    const std::string& nm = m.nodes[n].name;
    if (!nm.empty() && uses[nm] == 1) taken.insert(nm);
  }
  for (int n = 0; n < node_count; ++n) {
    const std::string& nm = m.nodes[n].name;
    if (!nm.empty() && uses[nm] == 1) {
      joint_name[n] = nm;
      continue;
    }
    std::string candidate = nm.empty() ? "node" + std::to_string(n) : nm + "#" + std::to_string(n);
    while (taken.count(candidate)) candidate += "_";
    taken.insert(candidate);
    joint_name[n] = candidate;
    if (!nm.empty()) ++renamed;
  }
  if (renamed > 0 && warnings) {
    warnings->push_back(name + ": " + std::to_string(renamed) +
                        " nodes share their name with another node; they are called NAME#INDEX");
  }
  return joint_name;
}

// What reading one skinned mesh node shares with the rest of the file.
struct SkinContext {
  const tinygltf::Model& m;
  const std::string& name;
  const NodeGraph& graph;
  const std::vector<std::vector<NodeChannel>>& animations;
  ReadBudget* budget;
  Warnings* warnings;
};

// The skin's joints and their ancestors, in the scene's depth-first order,
// then those outside the scene in the same manner from their own roots.
// *slot_of_node receives each node's index in skin.joints (or -1).
Status SkinJointOrder(const SkinContext& c, const tinygltf::Skin& skin, const std::string& skin_label,
                      std::vector<int>* joint_order, std::vector<int>* slot_of_node) {
  const int node_count = static_cast<int>(c.m.nodes.size());
  std::vector<char> wanted(node_count, 0);
  slot_of_node->assign(node_count, -1);
  for (size_t k = 0; k < skin.joints.size(); ++k) {
    const int j = skin.joints[k];
    if (j < 0 || j >= node_count) {
      return Status::BadInput(skin_label + " joint " + std::to_string(k) + " refers to node " + std::to_string(j) +
                              ", which does not exist");
    }
    if ((*slot_of_node)[j] >= 0) return Status::BadInput(skin_label + " lists " + NodeLabel(c.m, j) + " twice");
    (*slot_of_node)[j] = static_cast<int>(k);
    for (int a = j; a >= 0 && !wanted[a]; a = c.graph.parent[a]) wanted[a] = 1;
  }
  std::vector<char> placed(node_count, 0);
  for (int n : c.graph.order) {
    if (wanted[n]) {
      joint_order->push_back(n);
      placed[n] = 1;
    }
  }
  for (int n = 0; n < node_count; ++n) {
    if (!wanted[n] || placed[n] || c.graph.parent[n] >= 0) continue;
    std::vector<int> stack{n};
    while (!stack.empty()) {
      const int x = stack.back();
      stack.pop_back();
      if (!wanted[x]) continue;
      joint_order->push_back(x);
      placed[x] = 1;
      const std::vector<int>& ch = c.m.nodes[x].children;
      for (auto it = ch.rbegin(); it != ch.rend(); ++it) stack.push_back(*it);
    }
  }
  return Status::Ok();
}

// The skeleton of the skin (joints with their bind matrices) and the helper
// bones skinfit wrote into node extras. *joint_of_node maps nodes to joints.
Status ReadSkeleton(const SkinContext& c, const tinygltf::Skin& skin, const std::string& skin_label,
                    GltfSkinnedMesh* sm, std::vector<int>* joint_of_node) {
  std::vector<int> joint_order, slot_of_node;
  Status s = SkinJointOrder(c, skin, skin_label, &joint_order, &slot_of_node);
  if (!s.ok()) return s;
  std::vector<double> ibm;
  if (skin.inverseBindMatrices >= 0) {
    int comps = 0;
    size_t n = 0;
    s = ReadAccessor(c.m, skin.inverseBindMatrices, skin_label + " inverseBindMatrices", &ibm, &comps, &n, c.budget);
    if (!s.ok()) return s;
    if (comps != 16 || n < skin.joints.size()) {
      return Status::BadInput(skin_label + ": inverseBindMatrices must be one MAT4 per joint");
    }
  }
  joint_of_node->assign(c.m.nodes.size(), -1);
  Skeleton& sk = sm->rig.skeleton;
  for (int n : joint_order) {
    const int p = c.graph.parent[n] >= 0 ? (*joint_of_node)[c.graph.parent[n]] : -1;
    Eigen::Affine3d bind = Eigen::Affine3d::Identity();
    const int slot = slot_of_node[n];
    if (slot >= 0 && !ibm.empty()) {
      for (int col = 0; col < 4; ++col)
        for (int r = 0; r < 4; ++r) bind.matrix()(r, col) = ibm[16 * slot + 4 * col + r];
      if (!bind.matrix().allFinite()) {
        return Status::BadInput(skin_label + ": inverse bind matrix of joint " + std::to_string(slot) +
                                " is not finite");
      }
    }
    (*joint_of_node)[n] = sk.AddJoint(c.graph.joint_name[n], p, c.graph.rest[n], bind, slot >= 0);
    sm->joint_nodes.push_back(n);
    sm->skin_slot.push_back(slot);
  }
  for (int j = 0; j < sk.size(); ++j) {
    const tinygltf::Value& extras = c.m.nodes[sm->joint_nodes[j]].extras;
    if (!extras.IsObject() || !extras.Has("skinfit_helper")) continue;
    HelperBone h;
    s = HelperFromJson(gltf_internal::ValueToJson(extras.Get("skinfit_helper")), sk,
                       c.name + ": " + NodeLabel(c.m, sm->joint_nodes[j]) + " extras.skinfit_helper", &h);
    if (!s.ok()) return s;
    h.helper_joint = j;
    h.name = sk.names[j];
    sm->rig.helpers.push_back(h);
  }
  return Status::Ok();
}

// Says what weight normalization did.
void WarnAboutWeights(const SkinContext& c, int node_index, const GltfSkinnedMesh& sm) {
  const WeightNormalizationStats& ws = sm.weight_stats;
  if (!c.warnings) return;
  if (ws.rows_rescaled > 0 || ws.zero_rows > 0) {
    c.warnings->push_back(
        c.name + ": " + NodeLabel(c.m, node_index) + ": weights of " + std::to_string(ws.rows_rescaled + ws.zero_rows) +
        " of " + std::to_string(sm.rig.weights.vertex_count()) + " vertices did not sum to 1 (sums from " +
        std::to_string(ws.min_sum) + " to " + std::to_string(ws.max_sum) + "); normalized" +
        (ws.zero_rows ? " (" + std::to_string(ws.zero_rows) + " with no weight were bound to their first joint)" : ""));
  }
  if (ws.rows_truncated > 0) {
    c.warnings->push_back(c.name + ": " + NodeLabel(c.m, node_index) + ": " + std::to_string(ws.rows_truncated) +
                          " vertices have more than 8 influences; the 8 largest are kept");
  }
}

// The file's clips retargeted to this skeleton.
Status RetargetClips(const SkinContext& c, int node_index, const std::vector<int>& joint_of_node, GltfSkinnedMesh* sm) {
  for (size_t a = 0; a < c.animations.size(); ++a) {
    Clip clip;
    clip.name = c.m.animations[a].name;
    for (const NodeChannel& nc : c.animations[a]) {
      const int j = joint_of_node[nc.node];
      if (j < 0) continue;
      Status s = c.budget->Take(nc.channel.times.size() + nc.channel.values.size(),
                                c.name + ": " + NodeLabel(c.m, node_index) + " animation " + std::to_string(a));
      if (!s.ok()) return s;
      Channel ch = nc.channel;
      ch.joint = j;
      clip.channels.push_back(std::move(ch));
    }
    sm->clips.push_back(std::move(clip));
  }
  return Status::Ok();
}

// Multi-weight enveloping coefficients written by skinfit (mesh extras).
Status ReadMwe(const SkinContext& c, int mesh, const std::vector<int>& slot_to_joint, GltfSkinnedMesh* sm) {
  const tinygltf::Value& mesh_extras = c.m.meshes[mesh].extras;
  if (!mesh_extras.IsObject() || !mesh_extras.Has("skinfit_mwe")) return Status::Ok();
  const nlohmann::json x = gltf_internal::ValueToJson(mesh_extras.Get("skinfit_mwe"));
  const std::string where = c.name + ": mesh " + std::to_string(mesh) + " extras.skinfit_mwe";
  auto int_field = [&x](const char* key, int fallback) {
    return x.is_object() && x.contains(key) && x[key].is_number_integer() ? x[key].get<int>() : fallback;
  };
  const int k = int_field("influences", 0), nv = int_field("vertices", -1);
  if (k < 1 || k > 8 || nv != sm->rig.mesh.vertex_count()) {
    return Status::BadInput(where + ": 'influences' must be 1 to 8 and 'vertices' the mesh's vertex count");
  }
  std::vector<double> js, cs;
  int comps = 0;
  size_t n = 0;
  Status s = ReadAccessor(c.m, int_field("joints", -1), where + " joints", &js, &comps, &n, c.budget);
  if (s.ok()) s = ReadAccessor(c.m, int_field("coefficients", -1), where + " coefficients", &cs, &comps, &n, c.budget);
  if (!s.ok()) return s;
  if (js.size() != static_cast<size_t>(k) * nv || cs.size() != 12 * js.size()) {
    return Status::BadInput(where + ": accessor sizes do not match " + std::to_string(nv) + " vertices x " +
                            std::to_string(k) + " influences");
  }
  MweWeights& mwe = sm->rig.mwe;
  mwe.joints.resize(k, nv);
  mwe.coefficients = std::move(cs);
  for (int v = 0; v < nv; ++v) {
    for (int i = 0; i < k; ++i) {
      const double slot = js[static_cast<size_t>(v) * k + i];
      if (!(slot >= 0) || slot >= static_cast<double>(slot_to_joint.size())) {
        return Status::BadInput(where + ": vertex " + std::to_string(v) + " refers to a joint the skin lacks");
      }
      mwe.joints(i, v) = slot_to_joint[static_cast<size_t>(slot)];
    }
  }
  // Coefficients are stored relative to the (normalized) LBS weights.
  const SkinWeights& w = sm->rig.weights;
  for (int v = 0; v < nv; ++v) {
    for (int i = 0; i < k; ++i) {
      double lbs = 0;
      for (int s2 = 0; s2 < w.max_influences(); ++s2)
        if (w.joints(s2, v) == mwe.joints(i, v)) lbs += w.weights(s2, v);
      for (int col = 0; col < 12; ++col) mwe.At(v, i)[col] += lbs;
    }
  }
  return Status::Ok();
}

// Stage 4, per skinned mesh node: its skeleton, primitives, weights, clips
// and MWE coefficients, as one rig.
Status ReadSkinnedMeshNode(const SkinContext& c, int node_index, GltfSkinnedMesh* sm) {
  const tinygltf::Model& m = c.m;
  const tinygltf::Node& node = m.nodes[node_index];
  if (node.mesh >= static_cast<int>(m.meshes.size())) {
    return Status::BadInput(c.name + ": " + NodeLabel(m, node_index) + " refers to mesh " + std::to_string(node.mesh) +
                            ", which does not exist");
  }
  if (node.skin >= static_cast<int>(m.skins.size())) {
    return Status::BadInput(c.name + ": " + NodeLabel(m, node_index) + " refers to skin " + std::to_string(node.skin) +
                            ", which does not exist");
  }
  const tinygltf::Skin& skin = m.skins[node.skin];
  const std::string skin_label =
      c.name + ": skin " + std::to_string(node.skin) + (skin.name.empty() ? "" : " '" + skin.name + "'");
  if (skin.joints.empty()) return Status::BadInput(skin_label + " has no joints");
  // Each skinned mesh node costs a pass over all nodes; thousands of nodes
  // sharing one mesh and skin must not cost node_count^2 for free.
  Status s = c.budget->Take(4 * m.nodes.size(), c.name + ": " + NodeLabel(m, node_index));
  if (!s.ok()) return s;
  sm->node = node_index;
  sm->mesh = node.mesh;
  sm->skin = node.skin;
  sm->rig.name = node.name.empty() ? m.meshes[node.mesh].name : node.name;
  std::vector<int> joint_of_node;
  s = ReadSkeleton(c, skin, skin_label, sm, &joint_of_node);
  if (!s.ok()) return s;
  std::vector<int> slot_to_joint(skin.joints.size());
  for (size_t k = 0; k < skin.joints.size(); ++k) slot_to_joint[k] = joint_of_node[skin.joints[k]];
  MatrixXi raw_joints;
  Eigen::MatrixXd raw_weights;
  s = ReadSkinnedPrimitives(m, c.name, node_index, slot_to_joint, sm, &raw_joints, &raw_weights, c.budget, c.warnings);
  if (!s.ok()) return s;
  const int k_out = std::min(8, std::max(1, sm->source_influences));
  sm->rig.weights = NormalizeRawWeights(raw_joints, raw_weights, k_out, &sm->weight_stats);
  WarnAboutWeights(c, node_index, *sm);
  s = RetargetClips(c, node_index, joint_of_node, sm);
  if (s.ok()) s = ReadMwe(c, node.mesh, slot_to_joint, sm);
  if (!s.ok()) return s;
  s = sm->rig.Validate();
  return s.WithPrefix(c.name + ": " + NodeLabel(m, node_index));
}

}  // namespace

Status ParseGltf(const std::string& data, const std::string& name, const std::string& base_dir, GltfAsset* asset,
                 Warnings* warnings, ExternalUris uris) {
  *asset = GltfAsset();
  asset->path = name;
  auto source = std::make_shared<GltfSourceModel>();
  tinygltf::Model& m = source->model;
  Status s = LoadModel(data, name, base_dir, &m, warnings, uris);
  if (!s.ok()) return s;
  const int node_count = static_cast<int>(m.nodes.size());
  asset->node_count = node_count;
  asset->mesh_count = static_cast<int>(m.meshes.size());
  asset->skin_count = static_cast<int>(m.skins.size());
  NodeGraph graph;
  s = ReadHierarchy(m, name, &asset->scene, &graph);
  if (!s.ok()) return s;
  // Stage 3: rest transforms, animations and names of all nodes.
  graph.rest.resize(node_count);
  int non_unit_rotations = 0;
  for (int n = 0; n < node_count; ++n) {
    s = NodeRest(m, n, name, &graph.rest[n], warnings, &non_unit_rotations);
    if (!s.ok()) return s;
  }
  if (non_unit_rotations > 0 && warnings) {
    warnings->push_back(name + ": " + std::to_string(non_unit_rotations) +
                        " node rotations were not unit quaternions; normalized");
  }
  std::vector<std::vector<NodeChannel>> animations;
  // Everything below is charged to one budget in proportion to the input size.
  ReadBudget budget = ReadBudget::ForModel(m, data.size());
  s = ReadAnimations(m, name, &animations, &asset->clips, &budget, warnings);
  if (!s.ok()) return s;
  graph.joint_name = UniqueJointNames(m, name, warnings);
  asset->node_names = graph.joint_name;
  asset->node_rest = graph.rest;
  for (size_t a = 0; a < animations.size(); ++a) {
    Clip clip;
    clip.name = m.animations[a].name;
    for (const NodeChannel& nc : animations[a]) {
      Channel ch = nc.channel;
      ch.joint = nc.node;
      clip.channels.push_back(std::move(ch));
    }
    asset->node_clips.push_back(std::move(clip));
  }
  // Stage 4: every skinned mesh node of the scene.
  const SkinContext context{m, name, graph, animations, &budget, warnings};
  bool morph_warned = false;
  for (int node_index : graph.order) {
    if (m.nodes[node_index].mesh < 0 || m.nodes[node_index].skin < 0) continue;
    GltfSkinnedMesh sm;
    s = ReadSkinnedMeshNode(context, node_index, &sm);
    if (!s.ok()) return s;
    if (sm.has_morph_targets && !morph_warned && warnings) {
      warnings->push_back(name + ": morph targets are not applied");
      morph_warned = true;
    }
    asset->skinned_meshes.push_back(std::move(sm));
  }
  asset->source = std::move(source);
  return Status::Ok();
}

Status ReadGltf(const std::string& path, GltfAsset* asset, Warnings* warnings, ExternalUris uris) {
  // A GLB's header declares its length: checked before reading the rest.
  std::string header;
  uint64_t size = 0;
  Status s = ReadFilePrefix(path, 12, &header, &size);
  if (!s.ok()) return s;
  if (header.size() >= 12 && header.compare(0, 4, "glTF") == 0) {
    uint32_t length = 0;
    for (int i = 0; i < 4; ++i) length |= static_cast<uint32_t>(static_cast<unsigned char>(header[8 + i])) << (8 * i);
    if (length != size) {
      return Status::BadInput(path + ": the GLB header declares " + std::to_string(length) + " bytes, the file has " +
                              std::to_string(size) + (length > size ? " (truncated)" : ""));
    }
  }
  std::string data;
  s = ReadFileToString(path, &data, InputKind::kBinary);
  if (!s.ok()) return s;
  return ParseGltf(data, path, FolderOf(path), asset, warnings, uris);
}

}  // namespace skinfit
