// Runs the skinfit binary in a fresh folder per test (CliTest), and the
// fit-specific helpers the command files share (FitCliTest: batch_test.cc,
// eval_test.cc, bind_test.cc, synth_test.cc, fit_test.cc,
// fit_inputs_test.cc, three_playback_test.cc, atomic_write_test.cc).
#ifndef SKINFIT_TESTS_CLI_CLI_FIXTURE_H_
#define SKINFIT_TESTS_CLI_CLI_FIXTURE_H_

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "io/input_files.h"
#include "io/reference_json.h"
#include "model/mesh.h"
#include "tests/test_util.h"

namespace skinfit {

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::testing::TempDir() + "/skinfit_cli_" + std::to_string(getpid()) + "_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::string ignored;
    testing::RunCommand("rm -rf '" + dir_ + "' && mkdir -p '" + dir_ + "'", &ignored);
  }
  void TearDown() override {
    std::string ignored;
    testing::RunCommand("rm -rf '" + dir_ + "'", &ignored);
  }

 public:
  int Run(const std::string& args) { return testing::RunCommand(std::string(SKINFIT_BINARY) + " " + args, &out_); }
  std::string Path(const std::string& name) const { return dir_ + "/" + name; }
  static bool Exists(const std::string& path) { return std::ifstream(path).good(); }
  void Write(const std::string& name, const std::string& text) { std::ofstream(Path(name), std::ios::binary) << text; }

  // three.js (not knowing skinfit) against `skinfit pose` on `clip` of the
  // glTF `rig`, at the key times pose samples (every `step`-th): the largest
  // distance of a vertex, relative to the posed mesh's bounding-box diagonal.
  // A negative value after a failure (the failure recorded).
  double ThreeAgainstSkinfit(const std::string& rig, const std::string& clip, int step = 1) {
    if (Run("pose -q --rig '" + rig + "' --clip " + clip + " --out " + Path("ours.json")) != 0) {
      ADD_FAILURE() << out_;
      return -1;
    }
    std::string text;
    std::vector<PosedSample> all, ours, three;
    if (!ReadFileToString(Path("ours.json"), &text).ok() || !ParseSkinSamplesJson(text, "ours", &all).ok()) {
      ADD_FAILURE() << "ours.json";
      return -1;
    }
    std::string times;
    for (size_t i = 0; i < all.size(); i += step) {
      ours.push_back(all[i]);
      char buf[64];
      std::snprintf(buf, sizeof buf, "%s%.17g", times.empty() ? "" : ",", all[i].t);
      times += buf;
    }
    std::string output;
    if (testing::RunThreeSkin("'" + rig + "' --clip " + clip + " --times " + times + " --out '" + Path("three.json") +
                                  "'",
                              &output) != 0 ||
        !ReadFileToString(Path("three.json"), &text).ok() || !ParseSkinSamplesJson(text, "three", &three).ok() ||
        three.size() != ours.size()) {
      ADD_FAILURE() << output;
      return -1;
    }
    double worst = 0;
    for (size_t i = 0; i < ours.size(); ++i) {
      const double diag = BoundingBoxDiagonal(three[i].meshes[0].positions);
      worst = std::max(worst, testing::MaxDistance(ours[i].meshes[0].positions, three[i].meshes[0].positions) / diag);
    }
    return worst;
  }

  std::string dir_, out_;
};

// synth, fit and their JSON reports (the tests of fit and of the commands
// around it).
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

}  // namespace skinfit

#endif  // SKINFIT_TESTS_CLI_CLI_FIXTURE_H_
