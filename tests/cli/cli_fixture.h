// Runs the skinfit binary in a fresh folder per test.
#ifndef SKINFIT_TESTS_CLI_CLI_FIXTURE_H_
#define SKINFIT_TESTS_CLI_CLI_FIXTURE_H_

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "io/reference_json.h"
#include "io/text_util.h"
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

}  // namespace skinfit

#endif  // SKINFIT_TESTS_CLI_CLI_FIXTURE_H_
