// A mesh sequence made from an asset's clip with its own weights (the
// decomposition's and the skeleton extraction's known answers).
#ifndef SKINFIT_TESTS_SOLVER_ASSET_SEQUENCE_H_
#define SKINFIT_TESTS_SOLVER_ASSET_SEQUENCE_H_

#include <gtest/gtest.h>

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

}  // namespace skinfit

#endif  // SKINFIT_TESTS_SOLVER_ASSET_SEQUENCE_H_
