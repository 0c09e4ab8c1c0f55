// The glTF reader's skinned primitives (io/gltf_internal.h
// ReadSkinnedPrimitives): attributes, skin sets and triangles of each
// primitive, then one mesh.
#include <cmath>
#include <limits>

#include "io/gltf_internal.h"
#include "io/gltf_reader.h"

namespace skinfit {
namespace gltf_internal {

namespace {

// One primitive's data as read, before the primitives become one mesh.
struct PrimData {
  std::vector<double> pos, nrm;
  std::vector<std::vector<double>> joints, weights;  // per set
  std::vector<int> tris;
  std::vector<double> source;  // _SKINFIT_VERTEX, when the primitive has it
  size_t count = 0;
};


// The JOINTS_n / WEIGHTS_n sets of a primitive of d.count vertices.
Status ReadSkinSets(const tinygltf::Model& m, const tinygltf::Primitive& prim, const std::string& where,
                    ReadBudget* budget, PrimData* d) {
  auto attr = [&](const std::string& name) {
    auto it = prim.attributes.find(name);
    return it == prim.attributes.end() ? -1 : it->second;
  };
  for (int set = 0;; ++set) {
    const int ja = attr("JOINTS_" + std::to_string(set));
    const int wa = attr("WEIGHTS_" + std::to_string(set));
    if (ja < 0 && wa < 0) break;
    if (ja < 0 || wa < 0) {
      return Status::BadInput(where + ": has " + (ja < 0 ? "WEIGHTS_" : "JOINTS_") + std::to_string(set) +
                              " without its " + (ja < 0 ? "JOINTS_" : "WEIGHTS_") + std::to_string(set));
    }
    std::vector<double> jv, wv;
    size_t nj = 0, nw = 0;
    int cj = 0, cw = 0;
    Status s = ReadAccessor(m, ja, where + " JOINTS_" + std::to_string(set), &jv, &cj, &nj, budget);
    if (!s.ok()) return s;
    s = ReadAccessor(m, wa, where + " WEIGHTS_" + std::to_string(set), &wv, &cw, &nw, budget);
    if (!s.ok()) return s;
    if (cj != 4 || cw != 4 || nj != d->count || nw != d->count) {
      return Status::BadInput(where + ": JOINTS_" + std::to_string(set) + "/WEIGHTS_" + std::to_string(set) +
                              " are not one VEC4 per vertex");
    }
    const int jct = m.accessors[ja].componentType;
    if (jct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && jct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) {
      return Status::BadInput(where + ": JOINTS_" + std::to_string(set) + " must be unsigned byte or unsigned short");
    }
    d->joints.push_back(std::move(jv));
    d->weights.push_back(std::move(wv));
  }
  if (d->joints.empty()) return Status::BadInput(where + ": skinned mesh primitive has no JOINTS_0/WEIGHTS_0");
  return Status::Ok();
}

// A primitive's triangles (local indices) from its indices (or none) and mode.
Status ReadTriangles(const tinygltf::Model& m, const tinygltf::Primitive& prim, const std::string& where,
                     ReadBudget* budget, PrimData* d) {
  std::vector<double> idx;
  if (prim.indices >= 0) {
    size_t n = 0;
    int comps = 0;
    Status s = ReadAccessor(m, prim.indices, where + " indices", &idx, &comps, &n, budget);
    if (!s.ok()) return s;
    if (comps != 1) return Status::BadInput(where + ": indices are not SCALAR");
    for (size_t i = 0; i < idx.size(); ++i) {
      if (idx[i] >= static_cast<double>(d->count)) {
        return Status::BadInput(where + ": index " + std::to_string(i) + " refers to vertex " +
                                std::to_string(static_cast<long long>(idx[i])) + " of " + std::to_string(d->count));
      }
    }
  } else {
    idx.resize(d->count);
    for (size_t i = 0; i < d->count; ++i) idx[i] = static_cast<double>(i);
  }
  const int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
  auto tri = [&](size_t a, size_t b, size_t c) {
    d->tris.push_back(static_cast<int>(idx[a]));
    d->tris.push_back(static_cast<int>(idx[b]));
    d->tris.push_back(static_cast<int>(idx[c]));
  };
  if (mode == TINYGLTF_MODE_TRIANGLES) {
    for (size_t i = 0; i + 2 < idx.size(); i += 3) tri(i, i + 1, i + 2);
  } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
    for (size_t i = 0; i + 2 < idx.size(); ++i) {
      if (i % 2 == 0)
        tri(i, i + 1, i + 2);
      else
        tri(i + 1, i, i + 2);
    }
  } else if (mode == TINYGLTF_MODE_TRIANGLE_FAN) {
    for (size_t i = 1; i + 1 < idx.size(); ++i) tri(0, i, i + 1);
  }
  return Status::Ok();
}

// One primitive: POSITION (finite), NORMAL (if any: *has_normals), the skin
// sets and the triangles.
Status ReadPrimitive(const tinygltf::Model& m, const tinygltf::Primitive& prim, const std::string& where,
                     ReadBudget* budget, PrimData* d, bool* has_normals) {
  auto attr = [&](const std::string& name) {
    auto it = prim.attributes.find(name);
    return it == prim.attributes.end() ? -1 : it->second;
  };
  int comps = 0;
  const int pos_acc = attr("POSITION");
  if (pos_acc < 0) return Status::BadInput(where + ": has no POSITION");
  Status s = ReadAccessor(m, pos_acc, where + " POSITION", &d->pos, &comps, &d->count, budget);
  if (!s.ok()) return s;
  if (comps != 3) return Status::BadInput(where + ": POSITION is not VEC3");
  for (size_t i = 0; i < d->pos.size(); ++i) {
    if (!std::isfinite(d->pos[i])) {
      return Status::BadInput(where + ": POSITION of vertex " + std::to_string(i / 3) + " is not finite");
    }
  }
  const int nrm_acc = attr("NORMAL");
  *has_normals = nrm_acc >= 0;
  if (nrm_acc >= 0) {
    size_t n = 0;
    s = ReadAccessor(m, nrm_acc, where + " NORMAL", &d->nrm, &comps, &n, budget);
    if (!s.ok()) return s;
    if (comps != 3 || n != d->count) return Status::BadInput(where + ": NORMAL is not one VEC3 per vertex");
  }
  const int src_acc = attr(kSourceVertexAttribute);
  if (src_acc >= 0) {
    size_t n = 0;
    s = ReadAccessor(m, src_acc, where + " " + kSourceVertexAttribute, &d->source, &comps, &n, budget);
    if (!s.ok()) return s;
    if (comps != 1 || n != d->count) {
      return Status::BadInput(where + ": " + kSourceVertexAttribute + " is not one SCALAR per vertex");
    }
    for (size_t i = 0; i < n; ++i) {
      const double v = d->source[i];
      if (!(v >= 0 && v < 2147483647.0) || v != std::floor(v)) {
        return Status::BadInput(where + ": " + kSourceVertexAttribute + " of vertex " + std::to_string(i) +
                                " is not a vertex index");
      }
    }
  }
  s = ReadSkinSets(m, prim, where, budget, d);
  if (!s.ok()) return s;
  return ReadTriangles(m, prim, where, budget, d);
}

// Vertex v (vertex i of primitive data d): its skin influences as read
// (joint slots mapped to skeleton joints) into column v of the raw matrices.
Status StoreRawInfluences(const PrimData& d, size_t i, int v, const std::vector<int>& slot_to_joint,
                          const std::string& where, MatrixXi* raw_joints, Eigen::MatrixXd* raw_weights,
                          int* clamped) {
  for (size_t set = 0; set < d.joints.size(); ++set) {
    for (int c = 0; c < 4; ++c) {
      double w = d.weights[set][4 * i + c];
      if (!std::isfinite(w) || w < -1e-6) {
        return Status::BadInput(where + ": WEIGHTS_" + std::to_string(set) + " of vertex " + std::to_string(i) +
                                " is negative or not finite");
      }
      if (w < 0) {
        w = 0;
        ++*clamped;
      }
      if (w == 0) continue;
      const double slot = d.joints[set][4 * i + c];
      if (slot >= static_cast<double>(slot_to_joint.size())) {
        return Status::BadInput(where + ": JOINTS_" + std::to_string(set) + " of vertex " + std::to_string(i) +
                                " refers to joint " + std::to_string(static_cast<long long>(slot)) +
                                " but the skin has " + std::to_string(slot_to_joint.size()));
      }
      (*raw_joints)(4 * set + c, v) = slot_to_joint[static_cast<size_t>(slot)];
      (*raw_weights)(4 * set + c, v) = w;
    }
  }
  return Status::Ok();
}

}  // namespace

Status ReadSkinnedPrimitives(const tinygltf::Model& m, const std::string& file, int node_index,
                             const std::vector<int>& slot_to_joint, GltfSkinnedMesh* out, MatrixXi* raw_joints,
                             Eigen::MatrixXd* raw_weights, ReadBudget* budget, Warnings* warnings) {
  const tinygltf::Mesh& mesh = m.meshes[out->mesh];
  std::vector<PrimData> prims(mesh.primitives.size());
  size_t total = 0;
  int sets = 0;
  bool all_normals = true;
  for (size_t p = 0; p < mesh.primitives.size(); ++p) {
    const tinygltf::Primitive& prim = mesh.primitives[p];
    const std::string where = file + ": mesh " + std::to_string(out->mesh) +
                              (mesh.name.empty() ? "" : " '" + mesh.name + "'") + " primitive " + std::to_string(p);
    bool has_normals = false;
    Status s = ReadPrimitive(m, prim, where, budget, &prims[p], &has_normals);
    if (!s.ok()) return s;
    all_normals = all_normals && has_normals;
    sets = std::max(sets, static_cast<int>(prims[p].joints.size()));
    if (!prim.targets.empty()) out->has_morph_targets = true;
    total += prims[p].count;
  }
  if (total > static_cast<size_t>(std::numeric_limits<int>::max() / 4)) {
    return Status::BadInput(file + ": " + NodeLabel(m, node_index) + " has too many vertices");
  }
  const int v_count = static_cast<int>(total);
  Mesh& rm = out->rig.mesh;
  rm.positions.resize(3, v_count);
  if (all_normals) rm.normals.resize(3, v_count);
  raw_joints->setZero(4 * sets, v_count);
  raw_weights->setZero(4 * sets, v_count);
  std::vector<int> tris;
  int first = 0;
  int clamped = 0;
  for (size_t p = 0; p < prims.size(); ++p) {
    const PrimData& d = prims[p];
    const std::string where = file + ": mesh " + std::to_string(out->mesh) + " primitive " + std::to_string(p);
    MeshPart part;
    part.name = mesh.name;
    part.first_vertex = first;
    part.vertex_count = static_cast<int>(d.count);
    part.source_node = node_index;
    part.source_mesh = out->mesh;
    part.source_primitive = static_cast<int>(p);
    rm.parts.push_back(part);
    for (size_t i = 0; i < d.count; ++i) {
      const int v = first + static_cast<int>(i);
      rm.positions.col(v) = Eigen::Vector3d(d.pos[3 * i], d.pos[3 * i + 1], d.pos[3 * i + 2]);
      if (all_normals) {
        Eigen::Vector3d n(d.nrm[3 * i], d.nrm[3 * i + 1], d.nrm[3 * i + 2]);
        const double len = n.norm();
        rm.normals.col(v) = len > 0 && std::isfinite(len) ? Eigen::Vector3d(n / len) : Eigen::Vector3d::UnitY();
      }
      Status s = StoreRawInfluences(d, i, v, slot_to_joint, where, raw_joints, raw_weights, &clamped);
      if (!s.ok()) return s;
    }
    for (int t : d.tris) tris.push_back(t + first);
    first += static_cast<int>(d.count);
  }
  rm.triangles = Eigen::Map<const Eigen::Matrix3Xi>(tris.data(), 3, static_cast<int>(tris.size() / 3));
  // Source vertices when every primitive records them.
  bool all_sources = !prims.empty();
  for (const PrimData& d : prims) all_sources = all_sources && d.source.size() == d.count;
  if (all_sources) {
    rm.source_vertex.reserve(v_count);
    for (const PrimData& d : prims)
      for (double v : d.source) rm.source_vertex.push_back(static_cast<int>(v));
  }
  out->source_influences = 4 * sets;
  if (clamped > 0 && warnings) {
    warnings->push_back(file + ": " + std::to_string(clamped) + " slightly negative weights set to 0");
  }
  return Status::Ok();
}


}  // namespace gltf_internal
}  // namespace skinfit
