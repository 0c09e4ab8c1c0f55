// The FBX and Collada reader (io/assimp_reader.h) against Blender: RiggedSimple
// exported by Blender 3.4.1 (fixtures/fbx, tools/reference/blender_export.py)
// as FBX with three axis and unit settings and as Collada, read by skinfit and
// posed by its evaluator, against Blender's own FBX importer evaluating the
// default FBX (fixtures/reference/blender_RiggedSimple_fbx.json,
// tools/reference/blender_fbx.py) and against the glTF the FBX was made from.
#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "io/assimp_reader.h"
#include "io/gltf_reader.h"
#include "io/input_files.h"
#include "io/rig_reader.h"
#include "model/animation.h"
#include "model/lbs.h"
#include "model/mesh.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

Eigen::Matrix3Xd Points(const nlohmann::json& flat) {
  const std::vector<double> v = flat.get<std::vector<double>>();
  return Eigen::Map<const Eigen::Matrix3Xd>(v.data(), 3, static_cast<Eigen::Index>(v.size() / 3));
}

// For each column of `b`, the nearest column of `a` (brute force: small meshes).
std::vector<int> Nearest(const Eigen::Matrix3Xd& a, const Eigen::Matrix3Xd& b, double* worst) {
  std::vector<int> idx(b.cols());
  *worst = 0;
  for (int i = 0; i < b.cols(); ++i) {
    Eigen::Index k = 0;
    const double d = (a.colwise() - b.col(i)).colwise().squaredNorm().minCoeff(&k);
    idx[i] = static_cast<int>(k);
    *worst = std::max(*worst, std::sqrt(d));
  }
  return idx;
}

Eigen::Matrix3Xd Posed(const GltfSkinnedMesh& sm, int clip, double t) {
  const Pose pose = clip < 0 ? RestPose(sm.rig.skeleton) : PoseAt(sm.rig.skeleton, sm.clips[clip], t);
  Eigen::Matrix3Xd world;
  SkinLbs(SkinningMatrices(sm.rig.skeleton, pose), sm.rig.weights, sm.rig.mesh.positions, &world);
  return world;
}

struct BlenderReference;
double WorstAgainst(const BlenderReference& ref, const GltfSkinnedMesh& sm, const std::vector<int>& match);

struct BlenderReference {
  Eigen::Matrix3Xd rest;
  std::vector<double> times;
  std::vector<int> frames;
  std::vector<Eigen::Matrix3Xd> posed;
  double diagonal = 0;
};

BlenderReference LoadReference(const std::string& file = "blender_RiggedSimple_fbx.json") {
  std::string text;
  EXPECT_TRUE(ReadFileToString(testing::Fixture("reference/" + file), &text).ok());
  const nlohmann::json j = nlohmann::json::parse(text);
  BlenderReference r;
  r.rest = Points(j["rest"]);
  for (const auto& s : j["samples"]) {
    r.times.push_back(s["t"].get<double>());
    r.frames.push_back(s["frame"].get<int>());
    r.posed.push_back(Points(s["positions"]));
  }
  r.diagonal = BoundingBoxDiagonal(r.rest);
  return r;
}

// The worst vertex of sm posed at the reference's times against the
// reference (vertices matched by `match`), relative to its diagonal.
double WorstAgainst(const BlenderReference& ref, const GltfSkinnedMesh& sm, const std::vector<int>& match) {
  double worst = 0;
  for (size_t s = 0; s < ref.times.size(); ++s) {
    const Eigen::Matrix3Xd ours = Posed(sm, 0, ref.times[s]);
    for (int v = 0; v < ours.cols(); ++v)
      worst = std::max(worst, (ours.col(v) - ref.posed[s].col(match[v])).norm() / ref.diagonal);
  }
  return worst;
}

GltfAsset Read(const std::string& fixture, Warnings* warnings) {
  GltfAsset asset;
  const Status s = ReadRigAsset(testing::Fixture(fixture), &asset, warnings);
  EXPECT_TRUE(s.ok()) << s.message();
  return asset;
}

struct FbxCase {
  const char* file;
  const char* conversion;  // what inspect reports
};

std::ostream& operator<<(std::ostream& os, const FbxCase& c) { return os << c.file; }

class FbxAgainstBlender : public ::testing::TestWithParam<FbxCase> {};

// Every fourth frame of the action: skinfit's posed mesh is Blender's (its
// importer and Armature modifier, float32) to 1e-5 of the diagonal.
TEST_P(FbxAgainstBlender, PosedMeshesAreBlendersAtEveryFourthFrame) {
  const BlenderReference ref = LoadReference();
  ASSERT_EQ(ref.rest.cols(), 96);
  ASSERT_EQ(ref.posed.size(), 13u);
  Warnings warnings;
  const GltfAsset asset = Read(std::string("fbx/") + GetParam().file, &warnings);
  EXPECT_NE(asset.conversion.find(GetParam().conversion), std::string::npos) << asset.conversion;
  ASSERT_EQ(asset.skinned_meshes.size(), 1u);
  const GltfSkinnedMesh& sm = asset.skinned_meshes[0];
  ASSERT_EQ(sm.clips.size(), 1u);
  EXPECT_EQ(asset.clips[0].name, "Armature|Anim_0_Armature");
  EXPECT_NEAR(asset.clips[0].start, 0, 1e-9);
  EXPECT_NEAR(asset.clips[0].end, 2.0, 1e-6);  // frames 1 to 49 at 24 fps
  double rest_gap = 0;
  const std::vector<int> match = Nearest(ref.rest, sm.rig.mesh.positions, &rest_gap);
  EXPECT_LT(rest_gap / ref.diagonal, 1e-6);
  // The rest mesh is the rig's rest pose (to float32: the inverse binds pass
  // through glTF accessors).
  EXPECT_LT(testing::MaxDistance(Posed(sm, -1, 0), sm.rig.mesh.positions) / ref.diagonal, 1e-6);
  const double worst = WorstAgainst(ref, sm, match);
  EXPECT_LT(worst, 1e-5);
  RecordProperty("worst_relative", testing::Sci(worst));
}

INSTANTIATE_TEST_SUITE_P(AxesAndUnits, FbxAgainstBlender,
                         ::testing::Values(FbxCase{"RiggedSimple.fbx", "FBX: Y up, Z front, 1 cm per unit"},
                                           FbxCase{"RiggedSimple_zup.fbx", "FBX: Z up, -Y front, 1 cm per unit"},
                                           FbxCase{"RiggedSimple_xup.fbx", "FBX: X up, Z front, 100 cm per unit"}));

// The FBX has the rest mesh and the weights of the glTF Blender imported
// (whose joints have no names: each vertex's weights are compared as a set).
TEST(FbxReader, RestMeshAndWeightsAreTheSourceGltfs) {
  Warnings warnings;
  const GltfAsset fbx = Read("fbx/RiggedSimple.fbx", &warnings);
  const GltfAsset gltf = Read("gltf/RiggedSimple.glb", &warnings);
  const GltfSkinnedMesh& a = fbx.skinned_meshes.at(0);
  const GltfSkinnedMesh& b = gltf.skinned_meshes.at(0);
  const Eigen::Matrix3Xd rest_b = Posed(b, -1, 0);  // the glTF's mesh is in its node's space
  const double diag = BoundingBoxDiagonal(rest_b);
  double gap = 0;
  const std::vector<int> match = Nearest(rest_b, a.rig.mesh.positions, &gap);
  EXPECT_LT(gap / diag, 1e-6);
  const Eigen::MatrixXd wa = a.rig.weights.ToDense(a.rig.skeleton.size());
  const Eigen::MatrixXd wb = b.rig.weights.ToDense(b.rig.skeleton.size());
  double worst = 0;
  for (int v = 0; v < wa.cols(); ++v) {
    std::vector<double> x(wa.col(v).data(), wa.col(v).data() + wa.rows());
    std::vector<double> y(wb.col(match[v]).data(), wb.col(match[v]).data() + wb.rows());
    std::sort(x.rbegin(), x.rend());
    std::sort(y.rbegin(), y.rend());
    for (size_t k = 0; k < 2; ++k) worst = std::max(worst, std::abs(x[k] - y[k]));
  }
  EXPECT_LT(worst, 1e-6);
}

// Collada (Z up, metres), against Blender's Collada importer: every 12th
// frame of the 250 its exporter wrote (frame f at f / 24 s).
TEST(FbxReader, ColladaPosesAreBlendersColladaImporters) {
  const BlenderReference ref = LoadReference("blender_RiggedSimple_dae.json");
  ASSERT_EQ(ref.posed.size(), 21u);
  Warnings warnings;
  const GltfAsset asset = Read("fbx/RiggedSimple.dae", &warnings);
  EXPECT_NE(asset.conversion.find("Collada: Z up, 100 cm per unit"), std::string::npos) << asset.conversion;
  const GltfSkinnedMesh& sm = asset.skinned_meshes.at(0);
  double gap = 0;
  const std::vector<int> match = Nearest(ref.rest, sm.rig.mesh.positions, &gap);
  EXPECT_LT(gap / ref.diagonal, 1e-6);
  const double worst = WorstAgainst(ref, sm, match);
  EXPECT_LT(worst, 1e-5);
  RecordProperty("worst_relative", testing::Sci(worst));
}

TEST(FbxReader, ReadRigAssetDispatchesByExtension) {
  EXPECT_TRUE(IsAssimpFile("a/B.FBX"));
  EXPECT_TRUE(IsAssimpFile("x.dae"));
  EXPECT_FALSE(IsAssimpFile("x.glb"));
  Warnings warnings;
  const GltfAsset gltf = Read("gltf/RiggedSimple.glb", &warnings);
  EXPECT_TRUE(gltf.conversion.empty());
}

}  // namespace
}  // namespace skinfit
