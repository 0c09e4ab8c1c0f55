// three.js plays what skinfit fits: the helpers' motion baked into every
// animation of the fitted glTF is played by three.js (not knowing skinfit)
// as `skinfit pose` evaluates it, on Fox's twist helper and on the helpers
// auto placement keeps on CesiumMan's DQS examples (a free helper among
// them).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tests/cli/cli_fixture.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

using testing::Fixture;

// The helpers' motion is baked into every animation: three.js plays the
// fitted file (not knowing skinfit) as skinfit evaluates it, at key times:
// a twist helper on Fox, and on CesiumMan's DQS examples the helpers auto
// placement keeps, among them a free helper found in the residual (a
// pose-driven bone with its own rest offset).
TEST_F(FitCliTest, ThreeJsPlaysTheBakedHelpers) {
  SKINFIT_SKIP_UNLESS(testing::HaveThree(), "three.js not installed (scripts/test.sh installs it)");
  struct Case {
    std::string synth, fit;
    std::vector<std::string> clips;
    bool free_helper;
  };
  const std::vector<Case> cases = {
      {"--rig " + Fixture("gltf/Fox.glb") + " --random 25 --max-angle 50 --deform twist", "--helpers 1", {"1", "2"},
       false},
      {"--rig " + Fixture("gltf/CesiumMan.glb") + " --clip 0 --count 30 --deform dqs", "--helpers auto", {"0"}, true}};
  for (const Case& c : cases) {
    std::string ignored;
    testing::RunCommand("rm -rf '" + Path("set") + "'", &ignored);
    ASSERT_EQ(Run("synth -q " + c.synth + " --out " + Path("set")), 0) << out_;
    // K = 4: three.js reads JOINTS_0/WEIGHTS_0 only.
    ASSERT_EQ(Run("fit -q " + Path("set/manifest.json") + " -k 4 " + c.fit + " --out " + Path("fit.glb") +
                  " --report " + Path("fit.json")),
              0)
        << out_;
    const nlohmann::json fitted = Report("fit.json")["helpers"]["fitted"];
    ASSERT_FALSE(fitted.empty()) << c.synth;
    bool has_free = false;
    for (const auto& h : fitted) has_free = has_free || h["name"].get<std::string>().rfind("skinfit_free_", 0) == 0;
    EXPECT_EQ(has_free, c.free_helper) << fitted.dump();
    for (const std::string& clip : c.clips) {
      const double worst = ThreeAgainstSkinfit(Path("fit.glb"), clip);
      ASSERT_GE(worst, 0);
      EXPECT_LT(worst, 2e-6) << c.synth << ", clip " << clip;
      RecordProperty((c.free_helper ? "cesium_clip" : "fox_clip") + clip + "_worst_relative", testing::Sci(worst));
    }
  }
}

}  // namespace
}  // namespace skinfit
