#include "solver/skeleton_extract.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <queue>
#include <utility>

#include "model/pose.h"

namespace skinfit {

bool SkeletonExtractOptions::IsValid(std::string* error) const {
  if (!(boundary_pull >= 0) || !std::isfinite(boundary_pull)) {
    *error = "boundary_pull must be finite and >= 0 (got " + std::to_string(boundary_pull) + ")";
    return false;
  }
  return true;
}

int DeformingDepth(const Skeleton& skeleton) {
  std::vector<int> depth(skeleton.size(), 0);
  int most = 0;
  for (int j = 0; j < skeleton.size(); ++j) {
    const int above = skeleton.parents[j] < 0 ? 0 : depth[skeleton.parents[j]];
    depth[j] = above + (skeleton.deforms[j] ? 1 : 0);
    most = std::max(most, depth[j]);
  }
  return most;
}

namespace {

// Where the skin joins two bones: its weight and the weighted rest point sum.
struct Joining {
  double strength = 0;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  void Add(double w, const Eigen::Vector3d& p) {
    strength += w;
    sum += w * p;
  }
};

using PairKey = std::pair<int, int>;  // bones, a < b

// The joinings of every pair of bones the skin joins (weights are the flat
// rig's: joint j + 1 is bone j).
std::map<PairKey, Joining> Joinings(const Rig& flat) {
  std::map<PairKey, Joining> out;
  const SkinWeights& w = flat.weights;
  const Eigen::Matrix3Xd& u = flat.mesh.positions;
  const int k_count = w.max_influences();
  for (int v = 0; v < w.vertex_count(); ++v) {
    for (int k = 0; k < k_count; ++k) {
      for (int l = k + 1; l < k_count; ++l) {
        const double m = std::min(w.weights(k, v), w.weights(l, v));
        if (m <= 0) continue;
        const int a = w.joints(k, v) - 1, b = w.joints(l, v) - 1;
        out[{std::min(a, b), std::max(a, b)}].Add(m, u.col(v));
      }
    }
  }
  const Eigen::Matrix3Xi& tri = flat.mesh.triangles;
  for (int t = 0; t < tri.cols(); ++t) {
    for (int e = 0; e < 3; ++e) {
      const int v0 = tri(e, t), v1 = tri((e + 1) % 3, t);
      const int a = w.joints(0, v0) - 1, b = w.joints(0, v1) - 1;
      if (a == b) continue;
      Joining& j = out[{std::min(a, b), std::max(a, b)}];
      j.Add(0.5, u.col(v0));
      j.Add(0.5, u.col(v1));
    }
  }
  return out;
}

// A pair's pivot and disagreement.
struct Pivot {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  double disagreement = 0;
};

// The pivot of bones a and b (motions per frame: motion[f][bone]) pulled
// toward `c`.
Pivot SolvePivot(const std::vector<std::vector<Eigen::Affine3d>>& motion, int a, int b, const Eigen::Vector3d& c,
                 double pull) {
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  for (const auto& frame : motion) {
    const Eigen::Matrix3d dr = frame[a].linear() - frame[b].linear();
    const Eigen::Vector3d dt = frame[a].translation() - frame[b].translation();
    m += dr.transpose() * dr;
    rhs -= dr.transpose() * dt;
  }
  // The pull's floor keeps a pair that never moves apart at its boundary.
  const double lambda = std::max(pull * m.trace() / 3, 1e-12 * static_cast<double>(motion.size()));
  Pivot p;
  p.point = (m + lambda * Eigen::Matrix3d::Identity()).ldlt().solve(rhs + lambda * c);
  double sse = 0;
  for (const auto& frame : motion) sse += (frame[a] * p.point - frame[b] * p.point).squaredNorm();
  p.disagreement = motion.empty() ? 0 : std::sqrt(sse / motion.size());
  return p;
}

// Union-find's root of x.
int Find(std::vector<int>* up, int x) {
  while ((*up)[x] != x) x = (*up)[x] = (*up)[(*up)[x]];
  return x;
}

struct TreeEdge {
  int a = 0, b = 0;
  Pivot pivot;
  double boundary = 0;
};

// The spanning tree of least disagreement over `candidates` (sorted here);
// pieces they leave apart are linked by the least-disagreement pair between
// them (over every pair of bones, pulled toward the midpoint of their
// centroids).
std::vector<TreeEdge> SpanningTree(std::vector<TreeEdge> candidates, const std::vector<Eigen::Vector3d>& centroid,
                                   const std::vector<std::vector<Eigen::Affine3d>>& motion, double pull) {
  const int n = static_cast<int>(centroid.size());
  auto by_cost = [](const TreeEdge& x, const TreeEdge& y) {
    if (x.pivot.disagreement != y.pivot.disagreement) return x.pivot.disagreement < y.pivot.disagreement;
    return std::make_pair(x.a, x.b) < std::make_pair(y.a, y.b);
  };
  std::sort(candidates.begin(), candidates.end(), by_cost);
  std::vector<int> up(n);
  std::iota(up.begin(), up.end(), 0);
  std::vector<TreeEdge> tree;
  auto take = [&](const std::vector<TreeEdge>& sorted) {
    for (const TreeEdge& e : sorted) {
      const int ra = Find(&up, e.a), rb = Find(&up, e.b);
      if (ra == rb) continue;
      up[ra] = rb;
      tree.push_back(e);
    }
  };
  take(candidates);
  if (static_cast<int>(tree.size()) < n - 1) {
    std::vector<TreeEdge> links;
    for (int a = 0; a < n; ++a) {
      for (int b = a + 1; b < n; ++b) {
        if (Find(&up, a) == Find(&up, b)) continue;
        TreeEdge e;
        e.a = a;
        e.b = b;
        e.pivot = SolvePivot(motion, a, b, 0.5 * (centroid[a] + centroid[b]), pull);
        links.push_back(e);
      }
    }
    std::sort(links.begin(), links.end(), by_cost);
    take(links);
  }
  return tree;
}

// Rotation angle of a rigid motion's linear part, in degrees.
double TurnDegrees(const Eigen::Matrix3d& r) {
  const double c = std::clamp((r.trace() - 1) / 2, -1.0, 1.0);
  return std::acos(c) * 180 / M_PI;
}

// Bone motions over the first `frames` frames: motion[f][bone].
std::vector<std::vector<Eigen::Affine3d>> BoneMotions(const Decomposition& flat, int frames) {
  std::vector<std::vector<Eigen::Affine3d>> motion(frames);
  for (int f = 0; f < frames; ++f) {
    const std::vector<Eigen::Affine3d> s = SkinningMatrices(flat.rig.skeleton, flat.poses[f]);
    motion[f].assign(s.begin() + 1, s.end());
  }
  return motion;
}

}  // namespace

Status ExtractSkeleton(const Decomposition& flat, int training_frames, const SkeletonExtractOptions& options,
                       ExtractedSkeleton* out) {
  *out = ExtractedSkeleton();
  std::string error;
  if (!options.IsValid(&error)) return Status::BadInput("skeleton options: " + error);
  const Skeleton& fs = flat.rig.skeleton;
  const int n = fs.size() - 1;
  if (n < 1 || fs.deforms[0] || flat.rig.weights.empty()) {
    return Status::BadInput("the skeleton is extracted from a flat decomposition (a root and its bones, weighted)");
  }
  for (int j = 1; j <= n; ++j) {
    if (fs.parents[j] != 0) return Status::BadInput("not a flat decomposition: " + fs.names[j] + " is not under the root");
  }
  if (training_frames < 1 || training_frames > static_cast<int>(flat.poses.size())) {
    return Status::BadInput("the skeleton needs training frames (got " + std::to_string(training_frames) + ")");
  }
  // Bone motions over the training frames.
  const std::vector<std::vector<Eigen::Affine3d>> motion = BoneMotions(flat, training_frames);
  // Per bone: share, weighted (w^2) centroid, mean turn.
  const SkinWeights& w = flat.rig.weights;
  const Eigen::Matrix3Xd& u = flat.rig.mesh.positions;
  std::vector<double> share(n, 0), mass(n, 0), turn(n, 0);
  std::vector<Eigen::Vector3d> centroid(n, Eigen::Vector3d::Zero());
  for (int v = 0; v < w.vertex_count(); ++v) {
    for (int k = 0; k < w.max_influences(); ++k) {
      const double x = w.weights(k, v);
      if (x <= 0) continue;
      const int b = w.joints(k, v) - 1;
      share[b] += x / w.vertex_count();
      mass[b] += x * x;
      centroid[b] += x * x * u.col(v);
    }
  }
  for (int b = 0; b < n; ++b) {
    if (mass[b] > 0) centroid[b] /= mass[b];
    for (int f = 0; f < training_frames; ++f) turn[b] += TurnDegrees(motion[f][b].linear()) / training_frames;
  }
  // Candidate joints where the skin joins two bones.
  std::vector<TreeEdge> candidates;
  for (const auto& [key, joining] : Joinings(flat.rig)) {
    TreeEdge e;
    e.a = key.first;
    e.b = key.second;
    e.boundary = joining.strength;
    e.pivot = SolvePivot(motion, e.a, e.b, joining.sum / joining.strength, options.boundary_pull);
    candidates.push_back(e);
  }
  out->pairs = static_cast<int>(candidates.size());
  const std::vector<TreeEdge> tree = SpanningTree(candidates, centroid, motion, options.boundary_pull);
  // The root: the bone that turns least (ties: the larger share).
  int root = 0;
  for (int b = 1; b < n; ++b) {
    if (turn[b] < turn[root] || (turn[b] == turn[root] && share[b] > share[root])) root = b;
  }
  // Breadth first from the root: the joints' order and parents.
  std::vector<std::vector<std::pair<int, int>>> next(n);  // bone -> (bone, edge)
  for (int e = 0; e < static_cast<int>(tree.size()); ++e) {
    next[tree[e].a].push_back({tree[e].b, e});
    next[tree[e].b].push_back({tree[e].a, e});
  }
  std::vector<int> joint_of(n, -1);
  std::queue<int> q;
  q.push(root);
  ExtractedJoint rj;
  rj.bone = root;
  rj.position = centroid[root];
  out->joints.push_back(rj);
  joint_of[root] = 0;
  while (!q.empty()) {
    const int b = q.front();
    q.pop();
    for (const auto& [c, e] : next[b]) {
      if (joint_of[c] >= 0) continue;
      ExtractedJoint j;
      j.bone = c;
      j.parent = joint_of[b];
      j.position = tree[e].pivot.point;
      j.disagreement = tree[e].pivot.disagreement;
      j.boundary = tree[e].boundary;
      joint_of[c] = static_cast<int>(out->joints.size());
      out->joints.push_back(j);
      q.push(c);
    }
  }
  // The rig: joints at their positions, bound at rest, the weights carried over.
  Rig& rig = out->rig;
  rig.name = flat.rig.name;
  rig.mesh = flat.rig.mesh;
  const int width = n > 100 ? 3 : 2;
  for (size_t i = 0; i < out->joints.size(); ++i) {
    ExtractedJoint& j = out->joints[i];
    j.share = share[j.bone];
    j.turn_degrees = turn[j.bone];
    std::string id = std::to_string(i);
    id = std::string(std::max(0, width - static_cast<int>(id.size())), '0') + id;
    Trs rest;
    rest.translation = j.parent < 0 ? j.position : Eigen::Vector3d(j.position - out->joints[j.parent].position);
    Eigen::Affine3d inverse_bind = Eigen::Affine3d::Identity();
    inverse_bind.translation() = -j.position;
    rig.skeleton.AddJoint("joint_" + id, j.parent, rest, inverse_bind, true);
  }
  std::vector<int> to(n + 1, 0);  // the flat root's slots carry no weight
  for (int b = 0; b < n; ++b) to[b + 1] = joint_of[b];
  rig.weights = w;
  RemapJoints(to, &rig.weights.joints);
  out->depth = DeformingDepth(rig.skeleton);
  return Status::Ok();
}

}  // namespace skinfit
