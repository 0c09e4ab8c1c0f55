// skinfit synth through the command line: --holdout-clips holds out whole
// clips, so the fit's held-out numbers (and the range-of-motion guard in fit
// and eval) are those of motions the fit never saw; bad clips and flags are
// errors that write nothing.
#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tests/cli/cli_fixture.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

using testing::Fixture;

// synth --holdout-clips: training on one motion, held out on others, so the
// report's held-out numbers are those of motions the fit never saw.
TEST_F(FitCliTest, SynthHoldsOutWholeClips) {
  ASSERT_EQ(Run("synth -q --rig " + Fixture("gltf/Fox.glb") +
                " --clip Survey --holdout-clips Walk,2 --count 10 --deform dqs --out " + Path("set")),
            0)
      << out_;
  const nlohmann::json m = Report("set/manifest.json");
  EXPECT_EQ(m["examples"].size(), 30u);
  EXPECT_EQ(m["holdout"]["clips"], nlohmann::json({"1", "2"}));
  ASSERT_EQ(Run("fit -q " + Path("set/manifest.json") + " --out " + Path("f.glb") + " --report " + Path("f.json")), 0)
      << out_;
  const nlohmann::json r = Report("f.json");
  EXPECT_EQ(r["summary"]["training_examples"], 10);
  EXPECT_EQ(r["summary"]["holdout_examples"], 20);
  for (const nlohmann::json& e : r["fitted"]["holdout"]["per_example"]) {
    EXPECT_NE(e["name"].get<std::string>().rfind("clip0_", 0), 0u) << e["name"];
  }
  // Without the prior rule, the range-of-motion guard finds the joints
  // Survey never turns (Fox's legs turn less than 5 degrees in it) whose
  // weights the fit moved, in fit and in eval alike; with it, nothing departs
  // that far.
  ASSERT_EQ(Run("fit -q " + Path("set/manifest.json") + " --rom --prior-strength 0 --out " + Path("r.glb") +
                " --report " + Path("r.json")),
            0)
      << out_;
  const nlohmann::json rom = Report("r.json")["range_of_motion"];
  EXPECT_NE(rom["note"].get<std::string>().find("no ground truth"), std::string::npos);
  const std::vector<std::string> flagged = rom["flagged"];
  EXPECT_NE(std::find(flagged.begin(), flagged.end(), "b_LeftLeg01_015"), flagged.end()) << rom["flagged"];
  EXPECT_GT(rom["max_relative"].get<double>(), 0.01);
  ASSERT_EQ(
      Run("eval -q " + Path("set/manifest.json") + " --rig " + Path("r.glb") + " --rom --report " + Path("re.json")), 0)
      << out_;
  EXPECT_NEAR(Report("re.json")["range_of_motion"]["max_relative"].get<double>(), rom["max_relative"].get<double>(),
              1e-12);
  EXPECT_EQ(Report("re.json")["range_of_motion"]["flagged"], rom["flagged"]);
  ASSERT_EQ(
      Run("fit -q " + Path("set/manifest.json") + " --rom --out " + Path("p.glb") + " --report " + Path("p.json")), 0)
      << out_;
  EXPECT_EQ(Report("p.json")["range_of_motion"]["flagged"].size(), 0u) << Report("p.json")["range_of_motion"];
  EXPECT_LT(Report("p.json")["range_of_motion"]["max_relative"].get<double>(), 0.01);
  EXPECT_EQ(Run("synth --rig " + Fixture("gltf/Fox.glb") + " --random 5 --holdout-clips Walk --out " + Path("s2")), 1);
  EXPECT_NE(out_.find("--holdout-clips goes with --clip"), std::string::npos) << out_;
  EXPECT_EQ(Run("synth --rig " + Fixture("gltf/Fox.glb") + " --clip 0 --holdout-clips Swim --out " + Path("s3")), 2);
  EXPECT_NE(out_.find("no animation 'Swim' (has 'Survey', 'Walk', 'Run')"), std::string::npos) << out_;
  EXPECT_FALSE(Exists(Path("s3/manifest.json")));
}

}  // namespace
}  // namespace skinfit
