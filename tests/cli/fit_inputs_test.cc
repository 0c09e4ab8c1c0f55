// The files fit reads, through the command line: welded targets mapped
// through their welded rest mesh ("target_rest"), targets in another space
// (Z-up, centimetres) caught and stated with "target_space", .npy targets
// fitting as their OBJ targets do, and the uri rule (external buffers need
// --allow-external-uris; unreferenced bytes are not carried into outputs).
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <tuple>
#include <vector>

#include "io/gltf_internal.h"
#include "io/gltf_reader.h"
#include "io/input_files.h"
#include "io/npy.h"
#include "io/obj_io.h"
#include "model/lbs.h"
#include "model/mesh.h"
#include "model/pose.h"
#include "tests/cli/cli_fixture.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

using testing::Fixture;

// A TD welds the glTF's seam duplicates before exporting (a smoothing
// deformer on the unwelded mesh tears the seams open): welded targets with
// their welded rest mesh as "target_rest" give the fit of the unwelded ones;
// without it, the count mismatch says the targets look welded.
TEST_F(FitCliTest, WeldedTargetsMapThroughTheirRestMesh) {
  ASSERT_EQ(
      Run("synth -q --rig " + Fixture("gltf/CesiumMan.glb") + " --clip 0 --count 12 --deform dqs --out " + Path("set")),
      0)
      << out_;
  GltfAsset asset;
  ASSERT_TRUE(ReadGltf(Fixture("gltf/CesiumMan.glb"), &asset, nullptr).ok());
  const Eigen::Matrix3Xd& rest = asset.skinned_meshes[0].rig.mesh.positions;
  // Weld equal rest positions, keeping the first of each (a DCC's merge).
  std::map<std::tuple<double, double, double>, int> first;
  std::vector<int> kept;
  for (int v = 0; v < rest.cols(); ++v) {
    if (first.emplace(std::make_tuple(rest(0, v), rest(1, v), rest(2, v)), static_cast<int>(kept.size())).second) {
      kept.push_back(v);
    }
  }
  ASSERT_LT(kept.size(), static_cast<size_t>(rest.cols()));  // CesiumMan has seams
  auto welded = [&](const Eigen::Matrix3Xd& p) {
    Eigen::Matrix3Xd w(3, kept.size());
    for (size_t i = 0; i < kept.size(); ++i) w.col(i) = p.col(kept[i]);
    return w;
  };
  const Eigen::Matrix3Xi none(3, 0);
  // The rest mesh as the DCC shows it: the rig skinned at its rest pose
  // (CesiumMan's bind matrices turn its Z-up positions Y-up).
  const Rig& rig = asset.skinned_meshes[0].rig;
  Eigen::Matrix3Xd shown;
  SkinLbs(SkinningMatrices(rig.skeleton, rig.CompletePose(RestPose(rig.skeleton))), rig.weights, rest, &shown);
  ASSERT_GT((shown - rest).cwiseAbs().maxCoeff(), 0.1);
  ASSERT_TRUE(WriteObj(Path("set/welded_rest.obj"), welded(shown), Eigen::Matrix3Xd(3, 0), none, 17).ok());
  nlohmann::json m = Report("set/manifest.json");
  for (nlohmann::json& e : m["examples"]) {
    Mesh target;
    ASSERT_TRUE(ReadObj(Path("set/" + e["target"].get<std::string>()), &target, nullptr).ok());
    const std::string name = "targets/welded_" + e["name"].get<std::string>() + ".obj";
    ASSERT_TRUE(WriteObj(Path("set/" + name), welded(target.positions), Eigen::Matrix3Xd(3, 0), none, 17).ok());
    e["target"] = name;
  }
  Write("set/welded_no_rest.json", m.dump());
  EXPECT_EQ(Run("fit -q " + Path("set/welded_no_rest.json") + " --out " + Path("x.glb")), 2);
  EXPECT_NE(out_.find("the target looks welded; give the welded rest mesh as \"target_rest\""), std::string::npos)
      << out_;
  m["target_rest"] = "welded_rest.obj";
  Write("set/welded.json", m.dump());
  ASSERT_EQ(Run("fit -q --smooth 0 --prior-strength 1e-3 " + Path("set/manifest.json") + " --out " + Path("a.glb") +
                " --report " + Path("a.json")),
            0)
      << out_;
  ASSERT_EQ(Run("fit -q --smooth 0 --prior-strength 1e-3 " + Path("set/welded.json") + " --out " + Path("b.glb") +
                " --report " + Path("b.json")),
            0)
      << out_;
  const double a = Report("a.json")["fitted"]["holdout"]["erms"], b = Report("b.json")["fitted"]["holdout"]["erms"];
  EXPECT_NEAR(a, b, 1e-6 * a);
  // A rest mesh that is not the targets' (here: shifted) is refused, naming a vertex.
  Eigen::Matrix3Xd shifted = welded(rest);
  shifted.row(0).array() += 0.5;
  ASSERT_TRUE(WriteObj(Path("set/welded_rest.obj"), shifted, Eigen::Matrix3Xd(3, 0), none, 17).ok());
  EXPECT_EQ(Run("fit -q " + Path("set/welded.json") + " --out " + Path("c.glb")), 2);
  EXPECT_NE(out_.find("target_rest: "), std::string::npos) << out_;
  EXPECT_NE(out_.find("rest vertices have no vertex within"), std::string::npos) << out_;
  EXPECT_FALSE(Exists(Path("c.glb")));
}

// Targets exported Z-up (Blender's own axes) or in centimetres are refused
// before any fitting, with the "target_space" that explains them; with it
// set, the fit equals the one on the rig's own space. (DQS targets: an LBS
// rig fits noise-free LBS ones to the rounding of the files, where two equal
// fits differ by that rounding alone.)
TEST_F(FitCliTest, TargetsInAnotherSpaceAreCaughtAndCanBeStated) {
  ASSERT_EQ(Run("synth -q --rig " + Fixture("gltf/CesiumMan.glb") + " --clip 0 --count 8 --deform dqs --out " +
                Path("set")),
            0)
      << out_;
  ASSERT_EQ(Run("fit -q --smooth 0 --prior-strength 1e-3 " + Path("set/manifest.json") + " --out " + Path("a.glb") +
                " --report " + Path("a.json")),
            0)
      << out_;
  const nlohmann::json original = Report("set/manifest.json");
  struct Case {
    const char* what;
    Eigen::Matrix3d to_target;  // rig space -> the exported file's
    double scale;
    const char* message;
    const char* space;
  } cases[] = {
      {"Z-up", (Eigen::Matrix3d() << 1, 0, 0, 0, 0, -1, 0, 1, 0).finished(), 1, "looks Z-up",
       R"({"axes":["x","z","-y"],"scale":1.0})"},
      {"centimetres", Eigen::Matrix3d::Identity(), 100, "looks like other units",
       R"({"axes":["x","y","z"],"scale":0.01})"},
  };
  for (const Case& c : cases) {
    nlohmann::json m = original;
    for (nlohmann::json& e : m["examples"]) {
      Mesh target;
      ASSERT_TRUE(ReadObj(Path("set/" + e["target"].get<std::string>()), &target, nullptr).ok());
      const std::string name = std::string("targets/") + c.what + "_" + e["name"].get<std::string>() + ".obj";
      const Eigen::Matrix3Xd moved = c.scale * c.to_target * target.positions;
      ASSERT_TRUE(WriteObj(Path("set/" + name), moved, Eigen::Matrix3Xd(3, 0), Eigen::Matrix3Xi(3, 0), 17).ok());
      e["target"] = name;
    }
    Write("set/moved.json", m.dump());
    const std::string refused = Path(std::string("refused_") + c.what + ".glb");
    EXPECT_EQ(Run("fit -q " + Path("set/moved.json") + " --out " + refused), 2) << c.what;
    EXPECT_NE(out_.find("is far from the rig's posed mesh"), std::string::npos) << out_;
    EXPECT_NE(out_.find(c.message), std::string::npos) << out_;
    EXPECT_NE(out_.find(std::string("\"target_space\": ") + c.space), std::string::npos) << out_;
    EXPECT_FALSE(Exists(refused));
    m["target_space"] = nlohmann::json::parse(c.space);
    Write("set/moved.json", m.dump());
    ASSERT_EQ(Run("fit -q --smooth 0 --prior-strength 1e-3 " + Path("set/moved.json") + " --out " + Path("b.glb") +
                  " --report " + Path("b.json")),
              0)
        << c.what << ": " << out_;
    const double a = Report("a.json")["fitted"]["holdout"]["erms"], b = Report("b.json")["fitted"]["holdout"]["erms"];
    EXPECT_NEAR(a, b, 1e-6 * a + 1e-9) << c.what;
  }
}

// Targets as .npy arrays (one float64 array for the whole set, or a float32
// file per example) fit as the OBJ targets do: the same weights from the
// same numbers, and within float32's rounding from float32 ones.
TEST_F(FitCliTest, NpyTargetsFitAsTheirObjTargetsDo) {
  ASSERT_EQ(Run("synth -q --rig " + Fixture("gltf/CesiumMan.glb") + " --clip 0 --count 12 --deform dqs --out " +
                Path("set")),
            0)
      << out_;
  ASSERT_EQ(Run("fit -q --smooth 0 " + Path("set/manifest.json") + " --out " + Path("obj.glb") + " --report " +
                Path("obj.json")),
            0)
      << out_;
  nlohmann::json stacked = Report("set/manifest.json"), single = stacked;
  std::vector<Eigen::Matrix3Xd> targets;
  for (size_t i = 0; i < stacked["examples"].size(); ++i) {
    Mesh mesh;
    ASSERT_TRUE(ReadObj(Path("set/" + stacked["examples"][i]["target"].get<std::string>()), &mesh, nullptr).ok());
    targets.push_back(mesh.positions);
    stacked["examples"][i]["target"] = "all.npy";
    stacked["examples"][i]["target_index"] = i;
    const std::string one = "t" + std::to_string(i) + ".npy";
    Write("set/" + one, FormatNpy({mesh.positions}, true, false));
    single["examples"][i]["target"] = one;
  }
  Write("set/all.npy", FormatNpy(targets, false, true));
  Write("set/stacked.json", stacked.dump());
  Write("set/single.json", single.dump());
  for (const char* which : {"stacked", "single"}) {
    ASSERT_EQ(Run("fit -q --smooth 0 " + Path(std::string("set/") + which + ".json") + " --out " + Path("npy.glb") +
                  " --report " + Path("npy.json")),
              0)
        << which << ": " << out_;
    const double a = Report("obj.json")["fitted"]["holdout"]["erms"];
    const double b = Report("npy.json")["fitted"]["holdout"]["erms"];
    if (std::string(which) == "stacked") {
      EXPECT_EQ(a, b);
      std::string ga, gb;
      ASSERT_TRUE(ReadFileToString(Path("obj.glb"), &ga).ok());
      ASSERT_TRUE(ReadFileToString(Path("npy.glb"), &gb).ok());
      EXPECT_EQ(ga, gb);
    } else {
      EXPECT_NEAR(a, b, 1e-3 * a) << "float32 targets";  // measured: relative difference ~1e-6
    }
  }
}

// The uri rule end to end: an asset whose buffer lies outside its folder is
// refused by every command that reads it, read with --allow-external-uris
// (and the report says so); a fitted output carries no byte of a buffer or
// image that nothing references.
TEST_F(FitCliTest, ExternalUrisNeedTheFlagAndUnreferencedBytesAreDropped) {
  GltfAsset original;
  ASSERT_TRUE(ReadGltf(Fixture("gltf/SimpleSkin.gltf"), &original, nullptr).ok());
  const std::vector<unsigned char>& bytes = original.source->model.buffers[0].data;
  std::filesystem::create_directories(Path("asset"));
  std::filesystem::create_directories(Path("outside"));
  Write("outside/buf0.bin", std::string(bytes.begin(), bytes.end()));
  std::string text;
  ASSERT_TRUE(ReadFileToString(Fixture("gltf/SimpleSkin.gltf"), &text).ok());
  nlohmann::json j = nlohmann::json::parse(text);
  j["buffers"][0]["uri"] = "../outside/buf0.bin";
  // An unreferenced buffer and an image no texture uses, each holding a token.
  const std::string token = "SKINFIT-SECRET-TOKEN-0123456789";
  std::string b64 = "U0tJTkZJVC1TRUNSRVQtVE9LRU4tMDEyMzQ1Njc4OQ==";  // base64 of the token
  j["buffers"].push_back({{"uri", "data:application/octet-stream;base64," + b64}, {"byteLength", token.size()}});
  j["images"] = nlohmann::json::array({{{"uri", "data:image/png;base64," + b64}}});
  Write("asset/x.gltf", j.dump());
  const std::string rig = Path("asset/x.gltf");
  EXPECT_EQ(Run("inspect " + rig), 2) << out_;
  EXPECT_NE(out_.find("leaves the asset's folder"), std::string::npos) << out_;
  EXPECT_EQ(Run("inspect --allow-external-uris " + rig), 0) << out_;
  EXPECT_EQ(Run("synth -q --rig " + rig + " --random 6 --out " + Path("set")), 2) << out_;
  EXPECT_FALSE(Exists(Path("set")));
  ASSERT_EQ(Run("synth -q --allow-external-uris --rig " + rig + " --random 6 --out " + Path("set")), 0) << out_;
  EXPECT_EQ(Run("fit -q " + Path("set/manifest.json") + " --out " + Path("f.glb")), 2) << out_;
  EXPECT_FALSE(Exists(Path("f.glb")));
  ASSERT_EQ(Run("fit -q --allow-external-uris " + Path("set/manifest.json") + " --out " + Path("f.glb") +
                " --report " + Path("f.json")),
            0)
      << out_;
  EXPECT_EQ(Report("f.json")["options"]["allow_external_uris"], true);
  std::string written;
  ASSERT_TRUE(ReadFileToString(Path("f.glb"), &written).ok());
  EXPECT_EQ(written.find(token), std::string::npos);
  EXPECT_EQ(written.find(b64), std::string::npos);
  GltfAsset fitted;
  ASSERT_TRUE(ReadGltf(Path("f.glb"), &fitted, nullptr).ok());
  EXPECT_EQ(fitted.source->model.buffers.size(), 1u);
  EXPECT_TRUE(fitted.source->model.images.empty());
}

}  // namespace
}  // namespace skinfit
