#include "io/gltf_writer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <set>
#include <sstream>

#include "io/atomic_file.h"
#include "io/file_kind.h"
#include "io/gltf_internal.h"
#include "io/helper_json.h"
#include "model/animation.h"
#include "model/mwe.h"

namespace skinfit {

using gltf_internal::AccessorBytes;
using gltf_internal::ElementSize;
using gltf_internal::NodeRest;
using gltf_internal::SetNodeTrs;
using gltf_internal::ReadAccessor;
using gltf_internal::Repack;

namespace {

// Extensions the repacking is known to keep intact (none of them refers to
// accessors or bufferViews that repacking renumbers).
bool IsSafeExtension(const std::string& e) {
  static const char* kSafe[] = {"KHR_texture_transform", "KHR_lights_punctual", "KHR_mesh_quantization",
                                "KHR_texture_basisu",    "EXT_texture_webp",    "KHR_materials_variants",
                                "KHR_xmp_json_ld"};
  if (e.rfind("KHR_materials_", 0) == 0) return true;
  for (const char* s : kSafe)
    if (e == s) return true;
  return false;
}

// Appends a new accessor whose bytes live in a temporary buffer (index
// `staging`) that repacking folds into the output buffer.
class AccessorBuilder {
 public:
  explicit AccessorBuilder(tinygltf::Model* m) : m_(m) {
    staging_ = static_cast<int>(m_->buffers.size());
    m_->buffers.emplace_back();
  }
  int staging() const { return staging_; }

  template <typename T>
  int Add(const std::vector<T>& data, int component_type, int type, size_t count, bool normalized, bool with_min_max) {
    tinygltf::Buffer& buf = m_->buffers[staging_];
    while (buf.data.size() % 4) buf.data.push_back(0);
    tinygltf::BufferView view;
    view.buffer = staging_;
    view.byteOffset = buf.data.size();
    view.byteLength = data.size() * sizeof(T);
    const unsigned char* p = reinterpret_cast<const unsigned char*>(data.data());
    buf.data.insert(buf.data.end(), p, p + view.byteLength);
    m_->bufferViews.push_back(view);
    tinygltf::Accessor acc;
    acc.bufferView = static_cast<int>(m_->bufferViews.size()) - 1;
    acc.componentType = component_type;
    acc.type = type;
    acc.count = count;
    acc.normalized = normalized;
    if (with_min_max && count > 0) {
      const size_t n = data.size() / count;
      acc.minValues.assign(n, std::numeric_limits<double>::infinity());
      acc.maxValues.assign(n, -std::numeric_limits<double>::infinity());
      for (size_t i = 0; i < count; ++i) {
        for (size_t c = 0; c < n; ++c) {
          acc.minValues[c] = std::min(acc.minValues[c], static_cast<double>(data[i * n + c]));
          acc.maxValues[c] = std::max(acc.maxValues[c], static_cast<double>(data[i * n + c]));
        }
      }
    }
    m_->accessors.push_back(acc);
    return static_cast<int>(m_->accessors.size()) - 1;
  }

 private:
  tinygltf::Model* m_;
  int staging_;
};

bool SameTrs(const Trs& a, const Trs& b) {
  const double tol = 1e-12;
  return (a.translation - b.translation).cwiseAbs().maxCoeff() <= tol * std::max(1.0, a.translation.norm()) &&
         std::min((a.rotation.coeffs() - b.rotation.coeffs()).cwiseAbs().maxCoeff(),
                  (a.rotation.coeffs() + b.rotation.coeffs()).cwiseAbs().maxCoeff()) <= tol &&
         (a.scale - b.scale).cwiseAbs().maxCoeff() <= tol * std::max(1.0, a.scale.norm());
}

// Float data of a 3 x n block, and whether it equals an existing accessor.
std::vector<float> FloatColumns(const Eigen::Matrix3Xd& m, int first, int count) {
  std::vector<float> out(3 * static_cast<size_t>(count));
  for (int i = 0; i < count; ++i)
    for (int r = 0; r < 3; ++r) out[3 * i + r] = static_cast<float>(m(r, first + i));
  return out;
}

bool AccessorEquals(const tinygltf::Model& m, int accessor, const std::vector<float>& data) {
  std::vector<double> v;
  int comps = 0;
  size_t n = 0;
  if (!ReadAccessor(m, accessor, "", &v, &comps, &n, nullptr).ok() || v.size() != data.size()) return false;
  for (size_t i = 0; i < v.size(); ++i)
    if (static_cast<float>(v[i]) != data[i]) return false;
  return true;
}

// A plain white, rough, non-metallic material (added once) under which
// COLOR_0 shows as it is.
int HeatmapMaterial(tinygltf::Model* m) {
  for (size_t i = 0; i < m->materials.size(); ++i) {
    if (m->materials[i].name == "skinfit heatmap") return static_cast<int>(i);
  }
  tinygltf::Material mat;
  mat.name = "skinfit heatmap";
  mat.pbrMetallicRoughness.baseColorFactor = {1, 1, 1, 1};
  mat.pbrMetallicRoughness.metallicFactor = 0;
  mat.pbrMetallicRoughness.roughnessFactor = 1;
  mat.doubleSided = true;
  m->materials.push_back(mat);
  return static_cast<int>(m->materials.size()) - 1;
}

// The node of every joint: existing ones (their TRS updated), new nodes for
// joints added after reading (helpers).
std::vector<int> JointNodes(const GltfAsset& asset, const GltfSkinnedMesh& sm, tinygltf::Model* m) {
  const Skeleton& sk = sm.rig.skeleton;
  const int scene = asset.scene >= 0 ? asset.scene : -1;
  std::vector<int> node_of(sk.size(), -1);
  for (int j = 0; j < sk.size(); ++j) {
    if (j < static_cast<int>(sm.joint_nodes.size())) {
      node_of[j] = sm.joint_nodes[j];
      Trs current;
      if (NodeRest(*m, node_of[j], asset.path, &current, nullptr, nullptr).ok() && SameTrs(current, sk.rest[j])) {
        continue;
      }
      SetNodeTrs(sk.rest[j], &m->nodes[node_of[j]]);
      continue;
    }
    tinygltf::Node node;
    node.name = sk.names[j];
    SetNodeTrs(sk.rest[j], &node);
    m->nodes.push_back(node);
    node_of[j] = static_cast<int>(m->nodes.size()) - 1;
    const int p = sk.parents[j];
    if (p >= 0) {
      m->nodes[node_of[p]].children.push_back(node_of[j]);
    } else if (scene >= 0) {
      m->scenes[scene].nodes.push_back(node_of[j]);
    }
  }
  return node_of;
}

// The skin (a copy when another skinned mesh already rewrote it): deforming
// joints added, inverse bind matrices rewritten. *slot_of receives each
// joint's index in skin.joints (or -1); *skin_index the skin.
Status RewriteSkin(const GltfAsset& asset, const GltfSkinnedMesh& sm, const std::vector<int>& node_of,
                   tinygltf::Model* m, AccessorBuilder* builder, std::set<int>* skins_done, std::vector<int>* slot_of,
                   int* skin_index) {
  const Skeleton& sk = sm.rig.skeleton;
  *skin_index = sm.skin;
  if (skins_done->count(*skin_index)) {
    m->skins.push_back(m->skins[*skin_index]);
    *skin_index = static_cast<int>(m->skins.size()) - 1;
  }
  skins_done->insert(*skin_index);
  m->nodes[sm.node].skin = *skin_index;
  tinygltf::Skin& skin = m->skins[*skin_index];
  slot_of->assign(sk.size(), -1);
  for (int j = 0; j < sk.size(); ++j) {
    if (j < static_cast<int>(sm.skin_slot.size()) && sm.skin_slot[j] >= 0) (*slot_of)[j] = sm.skin_slot[j];
  }
  for (int j = 0; j < sk.size(); ++j) {
    if (sk.deforms[j] && (*slot_of)[j] < 0) {
      (*slot_of)[j] = static_cast<int>(skin.joints.size());
      skin.joints.push_back(node_of[j]);
    }
  }
  std::vector<float> ibm(16 * skin.joints.size(), 0.0f);
  for (size_t s = 0; s < skin.joints.size(); ++s) {
    for (int c = 0; c < 4; ++c) ibm[16 * s + 5 * c] = 1.0f;
  }
  for (int j = 0; j < sk.size(); ++j) {
    if ((*slot_of)[j] < 0) continue;
    const Eigen::Matrix4d& b = sk.inverse_bind[j].matrix();
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) ibm[16 * (*slot_of)[j] + 4 * c + r] = static_cast<float>(b(r, c));
  }
  skin.inverseBindMatrices =
      builder->Add(ibm, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, skin.joints.size(), false, false);
  if (skin.joints.size() > 65535) return Status::BadInput(asset.path + ": skin has more than 65535 joints");
  return Status::Ok();
}

// POSITION and NORMAL (new accessors only where they changed) and COLOR_0
// (the heatmap) of one primitive.
void WriteVertexAttributes(const GltfSkinnedMesh& sm, const MeshPart& part, tinygltf::Model* m,
                           AccessorBuilder* builder, tinygltf::Primitive* prim) {
  const Mesh& rm = sm.rig.mesh;
  const auto pos_it = prim->attributes.find("POSITION");
  const std::vector<float> pos = FloatColumns(rm.positions, part.first_vertex, part.vertex_count);
  if (pos_it == prim->attributes.end() || !AccessorEquals(*m, pos_it->second, pos)) {
    prim->attributes["POSITION"] =
        builder->Add(pos, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, part.vertex_count, false, true);
  }
  if (rm.has_normals()) {
    const std::vector<float> nrm = FloatColumns(rm.normals, part.first_vertex, part.vertex_count);
    const auto it = prim->attributes.find("NORMAL");
    if (it == prim->attributes.end() || !AccessorEquals(*m, it->second, nrm)) {
      prim->attributes["NORMAL"] =
          builder->Add(nrm, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, part.vertex_count, false, false);
    }
  }
  if (sm.vertex_colors.cols() == rm.vertex_count() && rm.vertex_count() > 0) {
    std::vector<float> col = FloatColumns(sm.vertex_colors, part.first_vertex, part.vertex_count);
    for (float& x : col) x = std::min(1.0f, std::max(0.0f, x));
    prim->attributes["COLOR_0"] =
        builder->Add(col, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, part.vertex_count, false, false);
    prim->material = HeatmapMaterial(m);
  }
}

// The WEIGHTS_<set> accessor of one primitive in the chosen format.
int WeightsAccessor(const SkinWeights& w, const MeshPart& part, int set, int sets, const std::vector<double>& wv,
                    const GltfWriteOptions& options, AccessorBuilder* builder) {
  if (options.weights_format == WeightsFormat::kFloat) {
    std::vector<float> wf(wv.begin(), wv.end());
    return builder->Add(wf, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, part.vertex_count, false, false);
  }
  // Quantize each vertex over all its K slots at once, so the sum over every
  // set is exact; this set stores its four.
  const uint32_t max_value = options.weights_format == WeightsFormat::kUnsignedShort ? 65535u : 255u;
  std::vector<uint32_t> q(4 * static_cast<size_t>(part.vertex_count));
  std::vector<double> all(8 * static_cast<size_t>(sets));
  std::vector<uint32_t> qall(all.size());
  for (int i = 0; i < part.vertex_count; ++i) {
    const int v = part.first_vertex + i;
    for (int s = 0; s < 4 * sets; ++s) all[s] = s < w.max_influences() ? w.weights(s, v) : 0.0;
    QuantizeWeights(all.data(), 4 * sets, max_value, qall.data());
    for (int c = 0; c < 4; ++c) q[4 * i + c] = qall[4 * set + c];
  }
  if (max_value == 65535u) {
    std::vector<uint16_t> qs(q.begin(), q.end());
    return builder->Add(qs, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC4, part.vertex_count, true, false);
  }
  std::vector<uint8_t> qb(q.begin(), q.end());
  return builder->Add(qb, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_TYPE_VEC4, part.vertex_count, true, false);
}

// JOINTS_n / WEIGHTS_n of one primitive (the old sets removed first).
void WriteSkinAttributes(const SkinWeights& w, const MeshPart& part, const std::vector<int>& slot_of, bool use_u16,
                         const GltfWriteOptions& options, AccessorBuilder* builder, tinygltf::Primitive* prim) {
  const int k = std::max(1, w.max_influences());
  const int sets = (k + 3) / 4;
  for (int set = 0;; ++set) {
    const std::string js = "JOINTS_" + std::to_string(set), ws = "WEIGHTS_" + std::to_string(set);
    if (!prim->attributes.count(js) && !prim->attributes.count(ws) && set >= sets) break;
    prim->attributes.erase(js);
    prim->attributes.erase(ws);
  }
  for (int set = 0; set < sets; ++set) {
    std::vector<uint16_t> j16(4 * static_cast<size_t>(part.vertex_count), 0);
    std::vector<double> wv(4 * static_cast<size_t>(part.vertex_count), 0.0);
    for (int i = 0; i < part.vertex_count; ++i) {
      const int v = part.first_vertex + i;
      for (int c = 0; c < 4; ++c) {
        const int slot = 4 * set + c;
        if (slot >= w.max_influences() || w.weights(slot, v) == 0) continue;
        j16[4 * i + c] = static_cast<uint16_t>(slot_of[w.joints(slot, v)]);
        wv[4 * i + c] = w.weights(slot, v);
      }
    }
    int ja;
    if (use_u16) {
      ja = builder->Add(j16, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC4, part.vertex_count, false,
                        false);
    } else {
      std::vector<uint8_t> j8(j16.begin(), j16.end());
      ja = builder->Add(j8, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_TYPE_VEC4, part.vertex_count, false, false);
    }
    prim->attributes["JOINTS_" + std::to_string(set)] = ja;
    prim->attributes["WEIGHTS_" + std::to_string(set)] = WeightsAccessor(w, part, set, sets, wv, options, builder);
  }
}

// Multi-weight enveloping: two accessors named from the mesh's extras (joint
// slots, then 12 coefficients per influence, row major).
void WriteMwe(const GltfSkinnedMesh& sm, const std::vector<int>& slot_of, AccessorBuilder* builder,
              tinygltf::Mesh* out_mesh) {
  tinygltf::Mesh& mesh = *out_mesh;
  const SkinWeights& w = sm.rig.weights;
  const MweWeights& mwe = sm.rig.mwe;
  std::vector<uint16_t> js;
  std::vector<float> cs;
  for (int v = 0; v < mwe.vertex_count(); ++v) {
    for (int k = 0; k < mwe.max_influences(); ++k) {
      int j = mwe.joints(k, v);
      if (slot_of[j] < 0) {
        // A padded slot (no weight) on a joint outside the skin: any skin
        // joint will do, as long as the difference is taken against it.
        j = static_cast<int>(std::find(slot_of.begin(), slot_of.end(), 0) - slot_of.begin());
      }
      js.push_back(static_cast<uint16_t>(slot_of[j]));
      // Stored as the difference from the LBS weight of the same joint, so
      // that float storage costs nothing where MWE stays at LBS.
      double lbs = 0;
      for (int s2 = 0; s2 < w.max_influences(); ++s2)
        if (w.joints(s2, v) == j) lbs += w.weights(s2, v);
      for (int i = 0; i < 12; ++i) cs.push_back(static_cast<float>(mwe.At(v, k)[i] - lbs));
    }
  }
  const int ja =
      builder->Add(js, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_SCALAR, js.size(), false, false);
  const int ca = builder->Add(cs, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_SCALAR, cs.size(), false, false);
  nlohmann::json extras = mesh.extras.IsObject() ? gltf_internal::ValueToJson(mesh.extras) : nlohmann::json::object();
  extras["skinfit_mwe"] = {
      {"version", 1},
      {"vertices", mwe.vertex_count()},
      {"influences", mwe.max_influences()},
      {"joints", ja},
      {"coefficients", ca},
      {"layout",
       "per vertex (primitives in order), per influence: a skin joint index in 'joints'; "
       "12 numbers in 'coefficients': W (3 x 4, row major) minus the vertex's LBS weight of that joint; "
       "v' = sum_k (W_k o S_k) [u; 1], S_k = joint world matrix * inverse bind matrix"}};
  mesh.extras = gltf_internal::JsonToValue(extras);
}

// Helper bones: their definition in the node's extras, and their motion
// baked into every animation so that any viewer plays the deformation.
void WriteHelpers(const GltfSkinnedMesh& sm, const std::vector<int>& node_of, tinygltf::Model* m,
                  AccessorBuilder* builder) {
  const Skeleton& sk = sm.rig.skeleton;
  for (const HelperBone& h : sm.rig.helpers) {
    m->nodes[node_of[h.helper_joint]].extras = gltf_internal::JsonToValue({{"skinfit_helper", HelperToJson(h, sk)}});
  }
  for (size_t a = 0; a < sm.clips.size() && a < m->animations.size() && !sm.rig.helpers.empty(); ++a) {
    const Clip& clip = sm.clips[a];
    tinygltf::Animation& anim = m->animations[a];
    for (const HelperBone& h : sm.rig.helpers) {
      std::vector<int> drivers = {h.joint};
      if (h.driver >= 0) drivers.push_back(h.driver);
      drivers.insert(drivers.end(), h.drivers.begin(), h.drivers.end());
      std::vector<double> times;
      for (const Channel& ch : clip.channels) {
        if (std::find(drivers.begin(), drivers.end(), ch.joint) != drivers.end()) {
          times.insert(times.end(), ch.times.begin(), ch.times.end());
        }
      }
      if (times.empty()) times.push_back(clip.StartTime());
      std::sort(times.begin(), times.end());
      times.erase(std::unique(times.begin(), times.end()), times.end());
      std::vector<float> input(times.begin(), times.end()), t_out, r_out, s_out;
      for (double t : times) {
        const Pose pose = sm.rig.CompletePose(PoseAt(sk, clip, t));
        const Trs& l = pose.local[h.helper_joint];
        for (int c = 0; c < 3; ++c) {
          t_out.push_back(static_cast<float>(l.translation[c]));
          s_out.push_back(static_cast<float>(l.scale[c]));
        }
        const Eigen::Quaterniond q = l.rotation.normalized();
        for (double c : {q.x(), q.y(), q.z(), q.w()}) r_out.push_back(static_cast<float>(c));
      }
      const int in_acc =
          builder->Add(input, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_SCALAR, input.size(), false, true);
      const std::pair<const char*, std::vector<float>*> outputs[] = {
          {"translation", &t_out}, {"rotation", &r_out}, {"scale", &s_out}};
      for (const auto& [path, data] : outputs) {
        const bool rot = std::string(path) == "rotation";
        tinygltf::AnimationSampler sampler;
        sampler.input = in_acc;
        sampler.output = builder->Add(*data, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                      rot ? TINYGLTF_TYPE_VEC4 : TINYGLTF_TYPE_VEC3, input.size(), false, false);
        sampler.interpolation = "LINEAR";
        anim.samplers.push_back(sampler);
        tinygltf::AnimationChannel channel;
        channel.sampler = static_cast<int>(anim.samplers.size()) - 1;
        channel.target_node = node_of[h.helper_joint];
        channel.target_path = path;
        anim.channels.push_back(channel);
      }
    }
  }
}

Status UpdateSkinnedMesh(const GltfAsset& asset, const GltfSkinnedMesh& sm, const GltfWriteOptions& options,
                         tinygltf::Model* m, AccessorBuilder* builder, std::set<int>* meshes_done,
                         std::set<int>* skins_done) {
  const std::vector<int> node_of = JointNodes(asset, sm, m);
  std::vector<int> slot_of;
  int skin_index = -1;
  Status s = RewriteSkin(asset, sm, node_of, m, builder, skins_done, &slot_of, &skin_index);
  if (!s.ok()) return s;
  // Mesh: a copy when another skinned mesh already rewrote this one.
  int mesh_index = sm.mesh;
  if (meshes_done->count(mesh_index)) {
    m->meshes.push_back(m->meshes[mesh_index]);
    mesh_index = static_cast<int>(m->meshes.size()) - 1;
  }
  meshes_done->insert(mesh_index);
  m->nodes[sm.node].mesh = mesh_index;
  const Mesh& rm = sm.rig.mesh;
  if (rm.parts.size() != m->meshes[mesh_index].primitives.size()) {
    return Status::BadInput(asset.path + ": rig '" + sm.rig.name + "' has " + std::to_string(rm.parts.size()) +
                            " mesh parts but the glTF mesh has " +
                            std::to_string(m->meshes[mesh_index].primitives.size()) + " primitives");
  }
  const bool use_u16 = m->skins[skin_index].joints.size() > 256;
  for (size_t p = 0; p < rm.parts.size(); ++p) {
    // HeatmapMaterial may grow m->materials, never m->meshes: the reference stays valid.
    tinygltf::Primitive& prim = m->meshes[mesh_index].primitives[p];
    WriteVertexAttributes(sm, rm.parts[p], m, builder, &prim);
    WriteSkinAttributes(sm.rig.weights, rm.parts[p], slot_of, use_u16, options, builder, &prim);
  }
  if (!sm.rig.mwe.empty()) WriteMwe(sm, slot_of, builder, &m->meshes[mesh_index]);
  WriteHelpers(sm, node_of, m, builder);
  return Status::Ok();
}

// tinygltf calls this for images with a URI: keep the URI, write nothing.
bool KeepImageUri(const std::string*, const std::string*, const tinygltf::Image*, bool, std::string*, void*) {
  return false;
}

// What GltfAsset::clips says of a clip.
GltfClipInfo ClipInfo(const Clip& clip) {
  GltfClipInfo info;
  info.name = clip.name;
  info.start = clip.StartTime();
  info.end = clip.EndTime();
  info.channel_count = static_cast<int>(clip.channels.size());
  info.max_keys = clip.MaxKeyCount();
  return info;
}

// A clip as a glTF animation on the joints' nodes (joint j is node node_of[j]).
Status AppendClip(const Clip& clip, const std::vector<int>& node_of, tinygltf::Model* m) {
  Status s = clip.Validate(static_cast<int>(node_of.size()));
  if (!s.ok()) return s.WithPrefix("clip '" + clip.name + "'");
  tinygltf::Animation anim;
  anim.name = clip.name;
  AccessorBuilder builder(m);  // its staging buffer is folded in when the asset is written
  for (const Channel& ch : clip.channels) {
    if (ch.interpolation != Interpolation::kLinear) {
      return Status::BadInput("clip '" + clip.name + "': only linear channels are written");
    }
    const std::vector<float> times(ch.times.begin(), ch.times.end()), values(ch.values.begin(), ch.values.end());
    tinygltf::AnimationSampler sampler;
    sampler.input = builder.Add(times, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_SCALAR, times.size(), false, true);
    sampler.output = builder.Add(values, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                 ch.components() == 4 ? TINYGLTF_TYPE_VEC4 : TINYGLTF_TYPE_VEC3, times.size(), false,
                                 false);
    sampler.interpolation = "LINEAR";
    anim.samplers.push_back(sampler);
    tinygltf::AnimationChannel channel;
    channel.sampler = static_cast<int>(anim.samplers.size()) - 1;
    channel.target_node = node_of[ch.joint];
    channel.target_path = ch.path == ChannelPath::kTranslation ? "translation"
                          : ch.path == ChannelPath::kRotation  ? "rotation"
                                                               : "scale";
    anim.channels.push_back(channel);
  }
  m->animations.push_back(anim);
  return Status::Ok();
}

}  // namespace

Status MakeGltfAsset(const Rig& rig, GltfAsset* asset, const std::vector<Clip>& clips) {
  Status s = rig.Validate();
  if (!s.ok()) return s;
  auto source = std::make_shared<GltfSourceModel>();
  tinygltf::Model& m = source->model;
  m.asset.version = "2.0";
  const Skeleton& sk = rig.skeleton;
  GltfSkinnedMesh sm;
  sm.rig = rig;
  m.scenes.emplace_back();
  m.defaultScene = 0;
  for (int j = 0; j < sk.size(); ++j) {
    tinygltf::Node node;
    node.name = sk.names[j];
    SetNodeTrs(sk.rest[j], &node);
    m.nodes.push_back(node);
    if (sk.parents[j] >= 0) {
      m.nodes[sk.parents[j]].children.push_back(j);
    } else {
      m.scenes[0].nodes.push_back(j);
    }
    sm.joint_nodes.push_back(j);
  }
  tinygltf::Skin skin;
  for (int j = 0; j < sk.size(); ++j) {
    sm.skin_slot.push_back(sk.deforms[j] ? static_cast<int>(skin.joints.size()) : -1);
    if (sk.deforms[j]) skin.joints.push_back(j);
  }
  m.skins.push_back(skin);
  // Indices per part (positions and skin attributes are written by WriteGltf).
  const Mesh& mesh = rig.mesh;
  std::vector<MeshPart> parts = mesh.parts;
  if (parts.empty()) parts.push_back(MeshPart{rig.name, 0, mesh.vertex_count()});
  sm.rig.mesh.parts = parts;
  std::vector<std::vector<uint32_t>> indices(parts.size());
  for (int t = 0; t < mesh.triangles.cols(); ++t) {
    const int v0 = mesh.triangles(0, t);
    size_t p = 0;
    while (p + 1 < parts.size() && v0 >= parts[p + 1].first_vertex) ++p;
    for (int c = 0; c < 3; ++c) {
      const int v = mesh.triangles(c, t);
      if (v < parts[p].first_vertex || v >= parts[p].first_vertex + parts[p].vertex_count) {
        return Status::BadInput("triangle " + std::to_string(t) + " spans two mesh parts");
      }
      indices[p].push_back(static_cast<uint32_t>(v - parts[p].first_vertex));
    }
  }
  m.buffers.emplace_back();
  tinygltf::Mesh gm;
  gm.name = rig.name;
  for (size_t p = 0; p < parts.size(); ++p) {
    tinygltf::Primitive prim;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    if (!indices[p].empty()) {
      std::vector<unsigned char>& buf = m.buffers[0].data;
      tinygltf::BufferView view;
      view.buffer = 0;
      view.byteOffset = buf.size();
      view.byteLength = indices[p].size() * 4;
      const unsigned char* b = reinterpret_cast<const unsigned char*>(indices[p].data());
      buf.insert(buf.end(), b, b + view.byteLength);
      m.bufferViews.push_back(view);
      tinygltf::Accessor acc;
      acc.bufferView = static_cast<int>(m.bufferViews.size()) - 1;
      acc.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
      acc.type = TINYGLTF_TYPE_SCALAR;
      acc.count = indices[p].size();
      m.accessors.push_back(acc);
      prim.indices = static_cast<int>(m.accessors.size()) - 1;
    }
    gm.primitives.push_back(prim);
    sm.rig.mesh.parts[p].source_mesh = 0;
    sm.rig.mesh.parts[p].source_primitive = static_cast<int>(p);
  }
  m.meshes.push_back(gm);
  std::vector<int> node_of(sk.size());
  std::iota(node_of.begin(), node_of.end(), 0);
  for (const Clip& clip : clips) {
    s = AppendClip(clip, node_of, &m);
    if (!s.ok()) return s;
    sm.clips.push_back(clip);
  }
  tinygltf::Node mesh_node;
  mesh_node.name = rig.name.empty() ? "mesh" : rig.name;
  mesh_node.mesh = 0;
  mesh_node.skin = 0;
  m.nodes.push_back(mesh_node);
  sm.node = static_cast<int>(m.nodes.size()) - 1;
  m.scenes[0].nodes.push_back(sm.node);
  for (MeshPart& part : sm.rig.mesh.parts) part.source_node = sm.node;
  sm.mesh = 0;
  sm.skin = 0;
  *asset = GltfAsset();
  asset->path = rig.name;
  asset->scene = 0;
  asset->node_count = static_cast<int>(m.nodes.size());
  asset->mesh_count = 1;
  asset->skin_count = 1;
  for (const Clip& clip : clips) {
    asset->clips.push_back(ClipInfo(clip));
    asset->node_clips.push_back(clip);
  }
  if (!clips.empty()) {
    // The joints' nodes as a pose source (the mesh node, last, is no joint).
    asset->node_names = sk.names;
    asset->node_names.push_back(m.nodes.back().name);
    asset->node_rest = sk.rest;
    asset->node_rest.push_back(Trs());
  }
  asset->skinned_meshes.push_back(std::move(sm));
  asset->source = std::move(source);
  return Status::Ok();
}

Status AddClip(const Clip& clip, int skinned_mesh, GltfAsset* asset) {
  if (!asset->source) return Status::BadInput("the asset was not read from a glTF file");
  GltfSkinnedMesh& sm = asset->skinned_meshes[skinned_mesh];
  auto source = std::make_shared<GltfSourceModel>(*asset->source);
  Status s = AppendClip(clip, sm.joint_nodes, &source->model);
  if (!s.ok()) return s;
  // Every skinned mesh has a clip per animation: the others' is empty.
  for (GltfSkinnedMesh& other : asset->skinned_meshes) {
    if (&other == &sm) continue;
    Clip none;
    none.name = clip.name;
    other.clips.push_back(none);
  }
  sm.clips.push_back(clip);
  asset->clips.push_back(ClipInfo(clip));
  Clip on_nodes = clip;
  for (Channel& ch : on_nodes.channels) ch.joint = sm.joint_nodes[ch.joint];
  asset->node_clips.push_back(on_nodes);
  asset->source = std::move(source);
  return Status::Ok();
}

void QuantizeWeights(const double* weights, int k, uint32_t max_value, uint32_t* out) {
  std::vector<double> frac(k);
  uint64_t sum = 0;
  for (int i = 0; i < k; ++i) {
    const double scaled = std::max(0.0, weights[i]) * max_value;
    out[i] = static_cast<uint32_t>(std::floor(scaled));
    frac[i] = scaled - out[i];
    sum += out[i];
  }
  std::vector<int> order(k);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return frac[a] > frac[b]; });
  for (int i = 0; sum < max_value && i < k; ++i, ++sum) ++out[order[i]];
  // Inputs summing above 1 (by rounding) take the excess from the largest.
  while (sum > max_value) {
    int largest = static_cast<int>(std::max_element(out, out + k) - out);
    --out[largest];
    --sum;
  }
}

Status WriteGltfToString(const GltfAsset& asset, bool binary, const GltfWriteOptions& options, std::string* out,
                         Warnings* warnings) {
  if (!asset.source) return Status::BadInput("the asset was not read from a glTF file");
  tinygltf::Model m = asset.source->model;
  for (const std::string& e : m.extensionsUsed) {
    if (!IsSafeExtension(e)) {
      return Status::BadInput(asset.path + ": cannot rewrite a file that uses the extension " + e);
    }
  }
  AccessorBuilder builder(&m);
  std::set<int> meshes_done, skins_done;
  for (const GltfSkinnedMesh& sm : asset.skinned_meshes) {
    Status s = sm.rig.Validate();
    if (!s.ok()) return s.WithPrefix("rig '" + sm.rig.name + "'");
    s = UpdateSkinnedMesh(asset, sm, options, &m, &builder, &meshes_done, &skins_done);
    if (!s.ok()) return s;
  }
  Status s = Repack(&m);
  if (!s.ok()) return s.WithPrefix(asset.path);
  m.asset.generator = options.generator;
  if (!options.extras.is_null()) {
    tinygltf::Value::Object extras;
    if (m.asset.extras.IsObject()) {
      for (const std::string& k : m.asset.extras.Keys()) extras[k] = m.asset.extras.Get(k);
    }
    extras["skinfit"] = gltf_internal::JsonToValue(options.extras);
    m.asset.extras = tinygltf::Value(std::move(extras));
  }
  if (m.asset.version.empty()) m.asset.version = "2.0";
  for (const tinygltf::Image& img : m.images) {
    if (!img.uri.empty() && warnings) {
      warnings->push_back("image '" + img.uri + "' is referenced by its relative URI, not embedded");
      break;
    }
  }
  tinygltf::TinyGLTF writer;
  writer.SetImageWriter(&KeepImageUri, nullptr);
  std::ostringstream ss;
  if (!writer.WriteGltfSceneToStream(&m, ss, !binary, binary)) {
    return Status::WriteFailed("could not serialize the glTF");
  }
  *out = ss.str();
  return Status::Ok();
}

const char* WeightsFormatName(WeightsFormat format) {
  switch (format) {
    case WeightsFormat::kUnsignedShort:
      return "u16";
    case WeightsFormat::kUnsignedByte:
      return "u8";
    case WeightsFormat::kFloat:
      break;
  }
  return "float";
}

bool ParseWeightsFormat(const std::string& name, WeightsFormat* format) {
  for (WeightsFormat f : {WeightsFormat::kFloat, WeightsFormat::kUnsignedShort, WeightsFormat::kUnsignedByte}) {
    if (name == WeightsFormatName(f)) {
      *format = f;
      return true;
    }
  }
  return false;
}

Status WriteGltf(const GltfAsset& asset, const std::string& path, const GltfWriteOptions& options, Warnings* warnings) {
  const bool binary = KindOfFile(path) == FileKind::kGltfBinary;
  std::string data;
  Status s = WriteGltfToString(asset, binary, options, &data, warnings);
  if (!s.ok()) return s;
  return WriteFileAtomically(path, data);
}

}  // namespace skinfit
