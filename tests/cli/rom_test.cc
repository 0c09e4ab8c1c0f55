// `skinfit rom` end to end: a fit from a far prior (bind's heat weights) to
// targets made at the clip's frames (LBS of CesiumMan's own weights, the
// known answer) recovers the answer, also on CesiumMan's walk, which the
// fit never saw; the clip keys frame i at i / fps and its listing says so;
// its BVH holds the same frames; bad options and clips are errors naming
// them, with nothing written.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "io/input_files.h"
#include "tests/cli/bad_input.h"
#include "tests/cli/cli_fixture.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

using testing::Fixture;

class RomCliTest : public CliTest {
 protected:
  nlohmann::json Json(const std::string& name) {
    std::string text;
    EXPECT_TRUE(ReadFileToString(Path(name), &text).ok()) << name;
    return nlohmann::json::parse(text);
  }
  // `set`'s manifest with its rig replaced (the poses still from its own
  // pose source).
  void Repoint(const std::string& set, const std::string& rig, const std::string& pose_source) {
    nlohmann::json m = Json(set + "/manifest.json");
    m["rig"] = rig;
    m["pose_source"] = pose_source;
    std::ofstream(Path(set + "/fit.json")) << m.dump(1);
  }
};

TEST_F(RomCliTest, ItsFramesDetermineTheWeightsFromAFarPrior) {
  const std::string cesium = Fixture("gltf/CesiumMan.glb");
  ASSERT_EQ(Run("rom --rig " + cesium + " --out " + Path("rom.glb")), 0) << out_;
  EXPECT_NE(out_.find("skinfit rom: 253 frames (rest, 216 single-joint, 36 chain, 0 around clips) of 18 joints"),
            std::string::npos)
      << out_;
  const nlohmann::json listing = Json("rom.json");
  ASSERT_EQ(listing["frames"].size(), 253u);
  EXPECT_EQ(listing["clip"], "rom");
  EXPECT_DOUBLE_EQ(listing["frames"][252]["time"].get<double>(), 252 / 24.0);
  // Targets at the clip's 253 frames (synth's evenly spaced times are the
  // frames' i / 24), the far prior from bind, the rig its file.
  ASSERT_EQ(Run("synth -q --rig " + Path("rom.glb") + " --clip rom --count 253 --out " + Path("rom_set")), 0) << out_;
  ASSERT_EQ(Run("bind -q --rig " + cesium + " --out " + Path("bound.glb")), 0) << out_;
  Repoint("rom_set", Path("bound.glb"), Path("rom.glb"));
  ASSERT_EQ(
      Run("fit -q " + Path("rom_set/fit.json") + " --out " + Path("fit.glb") + " --report " + Path("fit.report.json")),
      0)
      << out_;
  const nlohmann::json r = Json("fit.report.json");
  const double bound = r["baseline_input_weights"]["holdout"]["erms"].get<double>();
  EXPECT_GT(bound, 1.0);                                                  // bind is far from CesiumMan's weights
  EXPECT_LT(r["fitted"]["holdout"]["erms"].get<double>(), 1e-5 * bound);  // 7.7e-7 of 3.1 measured
  // CesiumMan's walk, which the fit never saw: LBS of the same weights.
  ASSERT_EQ(Run("synth -q --rig " + cesium + " --clip 0 --count 20 --out " + Path("walk")), 0) << out_;
  ASSERT_EQ(
      Run("eval -q " + Path("walk/manifest.json") + " --rig " + Path("fit.glb") + " --report " + Path("walk.json")), 0)
      << out_;
  EXPECT_LT(Json("walk.json")["fitted"]["holdout"]["erms"].get<double>(), 1e-5);
}

// --out ROM.bvh: the same frames as a BVH (frame i at i / fps): a manifest
// whose examples take their poses from its frames (the rig CesiumMan's
// glTF) lines up with targets made from the glTF clip at the same times, to
// the glTF's float rounding: CesiumMan's own weights reproduce them.
TEST_F(RomCliTest, ItsBvhHoldsTheSameFrames) {
  const std::string cesium = Fixture("gltf/CesiumMan.glb");
  ASSERT_EQ(Run("rom -q --rig " + cesium + " --out " + Path("rom.glb")), 0) << out_;
  ASSERT_EQ(Run("rom --rig " + cesium + " --out " + Path("rom.bvh")), 0) << out_;
  EXPECT_NE(out_.find("wrote " + Path("rom.bvh") + ", " + Path("rom.json")), std::string::npos) << out_;
  ASSERT_EQ(Run("synth -q --rig " + Path("rom.glb") + " --clip rom --count 253 --holdout-every 0 --out " +
                Path("set")),
            0)
      << out_;
  nlohmann::json m = Json("set/manifest.json");
  m["rig"] = cesium;
  m["pose_source"] = Path("rom.bvh");
  ASSERT_EQ(m["examples"].size(), 253u);
  for (size_t i = 0; i < m["examples"].size(); ++i) {
    nlohmann::json& e = m["examples"][i];
    e.erase("clip");
    e.erase("time");
    e["frame"] = i;
  }
  std::ofstream(Path("set/bvh.json")) << m.dump(1);
  ASSERT_EQ(Run("eval -q " + Path("set/bvh.json") + " --rig " + cesium + " --report " + Path("e.json")), 0) << out_;
  // The glTF clip's keys are float32 (1 part in 1e7), the BVH's 12 digits:
  // 1.2e-7 of the diagonal measured (erms is 1000 x RMS / diagonal).
  EXPECT_LT(Json("e.json")["fitted"]["training"]["erms"].get<double>(), 1e-3);
  std::string text;
  ASSERT_TRUE(ReadFileToString(Path("rom.bvh"), &text).ok());
  EXPECT_EQ(text.rfind("HIERARCHY\nROOT node0\n", 0), 0u) << text.substr(0, 100);
  EXPECT_NE(text.find("Frames: 253\nFrame Time: 0.0416666666667\n"), std::string::npos);
  // --out ROM.gltf is glTF text (its buffer embedded), not GLB bytes.
  ASSERT_EQ(Run("rom -q --rig " + cesium + " --out " + Path("rom.gltf")), 0) << out_;
  ASSERT_TRUE(ReadFileToString(Path("rom.gltf"), &text).ok());
  EXPECT_EQ(text.substr(0, 1), "{");
  ASSERT_EQ(Run("inspect " + Path("rom.gltf")), 0) << out_;
  EXPECT_NE(out_.find("animation 0 'rom': 0 to 10.5 s"), std::string::npos) << out_;
}

std::string Rom(const std::string& flags, const std::function<std::string(const std::string&)>& path) {
  return "rom --rig '" + Fixture("gltf/Fox.glb") + "' " + flags + " --out '" + path("rom.glb") + "'";
}

INSTANTIATE_TEST_SUITE_P(Rom, BadInputTest,
                         ::testing::Values(Row{"rom --from naming a clip the rig does not have",
                                               [](CliTest*, auto path) { return Rom("--from Walk,Swim", path); }, 2,
                                               "Fox.glb: no animation 'Swim' \\(has 'Survey', 'Walk', 'Run'\\)"},
                                           Row{"rom --steps outside 1 to 8",
                                               [](CliTest*, auto path) { return Rom("--steps 9", path); }, 1,
                                               "--steps must be an integer from 1 to 8, got 9"},
                                           Row{"rom --out naming an OBJ",
                                               [](CliTest*, auto path) {
                                                 return "rom --rig '" + Fixture("gltf/Fox.glb") + "' --out '" +
                                                        path("rom.obj") + "'";
                                               },
                                               1,
                                               "rom writes glTF \\(.glb, .gltf\\), FBX \\(.fbx\\) or BVH "
                                               "\\(.bvh\\)"}));

}  // namespace
}  // namespace skinfit
