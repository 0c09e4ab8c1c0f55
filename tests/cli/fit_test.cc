// skinfit synth -> fit -> eval, through the command line, on the bundled assets.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <tuple>

#include "io/bvh_reader.h"
#include "io/gltf_internal.h"
#include "io/gltf_reader.h"
#include "io/gltf_writer.h"
#include "io/npy.h"
#include "io/obj_io.h"
#include "io/reference_json.h"
#include "io/text_util.h"
#include "model/lbs.h"
#include "model/mesh.h"
#include "pipeline/viewer_assets.h"
#include "solver/synthesis.h"
#include "tests/cli/cli_fixture.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

using testing::Fixture;

class FitCliTest : public CliTest {
 protected:
  nlohmann::json Report(const std::string& name) {
    std::string text;
    EXPECT_TRUE(ReadFileToString(Path(name), &text).ok()) << name;
    return nlohmann::json::parse(text);
  }
  // synth then fit; returns the fit report.
  nlohmann::json SynthFit(const std::string& synth_args, const std::string& fit_args = "") {
    EXPECT_EQ(Run("synth -q " + synth_args + " --out " + Path("set")), 0) << out_;
    // The folder has the usual permissions, not those of its temporary name.
    const mode_t mask = umask(0);
    umask(mask);
    EXPECT_EQ(std::filesystem::status(Path("set")).permissions(), std::filesystem::perms(0777 & ~mask));
    EXPECT_EQ(Run("fit -q " + Path("set/manifest.json") + " --out " + Path("fit.glb") + " --report " +
                  Path("fit.json") + " " + fit_args),
              0)
        << out_;
    return Report("fit.json");
  }
  static double HeldErms(const nlohmann::json& r, const char* which = "fitted") {
    return r[which]["holdout"]["erms"].get<double>();
  }
};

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
  EXPECT_LT(HeldErms(chain), HeldErms(plain));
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
// asset's own weights on held-out poses.
TEST_F(FitCliTest, OnDqsExamplesTheFitBeatsTheInputWeights) {
  for (const std::string& rig : {std::string("gltf/CesiumMan.glb --clip 0"), std::string("gltf/Fox.glb --clip Run")}) {
    const nlohmann::json r = SynthFit("--rig " + Fixture(rig) + " --count 40 --deform dqs");
    EXPECT_LT(HeldErms(r), HeldErms(r, "baseline_input_weights")) << rig;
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

// skinfit batch: a job list fitted in process; a failing job does not stop
// the others; the exit code says whether to retry; a rerun skips what is
// done; tasks sharing the list write what one task writes, byte for byte;
// a job past --max-seconds is cancelled and nothing of it written.
TEST_F(FitCliTest, BatchFitsSkipsAndSplitsLikeOneTask) {
  for (const char* set : {"a", "b"}) {
    ASSERT_EQ(Run(std::string("synth -q --rig ") + Fixture("gltf/RiggedSimple.glb") + " --clip 0 --count 10 --out " +
                  Path(set)),
              0)
        << out_;
  }
  Write("bad.json", "{\"skinfit_examples\": 1, \"rig\": \"missing.glb\", \"examples\": []}");
  Write("jobs.jsonl",
        "{\"name\": \"a\", \"manifest\": \"a/manifest.json\", \"options\": {\"smooth\": 0}}\n"
        "# a comment\n"
        "{\"name\": \"bad\", \"manifest\": \"bad.json\"}\n"
        "{\"name\": \"b\", \"manifest\": \"b/manifest.json\", \"options\": {\"max-influences\": 2}}\n"
        "{\"name\": \"typo\", \"manifest\": \"a/manifest.json\", \"options\": {\"smoooth\": 0}}\n");
  auto status = [&](const std::string& dir, const std::string& name) {
    return Report(dir + "/" + name + ".status.json");
  };
  EXPECT_EQ(Run("batch -q " + Path("jobs.jsonl") + " --out-dir " + Path("all")), 2) << out_;  // bad input: do not retry
  EXPECT_EQ(status("all", "a")["status"], "fitted");
  EXPECT_EQ(status("all", "b")["status"], "fitted");
  EXPECT_EQ(status("all", "bad")["status"], "bad_input");
  EXPECT_EQ(status("all", "bad")["exit_class"], "do_not_retry");
  EXPECT_NE(status("all", "typo")["message"].get<std::string>().find("unknown option 'smoooth'"), std::string::npos);
  EXPECT_TRUE(Exists(Path("all/a.glb")) && Exists(Path("all/b.report.json")));
  EXPECT_FALSE(Exists(Path("all/bad.glb")));
  EXPECT_LT(Report("all/a.report.json")["fitted"]["holdout"]["erms"].get<double>(), 1e-3);
  std::string first, again;
  ASSERT_TRUE(ReadFileToString(Path("all/a.glb"), &first).ok());
  // A rerun fits nothing.
  EXPECT_EQ(Run("batch " + Path("jobs.jsonl") + " --out-dir " + Path("all")), 2) << out_;
  EXPECT_NE(out_.find("a: skipped"), std::string::npos) << out_;
  EXPECT_NE(out_.find("b: skipped"), std::string::npos) << out_;
  EXPECT_EQ(out_.find(": fitted"), std::string::npos) << out_;
  if (ViewerAssetsAvailable()) {
    // --html: the pages are missing, so the jobs are fitted again (the same
    // bytes) and write them; then skipped again.
    EXPECT_EQ(Run("batch " + Path("jobs.jsonl") + " --out-dir " + Path("all") + " --html"), 2) << out_;
    EXPECT_NE(out_.find("a: fitted"), std::string::npos) << out_;
    std::string page, refit;
    ASSERT_TRUE(ReadFileToString(Path("all/a.html"), &page).ok());
    EXPECT_NE(page.find("\"href\":\"a.glb\""), std::string::npos);
    ASSERT_TRUE(ReadFileToString(Path("all/a.glb"), &refit).ok());
    EXPECT_EQ(refit, first);
    EXPECT_FALSE(Exists(Path("all/bad.html")));
    EXPECT_EQ(Run("batch " + Path("jobs.jsonl") + " --out-dir " + Path("all") + " --html"), 2) << out_;
    EXPECT_NE(out_.find("a: skipped"), std::string::npos) << out_;
    // The index page: worst held-out erms first, links to each job's page.
    ASSERT_EQ(Run("batch-report " + Path("all") + " --json " + Path("summary.json") + " --html " +
                  Path("index.html")),
              0)
        << out_;
    std::string index;
    ASSERT_TRUE(ReadFileToString(Path("index.html"), &index).ok());
    EXPECT_NE(index.find("<a href=\"all/a.html\">page</a>"), std::string::npos) << index;
    EXPECT_EQ(index.find("all/bad.glb"), std::string::npos);  // nothing that is not there
    const nlohmann::json sum = Report("summary.json");
    const double ea = Report("all/a.report.json")["fitted"]["holdout"]["erms"], eb =
        Report("all/b.report.json")["fitted"]["holdout"]["erms"];
    EXPECT_EQ(index.find("<td>a</td>") < index.find("<td>b</td>"), ea >= eb) << ea << " " << eb;  // ties: file order
    EXPECT_LT(std::max(index.find("<td>a</td>"), index.find("<td>b</td>")), index.find("<td>bad</td>"));
    EXPECT_EQ(sum["jobs"], 4);
  }
  // Two tasks (as a Slurm array sets them) write the same bytes.
  for (const char* task : {"0", "1"}) {
    EXPECT_GE(Run("batch -q " + Path("jobs.jsonl") + " --out-dir " + Path("split") + " --tasks 2 --task-index " + task),
              0);
  }
  for (const char* name : {"a", "b"}) {
    std::string one, two;
    ASSERT_TRUE(ReadFileToString(Path(std::string("all/") + name + ".glb"), &one).ok());
    ASSERT_TRUE(ReadFileToString(Path(std::string("split/") + name + ".glb"), &two).ok()) << name;
    EXPECT_EQ(one, two) << name;
  }
  // A changed input is fitted again.
  std::string manifest;
  ASSERT_TRUE(ReadFileToString(Path("a/manifest.json"), &manifest).ok());
  Write("a/manifest.json", manifest + "\n");
  EXPECT_EQ(Run("batch " + Path("jobs.jsonl") + " --out-dir " + Path("all")), 2) << out_;
  EXPECT_NE(out_.find("a: fitted"), std::string::npos) << out_;
  // Over time: cancelled, reported for a retry, nothing written.
  EXPECT_EQ(Run("batch -q " + Path("jobs.jsonl") + " --out-dir " + Path("slow") + " --max-seconds 1e-9"), 4) << out_;
  EXPECT_EQ(status("slow", "a")["status"], "timed_out");
  EXPECT_EQ(status("slow", "a")["exit_class"], "retry");
  EXPECT_FALSE(Exists(Path("slow/a.glb")) || Exists(Path("slow/a.report.json")));
  // The summary.
  ASSERT_EQ(Run("batch-report " + Path("all")), 0) << out_;
  const nlohmann::json sum = Report("all/batch_summary.json");
  EXPECT_EQ(sum["jobs"], 4);
  EXPECT_EQ(sum["counts"]["fitted"], 1);
  EXPECT_EQ(sum["counts"]["skipped"], 1);
  EXPECT_EQ(sum["counts"]["bad_input"], 2);
  EXPECT_EQ(sum["worst"].size(), 2u);
  // Last: without three.js the --html part above did not run.
  SKINFIT_SKIP_UNLESS(ViewerAssetsAvailable(), "built without three.js: batch --html not tested");
}

// A bad job line or a corrupt status file costs that job alone: lines that
// are not JSON objects, names or manifests that are not strings, repeated
// names with or without a manifest never overwrite a good job's status; a
// corrupt status is refitted, and batch-report counts it "unreadable".
TEST_F(FitCliTest, BatchBadLinesAndCorruptStatusesCostTheirJobAlone) {
  ASSERT_EQ(Run(std::string("synth -q --rig ") + Fixture("gltf/RiggedSimple.glb") + " --clip 0 --count 6 --out " +
                Path("a")),
            0)
      << out_;
  Write("jobs.jsonl",
        "{\"name\": \"line2\", \"manifest\": \"a/manifest.json\"}\n"
        "not json\n"
        "{\"name\": 5, \"manifest\": \"a/manifest.json\"}\n"
        "[\"a\"]\n"
        "{\"name\": \"line2\"}\n"
        "{\"name\": \"line2\", \"manifest\": \"a/manifest.json\"}\n"
        "{\"name\": null, \"manifest\": 7}\n");
  auto status = [&](const std::string& name) { return Report("out/" + name + ".status.json"); };
  EXPECT_EQ(Run("batch -q " + Path("jobs.jsonl") + " --out-dir " + Path("out")), 2) << out_;
  EXPECT_EQ(status("line2")["status"], "fitted");  // not overwritten by line 2's "line2" fallback name, nor by 5, 6
  for (const char* bad : {"#line2", "#line3", "#line4", "line2#5", "line2#6", "#line7"}) {
    EXPECT_EQ(status(bad)["status"], "bad_input") << bad;
  }
  EXPECT_NE(status("line2#5")["message"].get<std::string>().find("jobs.jsonl:5: job name 'line2' is used twice"),
            std::string::npos);
  EXPECT_NE(status("#line3")["message"].get<std::string>().find("jobs.jsonl:3: 'name' must be a string"),
            std::string::npos);
  // Corrupt statuses: of the wrong types, not an object, not JSON.
  // (batch-report reads a status where it can: the first one says "fitted".)
  const std::vector<std::pair<std::string, std::string>> corrupt = {
      {"{\"input_hash\": 5, \"status\": \"fitted\"}", "fitted"},
      {"[1]", "unreadable"},
      {"{\"status\"", "unreadable"},
      {"{\"status\": 5}", "unreadable"}};
  for (const auto& [text, counted] : corrupt) {
    Write("out/line2.status.json", text);
    EXPECT_EQ(Run("batch -q " + Path("jobs.jsonl") + " --out-dir " + Path("out")), 2) << text << ": " << out_;
    EXPECT_EQ(status("line2")["status"], "fitted") << text;  // refitted: the file said nothing it could trust
    Write("out/line2.status.json", text);
    ASSERT_EQ(Run("batch-report " + Path("out")), 0) << text << ": " << out_;
    const nlohmann::json sum = Report("out/batch_summary.json");
    EXPECT_EQ(sum["counts"][counted], 1) << text;
    EXPECT_EQ(sum["counts"]["bad_input"], 6) << text;
  }
  // A status file whose fields have the wrong types: counted as what it says
  // where it can be read, no number taken from a string.
  Write("out/line2.status.json",
        "{\"name\": \"line2\", \"status\": \"fitted\", \"seconds\": \"9\", \"holdout_erms\": \"bad\"}");
  ASSERT_EQ(Run("batch-report " + Path("out")), 0) << out_;
  const nlohmann::json sum = Report("out/batch_summary.json");
  EXPECT_EQ(sum["counts"]["fitted"], 1);
  EXPECT_TRUE(sum["holdout_erms"].empty());
}

// A job whose outputs would land on its inputs (the out-dir holds the
// assets, the job is named after the rig) is refused and writes nothing.
TEST_F(FitCliTest, BatchNeverWritesOverAJobsInputs) {
  ASSERT_EQ(Run("synth -q --rig " + Fixture("gltf/RiggedSimple.glb") + " --clip 0 --count 6 --out " + Path("set")), 0);
  std::string ignored, before, after;
  testing::RunCommand("cp '" + Fixture("gltf/RiggedSimple.glb") + "' '" + Path("set/rig.glb") + "'", &ignored);
  std::string manifest;
  ASSERT_TRUE(ReadFileToString(Path("set/manifest.json"), &manifest).ok());
  nlohmann::json m = nlohmann::json::parse(manifest);
  m["rig"] = "rig.glb";
  Write("set/manifest.json", m.dump());
  Write("jobs.jsonl", "{\"name\": \"rig\", \"manifest\": \"set/manifest.json\"}\n");
  ASSERT_TRUE(ReadFileToString(Path("set/rig.glb"), &before).ok());
  EXPECT_EQ(Run("batch " + Path("jobs.jsonl") + " --out-dir " + Path("set")), 2) << out_;
  EXPECT_NE(out_.find("rig.glb: is an input of this run"), std::string::npos) << out_;
  ASSERT_TRUE(ReadFileToString(Path("set/rig.glb"), &after).ok());
  EXPECT_EQ(before, after);
  EXPECT_FALSE(Exists(Path("set/rig.report.json")));
  EXPECT_EQ(Report("set/rig.status.json")["status"], "bad_input");
}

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

// The fingerprint holds a glTF's external buffers: a changed .bin is fitted
// again, not skipped with stale outputs.
TEST_F(FitCliTest, BatchRefitsWhenAGltfBufferChanges) {
  GltfAsset asset;
  ASSERT_TRUE(ReadGltf(Fixture("gltf/SimpleSkin.gltf"), &asset, nullptr).ok());
  const std::vector<unsigned char>& bytes = asset.source->model.buffers[0].data;
  std::filesystem::create_directories(Path("rig"));
  std::ofstream(Path("rig/buf0.bin"), std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  std::string text;
  ASSERT_TRUE(ReadFileToString(Fixture("gltf/SimpleSkin.gltf"), &text).ok());
  nlohmann::json j = nlohmann::json::parse(text);
  j["buffers"][0]["uri"] = "buf0.bin";
  Write("rig/simple.gltf", j.dump());
  ASSERT_EQ(Run("synth -q --rig " + Path("rig/simple.gltf") + " --random 8 --out " + Path("set")), 0) << out_;
  Write("jobs.jsonl", "{\"name\": \"s\", \"manifest\": \"set/manifest.json\", \"options\": {\"smooth\": 0}}\n");
  ASSERT_EQ(Run("batch -q " + Path("jobs.jsonl") + " --out-dir " + Path("out")), 0) << out_;
  const std::string hash = Report("out/s.status.json")["input_hash"];
  ASSERT_EQ(Run("batch " + Path("jobs.jsonl") + " --out-dir " + Path("out")), 0) << out_;
  EXPECT_NE(out_.find("s: skipped"), std::string::npos) << out_;
  // One byte of the buffer's padding-free tail changed (a weight of the last vertex).
  std::vector<unsigned char> edited = bytes;
  edited[edited.size() - 1] ^= 0x01;
  std::ofstream(Path("rig/buf0.bin"), std::ios::binary).write(reinterpret_cast<const char*>(edited.data()), edited.size());
  Run("batch " + Path("jobs.jsonl") + " --out-dir " + Path("out"));
  EXPECT_EQ(out_.find("s: skipped"), std::string::npos) << out_;
  EXPECT_NE(Report("out/s.status.json")["input_hash"].get<std::string>(), hash);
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

// DQS-made examples: a helper lowers the held-out error of the LBS fit.
TEST_F(FitCliTest, HelpersLowerTheErrorOnDqsExamples) {
  for (const std::string& rig : {std::string("gltf/CesiumMan.glb --clip 0"), std::string("gltf/Fox.glb --clip Run")}) {
    ASSERT_EQ(Run("synth -q --rig " + Fixture(rig) + " --count 30 --deform dqs --out " + Path("set")), 0) << out_;
    ASSERT_EQ(Run("fit -q " + Path("set/manifest.json") + " --out " + Path("a.glb") + " --report " + Path("a.json")),
              0);
    ASSERT_EQ(Run("fit -q " + Path("set/manifest.json") + " --helpers 1 --out " + Path("b.glb") + " --report " +
                  Path("b.json")),
              0);
    const double without = HeldErms(Report("a.json")), with = HeldErms(Report("b.json"));
    EXPECT_LT(with, without) << rig;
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
      EXPECT_LT(mwe, lbs) << "DQS-made";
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

// skinfit bind: a glTF rig rebound (valid file, weights that sum to one), and
// a BVH skeleton with an OBJ of small triangles at the middle of each bone:
// each triangle follows the joint whose bone it sits on.
TEST_F(FitCliTest, BindWritesASkinnedGltf) {
  ASSERT_EQ(Run("bind --rig " + Fixture("gltf/CesiumMan.glb") + " --out " + Path("bound.glb") + " --report " +
                Path("bind.json")),
            0)
      << out_;
  EXPECT_NE(out_.find("skinfit bind: 3273 vertices (2338 after welding"), std::string::npos) << out_;
  GltfAsset bound;
  ASSERT_TRUE(ReadGltf(Path("bound.glb"), &bound, nullptr).ok());
  const SkinWeights& w = bound.skinned_meshes[0].rig.weights;
  EXPECT_EQ(bound.skinned_meshes[0].weight_stats.rows_rescaled, 0);  // the file's rows already sum to one
  EXPECT_EQ(w.vertex_count(), 3273);
  EXPECT_EQ(Report("bind.json")["summary"]["welded_vertices"], 2338);
  if (testing::HaveGltfValidator()) {
    std::string out;
    EXPECT_EQ(testing::ValidateGltf({Path("bound.glb")}, &out), 0) << out;
  }
  Bvh bvh;
  ASSERT_TRUE(ReadBvh(Fixture("bvh/bvhpython_test_mocapbank.bvh"), &bvh, nullptr).ok());
  const Skeleton& sk = bvh.skeleton;
  std::vector<Eigen::Affine3d> g;
  ComputeGlobalTransforms(sk, RestPose(sk), &g);
  std::vector<Eigen::Vector3d> points;
  std::vector<std::string> owner;
  for (int j = 0; j < sk.size(); ++j) {
    const int p = sk.parents[j];
    if (p < 0 || (g[j].translation() - g[p].translation()).norm() < 1) continue;
    const Eigen::Vector3d mid = 0.5 * (g[p].translation() + g[j].translation());
    const Eigen::Vector3d axis = (g[j].translation() - g[p].translation()).normalized();
    const Eigen::Vector3d u = axis.unitOrthogonal(), v = axis.cross(u);
    for (const Eigen::Vector3d& d : {u, v, Eigen::Vector3d(-u)}) points.push_back(mid + 0.05 * d);
    owner.push_back(sk.names[p]);
  }
  Eigen::Matrix3Xd rest(3, points.size());
  Eigen::Matrix3Xi tris(3, points.size() / 3);
  for (size_t i = 0; i < points.size(); ++i) rest.col(i) = points[i];
  for (int f = 0; f < tris.cols(); ++f) tris.col(f) << 3 * f, 3 * f + 1, 3 * f + 2;
  ASSERT_TRUE(WriteObj(Path("rest.obj"), rest, Eigen::Matrix3Xd(3, 0), tris, 17).ok());
  ASSERT_EQ(Run("bind -q --skeleton " + Fixture("bvh/bvhpython_test_mocapbank.bvh") + " --rest " + Path("rest.obj") +
                " -k 2 --out " + Path("bvh.glb")),
            0)
      << out_;
  GltfAsset from_bvh;
  ASSERT_TRUE(ReadGltf(Path("bvh.glb"), &from_bvh, nullptr).ok());
  const Rig& rig = from_bvh.skinned_meshes[0].rig;
  ASSERT_EQ(rig.mesh.vertex_count(), static_cast<int>(points.size()));
  int right = 0;
  for (int v = 0; v < rig.mesh.vertex_count(); ++v)
    right += rig.skeleton.names[rig.weights.joints(0, v)] == owner[v / 3];
  EXPECT_EQ(right, rig.mesh.vertex_count());
  // Usage and input errors write nothing.
  EXPECT_EQ(Run("bind --out " + Path("x.glb")), 1);
  EXPECT_EQ(Run("bind --rig " + Fixture("gltf/CesiumMan.glb") + " -k 9 --out " + Path("x.glb")), 1);
  EXPECT_NE(out_.find("--max-influences must be an integer from 1 to 8, got 9"), std::string::npos) << out_;
  EXPECT_EQ(Run("bind --rig " + Path("missing.glb") + " --out " + Path("x.glb")), 2);
  EXPECT_FALSE(Exists(Path("x.glb")));
  // Last: a missing validator skips the test visibly after its other checks.
  SKINFIT_SKIP_UNLESS(testing::HaveGltfValidator(), "glTF-Validator not configured: the outputs were not validated");
}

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

// A fit killed at any point leaves either the old output or the complete new
// one (outputs are written to a temporary name and renamed).
TEST_F(FitCliTest, AKilledFitLeavesTheOldFileOrTheNewOne) {
  ASSERT_EQ(Run("synth -q --rig " + Fixture("gltf/CesiumMan.glb") + " --clip 0 --count 30 --out " + Path("set")), 0);
  ASSERT_EQ(Run("fit -q " + Path("set/manifest.json") + " -k 2 --out " + Path("out.glb")), 0);
  std::string old_bytes, bytes;
  ASSERT_TRUE(ReadFileToString(Path("out.glb"), &old_bytes).ok());
  auto temporaries = [&]() {
    int n = 0;
    for (const auto& e : std::filesystem::directory_iterator(Path("")))
      n += e.path().filename().string().rfind(".out.glb.tmp.", 0) == 0;
    return n;
  };
  int saw_old = 0, saw_new = 0;
  int i = 0;
  for (int delay_ms : {5, 20, 50, 100, 150, 200, 300, 400, 600, 900, 10, 40, 120, 250, 500, 800}) {
    // SIGKILL and SIGTERM in turn; a run killed by SIGTERM removes its own
    // temporary file.
    const std::string signal = i++ % 2 ? "-TERM" : "-KILL";
    std::string ignored;
    testing::RunCommand("(" + std::string(SKINFIT_BINARY) + " fit -q " + Path("set/manifest.json") + " --out " +
                            Path("out.glb") + " & pid=$!; sleep " + std::to_string(delay_ms / 1000.0) + "; kill " +
                            signal + " $pid; wait $pid) 2>/dev/null",
                        &ignored);
    if (signal == "-TERM") {
      EXPECT_EQ(temporaries(), 0) << delay_ms;
    }
    ASSERT_TRUE(ReadFileToString(Path("out.glb"), &bytes).ok()) << delay_ms;
    if (bytes == old_bytes) {
      ++saw_old;
      continue;
    }
    GltfAsset asset;
    ASSERT_TRUE(ParseGltf(bytes, "out.glb", ".", &asset, nullptr).ok()) << "a partial file after " << delay_ms << " ms";
    EXPECT_EQ(asset.skinned_meshes[0].rig.weights.max_influences(), 4);  // the new fit (K = 4)
    ++saw_new;
    old_bytes = bytes;
  }
  RecordProperty("old_new", std::to_string(saw_old) + "/" + std::to_string(saw_new));
  // Whatever SIGKILL left behind, the next fit writing the same file removes.
  ASSERT_EQ(Run("fit -q " + Path("set/manifest.json") + " -k 2 --out " + Path("out.glb")), 0);
  EXPECT_EQ(temporaries(), 0);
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
      EXPECT_GT(fitted, 1.1 * input);  // measured 0.765 vs 0.605
    }
  }
}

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
