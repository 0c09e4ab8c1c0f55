#include "io/bvh_writer.h"

#include <gtest/gtest.h>

#include <random>

#include "io/bvh_reader.h"
#include "io/gltf_reader.h"
#include "io/rig_reader.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

Eigen::Matrix3d FromZxy(const Eigen::Vector3d& deg) {
  const double k = M_PI / 180;
  return (Eigen::AngleAxisd(deg[0] * k, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(deg[1] * k, Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(deg[2] * k, Eigen::Vector3d::UnitY()))
      .toRotationMatrix();
}

TEST(BvhWriterTest, ZxyAnglesRebuildTheRotation) {
  std::mt19937 rng(5);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Quaterniond q = testing::RandomRotation(&rng);
    const Eigen::Vector3d a = ZxyDegrees(q);
    EXPECT_LE(std::abs(a[1]), 90.0);
    EXPECT_LT((FromZxy(a) - q.toRotationMatrix()).cwiseAbs().maxCoeff(), 1e-12) << i;
  }
  // Gimbal lock: x at +-90 degrees, y folded into z.
  for (double x : {90.0, -90.0}) {
    const Eigen::Matrix3d r = FromZxy(Eigen::Vector3d(30, x, 20));
    const Eigen::Vector3d a = ZxyDegrees(Eigen::Quaterniond(r));
    EXPECT_NEAR(a[1], x, 1e-6);
    EXPECT_EQ(a[2], 0);
    EXPECT_LT((FromZxy(a) - r).cwiseAbs().maxCoeff(), 1e-7);
  }
  // Known angles come back as they were.
  const Eigen::Vector3d known(-120, 35, 170);
  EXPECT_LT((ZxyDegrees(Eigen::Quaterniond(FromZxy(known))) - known).cwiseAbs().maxCoeff(), 1e-10);
}

// Random poses of `sk`, the root moved, joint 2 translated in one of them.
std::vector<Pose> RandomPoses(const Skeleton& sk, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<Pose> poses = {RestPose(sk)};
  for (int f = 0; f < 8; ++f) {
    Pose p = RestPose(sk);
    for (int j = 0; j < sk.size(); ++j) p.local[j].rotation = testing::RandomRotation(&rng);
    p.local[0].translation += Eigen::Vector3d(0.1 * f, -0.2, 0.05 * f);
    if (f == 3) p.local[2].translation = 1.5 * p.local[2].translation + Eigen::Vector3d(0, 0.1, 0);
    poses.push_back(p);
  }
  return poses;
}

// The largest difference of the joints' world transforms between two sets of
// poses of two skeletons (joints matched by name), relative to the rig's size.
double WorstWorldDifference(const Skeleton& a, const std::vector<Pose>& pa, const Skeleton& b,
                            const std::vector<Pose>& pb) {
  const std::vector<int> to = JointsByName(a, b);
  std::vector<Eigen::Affine3d> g;
  ComputeGlobalTransforms(a, pa[0], &g);
  double scale = 1, worst = 0;
  for (const auto& x : g) scale = std::max(scale, x.translation().norm());
  for (size_t f = 0; f < pa.size(); ++f) {
    std::vector<Eigen::Affine3d> want, got;
    ComputeGlobalTransforms(a, pa[f], &want);
    ComputeGlobalTransforms(b, pb[f], &got);
    for (int j = 0; j < a.size(); ++j) {
      if (to[j] < 0) return 1e30;
      worst = std::max(worst, (want[j].matrix() - got[to[j]].matrix()).cwiseAbs().maxCoeff() / scale);
    }
  }
  return worst;
}

// CesiumMan (rest rotations that are not the identity, a scaled joint) in
// random poses, written and read back: applied to the rig by joint name (a
// manifest's BVH pose source) every frame is the rig's pose, to the 12
// digits written.
TEST(BvhWriterTest, ItsFramesAppliedToTheRigAreTheRigsPoses) {
  GltfAsset asset;
  ASSERT_TRUE(ReadGltf(testing::Fixture("gltf/CesiumMan.glb"), &asset, nullptr).ok());
  const Skeleton& sk = asset.skinned_meshes[0].rig.skeleton;
  const std::vector<Pose> poses = RandomPoses(sk, 11);
  std::string text;
  const Status written = WriteBvhText(sk, poses, 1.0 / 24, &text);
  ASSERT_TRUE(written.ok()) << written.message();
  Bvh bvh;
  ASSERT_TRUE(ParseBvh(text, "rom.bvh", &bvh, nullptr).ok()) << text.substr(0, 2000);
  EXPECT_EQ(bvh.frame_count, static_cast<int>(poses.size()));
  EXPECT_NEAR(bvh.frame_time, 1.0 / 24, 1e-12);
  std::vector<Pose> applied;
  int matched = 0;
  for (int f = 0; f < bvh.frame_count; ++f) applied.push_back(BvhFramePoseFor(bvh, f, sk, &matched));
  EXPECT_EQ(matched, sk.size());
  EXPECT_LT(WorstWorldDifference(sk, poses, sk, applied), 1e-9);
  // End Sites for the leaves, one per joint without children; position
  // channels on the root and the joint that moves.
  int leaves = 0;
  for (int j = 0; j < sk.size(); ++j) leaves += std::find(sk.parents.begin(), sk.parents.end(), j) == sk.parents.end();
  EXPECT_EQ(bvh.skeleton.size(), sk.size() + leaves);
  const std::vector<int> to = JointsByName(sk, bvh.skeleton);
  EXPECT_EQ(bvh.channels[to[0]].size(), 6u);
  EXPECT_EQ(bvh.channels[to[2]].size(), 6u);
  EXPECT_EQ(bvh.channels[to[3]].size(), 3u);
}

// Without scales the BVH's own skeleton plays the rig's world transforms.
TEST(BvhWriterTest, AnUnscaledRigsBvhSkeletonHasItsWorldTransforms) {
  Skeleton sk = testing::MakeChain(5);
  std::mt19937 rng(2);
  for (int j = 0; j < sk.size(); ++j) sk.rest[j].rotation = testing::RandomRotation(&rng);
  sk.AddJoint("branch", 1, Trs());
  sk.rest.back().translation = Eigen::Vector3d(0, 0.5, 0);
  const std::vector<Pose> poses = RandomPoses(sk, 4);
  std::string text;
  ASSERT_TRUE(WriteBvhText(sk, poses, 0.5, &text).ok());
  Bvh bvh;
  ASSERT_TRUE(ParseBvh(text, "chain.bvh", &bvh, nullptr).ok()) << text;
  std::vector<Pose> frames;
  for (int f = 0; f < bvh.frame_count; ++f) frames.push_back(bvh.FramePose(f));
  EXPECT_LT(WorstWorldDifference(sk, poses, bvh.skeleton, frames), 1e-9);
}

TEST(BvhWriterTest, RefusesWhatABvhCannotHold) {
  Skeleton sk = testing::MakeChain(3);
  std::vector<Pose> poses = {RestPose(sk)};
  std::string text;
  Pose scaled = RestPose(sk);
  scaled.local[1].scale = Eigen::Vector3d(1, 2, 1);
  Status s = WriteBvhText(sk, {scaled}, 0.04, &text);
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_NE(s.message().find("pose 0, joint 'j1' is scaled from its rest"), std::string::npos) << s.message();
  Pose nan = RestPose(sk);
  nan.local[2].translation.x() = std::nan("");
  s = WriteBvhText(sk, {nan}, 0.04, &text);
  EXPECT_NE(s.message().find("pose 0, joint 'j2' is not finite"), std::string::npos) << s.message();
  s = WriteBvhText(sk, {Pose()}, 0.04, &text);
  EXPECT_NE(s.message().find("pose 0 has 0 joints, the skeleton 3"), std::string::npos) << s.message();
  EXPECT_FALSE(WriteBvhText(sk, poses, 0, &text).ok());
  sk.names[1] = "left arm";
  s = WriteBvhText(sk, poses, 0.04, &text);
  EXPECT_NE(s.message().find("joint 'left arm': a BVH name has no white space"), std::string::npos) << s.message();
  sk = testing::MakeChain(3);
  sk.rest[0].scale = Eigen::Vector3d::Constant(0.01);  // a rest scale is kept by the rig, not the BVH
  EXPECT_TRUE(WriteBvhText(sk, {RestPose(sk)}, 0.04, &text).ok());
}

}  // namespace
}  // namespace skinfit
