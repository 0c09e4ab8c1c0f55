// Helpers shared by the test suites.
#ifndef SKINFIT_TESTS_TEST_UTIL_H_
#define SKINFIT_TESTS_TEST_UTIL_H_

#include <sys/wait.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "io/rig_reader.h"
#include "model/skeleton.h"

namespace skinfit {
namespace testing {

// "1.23e-07": a number for RecordProperty.
inline std::string Sci(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", x);
  return buf;
}

inline std::string Fixture(const std::string& relative) { return std::string(SKINFIT_FIXTURES_DIR) + "/" + relative; }

// A fixture's rig as the jobs take it, named by its path under fixtures/
// (as their messages then name it).
inline RigSource FixtureRig(const std::string& relative) {
  RigSource source;
  const Status s = source.Read(Fixture(relative), "", ExternalUris::kInsideAssetFolder, nullptr);
  if (!s.ok()) std::fprintf(stderr, "%s\n", s.message().c_str());
  source.path = relative;
  return source;
}

// Largest distance between corresponding columns, ignoring columns where
// either side has a NaN.
inline double MaxDistance(const Eigen::Matrix3Xd& a, const Eigen::Matrix3Xd& b) {
  double worst = 0;
  for (int i = 0; i < a.cols(); ++i) {
    if (!a.col(i).allFinite() || !b.col(i).allFinite()) continue;
    worst = std::max(worst, (a.col(i) - b.col(i)).norm());
  }
  return worst;
}

inline Eigen::Quaterniond RandomRotation(std::mt19937* rng) {
  std::normal_distribution<double> n(0, 1);
  Eigen::Quaterniond q(n(*rng), n(*rng), n(*rng), n(*rng));
  return q.normalized();
}

// A chain of `n` joints along +x, one unit apart, with bind matrices equal to
// the inverse rest world transforms.
inline Skeleton MakeChain(int n) {
  Skeleton s;
  for (int j = 0; j < n; ++j) {
    Trs t;
    if (j > 0) t.translation = Eigen::Vector3d(1, 0, 0);
    s.AddJoint("j" + std::to_string(j), j - 1, t);
  }
  Eigen::Affine3d g = Eigen::Affine3d::Identity();
  for (int j = 0; j < n; ++j) {
    g = g * s.rest[j].ToAffine();
    s.inverse_bind[j] = g.inverse();
  }
  return s;
}

// Runs a shell command; returns its exit status and, in *output, what it
// printed on stdout and stderr.
inline int RunCommand(const std::string& command, std::string* output) {
  output->clear();
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return -1;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) output->append(buf, n);
  const int status = pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Whether every optional tool must be there (SKINFIT_REQUIRE_TOOLS=1 when
// the tests were configured: CI).
inline bool ToolsRequired() { return SKINFIT_REQUIRE_TOOLS; }

// In a test: when `present` is false, skip visibly (gtest reports it
// skipped), or fail where every tool is required. A test that checked other
// things first keeps their failures either way.
#define SKINFIT_SKIP_UNLESS(present, what)                                                     \
  do {                                                                                         \
    if (!(present)) {                                                                          \
      if (::skinfit::testing::ToolsRequired()) FAIL() << (what) << " (required: CI)";           \
      GTEST_SKIP() << (what);                                                                  \
    }                                                                                          \
  } while (0)

// Whether the glTF-Validator is configured for the tests.
inline bool HaveGltfValidator() {
  return std::string(SKINFIT_NODE).size() > 0 && std::string(SKINFIT_NODE).find("NOTFOUND") == std::string::npos &&
         std::string(SKINFIT_VALIDATOR_MODULES).size() > 0;
}

// Runs the validator on the files; returns its exit status (0: no errors).
inline int ValidateGltf(const std::vector<std::string>& files, std::string* output) {
  std::string cmd = std::string(SKINFIT_NODE) + " " + SKINFIT_VALIDATOR_SCRIPT + " " + SKINFIT_VALIDATOR_MODULES;
  for (const std::string& f : files) cmd += " '" + f + "'";
  return RunCommand(cmd, output);
}

// Whether three.js is installed next to the validator (SKINFIT_VALIDATOR_MODULES/three).
inline bool HaveThree() {
  if (!HaveGltfValidator()) return false;
  std::string out;
  return RunCommand("test -d '" + std::string(SKINFIT_VALIDATOR_MODULES) + "/three'", &out) == 0;
}

// Runs tools/reference/three_skin.mjs, the three.js client that made the
// reference files (copied next to node_modules so that it finds three), with
// the given arguments.
inline int RunThreeSkin(const std::string& args, std::string* output) {
  const std::string dir = std::string(SKINFIT_VALIDATOR_MODULES) + "/..";
  std::string ignored;
  RunCommand("cp '" + std::string(SKINFIT_THREE_SKIN_SCRIPT) + "' '" + dir + "/three_skin.mjs'", &ignored);
  return RunCommand(std::string(SKINFIT_NODE) + " '" + dir + "/three_skin.mjs' " + args, output);
}

}  // namespace testing
}  // namespace skinfit

#endif  // SKINFIT_TESTS_TEST_UTIL_H_
