// A mesh sequence made from an asset's clip with its own weights (the
// decomposition's and the skeleton extraction's known answers).
#ifndef SKINFIT_TESTS_SOLVER_ASSET_SEQUENCE_H_
#define SKINFIT_TESTS_SOLVER_ASSET_SEQUENCE_H_

#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "io/gltf_reader.h"
#include "model/animation.h"
#include "model/deformer.h"
#include "model/example_set.h"
#include "model/mesh.h"
#include "model/pose.h"
#include "tests/test_util.h"

namespace skinfit {

// A sequence of an asset's clip at 24 fps, deformed by `deformer` with the
// asset's own weights; every 5th frame held out (training frames first).
struct Sequence {
  Mesh rest;  // at the rest pose, in world space
  ExampleSet frames;
  int joints = 0;  // deforming joints
  Rig rig;         // the asset's, at its rest
};

inline Sequence AssetSequence(const std::string& file, int clip, Deformer deformer) {
  Sequence out;
  GltfAsset asset;
  EXPECT_TRUE(ReadGltf(testing::Fixture(file), &asset, nullptr).ok());
  const Rig& rig = asset.skinned_meshes[0].rig;
  out.rest = rig.mesh;
  out.rest.positions = Deform(rig, RestPose(rig.skeleton), Deformer::kLbs);
  const Clip& c = asset.skinned_meshes[0].clips[clip];
  std::vector<Eigen::Matrix3Xd> all;
  for (int f = 0; f / 24.0 <= asset.clips[clip].end + 1e-9; ++f) {
    all.push_back(Deform(rig, PoseAt(rig.skeleton, c, f / 24.0), deformer));
  }
  std::vector<int> order;
  for (int f = 0; f < static_cast<int>(all.size()); ++f)
    if ((f + 1) % 5 != 0) order.push_back(f);
  out.frames.training = static_cast<int>(order.size());
  for (int f = 4; f < static_cast<int>(all.size()); f += 5) order.push_back(f);
  out.frames.targets.resize(3 * all.size(), out.rest.vertex_count());
  for (size_t i = 0; i < order.size(); ++i) {
    Example e;
    e.name = "f" + std::to_string(order[i]);
    e.holdout = static_cast<int>(i) >= out.frames.training;
    out.frames.examples.push_back(e);
    out.frames.Target(static_cast<int>(i)) = all[order[i]];
  }
  for (bool d : rig.skeleton.deforms) out.joints += d ? 1 : 0;
  out.rig = rig;
  return out;
}

// Rest world positions of a skeleton's joints.
inline std::vector<Eigen::Vector3d> RestJointPositions(const Skeleton& sk) {
  std::vector<Eigen::Affine3d> g;
  ComputeGlobalTransforms(sk, RestPose(sk), &g);
  std::vector<Eigen::Vector3d> out;
  for (const auto& m : g) out.push_back(m.translation());
  return out;
}

// The measure of a skeleton found from meshes: of the true rig's
// joints carrying >= 2% of the skin (their weights' sum over V), how many lie
// within 2% of `diagonal` of one of `found`; the median distance over them
// (of the diagonal).
struct JointMatch {
  int heavy = 0, near = 0;
  double median = 0;
};

inline JointMatch MatchJoints(const Rig& truth, const std::vector<Eigen::Vector3d>& found, double diagonal) {
  const int j_count = truth.skeleton.size();
  std::vector<double> share(j_count, 0);
  const SkinWeights& w = truth.weights;
  for (int v = 0; v < w.vertex_count(); ++v)
    for (int k = 0; k < w.max_influences(); ++k) share[w.joints(k, v)] += w.weights(k, v) / w.vertex_count();
  const std::vector<Eigen::Vector3d> at = RestJointPositions(truth.skeleton);
  JointMatch m;
  std::vector<double> d;
  for (int j = 0; j < j_count; ++j) {
    if (share[j] < 0.02) continue;
    double best = 1e300;
    for (const auto& p : found) best = std::min(best, (p - at[j]).norm() / diagonal);
    d.push_back(best);
    m.near += best <= 0.02 ? 1 : 0;
  }
  m.heavy = static_cast<int>(d.size());
  std::sort(d.begin(), d.end());
  if (!d.empty()) m.median = d[d.size() / 2];
  return m;
}

}  // namespace skinfit

#endif  // SKINFIT_TESTS_SOLVER_ASSET_SEQUENCE_H_
