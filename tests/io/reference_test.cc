// The evaluator and the readers against ground truth from three.js and
// Blender (fixtures/reference): skinned vertex positions of five glTF assets
// and joint positions of three BVH files.
#include <gtest/gtest.h>

#include "io/bvh_reader.h"
#include "io/gltf_reader.h"
#include "io/input_files.h"
#include "io/reference_json.h"
#include "model/animation.h"
#include "model/lbs.h"
#include "model/mesh.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

struct SkinCase {
  const char* asset;
  const char* clip;
  const char* reference;
};

std::ostream& operator<<(std::ostream& os, const SkinCase& c) { return os << c.reference; }

class SkinReferenceTest : public ::testing::TestWithParam<SkinCase> {};

// Worst vertex distance over all samples, relative to the diagonal of each
// sample's reference bounding box (as compare.py measures it).
TEST_P(SkinReferenceTest, WorstVertexWithin2e6OfTheDiagonal) {
  const SkinCase& c = GetParam();
  GltfAsset asset;
  Warnings warnings;
  ASSERT_TRUE(ReadGltf(testing::Fixture(std::string("gltf/") + c.asset), &asset, &warnings).ok());
  std::string text;
  ASSERT_TRUE(ReadFileToString(testing::Fixture(std::string("reference/") + c.reference), &text).ok());
  std::vector<PosedSample> samples;
  ASSERT_TRUE(ParseSkinSamplesJson(text, c.reference, &samples).ok());
  ASSERT_FALSE(samples.empty());
  const int clip = asset.FindClip(c.clip);
  ASSERT_GE(clip, 0);
  double worst_rel = 0;
  int compared = 0;
  for (const PosedSample& s : samples) {
    Eigen::Matrix3Xd all_ref(3, 0), all_ours(3, 0);
    for (const PosedPart& ref : s.meshes) {
      const GltfSkinnedMesh* sm = nullptr;
      for (const GltfSkinnedMesh& x : asset.skinned_meshes)
        if (x.node == ref.gltf_node && x.mesh == ref.gltf_mesh) sm = &x;
      ASSERT_NE(sm, nullptr) << "no skinned mesh for node " << ref.gltf_node;
      const MeshPart& part = sm->rig.mesh.parts.at(ref.gltf_primitive);
      ASSERT_EQ(part.vertex_count, ref.positions.cols());
      const Pose pose = PoseAt(sm->rig.skeleton, sm->clips[clip], s.t);
      Eigen::Matrix3Xd world;
      SkinLbs(SkinningMatrices(sm->rig.skeleton, pose), sm->rig.weights, sm->rig.mesh.positions, &world);
      Eigen::Matrix3Xd ours = world.middleCols(part.first_vertex, part.vertex_count);
      all_ref.conservativeResize(3, all_ref.cols() + ours.cols());
      all_ours.conservativeResize(3, all_ours.cols() + ours.cols());
      all_ref.rightCols(ours.cols()) = ref.positions;
      all_ours.rightCols(ours.cols()) = ours;
    }
    // Blender's null (unused) vertices are NaN: keep the rest for the box.
    std::vector<int> ok;
    for (int i = 0; i < all_ref.cols(); ++i)
      if (all_ref.col(i).allFinite()) ok.push_back(i);
    Eigen::Matrix3Xd box(3, ok.size());
    for (size_t i = 0; i < ok.size(); ++i) box.col(i) = all_ref.col(ok[i]);
    const double diag = BoundingBoxDiagonal(box);
    ASSERT_GT(diag, 0);
    worst_rel = std::max(worst_rel, testing::MaxDistance(all_ours, all_ref) / diag);
    compared += static_cast<int>(ok.size());
  }
  EXPECT_GT(compared, 0);
  EXPECT_LT(worst_rel, 2e-6) << c.reference;
  RecordProperty("worst_relative", testing::Sci(worst_rel));
}

// SimpleSkin is checked against Blender only: three.js does not normalize its
// non-unit keyframe quaternions (fixtures/README.md).
INSTANTIATE_TEST_SUITE_P(Assets, SkinReferenceTest,
                         ::testing::Values(SkinCase{"SimpleSkin.gltf", "0", "blender_SimpleSkin_keys.json"},
                                           SkinCase{"RiggedSimple.glb", "0", "three_RiggedSimple_mid.json"},
                                           SkinCase{"RiggedSimple.glb", "0", "blender_RiggedSimple_keys.json"},
                                           SkinCase{"RiggedFigure.glb", "0", "three_RiggedFigure_mid.json"},
                                           SkinCase{"RiggedFigure.glb", "0", "blender_RiggedFigure_keys.json"},
                                           SkinCase{"CesiumMan.glb", "0", "three_CesiumMan_mid.json"},
                                           SkinCase{"CesiumMan.glb", "0", "blender_CesiumMan_keys.json"},
                                           SkinCase{"Fox.glb", "Survey", "three_Fox_Survey_mid.json"},
                                           SkinCase{"Fox.glb", "Survey", "blender_Fox_Survey_keys.json"},
                                           SkinCase{"Fox.glb", "Walk", "three_Fox_Walk_mid.json"},
                                           SkinCase{"Fox.glb", "Walk", "blender_Fox_Walk_keys.json"},
                                           SkinCase{"Fox.glb", "Run", "three_Fox_Run_mid.json"},
                                           SkinCase{"Fox.glb", "Run", "blender_Fox_Run_keys.json"}));

class BvhReferenceTest : public ::testing::TestWithParam<const char*> {};

// Every joint and End Site, every frame of the reference, within 1e-6 of the
// extent (diagonal of the box around all joints over all frames).
TEST_P(BvhReferenceTest, EveryJointWithin1e6OfTheExtent) {
  const std::string name = GetParam();
  Bvh bvh;
  Warnings warnings;
  ASSERT_TRUE(ReadBvh(testing::Fixture("bvh/" + name + ".bvh"), &bvh, &warnings).ok());
  std::string text;
  ASSERT_TRUE(ReadFileToString(testing::Fixture("reference/blender_bvh_" + name + ".json"), &text).ok());
  std::vector<JointInfo> joints;
  std::vector<JointFrame> frames;
  ASSERT_TRUE(ParseJointFramesJson(text, name, &joints, &frames).ok());
  ASSERT_EQ(static_cast<int>(joints.size()), bvh.skeleton.size());
  std::vector<int> ours(joints.size());
  for (size_t i = 0; i < joints.size(); ++i) {
    ours[i] = bvh.skeleton.Find(joints[i].name);
    ASSERT_GE(ours[i], 0) << joints[i].name;
    EXPECT_EQ(bvh.end_site[ours[i]], joints[i].endsite) << joints[i].name;
  }
  Eigen::Matrix3Xd all(3, 0);
  double worst = 0;
  std::vector<Eigen::Affine3d> global;
  for (const JointFrame& f : frames) {
    ASSERT_LT(f.frame, bvh.frame_count);
    ComputeGlobalTransforms(bvh.skeleton, bvh.FramePose(f.frame), &global);
    for (size_t i = 0; i < joints.size(); ++i) {
      worst = std::max(worst, (global[ours[i]].translation() - f.positions.col(i)).norm());
    }
    all.conservativeResize(3, all.cols() + f.positions.cols());
    all.rightCols(f.positions.cols()) = f.positions;
  }
  const double extent = BoundingBoxDiagonal(all);
  EXPECT_LT(worst / extent, 1e-6) << "worst " << worst << " extent " << extent;
  RecordProperty("worst_relative", testing::Sci(worst / extent));
}

INSTANTIATE_TEST_SUITE_P(Files, BvhReferenceTest,
                         ::testing::Values("bvhpython_test_freebvh", "bvhpython_test_mocapbank",
                                           "pymo_AV_8Walk_Meredith_HVHA_Rep1"));

// The same joint positions through the evaluator of skinned meshes: a BVH
// skeleton's skinning matrices at rest are identities (bind = rest).
TEST(BvhRigTest, BindMatricesInvertTheRestPose) {
  Bvh bvh;
  ASSERT_TRUE(ReadBvh(testing::Fixture("bvh/bvhpython_test_mocapbank.bvh"), &bvh, nullptr).ok());
  for (const Eigen::Affine3d& m : SkinningMatrices(bvh.skeleton, RestPose(bvh.skeleton))) {
    EXPECT_LT((m.matrix() - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff(), 1e-9);
  }
}

}  // namespace
}  // namespace skinfit
