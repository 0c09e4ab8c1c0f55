// Targets in the DCC's own vertex order (issue: studio files you can trust):
// an FBX rig fitted to OBJ targets whose vertex i is the file's control
// point i (Blender's FBX importer's posed meshes, fixtures/reference), the
// same targets shuffled refused, and the probe's defects as commands (FBX
// output reported as read back, a batch job's lock, the time limit reaching
// the FBX parser).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <random>

#include "io/batch_files.h"
#include "io/input_files.h"
#include "tests/cli/cli_fixture.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

using testing::Fixture;

class DccOrderTest : public CliTest {
 protected:
  // OBJ targets of Blender's posed RiggedSimple (its FBX importer, Blender's
  // vertex order = the FBX's control points), `perm` applied to the vertex
  // order when not empty; a manifest on the FBX rig with every 4th held out.
  std::string Manifest(const std::vector<int>& perm) {
    std::string text;
    EXPECT_TRUE(ReadFileToString(Fixture("reference/blender_RiggedSimple_fbx.json"), &text).ok());
    const nlohmann::json ref = nlohmann::json::parse(text);
    nlohmann::json m = {{"skinfit_examples", 1},
                        {"rig", Fixture("fbx/RiggedSimple.fbx")},
                        {"holdout", {{"every", 4}}},
                        {"examples", nlohmann::json::array()}};
    int i = 0;
    for (const auto& s : ref["samples"]) {
      const std::vector<double> p = s["positions"].get<std::vector<double>>();
      const std::string name = "f" + std::to_string(i++);
      std::ofstream obj(Path(name + ".obj"));
      obj.precision(9);
      const int n = static_cast<int>(p.size() / 3);
      for (int v = 0; v < n; ++v) {
        const int from = perm.empty() ? v : perm[v];
        obj << "v " << p[3 * from] << " " << p[3 * from + 1] << " " << p[3 * from + 2] << "\n";
      }
      m["examples"].push_back({{"name", name}, {"clip", 0}, {"time", s["t"]}, {"target", Path(name + ".obj")}});
    }
    std::ofstream(Path("manifest.json")) << m.dump(1);
    return Path("manifest.json");
  }
};

TEST_F(DccOrderTest, FbxRigFitsTheDccsOwnOrderAndRefusesAShuffle) {
  ASSERT_EQ(Run("fit '" + Manifest({}) + "' --out '" + Path("fitted.glb") + "' --report '" + Path("r.json") + "' -q"),
            0)
      << out_;
  std::string text;
  ASSERT_TRUE(ReadFileToString(Path("r.json"), &text).ok());
  const nlohmann::json r = nlohmann::json::parse(text);
  // Blender's importer plays the file's own weights: LBS targets of the
  // rig's own skin, fitted to within float rounding.
  EXPECT_LT(r["fitted"]["holdout"]["erms"].get<double>(), 0.01) << r["fitted"]["holdout"].dump();  // 1e-5 of the diagonal
  // The fitted glTF keeps each vertex's control point: eval of the same
  // targets on it agrees.
  EXPECT_EQ(Run("eval '" + Path("manifest.json") + "' --rig '" + Path("fitted.glb") + "' -q"), 0) << out_;
  std::vector<int> perm(96);
  std::iota(perm.begin(), perm.end(), 0);
  std::mt19937 rng(3);
  std::shuffle(perm.begin(), perm.end(), rng);
  EXPECT_EQ(Run("fit '" + Manifest(perm) + "' --out '" + Path("shuffled.glb") + "' -q"), 2);
  EXPECT_NE(out_.find("example 'f0': target " + Path("f0.obj") + " is not the rig's mesh vertex for vertex"),
            std::string::npos)
      << out_;
  EXPECT_NE(out_.find("another order"), std::string::npos) << out_;
  EXPECT_NE(out_.find("target_rest"), std::string::npos) << out_;
  EXPECT_FALSE(std::ifstream(Path("shuffled.glb")).good());
}

TEST_F(DccOrderTest, DecomposeOfAnEmptyOrDegenerateRestIsBadInput) {
  struct Case {
    std::string rest;
    std::string message;
  };
  Write("empty.obj", "# nothing\n");
  Write("one.obj", "v 1 2 3\n");
  Write("same.obj", "v 1 2 3\nv 1 2 3\nv 1 2 3\nf 1 2 3\n");
  Write("huge.obj", "v 0 0 0\nv 1e150 0 0\nv 0 1e150 0\nf 1 2 3\n");
  Write("tiny.obj", "v 0 0 0\nv 1e-300 0 0\nv 0 1e-300 0\nf 1 2 3\n");
  // A (0, 3) float64 .npy.
  std::string header = "{'descr': '<f8', 'fortran_order': False, 'shape': (0, 3), }";
  while ((10 + header.size() + 1) % 64) header += ' ';
  header += '\n';
  std::string npy = std::string("\x93NUMPY\x01\x00", 8);
  npy.push_back(static_cast<char>(header.size() & 0xff));
  npy.push_back(static_cast<char>(header.size() >> 8));
  Write("empty.npy", npy + header);
  const std::vector<Case> cases = {{"empty.obj", "has no vertices"},
                                   {"empty.npy", "has no vertices"},
                                   {"one.obj", "the mesh is one vertex"},
                                   {"same.obj", "all 3 vertices are at one point"},
                                   {"huge.obj", "coordinates beyond 1e12"},
                                   {"tiny.obj", "below 1e-9"}};
  for (const Case& c : cases) {
    const nlohmann::json q = {{"skinfit_sequence", 1},
                              {"rest", Path(c.rest)},
                              {"fps", 24},
                              {"frames", {{{"name", "a"}, {"target", Path(c.rest)}}}}};
    std::ofstream(Path("seq.json")) << q.dump();
    EXPECT_EQ(Run("decompose '" + Path("seq.json") + "' --bones 2 --out '" + Path("out.glb") + "' -q"), 2) << c.rest;
    EXPECT_NE(out_.find(c.message), std::string::npos) << c.rest << ": " << out_;
    EXPECT_NE(out_.find(Path(c.rest)), std::string::npos) << out_;
    EXPECT_FALSE(std::ifstream(Path("out.glb")).good());
  }
}

TEST_F(DccOrderTest, DecomposeRefusesNegativeRestartsAndAnEmptyBoneCount) {
  const nlohmann::json q = {{"skinfit_sequence", 1}, {"rest", Fixture("gltf/RiggedSimple.glb")}, {"fps", 24},
                            {"frames", {{{"name", "a"}, {"target", Fixture("gltf/RiggedSimple.glb")}}}}};
  std::ofstream(Path("seq.json")) << q.dump();
  EXPECT_EQ(Run("decompose '" + Path("seq.json") + "' --bones 2 --restarts -1 --out '" + Path("out.glb") + "' -q"), 1);
  EXPECT_NE(out_.find("--restarts must be an integer from 0 to 1000, got -1"), std::string::npos) << out_;
  EXPECT_EQ(Run("decompose '" + Path("seq.json") + "' --bones '' --out '" + Path("out.glb") + "' -q"), 1);
  EXPECT_NE(out_.find("--bones"), std::string::npos) << out_;
  EXPECT_FALSE(std::ifstream(Path("out.glb")).good());
}

// `fit --out X.fbx` reports the FBX as read back: `eval` of the written
// file (an independent read: the FBX reader, the poses resampled onto the
// file's skeleton) gives the report's numbers, which are not the glTF's
// (FBX holds its transforms to float precision through the reader).
TEST_F(DccOrderTest, FbxOutputIsReportedAsReadBack) {
  ASSERT_EQ(Run("synth -q --rig " + Fixture("gltf/CesiumMan.glb") + " --clip 0 --count 12 --out " + Path("set")), 0)
      << out_;
  auto report = [&](const std::string& name) {
    std::string text;
    EXPECT_TRUE(ReadFileToString(Path(name), &text).ok()) << name;
    return nlohmann::json::parse(text)["fitted"];
  };
  for (const char* out : {"fit.fbx", "fit.glb"}) {
    ASSERT_EQ(Run("fit -q " + Path("set/manifest.json") + " --out " + Path(out) + " --report " + Path(out) + ".json"), 0)
        << out_;
    ASSERT_EQ(Run("eval -q " + Path("set/manifest.json") + " --rig " + Path(out) + " --report " + Path(out) + ".eval.json"),
              0)
        << out_;
    for (const char* set : {"training", "holdout"}) {
      const double fitted = report(std::string(out) + ".json")[set]["erms"].get<double>();
      const double evaluated = report(std::string(out) + ".eval.json")[set]["erms"].get<double>();
      EXPECT_NEAR(fitted, evaluated, 1e-9 * evaluated) << out << " " << set;
    }
  }
  // CesiumMan's LBS examples fit to float rounding: the FBX's rounding is
  // the larger (1.5e-5 against 7e-7 measured), and the report shows it.
  EXPECT_GT(report("fit.fbx.json")["training"]["erms"].get<double>(),
            5 * report("fit.glb.json")["training"]["erms"].get<double>());
}

// Two batch tasks given one job fit it once: the second finds its lock
// held, moves on and writes nothing of it; with the lock free it fits.
TEST_F(DccOrderTest, ABatchJobWhoseLockIsHeldIsLeftToItsHolder) {
  ASSERT_EQ(Run("synth -q --rig " + Fixture("gltf/RiggedSimple.glb") + " --clip 0 --count 6 --out " + Path("a")), 0)
      << out_;
  Write("jobs.jsonl", "{\"name\": \"a\", \"manifest\": \"a/manifest.json\"}\n");
  ASSERT_EQ(Run("batch -q " + Path("jobs.jsonl") + " --out-dir " + Path("out") + " --max-seconds 600"), 0) << out_;
  std::filesystem::remove(Path("out/a.status.json"));
  std::filesystem::remove(Path("out/a.glb"));
  {
    JobLock other_task;
    bool busy = true;
    ASSERT_TRUE(other_task.TryAcquire(Path("out/a.lock"), &busy).ok());
    ASSERT_FALSE(busy);
    EXPECT_EQ(Run("batch " + Path("jobs.jsonl") + " --out-dir " + Path("out")), 0) << out_;
    EXPECT_NE(out_.find("a: busy (another task holds " + Path("out/a.lock") + " and fits this job)"),
              std::string::npos)
        << out_;
    EXPECT_FALSE(Exists(Path("out/a.glb")) || Exists(Path("out/a.status.json")));
  }
  EXPECT_EQ(Run("batch " + Path("jobs.jsonl") + " --out-dir " + Path("out")), 0) << out_;
  EXPECT_NE(out_.find("a: fitted"), std::string::npos) << out_;
  EXPECT_TRUE(Exists(Path("out/a.glb")));
}

// batch --max-seconds with an FBX rig: the limit reaches the parser's child
// process; the job is timed_out (retry), not bad input.
TEST_F(DccOrderTest, BatchTimeLimitReachesTheFbxParser) {
  Manifest({});
  Write("jobs.jsonl", "{\"name\": \"f\", \"manifest\": \"" + Path("manifest.json") + "\"}\n");
  EXPECT_EQ(Run("batch -q " + Path("jobs.jsonl") + " --out-dir " + Path("out") + " --max-seconds 1e-9"), 4) << out_;
  std::string text;
  ASSERT_TRUE(ReadFileToString(Path("out/f.status.json"), &text).ok());
  const nlohmann::json st = nlohmann::json::parse(text);
  EXPECT_EQ(st["status"], "timed_out") << text;
  EXPECT_EQ(st["exit_class"], "retry");
  EXPECT_FALSE(Exists(Path("out/f.glb")));
}

}  // namespace
}  // namespace skinfit
