#include "solver/skeleton_poses.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "solver/decompose.h"
#include "solver/parallel.h"
#include "solver/procrustes.h"

namespace skinfit {
namespace {

// Per joint, the vertices some joint of its subtree influences (parents
// before children makes the ancestors of a joint a walk up its parents).
std::vector<std::vector<int>> SubtreeVertices(const Skeleton& sk, const SkinWeights& w) {
  const int j_count = sk.size();
  std::vector<std::vector<int>> list(j_count);
  std::vector<int> seen(j_count, -1);
  for (int v = 0; v < w.vertex_count(); ++v) {
    for (int k = 0; k < w.max_influences(); ++k) {
      if (!(w.weights(k, v) > 0)) continue;
      for (int a = w.joints(k, v); a >= 0; a = sk.parents[a]) {
        if (seen[a] == v) break;  // this ancestor and those above it have the vertex already
        seen[a] = v;
        list[a].push_back(v);
      }
    }
  }
  for (auto& l : list) std::sort(l.begin(), l.end());
  return list;
}

// in[j * J + k]: joint k is in the subtree of j (j itself included).
std::vector<char> InSubtree(const Skeleton& sk) {
  const int n = sk.size();
  std::vector<char> in(static_cast<size_t>(n) * n, 0);
  for (int k = 0; k < n; ++k)
    for (int a = k; a >= 0; a = sk.parents[a]) in[static_cast<size_t>(a) * n + k] = 1;
  return in;
}

// The joints that move freely (translation too): roots, and the topmost
// deforming joints (the skin's roots under structural nodes: a hip).
std::vector<char> FreeJoints(const Skeleton& sk) {
  std::vector<char> free(sk.size(), 0), below(sk.size(), 0);  // below: has a deforming ancestor
  for (int j = 0; j < sk.size(); ++j) {
    const int p = sk.parents[j];
    below[j] = p >= 0 && (below[p] || sk.deforms[p]);
    free[j] = p < 0 || (sk.deforms[j] && !below[j]);
  }
  return free;
}

struct Shared {
  std::vector<char> free;  // FreeJoints
  const Rig* rig = nullptr;
  const SkinWeights* weights = nullptr;
  std::vector<std::vector<int>> vertices;  // SubtreeVertices
  std::vector<char> in;                    // InSubtree
};

// One frame: `sweeps` passes over the joints from `pose`; returns the squared error.
double SolveFrame(const Shared& sh, const Eigen::Matrix3Xd& y, int sweeps, Pose* pose) {
  const Rig& rig = *sh.rig;
  const Skeleton& sk = rig.skeleton;
  const SkinWeights& w = *sh.weights;
  const Eigen::Matrix3Xd& u = rig.mesh.positions;
  const int j_count = sk.size(), kk = w.max_influences(), v_count = rig.mesh.vertex_count();
  std::vector<Eigen::Affine3d> g, s;
  ComputeGlobalTransforms(sk, *pose, &g);
  ComputeSkinningMatrices(sk, g, &s);
  // Each influence's position and each vertex's skin position.
  Eigen::Matrix3Xd q(3, static_cast<Eigen::Index>(v_count) * kk), p = Eigen::Matrix3Xd::Zero(3, v_count);
  for (int v = 0; v < v_count; ++v)
    for (int k = 0; k < kk; ++k) {
      q.col(v * kk + k) = s[w.joints(k, v)] * u.col(v);
      p.col(v) += w.weights(k, v) * q.col(v * kk + k);
    }
  for (int sweep = 0; sweep < sweeps; ++sweep) {
    for (int j = 0; j < j_count; ++j) {
      const std::vector<int>& verts = sh.vertices[j];
      if (verts.empty()) continue;
      const char* in = &sh.in[static_cast<size_t>(j) * j_count];
      const Eigen::Vector3d pivot = g[j].translation();
      ProcrustesMoments m;
      Eigen::Vector3d wx = Eigen::Vector3d::Zero(), wz = Eigen::Vector3d::Zero();
      double ww = 0;
      for (int v : verts) {
        Eigen::Vector3d a = Eigen::Vector3d::Zero();
        double share = 0;
        for (int k = 0; k < kk; ++k) {
          if (!in[w.joints(k, v)] || !(w.weights(k, v) > 0)) continue;
          a += w.weights(k, v) * q.col(v * kk + k);
          share += w.weights(k, v);
        }
        // Turning the subtree about the pivot by Q moves a to Q (a - W p) + W p.
        const Eigen::Vector3d x = a - share * pivot;
        const Eigen::Vector3d z = y.col(v) - (p.col(v) - a) - share * pivot;
        m.Add(1.0, x, z);
        wx += share * x, wz += share * z, ww += share * share;
      }
      Eigen::Matrix3d rot;
      Eigen::Vector3d shift = Eigen::Vector3d::Zero();
      if (sh.free[j]) {
        // A free joint also moves: its rotation as if every share were 1
        // (one root holds all), then the shift that is best for that rotation.
        rot = m.Solve(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Affine3d::Identity()).linear();
        if (ww > 0) shift = (wz - rot * wx) / ww;
      } else {
        rot = m.RotationAboutOrigins();
      }
      Eigen::Affine3d t = Eigen::Affine3d::Identity();
      t.linear() = rot;
      t.translation() = pivot + shift - rot * pivot;
      for (int k = j; k < j_count; ++k) {
        if (!in[k]) continue;
        g[k] = t * g[k];
        s[k] = t * s[k];
      }
      for (int v : verts) {
        p.col(v).setZero();
        for (int k = 0; k < kk; ++k) {
          if (in[w.joints(k, v)]) q.col(v * kk + k) = t * q.col(v * kk + k);
          p.col(v) += w.weights(k, v) * q.col(v * kk + k);
        }
      }
    }
  }
  // The local transforms: rotations solved, translations and scales the rest's.
  for (int j = 0; j < j_count; ++j) {
    const Eigen::Affine3d local = sk.parents[j] < 0 ? g[j] : g[sk.parents[j]].inverse() * g[j];
    Trs& l = pose->local[j];
    const Eigen::Matrix3d r = NearestRotation(local.linear() * sk.rest[j].scale.cwiseInverse().asDiagonal());
    l.rotation = Eigen::Quaterniond(r).normalized();
    l.scale = sk.rest[j].scale;
    l.translation = sh.free[j] ? Eigen::Vector3d(local.translation()) : sk.rest[j].translation;
  }
  return (y - p).squaredNorm();
}

// The poses that follow free bone motions as far as the skeleton lets them:
// parents first, each joint that carries weight takes the rotation of its
// motion (a free joint its translation too); the others keep their rest rotation.
void PosesFromMotions(const Rig& rig, const SkinWeights& w, const std::vector<char>& free,
                      const BoneMotion& motion, std::vector<Pose>* poses) {
  const Skeleton& sk = rig.skeleton;
  std::vector<char> carries(sk.size(), 0);
  for (int v = 0; v < w.vertex_count(); ++v)
    for (int k = 0; k < w.max_influences(); ++k)
      if (w.weights(k, v) > 0) carries[w.joints(k, v)] = 1;
  for (size_t f = 0; f < motion.size(); ++f) {
    Pose& pose = (*poses)[f];
    std::vector<Eigen::Affine3d> g(sk.size());
    for (int j = 0; j < sk.size(); ++j) {
      const Eigen::Affine3d parent = sk.parents[j] < 0 ? Eigen::Affine3d::Identity() : g[sk.parents[j]];
      if (carries[j]) {
        // The joint's wanted global transform: its motion after its bind.
        const Eigen::Affine3d wanted = motion[f][j] * sk.inverse_bind[j].inverse();
        const Eigen::Matrix3d local = parent.linear().inverse() * wanted.linear();
        pose.local[j].rotation =
            Eigen::Quaterniond(NearestRotation(local * sk.rest[j].scale.cwiseInverse().asDiagonal())).normalized();
        if (free[j]) pose.local[j].translation = parent.inverse() * wanted.translation();
      }
      g[j] = parent * pose.local[j].ToAffine();
    }
  }
}

}  // namespace

Status SolveSkeletonPoses(const Rig& rig, const ExampleSet& frames, const SkeletonPoseOptions& options,
                          std::vector<Pose>* poses, SkinWeights* weights, SkeletonPoseSummary* summary) {
  SkeletonPoseSummary local;
  SkeletonPoseSummary& sum = summary ? *summary : local;
  sum = SkeletonPoseSummary();
  Status st;
  if (!rig.has_weights()) st = Status::BadInput("the rig has no skin weights to start the poses from");
  if (st.ok() && !rig.helpers.empty()) st = Status::BadInput("the rig has helper bones: give a rig without them");
  if (st.ok() && (options.iterations < 1 || options.sweeps < 1)) {
    st = Status::BadInput("skeleton poses: iterations and sweeps must be >= 1");
  }
  if (st.ok() && options.start && static_cast<int>(options.start->size()) != frames.size()) {
    st = Status::BadInput("skeleton poses: " + std::to_string(options.start->size()) + " start poses for " +
                          std::to_string(frames.size()) + " frames");
  }
  if (st.ok() && frames.vertex_count() != rig.mesh.vertex_count()) {
    st = Status::BadInput("the frames have " + std::to_string(frames.vertex_count()) + " vertices, the rig " +
                          std::to_string(rig.mesh.vertex_count()));
  }
  if (!st.ok()) {
    sum.Close(st);
    return st;
  }
  double t_poses = 0, t_weights = 0;
  SkinWeights current = rig.weights;
  poses->assign(frames.size(), RestPose(rig.skeleton));
  Shared sh;
  sh.rig = &rig;
  sh.in = InSubtree(rig.skeleton);
  sh.free = FreeJoints(rig.skeleton);
  ExampleSet set = frames;
  std::vector<int> train(frames.training);
  for (int e = 0; e < frames.training; ++e) train[e] = e;
  const double train_points = static_cast<double>(frames.training) * rig.mesh.vertex_count();
  const double held_points = static_cast<double>(frames.size() - frames.training) * rig.mesh.vertex_count();
  Rig posed = rig;  // the weight fit's rig: its weights the current ones
  FitOptions fit = options.weights;
  fit.threads = options.threads;
  for (int it = 1; st.ok() && it <= options.iterations; ++it) {
    auto clock = std::chrono::steady_clock::now();
    sh.weights = &current;
    sh.vertices = SubtreeVertices(rig.skeleton, current);
    if (it == 1 && options.start) {
      *poses = *options.start;
    } else if (it == 1) {
      // The start: the free motion of every joint (the skeleton unconstrained).
      std::vector<Eigen::Matrix3Xd> targets;
      for (int f = 0; f < frames.size(); ++f) targets.push_back(frames.Target(f));
      PosesFromMotions(rig, current, sh.free,
                       FreeMotions(rig.mesh.positions, current, rig.skeleton.size(), targets,
                                                       options.sweeps, options.threads),
                       poses);
    }
    std::vector<double> sse(frames.size(), 0);
    ParallelFor(frames.size(), 1, options.threads, [&](int b, int e) {
      for (int f = b; f < e; ++f) sse[f] = SolveFrame(sh, Eigen::Matrix3Xd(frames.Target(f)), options.sweeps, &(*poses)[f]);
    });
    double tr = 0, ho = 0;
    for (int f = 0; f < frames.size(); ++f) (f < frames.training ? tr : ho) += sse[f];
    sum.training_rmse.push_back(std::sqrt(tr / train_points));
    sum.holdout_rmse.push_back(held_points > 0 ? std::sqrt(ho / held_points) : std::nan(""));
    t_poses += SecondsSince(clock);
    st = ReportProgress(options.progress, "skeleton poses", static_cast<double>(it) / options.iterations);
    if (!st.ok() || it == options.iterations) break;
    clock = std::chrono::steady_clock::now();
    for (int f = 0; f < frames.size(); ++f) set.examples[f].pose = (*poses)[f];
    posed.weights = current;
    st = FitWeights(posed, set, train, fit, &current, nullptr, nullptr);
    t_weights += SecondsSince(clock);
  }
  sum.timings = {{"poses", t_poses}, {"weights", t_weights}};
  if (st.ok()) *weights = current;
  sum.Close(st);
  return st;
}

}  // namespace skinfit
