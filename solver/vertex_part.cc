#include "solver/vertex_part.h"

#include <utility>

namespace skinfit {

VertexNeighbours::VertexNeighbours(const Mesh& mesh) : start(mesh.vertex_count() + 1, 0) {
  const Eigen::Matrix3Xi& t = mesh.triangles;
  for (int f = 0; f < t.cols(); ++f)
    for (int c = 0; c < 3; ++c) start[t(c, f) + 1] += 2;
  for (int v = 0; v < mesh.vertex_count(); ++v) start[v + 1] += start[v];
  nbr.resize(start.back());
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (int f = 0; f < t.cols(); ++f) {
    for (int c = 0; c < 3; ++c) {
      const int a = t(c, f);
      nbr[fill[a]++] = t((c + 1) % 3, f);
      nbr[fill[a]++] = t((c + 2) % 3, f);
    }
  }
}

std::vector<int> InteriorVertices(const VertexNeighbours& nb, const std::vector<int>& vertices, int depth) {
  const int v_count = static_cast<int>(nb.start.size()) - 1;
  std::vector<char> in(v_count, 0);
  for (int v : vertices) in[v] = 1;
  // Ring 0: vertices with a neighbour outside the set; then inward.
  std::vector<char> near_edge(v_count, 0);
  std::vector<int> frontier;
  for (int v : vertices) {
    bool edge = false;
    nb.ForEach(v, [&](int n) { edge = edge || !in[n]; });
    if (edge) {
      near_edge[v] = 1;
      frontier.push_back(v);
    }
  }
  for (int d = 1; d < depth; ++d) {
    std::vector<int> next;
    for (int v : frontier) {
      nb.ForEach(v, [&](int n) {
        if (in[n] && !near_edge[n]) {
          near_edge[n] = 1;
          next.push_back(n);
        }
      });
    }
    frontier = std::move(next);
  }
  std::vector<int> interior;
  for (int i = 0; i < static_cast<int>(vertices.size()); ++i)
    if (!near_edge[vertices[i]]) interior.push_back(i);
  return interior;
}

std::vector<int> GrowRings(const VertexNeighbours& nb, const std::vector<int>& cell, int rings, std::vector<char>* in) {
  std::vector<char>& set = *in;
  const int v_count = static_cast<int>(set.size());
  std::vector<std::vector<int>> mates(v_count);  // per cell representative, its other vertices
  for (int v = 0; v < v_count; ++v)
    if (cell[v] != v) mates[cell[v]].push_back(v);
  std::vector<int> frontier;
  auto add = [&](int v, std::vector<int>* to) {
    const int root = cell[v];
    auto one = [&](int u) {
      if (set[u]) return;
      set[u] = 1;
      to->push_back(u);
    };
    one(root);
    for (int u : mates[root]) one(u);
  };
  // The set closed over weld cells first: ring 0.
  for (int v = 0; v < v_count; ++v)
    if (set[v]) frontier.push_back(v);
  for (size_t i = 0, n = frontier.size(); i < n; ++i) add(frontier[i], &frontier);
  for (int r = 0; r < rings; ++r) {
    std::vector<int> next;
    for (int v : frontier) nb.ForEach(v, [&](int n) { add(n, &next); });
    frontier = std::move(next);
  }
  std::vector<int> out;
  for (int v = 0; v < v_count; ++v)
    if (set[v]) out.push_back(v);
  return out;
}

Status MakeRigPart(const Rig& rig, const ExampleSet& ex, const std::vector<int>& locked_vertices,
                   std::vector<int> vertices, RigPart* out) {
  const int v_count = rig.mesh.vertex_count();
  if (ex.vertex_count() != v_count) return Status::BadInput("examples and rig differ in vertex count");
  const int n = static_cast<int>(vertices.size());
  std::vector<int> sub(v_count, -1);
  for (int i = 0; i < n; ++i) sub[vertices[i]] = i;
  out->rig = RigOnVertices(rig, vertices);
  out->examples.examples = ex.examples;
  out->examples.training = ex.training;
  out->examples.targets.resize(ex.targets.rows(), n);
  for (int i = 0; i < n; ++i) out->examples.targets.col(i) = ex.targets.col(vertices[i]);
  out->locked.clear();
  for (int v : locked_vertices)
    if (v >= 0 && v < v_count && sub[v] >= 0) out->locked.push_back(sub[v]);
  out->vertices = std::move(vertices);
  return Status::Ok();
}

FitOptions PartFitOptions(const FitOptions& options, const Mesh& whole, const RigPart& part) {
  FitOptions o = options;
  o.rest_mean_squared_radius =
      options.rest_mean_squared_radius > 0 ? options.rest_mean_squared_radius : MeanSquaredRadius(whole.positions);
  o.rest_diagonal = options.rest_diagonal > 0 ? options.rest_diagonal : whole.BoundingBoxDiagonal();
  o.locked_vertices = part.locked;
  return o;
}

}  // namespace skinfit
