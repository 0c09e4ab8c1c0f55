// The weight fit's welding of coincident vertices and its smoothing
// adjacency (solver/weight_fit_internal.h).
#include "solver/weight_fit_internal.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <tuple>

#include "model/weld.h"
#include "solver/parallel.h"
#include "solver/product_kernel.h"
#include "solver/turn_gram.h"

namespace skinfit {
namespace weight_fit_internal {

Welding Weld(const Eigen::Matrix3Xd& rest, const ExampleSet& ex, const std::vector<int>& train, double tol) {
  Welding w;
  const int v_count = static_cast<int>(rest.cols());
  w.rep.resize(v_count);
  std::iota(w.rep.begin(), w.rep.end(), 0);
  // Rest-coincident groups (model/weld.h), each split into solve groups of
  // vertices whose training targets also agree within the tolerance.
  const std::vector<int> cell = WeldRepresentatives(rest, tol);
  std::vector<std::vector<int>> members(v_count);
  for (int v = 0; v < v_count; ++v)
    if (cell[v] != v) members[cell[v]].push_back(v);
  const double tol2 = tol * tol;
  for (int root = 0; root < v_count; ++root) {
    if (members[root].empty()) continue;
    std::vector<int> group = {root};
    group.insert(group.end(), members[root].begin(), members[root].end());
    std::vector<int> reps;
    for (int v : group) {
      bool merged = false;
      for (int r : reps) {
        bool same = true;
        for (size_t i = 0; i < train.size() && same; ++i) {
          const int e = train[i];
          same = (ex.targets.block<3, 1>(3 * e, v) - ex.targets.block<3, 1>(3 * e, r)).squaredNorm() <= tol2;
        }
        if (same) {
          w.rep[v] = r;
          merged = true;
          break;
        }
      }
      if (!merged) {
        for (int r : reps) w.seams.emplace_back(r, v);
        reps.push_back(v);
      }
    }
  }
  return w;
}

Adjacency BuildAdjacency(const Rig& rig, const Eigen::Matrix3Xd& rest, const ExampleSet& ex, const Problem& p,
                         const Welding& weld, double strain_half, int threads) {
  const int v_count = p.v_count;
  std::vector<std::pair<int, int>> edges;
  const Eigen::Matrix3Xi& t = rig.mesh.triangles;
  for (int f = 0; f < t.cols(); ++f) {
    for (int c = 0; c < 3; ++c) {
      int a = weld.rep[t(c, f)], b = weld.rep[t((c + 1) % 3, f)];
      if (a == b) continue;
      if (a > b) std::swap(a, b);
      edges.emplace_back(a, b);
    }
  }
  for (auto [a, b] : weld.seams) {
    a = weld.rep[a];
    b = weld.rep[b];
    if (a == b) continue;
    if (a > b) std::swap(a, b);
    edges.emplace_back(a, b);
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  // RMS relative length change of each edge over the training examples.
  std::vector<double> weight(edges.size());
  const double floor_len = 1e-6 * std::sqrt(p.norm / std::max(1, p.e_count)) + 1e-300;
  ParallelFor(static_cast<int>(edges.size()), 1024, threads, [&](int b0, int b1) {
    for (int i = b0; i < b1; ++i) {
      const auto [a, b] = edges[i];
      const double l0 = std::max((rest.col(a) - rest.col(b)).norm(), floor_len);
      double sum = 0, wsum = 0;
      for (int e = 0; e < p.e_count; ++e) {
        const int t = p.train[e];
        const double l = (ex.targets.block<3, 1>(3 * t, a) - ex.targets.block<3, 1>(3 * t, b)).norm();
        const double strain = (l - l0) / l0;
        sum += p.row_weight[3 * e] * strain * strain;
        wsum += p.row_weight[3 * e];
      }
      const double rms = std::sqrt(sum / std::max(wsum, 1e-300));
      weight[i] = 1.0 / (1.0 + (rms / strain_half) * (rms / strain_half));
    }
  });
  Adjacency adj;
  adj.start.assign(v_count + 1, 0);
  for (const auto& [a, b] : edges) {
    adj.start[a + 1]++;
    adj.start[b + 1]++;
  }
  for (int v = 0; v < v_count; ++v) adj.start[v + 1] += adj.start[v];
  adj.nbr.resize(adj.start[v_count]);
  adj.weight.resize(adj.start[v_count]);
  std::vector<int> fill(adj.start.begin(), adj.start.end() - 1);
  for (size_t i = 0; i < edges.size(); ++i) {
    const auto [a, b] = edges[i];
    adj.nbr[fill[a]] = b;
    adj.weight[fill[a]++] = weight[i];
    adj.nbr[fill[b]] = a;
    adj.weight[fill[b]++] = weight[i];
  }
  return adj;
}

}  // namespace weight_fit_internal
}  // namespace skinfit
