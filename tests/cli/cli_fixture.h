// Runs the skinfit binary in a fresh folder per test.
#ifndef SKINFIT_TESTS_CLI_CLI_FIXTURE_H_
#define SKINFIT_TESTS_CLI_CLI_FIXTURE_H_

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <string>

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

  std::string dir_, out_;
};

}  // namespace skinfit

#endif  // SKINFIT_TESTS_CLI_CLI_FIXTURE_H_
