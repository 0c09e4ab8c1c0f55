#include "io/gltf_writer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "io/gltf_internal.h"
#include "io/input_files.h"
#include "model/lbs.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

// Posed world positions of skinned mesh `i` at time t of clip 0.
Eigen::Matrix3Xd Posed(const GltfAsset& asset, size_t i, double t) {
  const GltfSkinnedMesh& sm = asset.skinned_meshes[i];
  const Pose pose = sm.clips.empty() ? RestPose(sm.rig.skeleton) : PoseAt(sm.rig.skeleton, sm.clips[0], t);
  Eigen::Matrix3Xd out;
  SkinLbs(SkinningMatrices(sm.rig.skeleton, pose), sm.rig.weights, sm.rig.mesh.positions, &out);
  return out;
}

Status RoundTrip(const GltfAsset& in, bool binary, const GltfWriteOptions& options, GltfAsset* out,
                 std::string* bytes = nullptr) {
  std::string data;
  Status s = WriteGltfToString(in, binary, options, &data, nullptr);
  if (!s.ok()) return s;
  if (bytes) *bytes = data;
  return ParseGltf(data, "roundtrip", ".", out, nullptr);
}

class GltfRoundTripTest : public ::testing::TestWithParam<const char*> {};

TEST_P(GltfRoundTripTest, WriteThenReadGivesTheSameRigsAndClips) {
  GltfAsset asset;
  ASSERT_TRUE(ReadGltf(testing::Fixture(std::string("gltf/") + GetParam()), &asset, nullptr).ok());
  for (bool binary : {true, false}) {
    GltfAsset back;
    std::string bytes;
    Status s = RoundTrip(asset, binary, GltfWriteOptions(), &back, &bytes);
    ASSERT_TRUE(s.ok()) << s.message();
    ASSERT_EQ(back.skinned_meshes.size(), asset.skinned_meshes.size());
    ASSERT_EQ(back.clips.size(), asset.clips.size());
    for (size_t i = 0; i < asset.skinned_meshes.size(); ++i) {
      const Rig& a = asset.skinned_meshes[i].rig;
      const Rig& b = back.skinned_meshes[i].rig;
      EXPECT_EQ(a.skeleton.names, b.skeleton.names);
      EXPECT_EQ(a.skeleton.parents, b.skeleton.parents);
      EXPECT_EQ(a.skeleton.deforms, b.skeleton.deforms);
      for (int j = 0; j < a.skeleton.size(); ++j) {
        EXPECT_TRUE(a.skeleton.rest[j] == b.skeleton.rest[j]) << a.skeleton.names[j];
        // Bind matrices were float in the file and are written as float.
        EXPECT_EQ(a.skeleton.inverse_bind[j].matrix(), b.skeleton.inverse_bind[j].matrix());
      }
      EXPECT_EQ(a.mesh.positions, b.mesh.positions);
      EXPECT_EQ(a.mesh.triangles, b.mesh.triangles);
      EXPECT_EQ(a.mesh.has_normals(), b.mesh.has_normals());
      EXPECT_EQ(a.weights.joints, b.weights.joints);
      // Weights are normalized doubles written as float.
      EXPECT_LT((a.weights.weights - b.weights.weights).cwiseAbs().maxCoeff(), 2e-7);
      EXPECT_EQ(back.skinned_meshes[i].weight_stats.rows_rescaled, 0);
      for (size_t c = 0; c < asset.clips.size(); ++c) {
        const Clip& ca = asset.skinned_meshes[i].clips[c];
        const Clip& cb = back.skinned_meshes[i].clips[c];
        ASSERT_EQ(ca.channels.size(), cb.channels.size());
        for (size_t k = 0; k < ca.channels.size(); ++k) {
          EXPECT_EQ(ca.channels[k].joint, cb.channels[k].joint);
          EXPECT_EQ(ca.channels[k].times, cb.channels[k].times);
          EXPECT_EQ(ca.channels[k].values, cb.channels[k].values);
        }
      }
      const double diag = a.mesh.BoundingBoxDiagonal();
      for (double t : {0.0, 0.3, 1.1}) {
        EXPECT_LT(testing::MaxDistance(Posed(asset, i, t), Posed(back, i, t)), 1e-6 * diag);
      }
    }
    // Writing is deterministic, and writing what was read back changes nothing.
    std::string again, twice;
    ASSERT_TRUE(WriteGltfToString(asset, binary, GltfWriteOptions(), &again, nullptr).ok());
    EXPECT_EQ(again, bytes);
    ASSERT_TRUE(WriteGltfToString(back, binary, GltfWriteOptions(), &twice, nullptr).ok());
    GltfAsset back2;
    ASSERT_TRUE(ParseGltf(twice, "twice", ".", &back2, nullptr).ok());
    EXPECT_LT((back2.skinned_meshes[0].rig.weights.weights - back.skinned_meshes[0].rig.weights.weights)
                  .cwiseAbs()
                  .maxCoeff(),
              2e-7);
  }
}

INSTANTIATE_TEST_SUITE_P(Assets, GltfRoundTripTest,
                         ::testing::Values("SimpleSkin.gltf", "RiggedSimple.glb", "RiggedFigure.glb", "CesiumMan.glb",
                                           "Fox.glb"));

TEST(GltfWriterTest, QuantizedWeightsSumExactlyToOne) {
  GltfAsset asset;
  ASSERT_TRUE(ReadGltf(testing::Fixture("gltf/CesiumMan.glb"), &asset, nullptr).ok());
  for (WeightsFormat f : {WeightsFormat::kUnsignedShort, WeightsFormat::kUnsignedByte}) {
    GltfWriteOptions options;
    options.weights_format = f;
    const double step = f == WeightsFormat::kUnsignedShort ? 1.0 / 65535 : 1.0 / 255;
    GltfAsset back;
    ASSERT_TRUE(RoundTrip(asset, true, options, &back).ok());
    const GltfSkinnedMesh& sm = back.skinned_meshes[0];
    EXPECT_EQ(sm.weight_stats.rows_rescaled, 0);
    EXPECT_NEAR(sm.weight_stats.min_sum, 1.0, 1e-12);
    EXPECT_NEAR(sm.weight_stats.max_sum, 1.0, 1e-12);
    const Eigen::MatrixXd a = asset.skinned_meshes[0].rig.weights.ToDense(sm.rig.skeleton.size());
    const Eigen::MatrixXd b = sm.rig.weights.ToDense(sm.rig.skeleton.size());
    EXPECT_LE((a - b).cwiseAbs().maxCoeff(), step);
  }
}

TEST(GltfWriterTest, EightInfluencesAndAddedJointsAreWritten) {
  GltfAsset asset;
  ASSERT_TRUE(ReadGltf(testing::Fixture("gltf/Fox.glb"), &asset, nullptr).ok());
  GltfSkinnedMesh& sm = asset.skinned_meshes[0];
  Skeleton& sk = sm.rig.skeleton;
  // A helper joint under joint 5, bound at rest.
  const int parent = 5;
  ASSERT_TRUE(sk.deforms[parent]);
  Trs local;
  local.translation = Eigen::Vector3d(1, 2, 3);
  local.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  const int helper = sk.AddJoint("helper", parent, local);
  std::vector<Eigen::Affine3d> g;
  ComputeGlobalTransforms(sk, RestPose(sk), &g);
  sk.inverse_bind[helper] = g[helper].inverse();
  // Spread every vertex over 8 joints including the helper.
  const int v_count = sm.rig.mesh.vertex_count();
  Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(v_count, sk.size());
  std::vector<int> deforming;
  for (int j = 0; j < sk.size(); ++j)
    if (sk.deforms[j]) deforming.push_back(j);
  for (int v = 0; v < v_count; ++v) {
    for (int k = 0; k < 7; ++k) dense(v, deforming[(v + 3 * k) % deforming.size()]) += 1.0 + k;
    dense(v, helper) += 2.5;
  }
  sm.rig.weights = SkinWeights::FromDense(dense, 8);
  ASSERT_TRUE(sm.rig.Validate().ok()) << sm.rig.Validate().message();
  GltfAsset back;
  Status s = RoundTrip(asset, true, GltfWriteOptions(), &back);
  ASSERT_TRUE(s.ok()) << s.message();
  const GltfSkinnedMesh& b = back.skinned_meshes[0];
  EXPECT_EQ(b.source_influences, 8);
  EXPECT_EQ(b.rig.skeleton.size(), sk.size());
  // The new node is read back in depth-first order, under its parent.
  const int h = b.rig.skeleton.Find("helper");
  ASSERT_GE(h, 0);
  EXPECT_TRUE(b.rig.skeleton.deforms[h]);
  EXPECT_EQ(b.rig.skeleton.names[b.rig.skeleton.parents[h]], sk.names[parent]);
  EXPECT_EQ(b.rig.weights.max_influences(), 8);
  double worst = 0;
  for (int v = 0; v < v_count; ++v) {
    for (int k = 0; k < 8; ++k) {
      const int j = b.rig.weights.joints(k, v);
      const int ja = sk.Find(b.rig.skeleton.names[j]);
      worst = std::max(worst, std::abs(b.rig.weights.weights(k, v) - dense(v, ja) / dense.row(v).sum()));
    }
  }
  EXPECT_LT(worst, 2e-7);
  const double diag = sm.rig.mesh.BoundingBoxDiagonal();
  for (double t : {0.0, 1.0, 2.5}) EXPECT_LT(testing::MaxDistance(Posed(asset, 0, t), Posed(back, 0, t)), 1e-6 * diag);
}

TEST(GltfWriterTest, ChangedRestPositionsAndBindMatricesAreWritten) {
  GltfAsset asset;
  ASSERT_TRUE(ReadGltf(testing::Fixture("gltf/RiggedFigure.glb"), &asset, nullptr).ok());
  Rig& rig = asset.skinned_meshes[0].rig;
  rig.mesh.positions.col(7) += Eigen::Vector3d(0.25, 0, 0);
  rig.skeleton.rest[3].translation += Eigen::Vector3d(0, 0.125, 0);
  GltfAsset back;
  ASSERT_TRUE(RoundTrip(asset, false, GltfWriteOptions(), &back).ok());
  const Rig& b = back.skinned_meshes[0].rig;
  EXPECT_LT((b.mesh.positions - rig.mesh.positions).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((b.skeleton.rest[3].translation - rig.skeleton.rest[3].translation).norm(), 1e-12);
}

TEST(GltfWriterTest, FailedWritesLeaveNothingBehind) {
  GltfAsset asset;
  ASSERT_TRUE(ReadGltf(testing::Fixture("gltf/SimpleSkin.gltf"), &asset, nullptr).ok());
  Status s = WriteGltf(asset, "/nonexistent-dir/out.glb", GltfWriteOptions(), nullptr);
  EXPECT_EQ(s.code(), StatusCode::kWriteFailed);
  EXPECT_NE(s.message().find("/nonexistent-dir/out.glb"), std::string::npos);
  // An invalid rig is refused before anything is written.
  const std::string path = ::testing::TempDir() + "/skinfit_writer_invalid_" + std::to_string(getpid()) + ".glb";
  std::remove(path.c_str());
  asset.skinned_meshes[0].rig.weights.weights(0, 0) = 7;
  s = WriteGltf(asset, path, GltfWriteOptions(), nullptr);
  EXPECT_FALSE(s.ok());
  EXPECT_FALSE(std::ifstream(path).good());
}

// Every file the writer makes passes the Khronos glTF-Validator with no
// errors: each asset as .glb and .gltf, float and quantized weights, and a rig
// with an added joint and 8 influences.
TEST(GltfValidatorTest, WrittenFilesHaveNoErrors) {
  SKINFIT_SKIP_UNLESS(testing::HaveGltfValidator(), "glTF-Validator not configured (SKINFIT_GLTF_VALIDATOR_MODULES)");
  std::vector<std::string> files;
  for (const char* name : {"SimpleSkin.gltf", "RiggedSimple.glb", "RiggedFigure.glb", "CesiumMan.glb", "Fox.glb"}) {
    GltfAsset asset;
    ASSERT_TRUE(ReadGltf(testing::Fixture(std::string("gltf/") + name), &asset, nullptr).ok());
    int variant = 0;
    for (WeightsFormat f : {WeightsFormat::kFloat, WeightsFormat::kUnsignedShort, WeightsFormat::kUnsignedByte}) {
      for (const char* ext : {".glb", ".gltf"}) {
        GltfWriteOptions options;
        options.weights_format = f;
        const std::string path = ::testing::TempDir() + "/skinfit_valid_" + std::to_string(getpid()) + "_" + name +
                                 std::to_string(variant++) + ext;
        ASSERT_TRUE(WriteGltf(asset, path, options, nullptr).ok());
        files.push_back(path);
      }
    }
  }
  std::string out;
  const int status = testing::ValidateGltf(files, &out);
  EXPECT_EQ(status, 0) << out;
  EXPECT_NE(out.find("errors 0"), std::string::npos) << out;
  RecordProperty("validator", out);
  // ... and three.js loads every one of them.
  if (testing::HaveThree()) {
    for (const std::string& f : files) {
      std::string three;
      EXPECT_EQ(testing::RunThreeSkin("'" + f + "' --list", &three), 0) << f << ": " << three;
      EXPECT_NE(three.find("skinned meshes 1"), std::string::npos) << f << ": " << three;
    }
  }
  for (const std::string& f : files) std::remove(f.c_str());
  SKINFIT_SKIP_UNLESS(testing::HaveThree(), "three.js not installed: the files were not loaded in three.js");
}

// Regressions found by the glTF fuzzer: a file whose unskinned mesh refers
// to an accessor that does not exist read fine and then indexed out of range
// while being written.
TEST(GltfFuzzRegressionTest, UnknownAccessorReferencesAreRefusedWhenWriting) {
  std::string data;
  ASSERT_TRUE(ReadFileToString(testing::Fixture("fuzz/gltf_unknown_accessor_reference.glb"), &data).ok());
  GltfAsset asset;
  if (!ParseGltf(data, "fuzz.glb", "/nonexistent", &asset, nullptr).ok()) return;  // refused on reading: fine too
  std::string out;
  const Status s = WriteGltfToString(asset, true, GltfWriteOptions(), &out, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kBadInput) << s.message();
}

// Images no texture uses are not carried into the output; the used ones are
// renumbered; with a texture that names its image in an extension, all are
// kept as they are.
TEST(GltfWriterTest, UnusedImagesAreDroppedAndUsedOnesRenumbered) {
  std::string text;
  ASSERT_TRUE(ReadFileToString(testing::Fixture("gltf/SimpleSkin.gltf"), &text).ok());
  const std::string png = "data:image/png;base64,iVBORw0KGgo=";
  for (bool extension : {false, true}) {
    nlohmann::json j = nlohmann::json::parse(text);
    j["images"] = nlohmann::json::array({{{"uri", png}, {"name", "a"}}, {{"uri", png}, {"name", "b"}},
                                         {{"uri", png}, {"name", "c"}}});
    j["textures"] = nlohmann::json::array({{{"source", 1}}});
    if (extension) {
      j["textures"].push_back({{"extensions", {{"EXT_texture_webp", {{"source", 2}}}}}});
      j["extensionsUsed"] = nlohmann::json::array({"EXT_texture_webp"});
    }
    GltfAsset asset;
    ASSERT_TRUE(ParseGltf(j.dump(), "images.gltf", ".", &asset, nullptr).ok());
    std::string out;
    ASSERT_TRUE(WriteGltfToString(asset, true, GltfWriteOptions(), &out, nullptr).ok());
    GltfAsset back;
    ASSERT_TRUE(ParseGltf(out, "out.glb", ".", &back, nullptr).ok());
    const tinygltf::Model& m = back.source->model;
    if (extension) {
      ASSERT_EQ(m.images.size(), 3u);
      EXPECT_EQ(m.textures[0].source, 1);
    } else {
      ASSERT_EQ(m.images.size(), 1u);
      EXPECT_EQ(m.images[0].name, "b");
      EXPECT_EQ(m.textures[0].source, 0);
    }
  }
}

TEST(QuantizeWeightsTest, SumsExactlyAndStaysWithinOneStep) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0, 1);
  for (uint32_t max_value : {255u, 65535u}) {
    for (int trial = 0; trial < 1000; ++trial) {
      const int k = 1 + trial % 8;
      std::vector<double> w(k);
      double sum = 0;
      for (double& x : w) sum += (x = u(rng) * u(rng));
      for (double& x : w) x /= sum;
      std::vector<uint32_t> q(k);
      QuantizeWeights(w.data(), k, max_value, q.data());
      uint64_t total = 0;
      for (int i = 0; i < k; ++i) {
        total += q[i];
        EXPECT_LT(std::abs(q[i] / double(max_value) - w[i]), 1.0 / max_value);
      }
      EXPECT_EQ(total, max_value);
    }
  }
  const double exact[4] = {0.5, 0.25, 0.25, 0};
  uint32_t q[4];
  QuantizeWeights(exact, 4, 255, q);
  EXPECT_EQ(q[0] + q[1] + q[2] + q[3], 255u);
  EXPECT_EQ(q[3], 0u);
}

}  // namespace
}  // namespace skinfit
