// skinfit batch and batch-report through the command line: a job list
// fitted in process, failures costing their job alone, reruns skipping what
// is done, tasks splitting the list writing the bytes one task writes, the
// time limit, the HTML pages and index; bad job lines and corrupt status
// files; a job never writing over its own inputs; the fingerprint holding a
// glTF's external buffers.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "io/gltf_internal.h"
#include "io/gltf_reader.h"
#include "io/input_files.h"
#include "pipeline/viewer_assets.h"
#include "tests/cli/cli_fixture.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

using testing::Fixture;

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

}  // namespace
}  // namespace skinfit
