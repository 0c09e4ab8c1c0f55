// The writer's repacking of a glTF's binary data (io/gltf_internal.h Repack).
#include <algorithm>
#include <cstring>
#include <vector>

#include "io/gltf_internal.h"

namespace skinfit {
namespace gltf_internal {

namespace {

// The "skinfit_mwe" extras of a mesh, or null.
const tinygltf::Value* MweExtras(const tinygltf::Mesh& mesh) {
  if (!mesh.extras.IsObject() || !mesh.extras.Has("skinfit_mwe")) return nullptr;
  return &mesh.extras.Get("skinfit_mwe");
}

// Per accessor, the role that decides its view's target: -1 unused, 0 other,
// 1 vertex attribute, 2 indices.
std::vector<int> AccessorRoles(const tinygltf::Model& m) {
  const int na = static_cast<int>(m.accessors.size());
  std::vector<int> role(na, -1);
  auto use = [&](int a, int r) {
    if (a >= 0 && a < na) role[a] = std::max(role[a], r);
  };
  for (const tinygltf::Mesh& mesh : m.meshes) {
    for (const tinygltf::Primitive& prim : mesh.primitives) {
      for (const auto& [name, a] : prim.attributes) use(a, 1);
      for (const auto& target : prim.targets)
        for (const auto& [name, a] : target) use(a, 1);
      use(prim.indices, 2);
    }
  }
  for (const tinygltf::Skin& skin : m.skins) use(skin.inverseBindMatrices, 0);
  for (const tinygltf::Mesh& mesh : m.meshes) {
    if (const tinygltf::Value* x = MweExtras(mesh)) {
      if (x->Has("joints") && x->Get("joints").IsInt()) use(x->Get("joints").Get<int>(), 0);
      if (x->Has("coefficients") && x->Get("coefficients").IsInt()) use(x->Get("coefficients").Get<int>(), 0);
    }
  }
  for (const tinygltf::Animation& anim : m.animations) {
    for (const tinygltf::AnimationSampler& s : anim.samplers) {
      use(s.input, 0);
      use(s.output, 0);
    }
  }
  return role;
}

// Every reference must name an accessor (parts of the file the reader does
// not use, such as unskinned meshes, were never checked).
Status CheckAccessorReferences(const tinygltf::Model& m) {
  const int na = static_cast<int>(m.accessors.size());
  auto valid = [&](int a) { return a >= 0 && a < na; };
  for (size_t mi = 0; mi < m.meshes.size(); ++mi) {
    for (const tinygltf::Primitive& prim : m.meshes[mi].primitives) {
      bool ok = prim.indices < 0 || valid(prim.indices);
      for (const auto& [name, a] : prim.attributes) ok = ok && valid(a);
      for (const auto& target : prim.targets)
        for (const auto& [name, a] : target) ok = ok && valid(a);
      if (!ok) return Status::BadInput("mesh " + std::to_string(mi) + " refers to an accessor that does not exist");
    }
  }
  for (size_t si = 0; si < m.skins.size(); ++si) {
    const int a = m.skins[si].inverseBindMatrices;
    if (a >= 0 && !valid(a))
      return Status::BadInput("skin " + std::to_string(si) + " refers to an accessor that does not exist");
  }
  for (size_t ai = 0; ai < m.animations.size(); ++ai) {
    for (const tinygltf::AnimationSampler& smp : m.animations[ai].samplers) {
      if (!valid(smp.input) || !valid(smp.output)) {
        return Status::BadInput("animation " + std::to_string(ai) + " refers to an accessor that does not exist");
      }
    }
  }
  return Status::Ok();
}

// The one output buffer and its views, filled in order.
struct Packed {
  tinygltf::Buffer buffer;
  std::vector<tinygltf::BufferView> views;
  std::vector<tinygltf::Accessor> accessors;
  std::vector<int> remap;  // source accessor -> output accessor, or -1

  int AddView(const unsigned char* data, size_t len, int target, size_t stride) {
    while (buffer.data.size() % 4) buffer.data.push_back(0);
    tinygltf::BufferView v;
    v.buffer = 0;
    v.byteOffset = buffer.data.size();
    v.byteLength = len;
    v.target = target;
    v.byteStride = stride;
    buffer.data.insert(buffer.data.end(), data, data + len);
    views.push_back(v);
    return static_cast<int>(views.size()) - 1;
  }
};

// The used accessors' bytes, each into a view of its own (vertex attribute
// elements padded to 4-byte boundaries), bounded by the source buffers.
Status PackAccessors(const tinygltf::Model& m, const std::vector<int>& role, Packed* out) {
  const int na = static_cast<int>(m.accessors.size());
  ReadBudget budget = ReadBudget::ForModel(m, 0);
  out->remap.assign(na, -1);
  for (int a = 0; a < na; ++a) {
    if (role[a] < 0) continue;
    std::vector<unsigned char> bytes;
    Status s = AccessorBytes(m, a, &bytes, &budget);
    if (!s.ok()) return s.WithPrefix("accessor " + std::to_string(a));
    tinygltf::Accessor acc = m.accessors[a];
    const size_t elem = ElementSize(acc.type, acc.componentType);
    size_t stride = 0;
    if (role[a] == 1 && elem % 4 != 0) {
      stride = (elem + 3) & ~size_t(3);
      std::vector<unsigned char> padded(acc.count * stride, 0);
      for (size_t i = 0; i < acc.count; ++i) std::memcpy(&padded[i * stride], &bytes[i * elem], elem);
      bytes.swap(padded);
    }
    const int target = role[a] == 1   ? TINYGLTF_TARGET_ARRAY_BUFFER
                       : role[a] == 2 ? TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER
                                      : 0;
    acc.bufferView = out->AddView(bytes.data(), bytes.size(), target, stride);
    acc.byteOffset = 0;
    acc.sparse.isSparse = false;
    acc.sparse.count = 0;
    out->remap[a] = static_cast<int>(out->accessors.size());
    out->accessors.push_back(std::move(acc));
  }
  return Status::Ok();
}

// Images no texture uses are dropped (their bytes are not the output's to
// carry), the others renumbered; kept as they are when a texture names its
// image in an extension (KHR_texture_basisu, EXT_texture_webp: "source"),
// whose index the renumbering would not reach. The kept ones' bytes (a view
// or a data URI) move into the output buffer.
Status PackImages(tinygltf::Model* m, Packed* out) {
  bool extension_sources = false;
  for (const tinygltf::Texture& t : m->textures)
    for (const auto& [name, value] : t.extensions) extension_sources = extension_sources || value.Has("source");
  if (!extension_sources) {
    std::vector<int> image_remap(m->images.size(), -1);
    for (const tinygltf::Texture& t : m->textures)
      if (t.source >= 0 && t.source < static_cast<int>(m->images.size())) image_remap[t.source] = 0;
    std::vector<tinygltf::Image> kept;
    for (size_t i = 0; i < m->images.size(); ++i) {
      if (image_remap[i] < 0) continue;
      image_remap[i] = static_cast<int>(kept.size());
      kept.push_back(std::move(m->images[i]));
    }
    for (tinygltf::Texture& t : m->textures)
      t.source = t.source >= 0 && t.source < static_cast<int>(image_remap.size()) ? image_remap[t.source] : -1;
    m->images = std::move(kept);
  }
  for (tinygltf::Image& img : m->images) {
    if (img.bufferView >= 0) {
      if (img.bufferView >= static_cast<int>(m->bufferViews.size())) {
        return Status::BadInput("image refers to a missing bufferView");
      }
      const tinygltf::BufferView& v = m->bufferViews[img.bufferView];
      if (v.buffer < 0 || v.buffer >= static_cast<int>(m->buffers.size()) ||
          v.byteOffset + v.byteLength > m->buffers[v.buffer].data.size()) {
        return Status::BadInput("image bufferView runs past its buffer");
      }
      img.bufferView = out->AddView(m->buffers[v.buffer].data.data() + v.byteOffset, v.byteLength, 0, 0);
    } else if (img.uri.empty() && !img.image.empty()) {
      // An embedded data URI image: stored in the buffer instead.
      img.bufferView = out->AddView(img.image.data(), img.image.size(), 0, 0);
    }
    img.image.clear();
    img.as_is = false;
  }
  return Status::Ok();
}

// Every accessor reference renumbered by `remap`.
void RemapAccessors(const std::vector<int>& remap, tinygltf::Model* m) {
  const int na = static_cast<int>(remap.size());
  for (tinygltf::Mesh& mesh : m->meshes) {
    for (tinygltf::Primitive& prim : mesh.primitives) {
      for (auto& [name, a] : prim.attributes) a = remap[a];
      for (auto& target : prim.targets)
        for (auto& [name, a] : target) a = remap[a];
      if (prim.indices >= 0) prim.indices = remap[prim.indices];
    }
  }
  for (tinygltf::Skin& skin : m->skins)
    if (skin.inverseBindMatrices >= 0) skin.inverseBindMatrices = remap[skin.inverseBindMatrices];
  for (tinygltf::Mesh& mesh : m->meshes) {
    if (!MweExtras(mesh)) continue;
    nlohmann::json extras = ValueToJson(mesh.extras);
    for (const char* key : {"joints", "coefficients"}) {
      const nlohmann::json& f = extras["skinfit_mwe"].is_object() && extras["skinfit_mwe"].contains(key)
                                    ? extras["skinfit_mwe"][key]
                                    : nlohmann::json();
      const int a = f.is_number_integer() ? f.get<int>() : -1;
      if (extras["skinfit_mwe"].is_object()) extras["skinfit_mwe"][key] = a >= 0 && a < na ? remap[a] : -1;
    }
    mesh.extras = JsonToValue(extras);
  }
  for (tinygltf::Animation& anim : m->animations) {
    for (tinygltf::AnimationSampler& s : anim.samplers) {
      s.input = remap[s.input];
      s.output = remap[s.output];
    }
  }
}

}  // namespace

Status Repack(tinygltf::Model* m) {
  const std::vector<int> role = AccessorRoles(*m);
  Status s = CheckAccessorReferences(*m);
  if (!s.ok()) return s;
  Packed packed;
  s = PackAccessors(*m, role, &packed);
  if (s.ok()) s = PackImages(m, &packed);
  if (!s.ok()) return s;
  RemapAccessors(packed.remap, m);
  m->accessors = std::move(packed.accessors);
  m->bufferViews = std::move(packed.views);
  m->buffers.clear();
  if (!packed.buffer.data.empty()) m->buffers.push_back(std::move(packed.buffer));
  return Status::Ok();
}

}  // namespace gltf_internal
}  // namespace skinfit
