// skinfit eval through the command line: its baseline is the manifest's
// mesh (by name or index, as the fit chooses it); fit -> write -> read ->
// eval gives the numbers the fit reported, for float and quantized weights,
// and every written glTF passes the glTF-Validator.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "io/input_files.h"
#include "tests/cli/cli_fixture.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

using testing::Fixture;

// eval's baseline (the manifest rig's own weights) is the mesh the manifest
// names, by name or by index, as the fit chooses it: "mesh": "1" of a rig
// with two skinned meshes is the second.
TEST_F(FitCliTest, EvalBaselineIsTheManifestsMeshByIndex) {
  std::string text;
  ASSERT_TRUE(ReadFileToString(Fixture("gltf/SimpleSkin.gltf"), &text).ok());
  nlohmann::json g = nlohmann::json::parse(text);
  g["nodes"][0]["name"] = "first";
  nlohmann::json second = g["nodes"][0];
  second["name"] = "second";
  g["nodes"].push_back(second);
  g["scenes"][0]["nodes"].push_back(static_cast<int>(g["nodes"].size()) - 1);
  Write("two.gltf", g.dump());
  ASSERT_EQ(Run("synth -q --rig " + Path("two.gltf") + " --mesh 1 --random 12 --out " + Path("set")), 0) << out_;
  ASSERT_TRUE(ReadFileToString(Path("set/manifest.json"), &text).ok());
  EXPECT_NE(text.find("\"mesh\": \"1\""), std::string::npos) << text;
  ASSERT_EQ(Run("fit -q " + Path("set/manifest.json") + " --out " + Path("fit.glb")), 0) << out_;
  ASSERT_EQ(Run("eval " + Path("set/manifest.json") + " --rig " + Path("fit.glb") + " --report " + Path("eval.json")),
            0)
      << out_;
  const nlohmann::json r = Report("eval.json");
  ASSERT_TRUE(r.contains("baseline_input_weights")) << r.dump().substr(0, 400);
  EXPECT_LT(r["baseline_input_weights"]["holdout"]["erms"].get<double>(), 1e-3);  // the rig's own weights made the set
}

// fit -> write -> read -> eval gives the numbers the fit reported, for
// float and quantized weights; every written glTF passes the validator.
TEST_F(FitCliTest, EvalReproducesTheFitAndOutputsAreValid) {
  ASSERT_EQ(Run("synth -q --rig " + Fixture("gltf/RiggedFigure.glb") +
                " --random 20 --max-angle 30 --noise 0.001 --out " + Path("set")),
            0)
      << out_;
  std::vector<std::string> files;
  for (const char* format : {"float", "u16", "u8"}) {
    const std::string glb = Path(std::string("fit_") + format + ".glb");
    ASSERT_EQ(Run("fit -q " + Path("set/manifest.json") + " --out " + glb + " --report " + Path("fit.json") +
                  " --heatmap " + Path(std::string("heat_") + format + ".glb") + " --weights-format " + format),
              0)
        << out_;
    ASSERT_EQ(Run("eval -q " + Path("set/manifest.json") + " --rig " + glb + " --report " + Path("eval.json")), 0)
        << out_;
    const nlohmann::json f = Report("fit.json"), e = Report("eval.json");
    for (const char* set : {"training", "holdout"}) {
      EXPECT_NEAR(f["fitted"][set]["erms"].get<double>(), e["fitted"][set]["erms"].get<double>(),
                  1e-12 * f["fitted"][set]["erms"].get<double>())
          << format << " " << set;
    }
    files.push_back(glb);
    files.push_back(Path(std::string("heat_") + format + ".glb"));
  }
  if (testing::HaveGltfValidator()) {
    std::string out;
    EXPECT_EQ(testing::ValidateGltf(files, &out), 0) << out;
  }
  // Last: a missing validator skips the test visibly after its other checks.
  SKINFIT_SKIP_UNLESS(testing::HaveGltfValidator(), "glTF-Validator not configured: the outputs were not validated");
}

}  // namespace
}  // namespace skinfit
