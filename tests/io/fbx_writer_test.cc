// The FBX writer (io/fbx_writer.h) read back by assimp (io/assimp_reader.h):
// glTF assets written as FBX pose as the glTF does at every key of every
// clip. Blender's FBX importer playing a fitted .fbx is
// tests/blender/blender_test.py.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <set>

#include "io/assimp_reader.h"
#include "io/fbx_writer.h"
#include "io/gltf_reader.h"
#include "model/animation.h"
#include "model/lbs.h"
#include "model/mesh.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

Eigen::Matrix3Xd Posed(const GltfSkinnedMesh& sm, int clip, double t) {
  const Pose pose = clip < 0 ? RestPose(sm.rig.skeleton) : PoseAt(sm.rig.skeleton, sm.clips[clip], t);
  Eigen::Matrix3Xd world;
  SkinLbs(SkinningMatrices(sm.rig.skeleton, pose), sm.rig.weights, sm.rig.mesh.positions, &world);
  return world;
}

// Written FBX bytes read back by the FBX reader (in its child process, as a
// file is read).
Status ReadBack(std::string bytes, GltfAsset* asset, Warnings* warnings = nullptr) {
  return ParseAssimp(&bytes, "written.fbx", true, asset, warnings, true);
}

class FbxWriterTest : public ::testing::TestWithParam<const char*> {};

// Every vertex read back matches a vertex of the glTF at its bind position
// (seam duplicates may come back in another order) along the whole clip.
TEST_P(FbxWriterTest, WrittenFbxPosesAsTheGltfAtEveryKey) {
  GltfAsset gltf;
  ASSERT_TRUE(ReadGltf(testing::Fixture(std::string("gltf/") + GetParam()), &gltf, nullptr).ok());
  std::string bytes;
  ASSERT_TRUE(FbxBytes(gltf, 0, &bytes).ok());
  GltfAsset fbx;
  Warnings warnings;
  const Status s = ReadBack(bytes, &fbx, &warnings);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_NE(fbx.conversion.find("FBX: Y up, Z front, 100 cm per unit -> Y up, metres (nothing to convert)"),
            std::string::npos)
      << fbx.conversion;
  const GltfSkinnedMesh& a = gltf.skinned_meshes[0];
  const GltfSkinnedMesh& b = fbx.skinned_meshes.at(0);
  ASSERT_EQ(b.clips.size(), a.clips.size());
  // The meshes at bind (the FBX's rest is its bind pose; a glTF's rest pose
  // may differ from its bind pose).
  const Eigen::Matrix3Xd& rest_a = a.rig.mesh.positions;
  const Eigen::Matrix3Xd& rest_b = b.rig.mesh.positions;
  const double diag = BoundingBoxDiagonal(rest_a);
  // Per vertex read back: the glTF's vertices at its rest position.
  std::vector<std::vector<int>> candidates(rest_b.cols());
  for (int v = 0; v < rest_b.cols(); ++v) {
    const Eigen::VectorXd d = (rest_a.colwise() - rest_b.col(v)).colwise().norm();
    for (int u = 0; u < d.size(); ++u)
      if (d[u] <= d.minCoeff() + 1e-7 * diag) candidates[v].push_back(u);
    EXPECT_LT(d.minCoeff(), 1e-6 * diag) << "vertex " << v;
  }
  double worst = 0;
  int keys = 0;
  for (size_t c = 0; c < a.clips.size(); ++c) {
    std::set<double> times;
    for (const Channel& ch : a.clips[c].channels) times.insert(ch.times.begin(), ch.times.end());
    const double start = *times.begin();
    for (double t : times) {
      const Eigen::Matrix3Xd pa = Posed(a, static_cast<int>(c), t), pb = Posed(b, static_cast<int>(c), t - start);
      for (int v = 0; v < pb.cols(); ++v) {
        double best = INFINITY;
        for (int u : candidates[v]) best = std::min(best, (pa.col(u) - pb.col(v)).norm());
        worst = std::max(worst, best / diag);
      }
      ++keys;
    }
  }
  EXPECT_GT(keys, 2);
  // FBX curves are float32 (Euler angles in degrees): 1e-6 of the diagonal.
  EXPECT_LT(worst, 1e-6);
  RecordProperty("worst_relative", testing::Sci(worst));
  RecordProperty("keys", keys);
}

INSTANTIATE_TEST_SUITE_P(Assets, FbxWriterTest, ::testing::Values("RiggedSimple.glb", "CesiumMan.glb", "Fox.glb"));

// An FBX rig written back keeps its control points: read again, vertex i
// is the same control point at the same place.
TEST(FbxWriter, AnFbxRigWrittenBackKeepsItsControlPoints) {
  GltfAsset rig;
  ASSERT_TRUE(ReadAssimpAsset(testing::Fixture("fbx/RiggedSimple.fbx"), &rig, nullptr).ok());
  const Mesh& m = rig.skinned_meshes[0].rig.mesh;
  ASSERT_FALSE(m.source_vertex.empty());
  std::string bytes;
  ASSERT_TRUE(FbxBytes(rig, 0, &bytes).ok());
  GltfAsset back;
  const Status s = ReadBack(bytes, &back);
  ASSERT_TRUE(s.ok()) << s.message();
  const Mesh& b = back.skinned_meshes.at(0).rig.mesh;
  ASSERT_EQ(b.source_count(), m.source_count());
  // Each control point at its place (first vertex of each).
  std::vector<int> first_m(m.source_count(), -1), first_b(b.source_count(), -1);
  for (int v = m.vertex_count() - 1; v >= 0; --v) first_m[m.source_vertex[v]] = v;
  for (int v = b.vertex_count() - 1; v >= 0; --v) first_b[b.source_vertex[v]] = v;
  const double diag = m.BoundingBoxDiagonal();
  for (int cp = 0; cp < m.source_count(); ++cp) {
    ASSERT_GE(first_b[cp], 0);
    EXPECT_LT((m.positions.col(first_m[cp]) - b.positions.col(first_b[cp])).norm(), 1e-6 * diag) << cp;
  }
}

TEST(FbxWriter, NamesReadersCutAreRefused) {
  GltfAsset rig;
  ASSERT_TRUE(ReadGltf(testing::Fixture("gltf/RiggedSimple.glb"), &rig, nullptr).ok());
  std::string bytes;
  const std::string longest(1023, 'a');
  rig.skinned_meshes[0].rig.skeleton.names[0] = longest;
  ASSERT_TRUE(FbxBytes(rig, 0, &bytes).ok());
  GltfAsset back;
  const Status read = ReadBack(bytes, &back);
  ASSERT_TRUE(read.ok()) << read.message();
  EXPECT_EQ(back.skinned_meshes.at(0).rig.skeleton.names[0], longest);  // read back whole
  rig.skinned_meshes[0].rig.skeleton.names[0] = std::string(1024, 'a');
  Status s = FbxBytes(rig, 0, &bytes);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("(1024 bytes): FBX readers keep names of at most 1023 bytes"), std::string::npos)
      << s.message();
  rig.skinned_meshes[0].rig.skeleton.names[0] = std::string("arm\0tail", 8);
  s = FbxBytes(rig, 0, &bytes);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("joint 'arm' (8 bytes, with a NUL byte)"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace skinfit
