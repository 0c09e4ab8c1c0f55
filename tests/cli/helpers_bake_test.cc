// `skinfit helpers-bake` end to end: a fit's helpers keyed on animations the
// fit never saw (a range-of-motion clip as glTF and as BVH, the rig's own
// clips after a fit on random poses), played by three.js (which knows
// nothing of skinfit's helpers) as skinfit evaluates the rig, which drives
// the helpers from their joints; bad inputs are errors naming the file.
#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>

#include "io/input_files.h"
#include "tests/cli/bad_input.h"
#include "tests/cli/cli_fixture.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

using testing::Fixture;

class HelpersBakeCliTest : public CliTest {};

TEST_F(HelpersBakeCliTest, ThreeJsPlaysTheHelpersOnAnimationsTheFitNeverSaw) {
  SKINFIT_SKIP_UNLESS(testing::HaveThree(), "three.js not installed (scripts/test.sh installs it)");
  const std::string cesium = Fixture("gltf/CesiumMan.glb");
  // CesiumMan's walk (DQS): helpers auto keeps a pose-driven bone found in
  // the residual, a bulge and an interpolated joint.
  ASSERT_EQ(Run("synth -q --rig " + cesium + " --clip 0 --count 30 --deform dqs --out " + Path("set")), 0) << out_;
  ASSERT_EQ(Run("fit -q " + Path("set/manifest.json") + " -k 4 --helpers auto --out " + Path("fit.glb")), 0) << out_;
  ASSERT_EQ(Run("rom -q --rig " + cesium + " --out " + Path("rom.glb")), 0) << out_;
  ASSERT_EQ(Run("rom -q --rig " + cesium + " --out " + Path("rom.bvh")), 0) << out_;
  for (const std::string& anim : {std::string("rom.glb"), std::string("rom.bvh")}) {
    const std::string out = Path("baked_" + anim + ".glb");
    ASSERT_EQ(Run("helpers-bake --rig " + Path("fit.glb") + " --anim " + Path(anim) + " --out " + out), 0) << out_;
    EXPECT_NE(out_.find("skinfit helpers-bake: 1 animation(s) on 21 joints, 4 helpers keyed"), std::string::npos)
        << out_;
    const double worst = ThreeAgainstSkinfit(out, "rom", 4);  // 64 of its 253 keys
    ASSERT_GE(worst, 0);
    EXPECT_LT(worst, 2e-6) << anim;
    std::printf("CesiumMan, helpers baked on %s: three.js within %.3g of the diagonal\n", anim.c_str(), worst);
  }
  // Fox fitted on random poses with a twist helper: its own clips, never
  // shown, taken from Fox.glb itself.
  ASSERT_EQ(Run("synth -q --rig " + Fixture("gltf/Fox.glb") + " --random 25 --max-angle 50 --deform twist --out " +
                Path("fox")),
            0)
      << out_;
  ASSERT_EQ(Run("fit -q " + Path("fox/manifest.json") + " -k 4 --helpers 1 --out " + Path("fox.glb")), 0) << out_;
  ASSERT_EQ(Run("helpers-bake --rig " + Path("fox.glb") + " --anim " + Fixture("gltf/Fox.glb") +
                " --clip Walk,Run --out " + Path("fox_baked.glb")),
            0)
      << out_;
  EXPECT_NE(out_.find("skinfit helpers-bake: 2 animation(s)"), std::string::npos) << out_;
  for (const std::string& clip : {std::string("Walk"), std::string("Run")}) {
    const double worst = ThreeAgainstSkinfit(Path("fox_baked.glb"), clip);
    ASSERT_GE(worst, 0);
    EXPECT_LT(worst, 2e-6) << clip;
    std::printf("Fox, twist helper baked on %s: three.js within %.3g of the diagonal\n", clip.c_str(), worst);
  }
}

// pipeline/viewer/helpers.js, the JavaScript evaluator docs/helpers.md
// describes, against skinfit on every helper type: in each baked file every
// helper key (skinfit's evaluation) against the evaluator given the same keys
// of the joints driving it (tests/tools/helpers_check.mjs), to float32.
TEST_F(HelpersBakeCliTest, TheJavaScriptEvaluatorAgreesWithSkinfitOnEveryHelperType) {
  SKINFIT_SKIP_UNLESS(testing::HaveGltfValidator(), "node not configured (scripts/test.sh installs it)");
  // CesiumMan, helpers auto: pose-driven, bulge, interpolated.
  ASSERT_EQ(Run("synth -q --rig " + Fixture("gltf/CesiumMan.glb") + " --clip 0 --count 30 --deform dqs --out " +
                Path("set")),
            0)
      << out_;
  ASSERT_EQ(Run("fit -q " + Path("set/manifest.json") + " --helpers auto --out " + Path("auto.glb")), 0) << out_;
  // Fox with a twist and two swing-twist joints (one taking its child's
  // twist) listed in the manifest.
  ASSERT_EQ(Run("synth -q --rig " + Fixture("gltf/Fox.glb") + " --random 25 --max-angle 50 --deform twist --out " +
                Path("fox")),
            0)
      << out_;
  std::string text;
  ASSERT_TRUE(ReadFileToString(Path("fox/manifest.json"), &text).ok());
  nlohmann::json m = nlohmann::json::parse(text);
  m["helpers"] = {{{"type", "twist"}, {"joint", "b_Hip_01"}, {"alpha", 0.3}},
                  {{"type", "swing_twist"}, {"joint", "b_LeftUpperArm_09"}, {"swing", 1}, {"twist", 0.5}},
                  {{"type", "swing_twist"},
                   {"joint", "b_RightUpperArm_06"},
                   {"swing", 0.5},
                   {"twist", 0.5},
                   {"twist_from", "b_RightForeArm_07"}}};
  Write("fox/all.json", m.dump());
  ASSERT_EQ(Run("fit -q " + Path("fox/all.json") + " --out " + Path("listed.glb")), 0) << out_;
  ASSERT_EQ(Run("rom -q --rig " + Fixture("gltf/CesiumMan.glb") + " --out " + Path("rom.glb")), 0) << out_;
  ASSERT_EQ(Run("helpers-bake -q --rig " + Path("auto.glb") + " --anim " + Path("rom.glb") + " --out " +
                Path("auto_rom.glb")),
            0)
      << out_;
  ASSERT_EQ(Run("helpers-bake -q --rig " + Path("listed.glb") + " --anim " + Fixture("gltf/Fox.glb") + " --out " +
                Path("listed_clips.glb")),
            0)
      << out_;
  std::map<std::string, int> keys_by_type;
  for (const std::string& file : {std::string("auto_rom.glb"), std::string("listed_clips.glb")}) {
    std::string output;
    ASSERT_EQ(testing::RunCommand(std::string(SKINFIT_NODE) + " '" + SKINFIT_HELPERS_CHECK_SCRIPT + "' '" +
                                      Path(file) + "'",
                                  &output),
              0)
        << output;
    const nlohmann::json r = nlohmann::json::parse(output);
    for (const auto& h : r["helpers"]) {
      keys_by_type[h["type"].get<std::string>()] += h["keys"].get<int>();
      EXPECT_LT(h["worst"].get<double>(), 1e-6) << file << ": " << h.dump();
      std::printf("%s, %s helper %s on '%s': %d keys, JavaScript within %.3g\n", file.c_str(),
                  h["type"].get<std::string>().c_str(), h["name"].get<std::string>().c_str(),
                  h["animation"].get<std::string>().c_str(), h["keys"].get<int>(), h["worst"].get<double>());
    }
  }
  for (const char* type : {"interpolated", "twist", "swing_twist", "bulge", "pose_driven"}) {
    EXPECT_GT(keys_by_type[type], 10) << type;
  }
}

std::string Bake(const std::string& rig, const std::string& anim, const std::string& flags,
                 const std::function<std::string(const std::string&)>& path) {
  return "helpers-bake --rig '" + rig + "' --anim '" + anim + "' " + flags + " --out '" + path("out.glb") + "'";
}

// Fox fitted with a twist helper, as h.glb in the test's folder.
std::string FoxWithAHelper(CliTest* t, const std::function<std::string(const std::string&)>& path) {
  t->Run("synth -q --rig '" + Fixture("gltf/Fox.glb") + "' --random 12 --max-angle 40 --deform twist --out '" +
         path("s") + "'");
  t->Run("fit -q '" + path("s/manifest.json") + "' --helpers 1 --out '" + path("h.glb") + "'");
  return path("h.glb");
}

INSTANTIATE_TEST_SUITE_P(
    HelpersBake, BadInputTest,
    ::testing::Values(Row{"helpers-bake of a rig without helpers",
                          [](CliTest*, auto path) {
                            return Bake(Fixture("gltf/Fox.glb"), Fixture("gltf/Fox.glb"), "", path);
                          },
                          2, "Fox.glb: the rig has no helper bones"},
                      Row{"helpers-bake --clip naming a clip the animation does not have",
                          [](CliTest* t, auto path) {
                            return Bake(FoxWithAHelper(t, path), Fixture("gltf/Fox.glb"), "--clip Swim", path);
                          },
                          2, "Fox.glb: no animation 'Swim' \\(has 'Survey', 'Walk', 'Run'\\)"},
                      Row{"helpers-bake of an animation of another skeleton",
                          [](CliTest* t, auto path) {
                            return Bake(FoxWithAHelper(t, path), Fixture("bvh/pymo_AV_8Walk_Meredith_HVHA_Rep1.bvh"),
                                        "", path);
                          },
                          2, "no joint it animates is a joint of"},
                      Row{"helpers-bake --out naming an OBJ",
                          [](CliTest*, auto path) {
                            return "helpers-bake --rig '" + Fixture("gltf/Fox.glb") + "' --anim '" +
                                   Fixture("gltf/Fox.glb") + "' --out '" + path("out.obj") + "'";
                          },
                          1, "--out must end in .glb, .gltf or .fbx"}));

}  // namespace
}  // namespace skinfit
