// The skinning decomposition's start: k-means on the vertices' paths, then
// rigid clustering (each vertex to the bone whose motion carries it best).
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

#include "solver/decompose_internal.h"
#include "solver/parallel.h"
#include "solver/procrustes.h"

namespace skinfit {
namespace decompose_internal {
namespace {

constexpr int kSampleFrames = 16;   // frames of the paths k-means and the rigid rounds compare
constexpr int kKmeansRounds = 12;
constexpr int kRigidRounds = 4;
constexpr int kChunk = 512;

// Evenly spaced frames, at most kSampleFrames.
std::vector<int> SampleFrames(int f_count) {
  std::vector<int> out;
  const int n = std::min(f_count, kSampleFrames);
  for (int i = 0; i < n; ++i) out.push_back(static_cast<int>(static_cast<long long>(i) * f_count / n));
  return out;
}

// A uniform double in [0, 1) from the engine (the same on every platform).
double Uniform(std::mt19937* rng) { return (*rng)() / 4294967296.0; }

// Per vertex its path: the rest position, then its position in each frame.
Eigen::MatrixXd Paths(const Eigen::Matrix3Xd& rest, const std::vector<Eigen::Matrix3Xd>& targets) {
  Eigen::MatrixXd p(3 * (targets.size() + 1), rest.cols());
  p.topRows(3) = rest;
  for (size_t s = 0; s < targets.size(); ++s) p.middleRows(3 * (s + 1), 3) = targets[s];
  return p;
}

// k-means++ seeds, then Lloyd rounds; label per vertex.
std::vector<int> KMeans(const Eigen::MatrixXd& paths, int k, unsigned seed, int threads) {
  const int v_count = static_cast<int>(paths.cols());
  std::mt19937 rng(seed);
  Eigen::MatrixXd centre(paths.rows(), k);
  Eigen::VectorXd d2 = Eigen::VectorXd::Constant(v_count, std::numeric_limits<double>::infinity());
  int pick = static_cast<int>(Uniform(&rng) * v_count);
  for (int c = 0; c < k; ++c) {
    centre.col(c) = paths.col(pick);
    double total = 0;
    for (int v = 0; v < v_count; ++v) {
      d2[v] = std::min(d2[v], (paths.col(v) - centre.col(c)).squaredNorm());
      total += d2[v];
    }
    if (c + 1 == k) break;
    // The next seed with probability proportional to d^2 (the farthest
    // vertex when every vertex sits on a seed).
    double r = Uniform(&rng) * total;
    pick = -1;
    for (int v = 0; v < v_count && total > 0; ++v) {
      r -= d2[v];
      if (r < 0 && d2[v] > 0) {
        pick = v;
        break;
      }
    }
    if (pick < 0) d2.maxCoeff(&pick);
  }
  std::vector<int> label(v_count, 0);
  for (int round = 0; round < kKmeansRounds; ++round) {
    std::vector<int> before = label;
    ParallelFor(v_count, kChunk, threads, [&](int b, int e) {
      for (int v = b; v < e; ++v) {
        Eigen::Index best;
        (centre.colwise() - paths.col(v)).colwise().squaredNorm().minCoeff(&best);
        label[v] = static_cast<int>(best);
      }
    });
    if (round > 0 && label == before) break;
    Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(paths.rows(), k);
    std::vector<int> count(k, 0);
    for (int v = 0; v < v_count; ++v) {
      sum.col(label[v]) += paths.col(v);
      ++count[label[v]];
    }
    for (int c = 0; c < k; ++c) {
      if (count[c] > 0) centre.col(c) = sum.col(c) / count[c];
    }
  }
  return label;
}

std::vector<std::vector<int>> Members(const std::vector<int>& label, int k) {
  std::vector<std::vector<int>> m(k);
  for (int v = 0; v < static_cast<int>(label.size()); ++v)
    if (label[v] >= 0) m[label[v]].push_back(v);
  return m;
}

// Rigid rounds: every vertex to the bone whose motion carries it best; an emptied bone takes the worst-carried vertex
// and its rest neighbours; then the motions again.
void RigidRounds(const Eigen::Matrix3Xd& rest, const std::vector<Eigen::Matrix3Xd>& targets, int threads,
                 std::vector<int>* label, BoneMotion* motion, int k = -1) {
  const int v_count = static_cast<int>(rest.cols());
  if (k < 0) k = static_cast<int>(motion->front().size());
  std::vector<double> error(v_count, 0);
  for (int round = 0; round < kRigidRounds; ++round) {
    std::vector<int> before = *label;
    ParallelFor(v_count, kChunk, threads, [&](int b, int e) {
      for (int v = b; v < e; ++v) {
        double best = std::numeric_limits<double>::infinity();
        int arg = (*label)[v];
        for (int j = 0; j < k; ++j) {
          double s = 0;
          for (size_t f = 0; f < targets.size(); ++f) s += ((*motion)[f][j] * rest.col(v) - targets[f].col(v)).squaredNorm();
          if (s < best) best = s, arg = j;
        }
        (*label)[v] = arg;
        error[v] = best;
      }
    });
    std::vector<std::vector<int>> members = Members(*label, k);
    for (int j = 0; j < k; ++j) {
      if (members[j].size() >= 3) continue;
      const int worst = static_cast<int>(std::max_element(error.begin(), error.end()) - error.begin());
      for (int v : NearestVertices(rest, worst, std::max(3, v_count / (4 * k)))) {
        (*label)[v] = j;
        error[v] = 0;
      }
    }
    members = Members(*label, k);
    ClusterMotion(rest, targets, members, threads, motion);
    if (*label == before) break;
  }
}

// Clusters by splitting: one bone for every vertex, then, until there are
// k, the cluster whose vertices its motion carries worst is split in two (the
// half of it nearest its worst-carried vertex at rest, and the rest), and
// the two halves' vertices go to whichever of the two carries them better.
std::vector<int> SplitClusters(const Eigen::Matrix3Xd& rest, const std::vector<Eigen::Matrix3Xd>& targets, int k,
                               int threads, BoneMotion* motion) {
  const int v_count = static_cast<int>(rest.cols());
  std::vector<int> label(v_count, 0);
  std::vector<double> error(v_count, 0);
  auto carried = [&](int v, int j) {
    double s = 0;
    for (size_t f = 0; f < targets.size(); ++f) s += ((*motion)[f][j] * rest.col(v) - targets[f].col(v)).squaredNorm();
    return s;
  };
  auto motions_of = [&](const std::vector<int>& bones) {
    std::vector<std::vector<int>> members(k);
    for (int v = 0; v < v_count; ++v) members[label[v]].push_back(v);
    for (int j = 0; j < k; ++j)
      if (std::find(bones.begin(), bones.end(), j) == bones.end()) members[j].clear();
    ClusterMotion(rest, targets, members, threads, motion);
  };
  motions_of({0});
  for (int v = 0; v < v_count; ++v) error[v] = carried(v, 0);
  for (int n = 1; n < k; ++n) {
    std::vector<double> total(n, 0);
    for (int v = 0; v < v_count; ++v) total[label[v]] += error[v];
    const int c = static_cast<int>(std::max_element(total.begin(), total.end()) - total.begin());
    std::vector<int> members;
    int worst = -1;
    for (int v = 0; v < v_count; ++v) {
      if (label[v] != c) continue;
      members.push_back(v);
      if (worst < 0 || error[v] > error[worst]) worst = v;
    }
    if (members.size() < 6) break;  // nothing left to split: the rigid rounds re-seed
    std::sort(members.begin(), members.end(), [&](int a, int b) {
      const double da = (rest.col(a) - rest.col(worst)).squaredNorm(), db = (rest.col(b) - rest.col(worst)).squaredNorm();
      return da < db || (da == db && a < b);
    });
    for (size_t i = 0; i < members.size() / 2; ++i) label[members[i]] = n;
    for (int round = 0; round < 2; ++round) {
      motions_of({c, n});
      for (int v : members) {
        const double ec = carried(v, c), en = carried(v, n);
        label[v] = en < ec ? n : c;
        error[v] = std::min(ec, en);
      }
    }
    motions_of({c, n});
    RigidRounds(rest, targets, threads, &label, motion, n + 1);
  }
  return label;
}

}  // namespace

std::vector<int> NearestVertices(const Eigen::Matrix3Xd& rest, int seed, int count) {
  std::vector<int> order(rest.cols());
  std::iota(order.begin(), order.end(), 0);
  const Eigen::VectorXd d = (rest.colwise() - rest.col(seed)).colwise().squaredNorm();
  count = std::min<int>(count, static_cast<int>(order.size()));
  std::partial_sort(order.begin(), order.begin() + count, order.end(), [&](int a, int b) {
    return d[a] < d[b] || (d[a] == d[b] && a < b);
  });
  order.resize(count);
  return order;
}


void ClusterMotion(const Eigen::Matrix3Xd& rest, const std::vector<Eigen::Matrix3Xd>& targets,
                   const std::vector<std::vector<int>>& members, int threads, BoneMotion* motion) {
  const int k = static_cast<int>(members.size());
  std::vector<Eigen::Vector3d> centre(k, Eigen::Vector3d::Zero());
  for (int j = 0; j < k; ++j) {
    for (int v : members[j]) centre[j] += rest.col(v);
    if (!members[j].empty()) centre[j] /= static_cast<double>(members[j].size());
  }
  ParallelFor(static_cast<int>(motion->size()), 1, threads, [&](int b, int e) {
    for (int f = b; f < e; ++f) {
      for (int j = 0; j < k; ++j) {
        if (members[j].size() < 3) continue;
        Eigen::Vector3d oy = Eigen::Vector3d::Zero();
        for (int v : members[j]) oy += targets[f].col(v);
        oy /= static_cast<double>(members[j].size());
        ProcrustesMoments m;
        for (int v : members[j]) m.Add(1.0, rest.col(v) - centre[j], targets[f].col(v) - oy);
        (*motion)[f][j] = m.Solve(centre[j], oy, (*motion)[f][j]);
      }
    }
  });
}

Status StartBones(const Mesh& mesh, const std::vector<Eigen::Matrix3Xd>& targets, int frames,
                  const DecomposeOptions& options, std::vector<Eigen::Vector3d>* centres, BoneMotion* motion) {
  const Eigen::Matrix3Xd& rest = mesh.positions;
  const int k = options.bones;
  const int f_count = frames;
  // The clusters are found on the sampled frames; their motions then on all.
  std::vector<Eigen::Matrix3Xd> sampled;
  for (int f : SampleFrames(f_count)) sampled.push_back(targets[f]);
  BoneMotion on_sample(sampled.size(), std::vector<Eigen::Affine3d>(k, Eigen::Affine3d::Identity()));
  std::vector<int> label;
  if (!options.start_labels.empty()) {
    label = options.start_labels;
  } else if (options.start == DecomposeStart::kKMeans) {
    label = KMeans(Paths(rest, sampled), k, options.seed, options.threads);
  } else {
    label = SplitClusters(rest, sampled, k, options.threads, &on_sample);
  }
  ClusterMotion(rest, sampled, Members(label, k), options.threads, &on_sample);
  if (options.start_labels.empty()) RigidRounds(rest, sampled, options.threads, &label, &on_sample);
  const std::vector<std::vector<int>> members = Members(label, k);
  motion->assign(f_count, std::vector<Eigen::Affine3d>(k, Eigen::Affine3d::Identity()));
  ClusterMotion(rest, targets, members, options.threads, motion);
  centres->assign(k, Eigen::Vector3d::Zero());
  for (int j = 0; j < k; ++j) {
    for (int v : members[j]) (*centres)[j] += rest.col(v);
    if (!members[j].empty()) (*centres)[j] /= static_cast<double>(members[j].size());
  }
  return Status::Ok();
}

}  // namespace decompose_internal
}  // namespace skinfit
