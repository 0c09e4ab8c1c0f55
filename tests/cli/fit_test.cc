// skinfit fit through the command line, on the bundled assets: synth ->
// fit recovers LBS-made examples exactly and stays near the truth with
// noise; on DQS-made and helper-made examples (twist, bulge, the tube arm's
// deformation) helpers and multi-weight enveloping cut the held-out error by
// a measured margin, and eval reads them back with the same numbers; a BVH
// skeleton with an OBJ rest mesh is fitted; helpers given in the manifest are
// fitted; the thread count does not change the output; bad manifests and
// options write nothing; the prior rule holds in motions the examples do not
// cover. (batch, eval, bind, synth, three.js playback, atomic writes and
// input formats have their own files: batch_test.cc, eval_test.cc,
// bind_test.cc, synth_test.cc, three_playback_test.cc, atomic_write_test.cc,
// fit_inputs_test.cc.)
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "io/bvh_reader.h"
#include "io/gltf_reader.h"
#include "io/gltf_writer.h"
#include "io/input_files.h"
#include "io/obj_io.h"
#include "model/lbs.h"
#include "model/mesh.h"
#include "model/pose.h"
#include "pipeline/viewer_assets.h"
#include "solver/synthesis.h"
#include "tests/cli/cli_fixture.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

using testing::Fixture;

// `synth --deform arm` on the tube arm: a forearm twist spread along the
// forearm and a biceps swelling with the elbow's bend, which no helper models
// exactly. `fit --helpers auto` at least halves LBS's held-out error, and the
// report lists each kept helper's contribution. Two helpers of one type at
// one joint can be listed without names.
TEST_F(FitCliTest, HelpersHalveTheErrorOfTheSynthArm) {
  // The bundled fixture is the tube arm skinfit makes.
  GltfAsset arm;
  ASSERT_TRUE(MakeGltfAsset(MakeTubeArm(), &arm).ok());
  ASSERT_TRUE(WriteGltf(arm, Path("arm.glb"), GltfWriteOptions(), nullptr).ok());
  std::string made, bundled;
  ASSERT_TRUE(ReadFileToString(Path("arm.glb"), &made).ok());
  ASSERT_TRUE(ReadFileToString(Fixture("gltf/TubeArm.glb"), &bundled).ok());
  EXPECT_EQ(made, bundled) << "fixtures/gltf/TubeArm.glb is not what MakeTubeArm() makes";
  const nlohmann::json plain = SynthFit("--rig " + Fixture("gltf/TubeArm.glb") +
                                        " --random 40 --max-angle 90 --deform arm --helper-joint elbow");
  nlohmann::json manifest = Report("set/manifest.json");
  EXPECT_EQ(manifest["synth"]["effects"]["joint"], "elbow");
  EXPECT_EQ(manifest["synth"]["effects"]["muscle"], 0.3);
  ASSERT_EQ(Run("fit -q " + Path("set/manifest.json") + " --helpers auto --out " + Path("h.glb") + " --report " +
                Path("h.json")),
            0)
      << out_;
  const nlohmann::json helped = Report("h.json");
  EXPECT_LT(HeldErms(helped), 0.5 * HeldErms(plain)) << HeldErms(plain) << " -> " << HeldErms(helped);
  const nlohmann::json& kept = helped["helpers"]["contributions"];
  ASSERT_EQ(kept.size(), helped["helpers"]["fitted"].size());
  EXPECT_GE(kept.size(), 2u);
  for (size_t i = 0; i < kept.size(); ++i) {
    EXPECT_EQ(kept[i]["name"], helped["helpers"]["fitted"][i]["name"]);
    EXPECT_LT(kept[i]["validation_erms_after"].get<double>(), 0.98 * kept[i]["validation_erms_before"].get<double>());
    EXPECT_LT(kept[i]["blocks_erms_after"].get<double>(), kept[i]["blocks_erms_before"].get<double>());
  }
  RecordProperty("lbs_vs_helpers", testing::Sci(HeldErms(plain)) + " -> " + testing::Sci(HeldErms(helped)));
  // A twist chain listed by hand.
  manifest["helpers"] = {{{"type", "twist"}, {"joint", "wrist"}, {"alpha", 0.3}},
                         {{"type", "twist"}, {"joint", "wrist"}, {"alpha", 0.7}}};
  Write("set/chain.json", manifest.dump());
  ASSERT_EQ(Run("fit -q " + Path("set/chain.json") + " --out " + Path("c.glb") + " --report " + Path("c.json")), 0)
      << out_;
  const nlohmann::json chain = Report("c.json");
  ASSERT_EQ(chain["helpers"]["fitted"].size(), 2u);
  EXPECT_EQ(chain["helpers"]["fitted"][0]["name"], "helper_twist_wrist");
  EXPECT_EQ(chain["helpers"]["fitted"][1]["name"], "helper_twist_wrist_2");
  // The forearm twist is most of the arm's error and a two-bone chain spreads
  // it: measured 6.12 -> 2.33 (0.38 of LBS's). Halving it, as the auto
  // placement must above, leaves room; a chain whose alphas were not fitted
  // (or whose second bone got no weight) would not.
  EXPECT_LT(HeldErms(chain), 0.5 * HeldErms(plain)) << HeldErms(plain) << " -> " << HeldErms(chain);
}

// Examples made by LBS from the asset's own weights (float32 OBJ files): the
// fit recovers them, held-out erms <= 1e-3.
TEST_F(FitCliTest, ExactRecoveryOnCesiumManAndFox) {
  for (const std::string& rig :
       {std::string("gltf/CesiumMan.glb --clip 0"), std::string("gltf/Fox.glb --clip Survey")}) {
    const nlohmann::json r = SynthFit("--rig " + Fixture(rig) + " --count 30 --deform lbs");
    EXPECT_EQ(r["summary"]["training_examples"], 24);
    EXPECT_EQ(r["summary"]["holdout_examples"], 6);
    EXPECT_LE(HeldErms(r), 1e-3) << rig;
    EXPECT_LE(r["fitted"]["training"]["erms"].get<double>(), 1e-3) << rig;
    RecordProperty(rig.substr(5, 3) + "_holdout_erms", testing::Sci(HeldErms(r)));
    std::string ignored;
    testing::RunCommand("rm -rf '" + Path("set") + "'", &ignored);
  }
}

// Noise of 0.5% of the diagonal: the fit's held-out error is within 10% of
// the true weights' own held-out error.
TEST_F(FitCliTest, WithNoiseTheHeldOutErrorIsNearTheTruth) {
  const nlohmann::json r = SynthFit("--rig " + Fixture("gltf/CesiumMan.glb") + " --clip 0 --count 30 --noise 0.005");
  const double truth = HeldErms(r, "baseline_input_weights");
  EXPECT_LE(HeldErms(r), 1.10 * truth) << HeldErms(r) << " vs " << truth;
  EXPECT_NEAR(truth, 5.0, 0.25);  // erms of pure noise: 1000 * 0.005
  RecordProperty("fitted_over_truth", testing::Sci(HeldErms(r) / truth));
}

// Examples made by DQS are not reachable by LBS: the fit still beats the
// asset's own weights on held-out poses, by at least half the margin
// measured: CesiumMan 0.612 -> 0.513 (0.839 of the input weights' held-out
// erms), Fox 1.52 -> 1.15 (0.759); the bounds 0.92 and 0.88 ask for half
// of each gain, which a fit that barely moved off its prior fails.
TEST_F(FitCliTest, OnDqsExamplesTheFitBeatsTheInputWeights) {
  const std::pair<std::string, double> cases[] = {{"gltf/CesiumMan.glb --clip 0", 0.92},
                                                  {"gltf/Fox.glb --clip Run", 0.88}};
  for (const auto& [rig, bound] : cases) {
    const nlohmann::json r = SynthFit("--rig " + Fixture(rig) + " --count 40 --deform dqs");
    EXPECT_LT(HeldErms(r), bound * HeldErms(r, "baseline_input_weights"))
        << rig << ": " << HeldErms(r, "baseline_input_weights") << " -> " << HeldErms(r);
    RecordProperty(rig.substr(5, 3) + "_fit_vs_input",
                   testing::Sci(HeldErms(r)) + " vs " + testing::Sci(HeldErms(r, "baseline_input_weights")));
    std::string ignored;
    testing::RunCommand("rm -rf '" + Path("set") + "'", &ignored);
  }
}

// Auto placement keeps a helper only if it wins on the validation split and
// on contiguous blocks of the training motion; on motions the examples never
// showed (Fox trained on Survey, held out on Walk and Run, DQS-made targets)
// the fit with helpers is no worse than without.
TEST_F(FitCliTest, HelpersAreNoWorseOnMotionsTheExamplesNeverShowed) {
  const nlohmann::json plain =
      SynthFit("--rig " + Fixture("gltf/Fox.glb") + " --clip Survey --holdout-clips Walk,Run --count 30 --deform dqs");
  ASSERT_EQ(Run("fit -q " + Path("set/manifest.json") + " --helpers auto --out " + Path("h.glb") + " --report " +
                Path("h.json")),
            0)
      << out_;
  const nlohmann::json helped = Report("h.json");
  EXPECT_LE(HeldErms(helped), HeldErms(plain)) << HeldErms(plain) << " -> " << HeldErms(helped);
  for (const auto& w : helped["warnings"]) EXPECT_EQ(w.get<std::string>().find("skinfit_"), std::string::npos) << w;
  RecordProperty("fox_walk_run_lbs_vs_helpers",
                 testing::Sci(HeldErms(plain)) + " -> " + testing::Sci(HeldErms(helped)));
}

TEST_F(FitCliTest, ThreadCountDoesNotChangeTheOutput) {
  ASSERT_EQ(
      Run("synth -q --rig " + Fixture("gltf/Fox.glb") + " --clip Walk --count 15 --noise 0.002 --out " + Path("set")),
      0);
  ASSERT_EQ(Run("fit -q " + Path("set/manifest.json") + " --threads 1 --out " + Path("a.glb") + " --report " +
                Path("a.json")),
            0);
  ASSERT_EQ(Run("fit -q " + Path("set/manifest.json") + " --threads 2 --out " + Path("b.glb") + " --report " +
                Path("b.json")),
            0);
  std::string a, b;
  ASSERT_TRUE(ReadFileToString(Path("a.glb"), &a).ok());
  ASSERT_TRUE(ReadFileToString(Path("b.glb"), &b).ok());
  EXPECT_TRUE(a == b) << "outputs differ";
  EXPECT_EQ(Report("a.json")["fitted"], Report("b.json")["fitted"]);
}

// A BVH skeleton with an OBJ rest mesh: targets made here by LBS with known
// weights from the BVH's frames; the fit recovers them and writes a new glTF.
TEST_F(FitCliTest, FitsABvhAndObjRig) {
  Bvh bvh;
  ASSERT_TRUE(ReadBvh(Fixture("bvh/bvhpython_test_mocapbank.bvh"), &bvh, nullptr).ok());
  Skeleton& sk = bvh.skeleton;
  std::vector<Eigen::Affine3d> g;
  ComputeGlobalTransforms(sk, RestPose(sk), &g);
  // Vertices along each bone (joint to child), weighted between the two.
  std::vector<Eigen::Vector3d> points;
  std::vector<std::pair<int, int>> bones;
  for (int j = 0; j < sk.size(); ++j) {
    const int p = sk.parents[j];
    if (p < 0) continue;
    for (int i = 0; i < 6; ++i) {
      const double t = (i + 0.5) / 6;
      const Eigen::Vector3d side = Eigen::Vector3d(std::cos(i * 2.1), std::sin(i * 1.3), std::cos(i * 0.7)) * 2.0;
      points.push_back((1 - t) * g[p].translation() + t * g[j].translation() + side);
      bones.emplace_back(p, sk.deforms[j] ? j : p);
    }
  }
  const int v_count = static_cast<int>(points.size());
  Eigen::Matrix3Xd rest(3, v_count);
  Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(v_count, sk.size());
  for (int v = 0; v < v_count; ++v) {
    rest.col(v) = points[v];
    const double t = ((v % 6) + 0.5) / 6;
    dense(v, bones[v].first) += 1 - t;
    dense(v, bones[v].second) += t;
  }
  const SkinWeights truth = SkinWeights::FromDense(dense, 2);
  ASSERT_TRUE(WriteObj(Path("rest.obj"), rest, Eigen::Matrix3Xd(3, 0), Eigen::Matrix3Xi(3, 0), 17).ok());
  nlohmann::json m = {{"skinfit_examples", 1},
                      {"rig", {{"skeleton", Fixture("bvh/bvhpython_test_mocapbank.bvh")}, {"mesh", "rest.obj"}}},
                      {"holdout", {{"every", 4}}}};
  for (int f = 0; f < 400; f += 10) {
    Eigen::Matrix3Xd out;
    SkinLbs(SkinningMatrices(sk, bvh.FramePose(f)), truth, rest, &out);
    const std::string name = "f" + std::to_string(f);
    ASSERT_TRUE(WriteObj(Path(name + ".obj"), out, Eigen::Matrix3Xd(3, 0), Eigen::Matrix3Xi(3, 0), 17).ok());
    m["examples"].push_back({{"name", name}, {"frame", f}, {"target", name + ".obj"}});
  }
  Write("manifest.json", m.dump());
  // (With the HTML report: a rig from BVH + OBJ, without triangles, has one too.)
  const std::string page = ViewerAssetsAvailable() ? " --html " + Path("fit.html") : "";
  ASSERT_EQ(Run("fit -q " + Path("manifest.json") + " --out " + Path("fit.glb") + " --report " + Path("fit.json") + page),
            0)
      << out_;
  EXPECT_EQ(Exists(Path("fit.html")), ViewerAssetsAvailable());
  const nlohmann::json r = Report("fit.json");
  // Exact up to the float32 weights of the file (this rig sits ~200 units
  // from the origin, so float weights alone cost ~4e-5 erms).
  EXPECT_LT(r["fitted"]["holdout"]["erms"].get<double>(), 1e-3);
  // The rig has no weights: bound ones were the prior (and the baseline).
  EXPECT_EQ(r["prior"]["source"], "bind");
  EXPECT_GT(r["baseline_input_weights"]["holdout"]["erms"].get<double>(),
            100 * r["fitted"]["holdout"]["erms"].get<double>());
  ASSERT_EQ(Run("eval -q " + Path("manifest.json") + " --rig " + Path("fit.glb") + " --report " + Path("eval.json")), 0)
      << out_;
  EXPECT_NEAR(Report("eval.json")["fitted"]["holdout"]["erms"].get<double>(),
              r["fitted"]["holdout"]["erms"].get<double>(), 1e-9);
  if (testing::HaveGltfValidator()) {
    std::string out;
    EXPECT_EQ(testing::ValidateGltf({Path("fit.glb")}, &out), 0) << out;
  }
  // The fitted glTF has the BVH's joint names and known weights: synth can
  // pose it from the BVH's frames, and a second fit recovers those weights.
  ASSERT_EQ(Run("synth -q --rig " + Path("fit.glb") + " --bvh " + Fixture("bvh/bvhpython_test_mocapbank.bvh") +
                " --frames 100:160 --out " + Path("again")),
            0)
      << out_;
  ASSERT_EQ(
      Run("fit -v " + Path("again/manifest.json") + " --out " + Path("again.glb") + " --report " + Path("again.json")),
      0)
      << out_;
  EXPECT_NE(out_.find("fit succeeded"), std::string::npos) << out_;  // --verbose prints the solver's report
  EXPECT_LT(Report("again.json")["fitted"]["holdout"]["erms"].get<double>(), 1e-3);
  // Last: a missing validator skips the test visibly after its other checks.
  SKINFIT_SKIP_UNLESS(testing::HaveGltfValidator(), "glTF-Validator not configured: the outputs were not validated");
}

// Examples made with a known helper bone (twist, bulge): helpers placed by
// --helpers cut the held-out erms by at least half against LBS alone with the
// same K (5: the known answer's own influence count).
TEST_F(FitCliTest, HelpersBeatLbsOnTwistAndBulgeExamples) {
  for (const std::string& deform : {std::string("twist"), std::string("bulge")}) {
    ASSERT_EQ(Run("synth -q --rig " + Fixture("gltf/CesiumMan.glb") + " --random 30 --max-angle 50 --deform " + deform +
                  " --out " + Path(deform)),
              0)
        << out_;
    ASSERT_EQ(Run("fit -q " + Path(deform + "/manifest.json") + " -k 5 --out " + Path("lbs.glb") + " --report " +
                  Path("lbs.json")),
              0)
        << out_;
    ASSERT_EQ(Run("fit -q " + Path(deform + "/manifest.json") + " -k 5 --helpers 2 --out " + Path("h.glb") +
                  " --report " + Path("h.json")),
              0)
        << out_;
    const nlohmann::json lbs = Report("lbs.json"), h = Report("h.json");
    EXPECT_FALSE(h["helpers"]["fitted"].empty()) << deform;
    EXPECT_LE(HeldErms(h), 0.5 * HeldErms(lbs)) << deform;
    RecordProperty(deform + "_lbs_vs_helpers", testing::Sci(HeldErms(lbs)) + " -> " + testing::Sci(HeldErms(h)));
    // The file holds the helpers: eval reads them back and agrees.
    ASSERT_EQ(
        Run("eval -q " + Path(deform + "/manifest.json") + " --rig " + Path("h.glb") + " --report " + Path("e.json")),
        0)
        << out_;
    EXPECT_NEAR(Report("e.json")["fitted"]["holdout"]["erms"].get<double>(), HeldErms(h), 1e-9 + 1e-9 * HeldErms(h));
    // ... and compares it with the manifest's rig, helpers or not.
    ASSERT_TRUE(Report("e.json").contains("baseline_input_weights")) << deform;
    EXPECT_NEAR(Report("e.json")["baseline_input_weights"]["holdout"]["erms"].get<double>(),
                h["baseline_input_weights"]["holdout"]["erms"].get<double>(), 1e-9);
    if (testing::HaveGltfValidator()) {
      std::string out;
      EXPECT_EQ(testing::ValidateGltf({Path("h.glb")}, &out), 0) << out;
    }
  }
  // Last: a missing validator skips the test visibly after its other checks.
  SKINFIT_SKIP_UNLESS(testing::HaveGltfValidator(), "glTF-Validator not configured: the outputs were not validated");
}

// DQS-made examples: a helper lowers the held-out error of the LBS fit, by
// at least half the gain measured: CesiumMan 0.531 -> 0.482 (0.907 of the
// fit without; a free helper at node2), Fox 1.147 -> 1.103 (0.962; a bulge
// at b_LeftLeg01_015). The bounds 0.95 and 0.98 ask for half of each gain:
// a helper kept for a gain within the placement's noise fails them.
TEST_F(FitCliTest, HelpersLowerTheErrorOnDqsExamples) {
  const std::pair<std::string, double> cases[] = {{"gltf/CesiumMan.glb --clip 0", 0.95},
                                                  {"gltf/Fox.glb --clip Run", 0.98}};
  for (const auto& [rig, bound] : cases) {
    ASSERT_EQ(Run("synth -q --rig " + Fixture(rig) + " --count 30 --deform dqs --out " + Path("set")), 0) << out_;
    ASSERT_EQ(Run("fit -q " + Path("set/manifest.json") + " --out " + Path("a.glb") + " --report " + Path("a.json")),
              0);
    ASSERT_EQ(Run("fit -q " + Path("set/manifest.json") + " --helpers 1 --out " + Path("b.glb") + " --report " +
                  Path("b.json")),
              0);
    const double without = HeldErms(Report("a.json")), with = HeldErms(Report("b.json"));
    EXPECT_LT(with, bound * without) << rig << ": " << without << " -> " << with;
    RecordProperty(rig.substr(5, 3) + "_without_with", testing::Sci(without) + " -> " + testing::Sci(with));
    std::string ignored;
    testing::RunCommand("rm -rf '" + Path("set") + "'", &ignored);
  }
}

// Multi-weight enveloping: no worse than LBS on LBS-made examples (up to the
// float storage of both), better on DQS-made ones; stored in the glTF, read
// back by eval with the same numbers; the file stays valid.
TEST_F(FitCliTest, MultiWeightEnvelopingThroughTheCommandLine) {
  struct {
    std::string synth;
    bool lbs_made;
  } cases[] = {{"--rig " + Fixture("gltf/Fox.glb") + " --clip Survey --count 30 --deform lbs", true},
               {"--rig " + Fixture("gltf/CesiumMan.glb") + " --clip 0 --count 30 --deform dqs", false}};
  for (const auto& c : cases) {
    ASSERT_EQ(Run("synth -q " + c.synth + " --out " + Path("set")), 0) << out_;
    ASSERT_EQ(Run("fit -q " + Path("set/manifest.json") + " --mode mwe --out " + Path("m.glb") + " --report " +
                  Path("m.json")),
              0)
        << out_;
    const nlohmann::json r = Report("m.json");
    const double lbs = HeldErms(r), mwe = r["fitted_mwe"]["holdout"]["erms"].get<double>();
    if (c.lbs_made) {
      EXPECT_LE(mwe, lbs * 1.05 + 1e-7) << "LBS-made";
    } else {
      // Each vertex's 12 coefficients per joint reach most of what DQS does
      // that LBS cannot: measured 0.531 -> 0.0555 (0.105 of LBS's held-out
      // erms). The bound lets that error double; MWE that merely matched
      // LBS (its prior) or gained a few percent fails.
      EXPECT_LT(mwe, 0.2 * lbs) << "DQS-made: " << lbs << " -> " << mwe;
    }
    EXPECT_FALSE(r["mwe"]["curve"].empty());
    RecordProperty(c.lbs_made ? "lbs_made" : "dqs_made", testing::Sci(lbs) + " -> " + testing::Sci(mwe));
    ASSERT_EQ(Run("eval -q " + Path("set/manifest.json") + " --rig " + Path("m.glb") + " --report " + Path("e.json")),
              0)
        << out_;
    EXPECT_NEAR(Report("e.json")["fitted_mwe"]["holdout"]["erms"].get<double>(), mwe, 1e-12 + 1e-9 * mwe);
    // `pose --deform mwe` evaluates the same deformation: at the last held-out
    // example its distance to the target is the report's rmse there.
    const nlohmann::json manifest = Report("set/manifest.json");
    const nlohmann::json& last = manifest["examples"].back();
    const nlohmann::json& per = r["fitted_mwe"]["holdout"]["per_example"].back();
    ASSERT_EQ(per["name"], last["name"]);
    ASSERT_EQ(Run("pose -q --rig " + Path("m.glb") + " --clip " +
                  (last["clip"].is_string() ? last["clip"].get<std::string>() : last["clip"].dump()) + " --times " +
                  nlohmann::json(last["time"].get<double>()).dump() + " --deform mwe --out " + Path("p.obj")),
              0)
        << out_;
    Mesh posed, target;
    ASSERT_TRUE(ReadObj(Path("p.obj"), &posed, nullptr).ok());
    ASSERT_TRUE(ReadObj(Path("set/" + last["target"].get<std::string>()), &target, nullptr).ok());
    const double rmse = std::sqrt((posed.positions - target.positions).squaredNorm() / posed.vertex_count());
    // The OBJ holds 9 significant digits: agreement to 1e-8 of the diagonal
    // (d from the report: erms = 1000 rmse / (sqrt(3) d)).
    const nlohmann::json& held = r["fitted"]["holdout"];
    const double d = 1000 * held["rmse"].get<double>() / (std::sqrt(3.0) * held["erms"].get<double>());
    EXPECT_NEAR(rmse, per["rmse"].get<double>(), 1e-8 * d) << "d = " << d;
    if (testing::HaveGltfValidator()) {
      std::string out;
      EXPECT_EQ(testing::ValidateGltf({Path("m.glb")}, &out), 0) << out;
    }
    std::string ignored;
    testing::RunCommand("rm -rf '" + Path("set") + "'", &ignored);
  }
  EXPECT_EQ(Run("fit " + Fixture("gltf/Fox.glb") + " --out " + Path("x.glb") + " --mode cubic"), 1);
  // A rig without coefficients cannot be posed by MWE.
  EXPECT_EQ(Run("pose --rig " + Fixture("gltf/Fox.glb") + " --deform mwe --out " + Path("fox.json")), 2);
  EXPECT_NE(out_.find("has no multi-weight coefficients"), std::string::npos) << out_;
  EXPECT_FALSE(Exists(Path("fox.json")));
  // Last: a missing validator skips the test visibly after its other checks.
  SKINFIT_SKIP_UNLESS(testing::HaveGltfValidator(), "glTF-Validator not configured: the outputs were not validated");
}

// A helper given in the manifest is fitted (its parameter recovered).
TEST_F(FitCliTest, ManifestHelpersAreFitted) {
  ASSERT_EQ(Run("synth -q --rig " + Fixture("gltf/Fox.glb") + " --random 30 --max-angle 50 --deform twist --out " +
                Path("set")),
            0);
  std::string text;
  ASSERT_TRUE(ReadFileToString(Path("set/truth_weights.json"), &text).ok());
  const nlohmann::json truth = nlohmann::json::parse(text)["helpers"][0];
  ASSERT_TRUE(ReadFileToString(Path("set/manifest.json"), &text).ok());
  nlohmann::json m = nlohmann::json::parse(text);
  m["helpers"] = {{{"type", "twist"}, {"joint", truth["joint"]}, {"alpha", 0.2}, {"name", "my_twist"}}};
  Write("set/with_helper.json", m.dump());
  ASSERT_EQ(Run("fit -q " + Path("set/with_helper.json") + " -k 5 --out " + Path("fit.glb") + " --report " +
                Path("fit.json")),
            0)
      << out_;
  const nlohmann::json r = Report("fit.json");
  ASSERT_EQ(r["helpers"]["fitted"].size(), 1u);
  EXPECT_EQ(r["helpers"]["fitted"][0]["name"], "my_twist");
  EXPECT_NEAR(r["helpers"]["fitted"][0]["alpha"].get<double>(), truth["alpha"].get<double>(), 1e-4);
  EXPECT_LT(HeldErms(r), 1e-3);
  m["helpers"] = {{{"type", "twist"}, {"joint", "NoSuchJoint"}}};
  Write("set/bad_helper.json", m.dump());
  EXPECT_EQ(Run("fit " + Path("set/bad_helper.json") + " --out " + Path("bad.glb")), 2);
  EXPECT_NE(out_.find("helpers[0]: unknown joint 'NoSuchJoint'"), std::string::npos) << out_;
  EXPECT_FALSE(Exists(Path("bad.glb")));
}

TEST_F(FitCliTest, BadManifestsAndOptionsWriteNothing) {
  ASSERT_EQ(Run("synth -q --rig " + Fixture("gltf/RiggedSimple.glb") + " --clip 0 --count 6 --out " + Path("set")), 0);
  std::string text;
  ASSERT_TRUE(ReadFileToString(Path("set/manifest.json"), &text).ok());
  nlohmann::json m = nlohmann::json::parse(text);
  m["examples"][2]["target"] = "targets/missing.obj";
  Write("set/bad.json", m.dump());
  EXPECT_EQ(Run("fit " + Path("set/bad.json") + " --out " + Path("x.glb") + " --report " + Path("x.json")), 2);
  EXPECT_NE(out_.find("error: " + Path("set/bad.json") + ": example 'clip0_002': "), std::string::npos) << out_;
  EXPECT_FALSE(Exists(Path("x.glb")));
  EXPECT_FALSE(Exists(Path("x.json")));
  for (const std::string& opts : {std::string("-k 9"), std::string("--weights-format f16"), std::string("--smooth -1"),
                                  std::string("--smooth much"), std::string("--lock-vertices a")}) {
    EXPECT_EQ(Run("fit " + Path("set/manifest.json") + " --out " + Path("x.glb") + " " + opts), 1) << opts;
    EXPECT_FALSE(Exists(Path("x.glb"))) << opts;
  }
  EXPECT_EQ(Run("fit " + Path("set/manifest.json") + " --out " + Path("set/manifest.json")), 1);  // not .glb
  EXPECT_EQ(Run("fit " + Path("set/manifest.json") + " --out " + Path("x.glb") + " --lock-joints NoSuchJoint"), 2);
  EXPECT_NE(out_.find("locked joint 'NoSuchJoint'"), std::string::npos) << out_;
  // synth: a bad clip writes nothing; an existing non-empty folder is refused.
  EXPECT_EQ(Run("synth --rig " + Fixture("gltf/RiggedSimple.glb") + " --clip Dance --out " + Path("s2")), 2);
  EXPECT_FALSE(Exists(Path("s2/manifest.json")));
  EXPECT_EQ(Run("synth --rig " + Fixture("gltf/RiggedSimple.glb") + " --clip 0 --out " + Path("set")), 4);
  EXPECT_EQ(Run("synth --rig " + Fixture("gltf/RiggedSimple.glb") + " --clip 0 --random 3 --out " + Path("s3")), 1);
  EXPECT_EQ(Run("fit " + Path("set/manifest.json") + " --out " + Path("x.glb") + " --helpers many"), 1);
}

// The prior rule on the case that motivated it: Fox fitted on DQS-made
// examples of Survey, then played in Walk and Run, which Survey does not
// cover (its legs barely turn). The fitted rig must be no worse there than
// the artist's weights it started from, and keep at least 80% of what the
// fit gains on held-out Survey poses without the rule.
TEST_F(FitCliTest, PriorHoldsInMotionsTheExamplesDoNotCover) {
  const std::string fox = Fixture("gltf/Fox.glb");
  ASSERT_EQ(Run("synth -q --rig " + fox + " --clip Survey --count 30 --deform dqs --out " + Path("survey")), 0) << out_;
  for (const std::string clip : {"Walk", "Run"}) {
    ASSERT_EQ(Run("synth -q --rig " + fox + " --clip " + clip + " --count 30 --deform dqs --holdout-every 0 --out " +
                  Path(clip)),
              0)
        << out_;
  }
  // erms of `rig` (and of the input weights) on every example of a set.
  auto on_clip = [&](const std::string& rig, const std::string& clip, double* fitted, double* input) {
    ASSERT_EQ(
        Run("eval -q " + Path(clip + "/manifest.json") + " --rig " + Path(rig) + " --report " + Path(clip + ".json")),
        0)
        << out_;
    const nlohmann::json r = Report(clip + ".json");
    *fitted = r["fitted"]["training"]["erms"];
    *input = r["baseline_input_weights"]["training"]["erms"];
  };
  ASSERT_EQ(Run("fit -q " + Path("survey/manifest.json") + " --prior-strength 0 --out " + Path("free.glb") +
                " --report " + Path("free.json")),
            0)
      << out_;
  ASSERT_EQ(Run("fit -q " + Path("survey/manifest.json") + " --out " + Path("prior.glb") + " --report " +
                Path("prior.json") + " --coverage-map " + Path("coverage.glb")),
            0)
      << out_;
  const nlohmann::json free = Report("free.json"), prior = Report("prior.json");
  const double input = prior["baseline_input_weights"]["holdout"]["erms"];
  const double gain_free = input - free["fitted"]["holdout"]["erms"].get<double>();
  const double gain_prior = input - prior["fitted"]["holdout"]["erms"].get<double>();
  EXPECT_GT(gain_free, 0.2 * input);  // the examples do say something about Survey (measured 0.065 -> 0.042)
  EXPECT_GE(gain_prior, 0.8 * gain_free) << prior["fitted"]["holdout"]["erms"];
  for (const std::string clip : {"Walk", "Run"}) {
    double with_free = 0, with_prior = 0, with_input = 0;
    on_clip("free.glb", clip, &with_free, &with_input);
    on_clip("prior.glb", clip, &with_prior, &with_input);
    EXPECT_GT(with_free, 3 * with_input) << clip;  // the failure the rule cures (measured 7.2 vs 0.59 and 1.51)
    EXPECT_LE(with_prior, with_input) << clip;
  }
  // The report says where the prior held.
  EXPECT_EQ(prior["prior"]["source"], "input weights");
  EXPECT_GT(prior["prior"]["vertices_pulled"].get<int>(), 0);
  EXPECT_LT(prior["prior"]["mean_determined"].get<double>(), 1.0);
  GltfAsset coverage;
  ASSERT_TRUE(ReadGltf(Path("coverage.glb"), &coverage, nullptr).ok());
  ASSERT_EQ(coverage.skinned_meshes[0].rig.mesh.vertex_count(), 1728);
  if (testing::HaveGltfValidator()) {
    std::string out;
    EXPECT_EQ(testing::ValidateGltf({Path("coverage.glb")}, &out), 0) << out;
  }
  // Without a prior there is nothing to map: exit 2, nothing written.
  EXPECT_EQ(Run("fit -q " + Path("survey/manifest.json") + " --prior-strength 0 --out " + Path("none.glb") +
                " --coverage-map " + Path("none_cov.glb")),
            2);
  EXPECT_FALSE(Exists(Path("none.glb")));
  EXPECT_FALSE(Exists(Path("none_cov.glb")));
  // Last: a missing validator skips the test visibly after its other checks.
  SKINFIT_SKIP_UNLESS(testing::HaveGltfValidator(), "glTF-Validator not configured: the outputs were not validated");
}

// The same on CesiumMan, trained on the first quarter of its walk and held
// out on the rest.
TEST_F(FitCliTest, PriorHoldsBeyondAPartOfTheWalk) {
  ASSERT_EQ(Run("synth -q --rig " + Fixture("gltf/CesiumMan.glb") + " --clip 0 --count 40 --deform dqs --out " +
                Path("walk")),
            0)
      << out_;
  nlohmann::json m = Report("walk/manifest.json");
  m["holdout"] = nlohmann::json::object();
  m["holdout"]["pattern"] = "clip0_0[1-3]*";  // examples 10 to 39
  Write("walk/manifest.json", m.dump());
  for (const std::string& flags : {std::string("--prior-strength 0"), std::string()}) {
    ASSERT_EQ(Run("fit -q " + Path("walk/manifest.json") + " " + flags + " --out " + Path("f.glb") + " --report " +
                  Path("f.json")),
              0)
        << out_;
    const nlohmann::json r = Report("f.json");
    EXPECT_EQ(r["summary"]["training_examples"], 10);
    const double input = r["baseline_input_weights"]["holdout"]["erms"];
    const double fitted = r["fitted"]["holdout"]["erms"];
    if (flags.empty()) {
      EXPECT_LE(fitted, input);
    } else {
      EXPECT_GT(fitted, 1.1 * input);  // measured 0.878 vs 0.605
    }
  }
}

}  // namespace
}  // namespace skinfit
