// skinfit rig through the command line: CesiumMan's rest mesh rigged with
// the biped template (a valid skinned glTF with the template's joints and
// bind's weights, the report's joints as written), a rig used as the
// template, the usage errors that write nothing, and three.js playing a
// rig's range of motion as skinfit evaluates it.
#include <gtest/gtest.h>

#include <string>

#include "io/gltf_reader.h"
#include "tests/cli/cli_fixture.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

using testing::Fixture;

TEST_F(FitCliTest, RigEmbedsTheBipedInCesiumMan) {
  ASSERT_EQ(Run("rig " + Fixture("gltf/CesiumMan.glb") + " --template biped --out " + Path("rig.glb") +
                " --report " + Path("rig.json")),
            0)
      << out_;
  EXPECT_NE(out_.find("skinfit rig: 2338 welded vertices, closed, one piece; biped (21 joints, 8 mirror pairs) "
                      "embedded in frame up +z front +x"),
            std::string::npos)
      << out_;
  GltfAsset rig;
  ASSERT_TRUE(ReadGltf(Path("rig.glb"), &rig, nullptr).ok());
  ASSERT_EQ(rig.skinned_meshes.size(), 1u);
  const Rig& r = rig.skinned_meshes[0].rig;
  EXPECT_EQ(r.mesh.vertex_count(), 3273);
  EXPECT_EQ(rig.skinned_meshes[0].weight_stats.rows_rescaled, 0);
  ASSERT_GE(r.skeleton.Find("Hand_L"), 0);
  EXPECT_GE(r.skeleton.Find("Toes_R"), 0);
  const nlohmann::json report = Report("rig.json");
  EXPECT_EQ(report["summary"]["joints"], 21);
  EXPECT_EQ(report["summary"]["outside_after"], 0);
  EXPECT_EQ(report["summary"]["frame"]["up"], "+z");
  EXPECT_EQ(report["joints"].size(), 21u);
  if (testing::HaveGltfValidator()) {
    std::string out;
    EXPECT_EQ(testing::ValidateGltf({Path("rig.glb")}, &out), 0) << out;
  }
  // The rig just written as the template: its joints' names kept.
  ASSERT_EQ(Run("rig " + Fixture("gltf/CesiumMan.glb") + " --template " + Path("rig.glb") +
                " --template-up +z --template-front +x --out " + Path("again.glb")),
            0)
      << out_;
  GltfAsset again;
  ASSERT_TRUE(ReadGltf(Path("again.glb"), &again, nullptr).ok());
  EXPECT_EQ(again.skinned_meshes[0].rig.skeleton.names, r.skeleton.names);
  // Usage: a bad axis, the same axis for up and front; nothing written.
  EXPECT_EQ(Run("rig " + Fixture("gltf/CesiumMan.glb") + " --template biped --up +w --out " + Path("u.glb")), 1)
      << out_;
  EXPECT_NE(out_.find("--up must be auto, +x, -x, +y, -y, +z or -z, got '+w'"), std::string::npos) << out_;
  EXPECT_EQ(Run("rig " + Fixture("gltf/CesiumMan.glb") + " --template biped --up +z --front -z --out " +
                Path("u.glb")),
            1)
      << out_;
  EXPECT_NE(out_.find("up and front must be different axes"), std::string::npos) << out_;
  EXPECT_FALSE(Exists(Path("u.glb")));
}

// three.js plays the rig as skinfit evaluates it: the Fox rigged with the
// quadruped template, then its range of motion (`rom`) played by three.js
// (not knowing skinfit) against `skinfit pose`, at every 8th key time.
TEST_F(FitCliTest, ThreeJsPlaysTheRigsRangeOfMotion) {
  SKINFIT_SKIP_UNLESS(testing::HaveThree(), "three.js not installed (scripts/test.sh installs it)");
  ASSERT_EQ(Run("rig -q " + Fixture("gltf/Fox.glb") + " --template quadruped --out " + Path("rig.glb")), 0) << out_;
  ASSERT_EQ(Run("rom -q --rig " + Path("rig.glb") + " --steps 1 --no-chains --out " + Path("rom.glb")), 0) << out_;
  const double worst = ThreeAgainstSkinfit(Path("rom.glb"), "rom", 8);
  ASSERT_GE(worst, 0);
  EXPECT_LT(worst, 2e-6);
  RecordProperty("fox_rig_rom_worst_relative", testing::Sci(worst));
}

}  // namespace
}  // namespace skinfit
