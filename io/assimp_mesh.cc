#include "io/assimp_mesh.h"

#include <algorithm>
#include <cmath>
#include <map>

namespace skinfit {
namespace assimp_internal {

namespace {

// A corner's identity for joining corners into vertices: `lead` (its
// position, or its control point), then its normal and weights.
void CornerKey(const aiMesh* m, unsigned v, const void* lead, size_t lead_bytes, const Influences& influences,
               std::string* key) {
  key->assign(static_cast<const char*>(lead), lead_bytes);
  if (m->mNormals) key->append(reinterpret_cast<const char*>(&m->mNormals[v]), sizeof(aiVector3D));
  for (const auto& [w, slot] : influences[v]) {
    key->append(reinterpret_cast<const char*>(&w), sizeof w);
    key->append(reinterpret_cast<const char*>(&slot), sizeof slot);
  }
}

// One vertex of the primitive being written: corner `corner` of meshes[mesh].
struct Corner {
  size_t mesh;
  unsigned corner;
};

// The primitive of `vertices` (corners of `meshes`): positions in world
// place, normals, JOINTS_n / WEIGHTS_n (up to kMaxInfluences per vertex),
// _SKINFIT_VERTEX when `source` (a control point per vertex) is not empty,
// and the meshes' triangles, corner c of meshes[k] being vertex vertex_of[k][c].
Status WritePrimitive(const std::vector<const aiMesh*>& meshes, const std::vector<Influences>& influences,
                      const std::vector<Corner>& vertices, const std::vector<std::vector<unsigned>>& vertex_of,
                      const std::vector<int>& source, const std::string& where, const Eigen::Affine3d& mesh_to_world,
                      ModelBuilder* b, tinygltf::Primitive* prim) {
  const bool normals = std::all_of(meshes.begin(), meshes.end(), [](const aiMesh* m) { return m->mNormals != nullptr; });
  const Eigen::Matrix3d normal_matrix = mesh_to_world.linear().inverse().transpose();
  const size_t nv = vertices.size();
  std::vector<float> pos(3 * nv), nrm(normals ? 3 * nv : 0);
  std::vector<float> lo(3, INFINITY), hi(3, -INFINITY);
  std::vector<uint16_t> jts[2];
  std::vector<float> wts[2];
  for (int set = 0; set < 2; ++set) {
    jts[set].assign(4 * nv, 0);
    wts[set].assign(4 * nv, 0.f);
  }
  bool second = false;
  for (size_t i = 0; i < nv; ++i) {
    const aiMesh* m = meshes[vertices[i].mesh];
    const unsigned corner = vertices[i].corner;
    const aiVector3D& p = m->mVertices[corner];
    const Eigen::Vector3d q = mesh_to_world * Eigen::Vector3d(p.x, p.y, p.z);
    if (!q.allFinite()) {
      return Status::BadInput(where + (source.empty() ? ": vertex " + std::to_string(corner)
                                                      : ": control point " + std::to_string(source[i])) +
                              " is not finite");
    }
    for (int r = 0; r < 3; ++r) {
      pos[3 * i + r] = static_cast<float>(q[r]);
      lo[r] = std::min(lo[r], pos[3 * i + r]);
      hi[r] = std::max(hi[r], pos[3 * i + r]);
    }
    if (normals) {
      const aiVector3D& nc = m->mNormals[corner];
      Eigen::Vector3d k = normal_matrix * Eigen::Vector3d(nc.x, nc.y, nc.z);
      const double len = k.norm();
      k = len > 0 && std::isfinite(len) ? Eigen::Vector3d(k / len) : Eigen::Vector3d::UnitY();
      for (int r = 0; r < 3; ++r) nrm[3 * i + r] = static_cast<float>(k[r]);
    }
    const auto& in = influences[vertices[i].mesh][corner];
    for (size_t k = 0; k < in.size() && k < kMaxInfluences; ++k) {
      jts[k / 4][4 * i + k % 4] = static_cast<uint16_t>(in[k].second);
      wts[k / 4][4 * i + k % 4] = in[k].first;
      if (k >= 4) second = true;
    }
  }
  prim->attributes["POSITION"] = b->Floats(pos, TINYGLTF_TYPE_VEC3, 3);
  b->model.accessors.back().minValues.assign(lo.begin(), lo.end());
  b->model.accessors.back().maxValues.assign(hi.begin(), hi.end());
  if (normals) prim->attributes["NORMAL"] = b->Floats(nrm, TINYGLTF_TYPE_VEC3, 3);
  if (!source.empty()) {
    const std::vector<float> points(source.begin(), source.end());
    prim->attributes[kSourceVertexAttribute] = b->Floats(points, TINYGLTF_TYPE_SCALAR, 1);
  }
  for (int set = 0; set < (second ? 2 : 1); ++set) {
    prim->attributes["JOINTS_" + std::to_string(set)] =
        b->Add(jts[set].data(), jts[set].size() * 2, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC4, nv);
    prim->attributes["WEIGHTS_" + std::to_string(set)] = b->Floats(wts[set], TINYGLTF_TYPE_VEC4, 4);
  }
  std::vector<uint32_t> idx;
  for (size_t k = 0; k < meshes.size(); ++k) {
    const aiMesh* m = meshes[k];
    for (unsigned f = 0; f < m->mNumFaces; ++f) {
      const aiFace& face = m->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines
      for (int c = 0; c < 3; ++c) {
        if (face.mIndices[c] >= m->mNumVertices) {
          return Status::BadInput(where + ": face " + std::to_string(f) + " refers to vertex " +
                                  std::to_string(face.mIndices[c]) + " of " + std::to_string(m->mNumVertices));
        }
        idx.push_back(vertex_of[k][face.mIndices[c]]);
      }
    }
  }
  if (!idx.empty()) {
    prim->indices =
        b->Add(idx.data(), idx.size() * 4, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, idx.size());
  }
  return Status::Ok();
}

}  // namespace

Status AddCornerPrimitive(const aiMesh* m, const Influences& influences, const std::string& where,
                          const Eigen::Affine3d& mesh_to_world, ModelBuilder* b, tinygltf::Primitive* prim) {
  // Corners with the same position, normal and weights become one vertex.
  std::map<std::string, unsigned> seen;
  std::vector<Corner> vertices;
  std::vector<std::vector<unsigned>> vertex_of(1, std::vector<unsigned>(m->mNumVertices, 0));
  std::string key;
  for (unsigned v = 0; v < m->mNumVertices; ++v) {
    CornerKey(m, v, &m->mVertices[v], sizeof(aiVector3D), influences, &key);
    const auto [it, added] = seen.emplace(key, static_cast<unsigned>(vertices.size()));
    if (added) vertices.push_back({0, v});
    vertex_of[0][v] = it->second;
  }
  return WritePrimitive({m}, {influences}, vertices, vertex_of, {}, where, mesh_to_world, b, prim);
}

// The control point of each vertex (corner) of each of `meshes`, when they
// are the corners of polygons of `g` in its order (assimp emits a mesh's
// corners polygon by polygon, each material's polygons in file order), the
// positions agreeing. False when they are not.
bool MatchCorners(const ControlPointMesh& g, const std::vector<const aiMesh*>& meshes,
                  std::vector<std::vector<int>>* corner_point) {
  const size_t polygons = g.polygon_sizes.size();
  std::vector<size_t> first(polygons + 1, 0);
  for (size_t p = 0; p < polygons; ++p) first[p + 1] = first[p] + static_cast<size_t>(g.polygon_sizes[p]);
  double extent = 0;
  for (double v : g.points) extent = std::max(extent, std::abs(v));
  const double tol = 1e-6 * std::max(extent, 1e-30);
  std::vector<char> used(polygons, 0);
  corner_point->assign(meshes.size(), {});
  for (size_t k = 0; k < meshes.size(); ++k) {
    const aiMesh* m = meshes[k];
    std::vector<int>& out = (*corner_point)[k];
    out.assign(m->mNumVertices, -1);
    size_t j = 0;
    for (size_t p = 0; p < polygons && j < m->mNumVertices; ++p) {
      const size_t n = static_cast<size_t>(g.polygon_sizes[p]);
      if (used[p] || n < 3 || n > m->mNumVertices - j) continue;
      bool same = true;
      for (size_t c = 0; c < n && same; ++c) {
        const int cp = g.corners[first[p] + c];
        const aiVector3D& v = m->mVertices[j + c];
        same = std::abs(g.points[3 * cp] - v.x) <= tol && std::abs(g.points[3 * cp + 1] - v.y) <= tol &&
               std::abs(g.points[3 * cp + 2] - v.z) <= tol;
      }
      if (!same) continue;
      for (size_t c = 0; c < n; ++c) out[j + c] = g.corners[first[p] + c];
      used[p] = 1;
      j += n;
    }
    if (j != m->mNumVertices) return false;
  }
  return true;
}

// The meshes of one node as one primitive whose vertices are the control
// points: vertex i is control point i while no control point is split or
// unused; corners of one control point with other normals are further
// vertices after them, each recording its control point (_SKINFIT_VERTEX).
Status AddControlPointPrimitive(const std::vector<const aiMesh*>& meshes, const std::vector<Influences>& influences,
                                const std::vector<std::vector<int>>& corner_point, int point_count,
                                const std::string& where, const Eigen::Affine3d& mesh_to_world, ModelBuilder* b,
                                tinygltf::Primitive* prim) {
  // Distinct (control point, normal, weights) per corner, first seen first;
  // remap[k][c]: the variant of corner c of meshes[k].
  std::vector<Corner> variants;
  std::vector<int> variant_point;
  std::vector<std::vector<unsigned>> remap(meshes.size());
  std::map<std::string, unsigned> seen;
  std::string key;
  for (size_t k = 0; k < meshes.size(); ++k) {
    const aiMesh* m = meshes[k];
    remap[k].assign(m->mNumVertices, 0);
    for (unsigned v = 0; v < m->mNumVertices; ++v) {
      const int cp = corner_point[k][v];
      CornerKey(m, v, &cp, sizeof cp, influences[k], &key);
      const auto [it, added] = seen.emplace(key, static_cast<unsigned>(variants.size()));
      if (added) {
        variants.push_back({k, v});
        variant_point.push_back(cp);
      }
      remap[k][v] = it->second;
    }
  }
  // Order: each used control point's first variant by control point, then
  // the other variants by control point.
  std::vector<std::vector<unsigned>> by_point(point_count);
  for (unsigned i = 0; i < variants.size(); ++i) by_point[variant_point[i]].push_back(i);
  std::vector<unsigned> order, further;
  for (const std::vector<unsigned>& of_point : by_point) {
    if (of_point.empty()) continue;
    order.push_back(of_point[0]);
    further.insert(further.end(), of_point.begin() + 1, of_point.end());
  }
  order.insert(order.end(), further.begin(), further.end());
  std::vector<unsigned> position_of(variants.size());
  std::vector<Corner> vertices(order.size());
  std::vector<int> source(order.size());
  for (unsigned i = 0; i < order.size(); ++i) {
    position_of[order[i]] = i;
    vertices[i] = variants[order[i]];
    source[i] = variant_point[order[i]];
  }
  for (std::vector<unsigned>& r : remap)
    for (unsigned& v : r) v = position_of[v];
  return WritePrimitive(meshes, influences, vertices, remap, source, where, mesh_to_world, b, prim);
}

}  // namespace assimp_internal
}  // namespace skinfit
