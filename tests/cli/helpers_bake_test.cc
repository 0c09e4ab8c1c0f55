// `skinfit helpers-bake` end to end: a fit's helpers keyed on animations the
// fit never saw (a range-of-motion clip as glTF and as BVH, the rig's own
// clips after a fit on random poses), played by three.js (which knows
// nothing of skinfit's helpers) as skinfit evaluates the rig, which drives
// the helpers from their joints; bad inputs are errors naming the file.
#include <gtest/gtest.h>

#include <cstdio>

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
