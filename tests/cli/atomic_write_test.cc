// Atomic writes through the command line: a fit killed at any point
// (SIGKILL or SIGTERM) leaves the old output or the complete new one, never
// a partial file, and the temporary files it leaves are removed.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "io/gltf_reader.h"
#include "io/input_files.h"
#include "tests/cli/cli_fixture.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

using testing::Fixture;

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

}  // namespace
}  // namespace skinfit
