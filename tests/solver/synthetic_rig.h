// A synthetic rig in double precision with known weights, for exact-recovery
// tests and benchmarks.
#ifndef SKINFIT_TESTS_SOLVER_SYNTHETIC_RIG_H_
#define SKINFIT_TESTS_SOLVER_SYNTHETIC_RIG_H_

#include <random>

#include "model/example_set.h"
#include "model/lbs.h"
#include "model/rig.h"

namespace skinfit {
namespace testing {

// A tree of `joints` joints (each child of a random earlier joint, offset
// about one unit), `vertices` vertices scattered around the bones, each with
// 1 to max_k influences among nearby joints, bound at rest. Examples: random
// rotations of up to `max_angle` radians at every joint, targets made by LBS
// in double precision (plus Gaussian noise of `noise` scene units).
struct SyntheticSet {
  Rig rig;  // rig.weights are the true weights
  ExampleSet examples;
};

inline SyntheticSet MakeSyntheticSet(int joints, int vertices, int examples, int holdout, int max_k, double max_angle,
                                     unsigned seed, double noise = 0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  SyntheticSet s;
  Skeleton& sk = s.rig.skeleton;
  for (int j = 0; j < joints; ++j) {
    Trs t;
    const int parent = j == 0 ? -1 : static_cast<int>(rng() % j);
    if (j > 0) t.translation = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized() * (0.8 + 0.4 * std::abs(u(rng)));
    sk.AddJoint("joint" + std::to_string(j), parent, t);
  }
  std::vector<Eigen::Affine3d> g;
  ComputeGlobalTransforms(sk, RestPose(sk), &g);
  for (int j = 0; j < joints; ++j) sk.inverse_bind[j] = g[j].inverse();
  s.rig.mesh.positions.resize(3, vertices);
  Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(vertices, joints);
  for (int v = 0; v < vertices; ++v) {
    const int j = static_cast<int>(rng() % joints);
    const Eigen::Vector3d p = g[j].translation() + 0.4 * Eigen::Vector3d(u(rng), u(rng), u(rng));
    s.rig.mesh.positions.col(v) = p;
    // Influences: the joint and up to max_k - 1 of the nearest other joints.
    std::vector<std::pair<double, int>> near;
    for (int k = 0; k < joints; ++k) near.emplace_back((g[k].translation() - p).squaredNorm(), k);
    std::sort(near.begin(), near.end());
    const int n = 1 + static_cast<int>(rng() % max_k);
    dense(v, j) = 0.5 + std::abs(u(rng));
    for (int i = 0, added = 1; added < n && i < joints; ++i) {
      if (near[i].second == j) continue;
      dense(v, near[i].second) = 0.1 + std::abs(u(rng));
      ++added;
    }
  }
  s.rig.weights = SkinWeights::FromDense(dense, max_k);
  s.rig.mesh.parts.push_back(MeshPart{"synthetic", 0, vertices});
  const int e_count = examples + holdout;
  s.examples.targets.resize(3 * e_count, vertices);
  std::normal_distribution<double> gauss(0, 1);
  for (int e = 0; e < e_count; ++e) {
    Example ex;
    ex.name = "pose" + std::to_string(e);
    ex.pose = RestPose(sk);
    for (int j = 0; j < joints; ++j) {
      ex.pose.local[j].rotation = Eigen::Quaterniond(
          Eigen::AngleAxisd(max_angle * std::abs(u(rng)), Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized()));
    }
    ex.holdout = e >= examples;
    Eigen::Matrix3Xd out;
    SkinLbs(SkinningMatrices(sk, ex.pose), s.rig.weights, s.rig.mesh.positions, &out);
    if (noise > 0) {
      for (int v = 0; v < vertices; ++v)
        for (int c = 0; c < 3; ++c) out(c, v) += noise * gauss(rng);
    }
    s.examples.Target(e) = out;
    s.examples.examples.push_back(ex);
  }
  s.examples.training = examples;
  return s;
}

}  // namespace testing
}  // namespace skinfit

#endif  // SKINFIT_TESTS_SOLVER_SYNTHETIC_RIG_H_
