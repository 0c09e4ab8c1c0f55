// Closed meshes for the rigging tests: the surface around a union of
// capsules (marching tetrahedra on a grid: closed, manifold, one piece when
// the capsules overlap), and the biped template posed and scaled in a frame
// of its own, with its known joint positions.
#ifndef SKINFIT_TESTS_SOLVER_RIG_SHAPES_H_
#define SKINFIT_TESTS_SOLVER_RIG_SHAPES_H_

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "model/mesh.h"
#include "solver/rig_embed.h"

namespace skinfit::testing {

struct Capsule {
  Eigen::Vector3d a, b;
  double radius;
  double Distance(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d ab = b - a;
    const double len2 = ab.squaredNorm();
    const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    return (p - (a + t * ab)).norm() - radius;
  }
};

// The zero level of min over capsules of Distance, on a grid of cell `h`.
inline Mesh CapsuleUnionMesh(const std::vector<Capsule>& caps, double h) {
  Eigen::Vector3d lo = caps[0].a, hi = caps[0].a;
  for (const Capsule& c : caps) {
    for (const Eigen::Vector3d& p : {c.a, c.b}) {
      lo = lo.cwiseMin(p - Eigen::Vector3d::Constant(c.radius));
      hi = hi.cwiseMax(p + Eigen::Vector3d::Constant(c.radius));
    }
  }
  lo -= Eigen::Vector3d::Constant(2 * h);
  hi += Eigen::Vector3d::Constant(2 * h);
  const Eigen::Vector3i n = ((hi - lo) / h).array().ceil().cast<int>() + 1;
  auto id = [&](int i, int j, int k) { return (static_cast<long>(k) * n[1] + j) * n[0] + i; };
  std::vector<double> f(static_cast<size_t>(n[0]) * n[1] * n[2]);
  std::vector<Eigen::Vector3d> pos(f.size());
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const Eigen::Vector3d p = lo + h * Eigen::Vector3d(i, j, k);
        double d = 1e30;
        for (const Capsule& c : caps) d = std::min(d, c.Distance(p));
        if (d == 0) d = 1e-9;
        f[id(i, j, k)] = d;
        pos[id(i, j, k)] = p;
      }
  std::map<std::pair<long, long>, int> edge_vertex;
  std::vector<Eigen::Vector3d> verts;
  std::vector<Eigen::Vector3i> tris;
  auto vertex = [&](long a, long b) {
    const auto key = std::make_pair(std::min(a, b), std::max(a, b));
    auto it = edge_vertex.find(key);
    if (it != edge_vertex.end()) return it->second;
    const double t = f[a] / (f[a] - f[b]);
    verts.push_back(pos[a] + t * (pos[b] - pos[a]));
    return edge_vertex[key] = static_cast<int>(verts.size()) - 1;
  };
  static const int kTets[6][4] = {{0, 1, 3, 7}, {0, 3, 2, 7}, {0, 2, 6, 7}, {0, 6, 4, 7}, {0, 4, 5, 7}, {0, 5, 1, 7}};
  for (int k = 0; k + 1 < n[2]; ++k)
    for (int j = 0; j + 1 < n[1]; ++j)
      for (int i = 0; i + 1 < n[0]; ++i) {
        long c[8];
        for (int b = 0; b < 8; ++b) c[b] = id(i + (b & 1), j + ((b >> 1) & 1), k + ((b >> 2) & 1));
        for (const auto& tet : kTets) {
          std::vector<long> in, out;
          for (int q = 0; q < 4; ++q) (f[c[tet[q]]] < 0 ? in : out).push_back(c[tet[q]]);
          if (in.size() == 1 || in.size() == 3) {
            const std::vector<long>& odd = in.size() == 1 ? in : out;
            const std::vector<long>& rest = in.size() == 1 ? out : in;
            tris.emplace_back(vertex(odd[0], rest[0]), vertex(odd[0], rest[1]), vertex(odd[0], rest[2]));
          } else if (in.size() == 2) {
            const int ac = vertex(in[0], out[0]), ad = vertex(in[0], out[1]), bd = vertex(in[1], out[1]),
                      bc = vertex(in[1], out[0]);
            tris.emplace_back(ac, ad, bd);
            tris.emplace_back(ac, bd, bc);
          }
        }
      }
  Mesh mesh;
  mesh.positions.resize(3, verts.size());
  for (size_t v = 0; v < verts.size(); ++v) mesh.positions.col(v) = verts[v];
  mesh.triangles.resize(3, tris.size());
  for (size_t t = 0; t < tris.size(); ++t) mesh.triangles.col(t) = tris[t];
  return mesh;
}

// A figure made from the biped template: its normalized joints and tips
// scaled to a figure `height` tall, `width` across the hands, `depth` deep,
// the arms turned `arm_turn` radians further down about the front axis at
// the upper arms, in the frame up = +z, front = +x (left = +y), feet at
// z = 0. The mesh is the union of capsules along the bones (radius
// `radius`, the head and hips thicker). *joints receives the figure's joints.
inline Mesh BipedFigure(double height, double width, double depth, double arm_turn, double radius, double h,
                        Eigen::Matrix3Xd* joints) {
  const RigTemplate t = BipedTemplate();
  auto place = [&](Eigen::Vector3d n) {  // normalized (x left, y up, z front) -> (x front, y left, z up)
    return Eigen::Vector3d(n.z() * depth, n.x() * width, n.y() * height);
  };
  Eigen::Matrix3Xd p(3, t.size()), tips = Eigen::Matrix3Xd::Constant(3, t.size(), NAN);
  for (int j = 0; j < t.size(); ++j) {
    p.col(j) = place(t.joints.col(j));
    if (t.tips.col(j).allFinite()) tips.col(j) = place(t.tips.col(j));
  }
  // The arms below each upper arm, turned about the front axis.
  for (int j = 0; j < t.size(); ++j) {
    int a = j;
    while (a >= 0 && t.names[a].rfind("UpperArm", 0) != 0) a = t.parents[a];
    if (a < 0 || a == j) continue;
    const double s = p(1, a) > 0 ? -1 : 1;  // left arm turns down: about +x by -angle
    const Eigen::Matrix3d r = Eigen::AngleAxisd(s * arm_turn, Eigen::Vector3d::UnitX()).toRotationMatrix();
    p.col(j) = p.col(a) + r * (p.col(j) - p.col(a));
    if (tips.col(j).allFinite()) tips.col(j) = p.col(a) + r * (tips.col(j) - p.col(a));
  }
  std::vector<Capsule> caps;
  for (int j = 0; j < t.size(); ++j) {
    const std::string& name = t.names[j];
    double r = radius;
    if (name == "Spine" || name == "Chest" || name == "Hips") r = 2.2 * radius;
    if (t.parents[j] >= 0) caps.push_back({p.col(t.parents[j]), p.col(j), r});
    if (!tips.col(j).allFinite()) continue;
    // The tip capsule's surface ends at the tip.
    const double rr = name == "Head" ? 1.6 * radius : 0.8 * radius;
    const Eigen::Vector3d d = (tips.col(j) - p.col(j)).normalized();
    caps.push_back({p.col(j), Eigen::Vector3d(tips.col(j) - rr * d), rr});
  }
  *joints = p;
  return CapsuleUnionMesh(caps, h);
}

}  // namespace skinfit::testing

#endif  // SKINFIT_TESTS_SOLVER_RIG_SHAPES_H_
