// Targets in the DCC's own vertex order (issue: studio files you can trust):
// an FBX rig fitted to OBJ targets whose vertex i is the file's control
// point i (Blender's FBX importer's posed meshes, fixtures/reference), the
// same targets shuffled refused, and the probe's defects as commands.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <random>

#include "io/text_util.h"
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
  EXPECT_NE(out_.find("restarts is -1; it must be 0 to 1000"), std::string::npos) << out_;
  EXPECT_EQ(Run("decompose '" + Path("seq.json") + "' --bones '' --out '" + Path("out.glb") + "' -q"), 1);
  EXPECT_NE(out_.find("--bones"), std::string::npos) << out_;
  EXPECT_FALSE(std::ifstream(Path("out.glb")).good());
}

}  // namespace
}  // namespace skinfit
