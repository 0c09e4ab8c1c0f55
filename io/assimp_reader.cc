#include "io/assimp_reader.h"

// assimp's scene.h first: its other headers need its types.
#include <assimp/scene.h>
// (then the rest of assimp)
#include <assimp/config.h>
#include <assimp/postprocess.h>

#include <Eigen/SVD>
#include <algorithm>
#include <assimp/Importer.hpp>
#include <cmath>
#include <cstring>
#include <exception>
#include <map>
#include <set>
#include <sstream>
#include <utility>

#include "io/assimp_mesh.h"
#include "io/control_points.h"
#include "io/file_kind.h"
#include "io/gltf_internal.h"
#include "io/input_files.h"
#include "io/isolated_call.h"
#include "io/messages.h"

namespace skinfit {

namespace {

using gltf_internal::SetNodeTrs;

using namespace assimp_internal;  // NOLINT: the reader's own internal header

Eigen::Affine3d ToAffine(const aiMatrix4x4& m) {
  Eigen::Matrix4d e;
  e << m.a1, m.a2, m.a3, m.a4, m.b1, m.b2, m.b3, m.b4, m.c1, m.c2, m.c3, m.c4, m.d1, m.d2, m.d3, m.d4;
  Eigen::Affine3d a;
  a.matrix() = e;
  return a;
}

std::string NodeName(const aiNode* n) { return std::string(n->mName.C_Str()); }

// The file's axes and unit as one similarity: x -> translation + scale * rotation * x.
struct Conversion {
  double scale = 1;
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Eigen::Affine3d Affine() const {
    Eigen::Affine3d a = Eigen::Affine3d::Identity();
    a.linear() = scale * rotation.toRotationMatrix();
    a.translation() = translation;
    return a;
  }
  // The conversion applied to a top node's local transform.
  Trs Apply(const Trs& t) const {
    Trs out;
    out.translation = translation + scale * (rotation * t.translation);
    out.rotation = (rotation * t.rotation).normalized();
    out.scale = scale * t.scale;
    return out;
  }
};

bool MetaNumber(const aiMetadata* meta, const char* key, double* value) {
  if (!meta) return false;
  for (unsigned i = 0; i < meta->mNumProperties; ++i) {
    if (std::strcmp(meta->mKeys[i].C_Str(), key) != 0) continue;
    const aiMetadataEntry& e = meta->mValues[i];
    if (!e.mData) return false;
    switch (e.mType) {
      case AI_INT32: *value = *static_cast<const int32_t*>(e.mData); return true;
      case AI_UINT64: *value = static_cast<double>(*static_cast<const uint64_t*>(e.mData)); return true;
      case AI_FLOAT: *value = *static_cast<const float*>(e.mData); return true;
      case AI_DOUBLE: *value = *static_cast<const double*>(e.mData); return true;
      default: return false;
    }
  }
  return false;
}

std::string Number(double x) {
  std::ostringstream s;
  s << x;
  return s.str();
}

// FBX's axis and unit fields, and the root node's transform (where assimp puts
// Collada's up_axis and unit), as one similarity; *text says what it is.
Status FileConversion(const aiScene* scene, const std::string& path, bool fbx, Conversion* out, std::string* text) {
  const aiMetadata* meta = scene->mMetaData;
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
  double unit = 1;
  std::string from;
  if (fbx) {
    const char* axis_keys[3] = {"CoordAxis", "UpAxis", "FrontAxis"};
    const char* sign_keys[3] = {"CoordAxisSign", "UpAxisSign", "FrontAxisSign"};
    double axis[3] = {0, 1, 2}, sign[3] = {1, 1, 1};
    bool have_axes = true;
    for (int i = 0; i < 3; ++i) have_axes = MetaNumber(meta, axis_keys[i], &axis[i]) && have_axes;
    for (int i = 0; i < 3 && have_axes; ++i) MetaNumber(meta, sign_keys[i], &sign[i]);
    if (!have_axes) {
      axis[0] = 0, axis[1] = 1, axis[2] = 2;
      from = "no axis fields (taken as Y up)";
    }
    axes.setZero();
    bool used[3] = {false, false, false};
    for (int i = 0; i < 3; ++i) {
      const int a = static_cast<int>(axis[i]);
      if (a != axis[i] || a < 0 || a > 2 || used[a] || (sign[i] != 1 && sign[i] != -1)) {
        return Status::BadInput(path + ": " + axis_keys[i] + " " + Number(axis[i]) + " (sign " + Number(sign[i]) +
                                ") does not make the three axes a basis with CoordAxis, UpAxis and FrontAxis");
      }
      used[a] = true;
      axes(i, a) = sign[i];
    }
    if (from.empty()) {
      const char* names = "XYZ";
      from = std::string(sign[1] < 0 ? "-" : "") + names[static_cast<int>(axis[1])] + " up, " +
             (sign[2] < 0 ? "-" : "") + names[static_cast<int>(axis[2])] + " front";
    }
    double factor = 0;
    if (MetaNumber(meta, "UnitScaleFactor", &factor)) {
      if (!(factor > 0) || !std::isfinite(factor)) {
        return Status::BadInput(path + ": UnitScaleFactor " + Number(factor) + " is not a positive length");
      }
      unit = factor / 100;
      from += ", " + Number(factor) + " cm per unit";
    } else {
      from += ", no UnitScaleFactor (units kept)";
    }
  } else {
    from = "";  // said below, from the root node
  }
  if (axes.determinant() < 0) {
    return Status::BadInput(path + ": the file's axes (" + from +
                            ") are left-handed; a mirrored scene is not supported: export it right-handed");
  }
  const Eigen::Affine3d root = ToAffine(scene->mRootNode->mTransformation);
  Eigen::Affine3d c = Eigen::Affine3d::Identity();
  c.linear() = unit * axes;
  c = c * root;
  // A similarity: the linear part a scale times a rotation.
  const Eigen::Matrix3d l = c.linear();
  const double det = l.determinant();
  if (!(det > 0) || !std::isfinite(det)) {
    return Status::BadInput(path + ": the root node's transform with the file's axes (" + from +
                            ") mirrors or collapses the scene; not supported");
  }
  const double s = std::cbrt(det);
  const Eigen::Matrix3d r = l / s;
  if ((r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6) {
    return Status::BadInput(path + ": the root node's transform with the file's axes (" + from +
                            ") scales the scene non-uniformly or shears it; not supported");
  }
  if (!fbx) {
    // Collada's up_axis and unit, as assimp's root node carries them.
    Eigen::Index up = 0;
    r.row(1).cwiseAbs().maxCoeff(&up);
    from = std::string(r(1, up) < 0 ? "-" : "") + "XYZ"[up] + " up, " + Number(s * 100) + " cm per unit";
  }
  out->scale = s;
  out->rotation = Eigen::Quaterniond(r).normalized();
  out->translation = c.translation();
  const bool identity = std::abs(s - 1) < 1e-12 && out->rotation.angularDistance(Eigen::Quaterniond::Identity()) < 1e-9 &&
                        out->translation.isZero(1e-12);
  const double degrees = out->rotation.angularDistance(Eigen::Quaterniond::Identity()) * 180 / M_PI;
  *text = (fbx ? "FBX: " : "Collada: ") + from + " -> Y up, metres" +
          (identity ? " (nothing to convert)"
                    : " (scale " + Number(s) + (degrees < 1e-9 ? ", not rotated" : ", rotated " + Number(degrees) + " degrees") +
                          (out->translation.isZero(1e-12) ? "" : ", moved") + ")");
  return Status::Ok();
}


// What the conversion needs of the assimp scene.
struct SceneIndex {
  std::vector<const aiNode*> nodes;            // glTF node order (depth first, root left out)
  std::map<const aiNode*, int> index;          // assimp node -> glTF node
  std::map<std::string, int> by_name;          // first node of each name
  std::vector<Eigen::Affine3d> world;          // world transform below the root node
  std::vector<bool> top;                       // a child of the root
  std::vector<int> parent;                     // glTF node, -1 for a top node
};

void IndexNodes(const aiNode* n, const Eigen::Affine3d& parent_world, int parent, SceneIndex* x) {
  const int i = static_cast<int>(x->nodes.size());
  const bool top = parent < 0;
  x->nodes.push_back(n);
  x->index[n] = i;
  x->by_name.emplace(NodeName(n), i);
  x->world.push_back(parent_world * ToAffine(n->mTransformation));
  x->top.push_back(top);
  x->parent.push_back(parent);
  const Eigen::Affine3d w = x->world.back();
  for (unsigned c = 0; c < n->mNumChildren; ++c) IndexNodes(n->mChildren[c], w, i, x);
}

// One skin being gathered from the aiMeshes of a mesh node: its joints (glTF
// nodes, first seen first) and their inverse binds.
struct SkinBuilder {
  const SceneIndex& x;
  Eigen::Affine3d mesh_to_world;  // the conversion and the mesh node's transform
  std::vector<int> joints;
  std::vector<Eigen::Affine3d> inverse_bind;
  std::map<int, int> slot_of;  // glTF node -> skin slot
  int mismatched = 0;          // bones bound differently by two meshes
  int over = 0;                // vertices with more than kMaxInfluences

  // Per vertex of m, its (weight, skin slot) pairs, largest first.
  Status Influences(const aiMesh* m, const std::string& where, std::vector<std::vector<std::pair<float, int>>>* influences) {
    const Eigen::Affine3d world_to_mesh = mesh_to_world.inverse();
    influences->assign(m->mNumVertices, {});
    for (unsigned bi = 0; bi < m->mNumBones; ++bi) {
      const aiBone* bone = m->mBones[bi];
      const std::string bone_name = bone->mName.C_Str();
      auto it = x.by_name.find(bone_name);
      if (it == x.by_name.end()) return Status::BadInput(where + ": bone '" + bone_name + "' is not a node of the file");
      const Eigen::Affine3d ibm = ToAffine(bone->mOffsetMatrix) * world_to_mesh;
      if (!ibm.matrix().allFinite()) {
        return Status::BadInput(where + ": bone '" + bone_name + "': its bind matrix is not finite");
      }
      auto s = slot_of.find(it->second);
      int slot;
      if (s == slot_of.end()) {
        slot = static_cast<int>(joints.size());
        slot_of[it->second] = slot;
        joints.push_back(it->second);
        inverse_bind.push_back(ibm);
      } else {
        slot = s->second;
        const double d = (inverse_bind[slot].matrix() - ibm.matrix()).cwiseAbs().maxCoeff();
        if (d > 1e-6 * std::max(1.0, inverse_bind[slot].matrix().cwiseAbs().maxCoeff())) ++mismatched;
      }
      for (unsigned w = 0; w < bone->mNumWeights; ++w) {
        const aiVertexWeight& vw = bone->mWeights[w];
        if (vw.mVertexId >= m->mNumVertices) {
          return Status::BadInput(where + ": bone '" + bone_name + "' weights vertex " + std::to_string(vw.mVertexId) +
                                  " of " + std::to_string(m->mNumVertices));
        }
        if (!std::isfinite(vw.mWeight) || vw.mWeight < 0) {
          return Status::BadInput(where + ": bone '" + bone_name + "': vertex " + std::to_string(vw.mVertexId) +
                                  " has weight " + Number(vw.mWeight));
        }
        if (vw.mWeight > 0) (*influences)[vw.mVertexId].emplace_back(vw.mWeight, slot);
      }
    }
    for (auto& in : *influences) {
      std::stable_sort(in.begin(), in.end(), [](const auto& a, const auto& c) { return a.first > c.first; });
      if (in.size() > kMaxInfluences) ++over;
    }
    if (joints.size() > 65535) return Status::BadInput(where + ": more than 65535 bones");
    return Status::Ok();
  }
};


// The skinned meshes of glTF node `node` (assimp node x.nodes[node]): one
// glTF mesh, a primitive per aiMesh with bones, and one skin.
// *bind_world receives each joint's world transform at bind time (the first
// skin's, if several bind it).
Status AddSkinnedMesh(const aiScene* scene, const SceneIndex& x, const Conversion& conv, const std::string& path,
                      const std::vector<ControlPointMesh>& control_points, int node, ModelBuilder* b,
                      std::map<int, Eigen::Affine3d>* bind_world, Warnings* warnings) {
  const aiNode* n = x.nodes[node];
  std::vector<const aiMesh*> meshes;
  std::vector<std::string> unskinned;
  for (unsigned i = 0; i < n->mNumMeshes; ++i) {
    if (n->mMeshes[i] >= scene->mNumMeshes) {
      return Status::BadInput(path + ": node '" + NodeName(n) + "' names mesh " + std::to_string(n->mMeshes[i]) +
                              " of " + std::to_string(scene->mNumMeshes));
    }
    const aiMesh* m = scene->mMeshes[n->mMeshes[i]];
    if (!(m->mPrimitiveTypes & aiPrimitiveType_TRIANGLE) || m->mNumVertices == 0) continue;
    if (m->mNumBones == 0) {
      unskinned.push_back(m->mName.C_Str());
      continue;
    }
    meshes.push_back(m);
  }
  if (!unskinned.empty() && warnings) {
    warnings->push_back(path + ": node '" + NodeName(n) + "': " + std::to_string(unskinned.size()) + " of its " +
                        std::to_string(unskinned.size() + meshes.size()) +
                        " meshes have no skin (no bones bind them) and are left out (the first: '" + unskinned[0] +
                        "')");
  }
  if (meshes.empty()) return Status::Ok();
  SkinBuilder skin{x, conv.Affine() * x.world[node]};
  if (std::abs(skin.mesh_to_world.linear().determinant()) < 1e-300) {
    return Status::BadInput(path + ": node '" + NodeName(n) + "': its transform collapses the mesh");
  }
  tinygltf::Mesh gm;
  gm.name = NodeName(n);
  std::vector<Influences> influences(meshes.size());
  for (size_t k = 0; k < meshes.size(); ++k) {
    const std::string where = path + ": mesh '" + std::string(meshes[k]->mName.C_Str()) + "'";
    Status s = skin.Influences(meshes[k], where, &influences[k]);
    if (!s.ok()) return s;
  }
  // The file's control points, when its polygons are these corners.
  std::vector<std::vector<int>> corner_point;
  const ControlPointMesh* g = nullptr;
  for (const ControlPointMesh& c : control_points) {
    if (MatchCorners(c, meshes, &corner_point)) {
      g = &c;
      break;
    }
  }
  if (g) {
    tinygltf::Primitive prim;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    const std::string where = path + ": mesh '" + g->name + "'";
    Status s = AddControlPointPrimitive(meshes, influences, corner_point, g->point_count(), where, skin.mesh_to_world,
                                        b, &prim);
    if (!s.ok()) return s;
    gm.primitives.push_back(prim);
  } else {
    if (warnings) {
      warnings->push_back(path + ": node '" + NodeName(n) +
                          "': its corners are not the polygons of a mesh of the file as read, so its vertices are "
                          "numbered by distinct corner, not by the file's control points: targets the DCC exported "
                          "need \"target_rest\"");
    }
    for (size_t k = 0; k < meshes.size(); ++k) {
      const aiMesh* m = meshes[k];
      const std::string where = path + ": mesh '" + std::string(m->mName.C_Str()) + "'";
      tinygltf::Primitive prim;
      prim.mode = TINYGLTF_MODE_TRIANGLES;
      Status s = AddCornerPrimitive(m, influences[k], where, skin.mesh_to_world, b, &prim);
      if (!s.ok()) return s;
      gm.primitives.push_back(prim);
    }
  }
  if (warnings && skin.mismatched > 0) {
    warnings->push_back(path + ": node '" + NodeName(n) + "': " + std::to_string(skin.mismatched) +
                        " bones have different bind matrices in its meshes; the first mesh's are used");
  }
  if (warnings && skin.over > 0) {
    warnings->push_back(path + ": node '" + NodeName(n) + "': " + std::to_string(skin.over) +
                        " vertices have more than " + std::to_string(kMaxInfluences) + " influences; the " +
                        std::to_string(kMaxInfluences) + " largest are kept");
  }
  std::vector<float> ibm_data;
  for (size_t k = 0; k < skin.joints.size(); ++k) {
    bind_world->emplace(skin.joints[k], skin.inverse_bind[k].inverse());
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) ibm_data.push_back(static_cast<float>(skin.inverse_bind[k].matrix()(r, c)));
  }
  tinygltf::Skin gs;
  gs.name = NodeName(n);
  gs.joints = skin.joints;
  gs.inverseBindMatrices = b->Floats(ibm_data, TINYGLTF_TYPE_MAT4, 16);
  b->model.skins.push_back(gs);
  b->model.meshes.push_back(gm);
  b->model.nodes[node].mesh = static_cast<int>(b->model.meshes.size()) - 1;
  b->model.nodes[node].skin = static_cast<int>(b->model.skins.size()) - 1;
  return Status::Ok();
}

// FBX's InheritType: 1 (eInheritRSrs) composes transforms as matrices, as
// glTF and assimp do; 0 (eInheritRrSs) differs when the parent's world scale
// is not uniform, 2 (eInheritRrs, Maya's segment scale compensate) ignores
// the parent's own scale. Those cases are refused: assimp would compose them
// as matrices and move the joint.
Status CheckInheritance(const SceneIndex& x, const std::string& path) {
  for (size_t i = 0; i < x.nodes.size(); ++i) {
    double type = 1;
    if (x.parent[i] < 0 || !MetaNumber(x.nodes[i]->mMetaData, "InheritType", &type) || type == 1) continue;
    const int p = x.parent[i];
    const Eigen::Matrix3d world = x.world[p].linear();
    const Eigen::Vector3d local_scale = ToAffine(x.nodes[p]->mTransformation).linear().colwise().norm();
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(world);
    const Eigen::Vector3d sv = svd.singularValues();
    const bool non_uniform = sv.maxCoeff() - sv.minCoeff() > 1e-6 * sv.maxCoeff();
    const bool scaled = (local_scale.array() - 1).abs().maxCoeff() > 1e-6;
    if ((type == 0 && non_uniform) || (type == 2 && scaled) || (type != 0 && type != 2)) {
      std::ostringstream scale;
      scale << "(" << local_scale.x() << ", " << local_scale.y() << ", " << local_scale.z() << ")";
      return Status::BadInput(path + ": node '" + NodeName(x.nodes[i]) + "': InheritType " + Number(type) +
                              (type == 2 ? " (segment scale compensate)" : "") + " under '" + NodeName(x.nodes[p]) +
                              "', scaled " + scale.str() +
                              ": only InheritType 1 (RSrs) is read where a parent is scaled; turn segment scale "
                              "compensate off, or freeze the parent's scale, before exporting");
    }
  }
  return Status::Ok();
}

// FBX keeps the bind pose apart from the scene's pose (which is the pose at
// the frame the file was saved on); skinfit's rest is the bind pose: each
// joint's local transform is set so that its world transform is its bind
// world transform, the other nodes keep theirs. *moved receives the joints
// that moved by more than 1e-6 (relative) with their file transforms: a clip
// that does not animate one holds it there, as the file plays.
void RestAtBindPose(const SceneIndex& x, const Conversion& conv, const std::map<int, Eigen::Affine3d>& bind_world,
                    ModelBuilder* b, const std::string& path, std::map<int, Trs>* moved, Warnings* warnings) {
  const size_t n = x.nodes.size();
  std::vector<Eigen::Affine3d> world(n);
  const std::vector<int>& parent = x.parent;
  int sheared = 0;
  for (size_t i = 0; i < n; ++i) {  // parents come first (depth-first order)
    const Eigen::Affine3d file_local =
        x.top[i] ? Eigen::Affine3d(conv.Affine() * ToAffine(x.nodes[i]->mTransformation)) : ToAffine(x.nodes[i]->mTransformation);
    const Eigen::Affine3d parent_world = parent[i] < 0 ? Eigen::Affine3d::Identity() : world[parent[i]];
    auto it = bind_world.find(static_cast<int>(i));
    if (it == bind_world.end()) {
      world[i] = parent_world * file_local;
      continue;
    }
    world[i] = it->second;
    const Eigen::Affine3d local = parent_world.inverse() * it->second;
    const double size = std::max(1.0, file_local.matrix().cwiseAbs().maxCoeff());
    if ((local.matrix() - file_local.matrix()).cwiseAbs().maxCoeff() <= 1e-6 * size) continue;
    (*moved)[static_cast<int>(i)] = Trs::FromAffine(file_local, nullptr);
    double residual = 0;
    const Trs trs = Trs::FromAffine(local, &residual);
    if (residual > 1e-6 * std::max(1.0, trs.scale.cwiseAbs().maxCoeff())) ++sheared;
    SetNodeTrs(trs, &b->model.nodes[i]);
  }
  if (sheared > 0 && warnings) {
    warnings->push_back(path + ": " + std::to_string(sheared) +
                        " joints' bind transforms relative to their parents have shear; taken as the nearest "
                        "translation, rotation and scale");
  }
}

// A sampler of `times` (seconds, increasing) and `values` and its channel
// driving `path` of glTF node `node`.
void PushChannel(const std::vector<float>& times, const std::vector<float>& values, int components,
                 const char* interpolation, int node, const char* path, ModelBuilder* b, tinygltf::Animation* anim) {
  tinygltf::AnimationSampler sampler;
  sampler.input = b->Floats(times, TINYGLTF_TYPE_SCALAR, 1);
  b->model.accessors.back().minValues = {times.front()};
  b->model.accessors.back().maxValues = {times.back()};
  sampler.output = b->Floats(values, components == 4 ? TINYGLTF_TYPE_VEC4 : TINYGLTF_TYPE_VEC3, components);
  sampler.interpolation = interpolation;
  anim->samplers.push_back(sampler);
  tinygltf::AnimationChannel ch;
  ch.sampler = static_cast<int>(anim->samplers.size()) - 1;
  ch.target_node = node;
  ch.target_path = path;
  anim->channels.push_back(ch);
}

// Keys of one channel: times in seconds (strictly increasing; later keys at
// the same time dropped) and values. A key whose time or value is not
// finite is an error naming `where` (the take, the node and the curve).
template <typename Key, typename Value>
Status AddChannel(const Key* keys, unsigned count, double tps, int node, const char* target_path, int components,
                  const Value& value, const std::string& where, ModelBuilder* b, tinygltf::Animation* anim) {
  std::vector<float> times, values;
  double last = -INFINITY;
  for (unsigned k = 0; k < count; ++k) {
    const double t = keys[k].mTime / tps;
    const Eigen::VectorXd v = value(keys[k].mValue);
    if (!std::isfinite(t) || !std::isfinite(static_cast<float>(t)) || !v.allFinite() ||
        !v.cast<float>().allFinite()) {
      std::ostringstream o;
      o << where << ": key " << k << " (time " << keys[k].mTime << " ticks) is not finite";
      return Status::BadInput(o.str());
    }
    if (static_cast<float>(t) <= last) continue;
    last = static_cast<float>(t);
    times.push_back(static_cast<float>(t));
    for (int c = 0; c < components; ++c) values.push_back(static_cast<float>(v[c]));
  }
  if (times.empty()) return Status::Ok();
  PushChannel(times, values, components, "LINEAR", node, target_path, b, anim);
  return Status::Ok();
}

// One key holding a joint at `t` from time 0 (a clip that does not animate
// a joint the bind pose moved).
void AddHold(int node, const Trs& t, ModelBuilder* b, tinygltf::Animation* anim) {
  const std::vector<std::pair<const char*, std::vector<float>>> paths = {
      {"translation", {float(t.translation.x()), float(t.translation.y()), float(t.translation.z())}},
      {"rotation", {float(t.rotation.x()), float(t.rotation.y()), float(t.rotation.z()), float(t.rotation.w())}},
      {"scale", {float(t.scale.x()), float(t.scale.y()), float(t.scale.z())}}};
  for (const auto& [path, value] : paths)
    PushChannel({0.f}, value, static_cast<int>(value.size()), "STEP", node, path, b, anim);
}

Status AddAnimations(const aiScene* scene, const SceneIndex& x, const Conversion& conv, const std::string& path,
                     bool fbx, const std::map<int, Trs>& moved, ModelBuilder* b, Warnings* warnings) {
  int unknown = 0;
  std::string first_unknown;
  for (unsigned a = 0; a < scene->mNumAnimations; ++a) {
    const aiAnimation* an = scene->mAnimations[a];
    const double tps = an->mTicksPerSecond > 0 && std::isfinite(an->mTicksPerSecond) ? an->mTicksPerSecond : 25.0;
    tinygltf::Animation anim;
    anim.name = an->mName.C_Str();
    for (unsigned c = 0; c < an->mNumChannels; ++c) {
      const aiNodeAnim* ch = an->mChannels[c];
      auto it = x.by_name.find(ch->mNodeName.C_Str());
      if (it == x.by_name.end()) {
        if (unknown++ == 0) first_unknown = ch->mNodeName.C_Str();
        continue;
      }
      const int node = it->second;
      const bool top = x.top[node];
      // A top node's keys take the file's conversion (its parent is the root).
      const std::string where = path + ": " + (fbx ? "take '" : "animation '") + std::string(an->mName.C_Str()) +
                                "': node '" + std::string(ch->mNodeName.C_Str()) + "'";
      Status s = AddChannel(ch->mPositionKeys, ch->mNumPositionKeys, tps, node, "translation", 3,
                            [&](const aiVector3D& p) -> Eigen::VectorXd {
                              Eigen::Vector3d t(p.x, p.y, p.z);
                              return top ? Eigen::Vector3d(conv.translation + conv.scale * (conv.rotation * t)) : t;
                            },
                            where + ": translation curve", b, &anim);
      if (!s.ok()) return s;
      s = AddChannel(ch->mRotationKeys, ch->mNumRotationKeys, tps, node, "rotation", 4,
                     [&](const aiQuaternion& q) -> Eigen::VectorXd {
                       Eigen::Quaterniond r(q.w, q.x, q.y, q.z);
                       const double norm = r.norm();
                       if (!(norm > 0) || !std::isfinite(norm)) return Eigen::Vector4d::Constant(NAN);
                       r.normalize();
                       if (top) r = (conv.rotation * r).normalized();
                       return Eigen::Vector4d(r.x(), r.y(), r.z(), r.w());
                     },
                     where + ": rotation curve", b, &anim);
      if (!s.ok()) return s;
      s = AddChannel(ch->mScalingKeys, ch->mNumScalingKeys, tps, node, "scale", 3,
                     [&](const aiVector3D& v3) -> Eigen::VectorXd {
                       Eigen::Vector3d v(v3.x, v3.y, v3.z);
                       return top ? Eigen::Vector3d(conv.scale * v) : v;
                     },
                     where + ": scale curve", b, &anim);
      if (!s.ok()) return s;
    }
    if (anim.channels.empty()) continue;
    std::set<int> animated;
    for (const tinygltf::AnimationChannel& ch : anim.channels) animated.insert(ch.target_node);
    for (const auto& [node, local] : moved)
      if (!animated.count(node)) AddHold(node, local, b, &anim);
    b->model.animations.push_back(std::move(anim));
  }
  if (unknown > 0 && warnings) {
    warnings->push_back(path + ": " + std::to_string(unknown) + " animation channels name no node and are left out " +
                        "(the first: '" + first_unknown + "')");
  }
  return Status::Ok();
}

}  // namespace

bool IsAssimpFile(const std::string& path) {
  const FileKind k = KindOfFile(path);
  return k == FileKind::kFbx || k == FileKind::kCollada;
}

Status ReadAssimpAsset(const std::string& path, GltfAsset* asset, Warnings* warnings) {
  std::string data;
  Status s = ReadFileToString(path, &data, InputKind::kBinary);
  if (!s.ok()) return s;
  return ParseAssimp(&data, path, KindOfFile(path) == FileKind::kFbx, asset, warnings, true);
}

namespace {

// The glTF model of an imported scene; *conversion says what was converted.
Status BuildModel(const aiScene* scene, const std::string& path, bool fbx,
                  const std::vector<ControlPointMesh>& control_points, ModelBuilder* b, std::string* conversion,
                  Warnings* warnings) {
  Conversion conv;
  Status s = FileConversion(scene, path, fbx, &conv, conversion);
  if (!s.ok()) return s;
  SceneIndex x;
  // World transforms below the root: the root's own transform is part of conv.
  for (unsigned c = 0; c < scene->mRootNode->mNumChildren; ++c)
    IndexNodes(scene->mRootNode->mChildren[c], Eigen::Affine3d::Identity(), -1, &x);
  s = CheckInheritance(x, path);
  if (!s.ok()) return s;
  b->model.scenes.emplace_back();
  b->model.defaultScene = 0;
  for (size_t i = 0; i < x.nodes.size(); ++i) {
    const aiNode* n = x.nodes[i];
    tinygltf::Node node;
    node.name = NodeName(n);
    double residual = 0;
    Trs local = Trs::FromAffine(ToAffine(n->mTransformation), &residual);
    if (!local.translation.allFinite() || !local.scale.allFinite() || !local.rotation.coeffs().allFinite()) {
      return Status::BadInput(path + ": node '" + node.name + "': its transform is not finite");
    }
    if (residual > 1e-6 * std::max(1.0, local.scale.cwiseAbs().maxCoeff()) && warnings) {
      warnings->push_back(path + ": node '" + node.name + "': its transform has shear (" + Number(residual) +
                          "); taken as the nearest translation, rotation and scale");
    }
    if (x.top[i]) local = conv.Apply(local);
    SetNodeTrs(local, &node);
    for (unsigned c = 0; c < n->mNumChildren; ++c) node.children.push_back(x.index.at(n->mChildren[c]));
    b->model.nodes.push_back(node);
    if (x.top[i]) b->model.scenes[0].nodes.push_back(static_cast<int>(i));
  }
  std::map<int, Eigen::Affine3d> bind_world;
  for (size_t i = 0; i < x.nodes.size(); ++i) {
    s = AddSkinnedMesh(scene, x, conv, path, control_points, static_cast<int>(i), b, &bind_world, warnings);
    if (!s.ok()) return s;
  }
  std::map<int, Trs> moved;
  RestAtBindPose(x, conv, bind_world, b, path, &moved, warnings);
  if (!moved.empty()) {
    *conversion += "; rest pose: the bind pose (" + std::to_string(moved.size()) +
                   (moved.size() == 1 ? " joint" : " joints") + " moved from the scene's pose)";
  }
  // FBX plays a joint no curve animates at its node transform; Collada
  // readers (Blender's) keep it at its bind pose, as skinfit's rest does.
  return AddAnimations(scene, x, conv, path, fbx, fbx ? moved : std::map<int, Trs>(), b, warnings);
}

// assimp's import of the bytes, converted to a GLB (*glb).
Status ConvertToGlb(std::string* bytes, const std::string& path, bool fbx, std::string* glb, std::string* conversion,
                    Warnings* warnings) {
  Assimp::Importer importer;
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_PRESERVE_PIVOTS, false);
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_ALL_GEOMETRY_LAYERS, true);
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  // No aiProcess_JoinIdenticalVertices: it merges corners of control points
  // that coincide but carry other weights (their weights summed). WeldCorners
  // joins corners whose weights agree too.
  const unsigned flags = aiProcess_Triangulate | aiProcess_SortByPType | aiProcess_ValidateDataStructure;
  const aiScene* scene = nullptr;
  const std::string kind = fbx ? "FBX" : "Collada";
  // The file's own control points (and, for Collada, the checks assimp
  // does not make), read before assimp.
  std::vector<ControlPointMesh> control_points;
  Status scanned = fbx ? ReadFbxControlPoints(*bytes, path, &control_points)
                       : ReadColladaControlPoints(*bytes, path, &control_points);
  if (!scanned.ok()) return scanned;
  try {
    scene = importer.ReadFileFromMemory(bytes->data(), bytes->size(), flags, fbx ? "fbx" : "dae");
  } catch (const std::exception& e) {  // assimp reports its own errors; this is for what escapes it (bad_alloc)
    return Status::BadInput(path + ": not a readable " + kind + " file: " + PrintableText(e.what()));
  }
  if (!scene || !scene->mRootNode) {
    return Status::BadInput(path + ": not a readable " + kind + " file: " + PrintableText(importer.GetErrorString()));
  }
  bytes->clear();
  bytes->shrink_to_fit();
  ModelBuilder b;
  Status s = BuildModel(scene, path, fbx, control_points, &b, conversion, warnings);
  if (!s.ok()) return s;
  importer.FreeScene();
  std::ostringstream out;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&b.model, out, false, true)) {
    return Status::BadInput(path + ": could not convert the scene to glTF");
  }
  *glb = out.str();
  return Status::Ok();
}

}  // namespace

IsolationLimits AssimpLimits(size_t file_bytes) {
  IsolationLimits limits;
  limits.memory_bytes = (2ll << 30) + 64ll * static_cast<long long>(file_bytes);
  limits.cpu_seconds = 60 + 10.0 * static_cast<double>(file_bytes) / (1 << 20);
  return limits;
}

Status ParseAssimp(std::string* bytes, const std::string& path, bool fbx, GltfAsset* asset, Warnings* warnings,
                   bool isolated) {
  std::string glb, conversion;
  Status s;
  if (isolated) {
    // assimp runs in a child process (io/isolated_call.h): a file that makes
    // it crash, loop or allocate without bound is an error, not skinfit's end.
    std::string answer;
    s = RunIsolated(
        [&](std::string* out) {
          Warnings w;
          std::string g, c;
          Status r = ConvertToGlb(bytes, path, fbx, &g, &c, &w);
          w.insert(w.begin(), c);
          w.push_back(g);
          *out = PackStrings(w);
          return r;
        },
        AssimpLimits(bytes->size()), path, &answer);
    bytes->clear();
    if (!s.ok()) return s;
    std::vector<std::string> parts;
    if (!UnpackStrings(answer, &parts) || parts.size() < 2) {
      return Status::BadInput(path + ": the parser's answer could not be read");
    }
    conversion = parts.front();
    glb = parts.back();
    if (warnings) warnings->insert(warnings->end(), parts.begin() + 1, parts.end() - 1);
  } else {
    s = ConvertToGlb(bytes, path, fbx, &glb, &conversion, warnings);
    if (!s.ok()) return s;
  }
  s = ParseGltf(glb, path, FolderOf(path), asset, warnings);
  if (!s.ok()) return s;
  asset->conversion = conversion;
  return Status::Ok();
}

}  // namespace skinfit
