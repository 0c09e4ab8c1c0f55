// The CLI contract: exit codes, messages and outputs of `skinfit`, run as a
// separate process.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "io/input_files.h"
#include "io/obj_io.h"
#include "io/reference_json.h"
#include "tests/cli/cli_fixture.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

using testing::Fixture;

TEST_F(CliTest, InspectSummarizesEachKindOfFile) {
  ASSERT_EQ(Run("inspect " + Fixture("gltf/CesiumMan.glb")), 0) << out_;
  EXPECT_NE(out_.find("3273 vertices"), std::string::npos) << out_;
  EXPECT_NE(out_.find("joints: 19 in the skin"), std::string::npos) << out_;
  EXPECT_NE(out_.find("warning: "), std::string::npos);  // unnormalized weights
  ASSERT_EQ(Run("inspect --quiet " + Fixture("gltf/Fox.glb")), 0) << out_;
  EXPECT_NE(out_.find("animation 2 'Run'"), std::string::npos) << out_;
  ASSERT_EQ(Run("inspect " + Fixture("bvh/bvhpython_test_mocapbank.bvh")), 0) << out_;
  EXPECT_NE(out_.find("19 joints + 5 end sites"), std::string::npos) << out_;
  EXPECT_NE(out_.find("455 frames"), std::string::npos) << out_;
  ASSERT_EQ(Run("inspect --json --quiet " + Fixture("gltf/RiggedFigure.glb")), 0) << out_;
  const nlohmann::json j = nlohmann::json::parse(out_);
  EXPECT_EQ(j["skinned_meshes"][0]["vertices"], 370);
  EXPECT_NEAR(j["skinned_meshes"][0]["weight_sum_min"].get<double>(), 0.200, 1e-3);
}

TEST_F(CliTest, PoseMatchesTheThreeJsReference) {
  std::string text;
  ASSERT_TRUE(ReadFileToString(Fixture("reference/three_CesiumMan_mid.json"), &text).ok());
  std::vector<PosedSample> ref;
  ASSERT_TRUE(ParseSkinSamplesJson(text, "ref", &ref).ok());
  std::string times;
  for (const PosedSample& s : ref) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%s%.17g", times.empty() ? "" : ",", s.t);
    times += buf;
  }
  ASSERT_EQ(Run("pose -q --rig " + Fixture("gltf/CesiumMan.glb") + " --clip 0 --times " + times + " --out " +
                Path("pose.json")),
            0)
      << out_;
  ASSERT_TRUE(ReadFileToString(Path("pose.json"), &text).ok());
  std::vector<PosedSample> ours;
  ASSERT_TRUE(ParseSkinSamplesJson(text, "ours", &ours).ok());
  ASSERT_EQ(ours.size(), ref.size());
  for (size_t i = 0; i < ref.size(); ++i) {
    ASSERT_EQ(ours[i].meshes.size(), 1u);
    EXPECT_EQ(ours[i].meshes[0].gltf_node, ref[i].meshes[0].gltf_node);
    const double diag = BoundingBoxDiagonal(ref[i].meshes[0].positions);
    EXPECT_LT(testing::MaxDistance(ours[i].meshes[0].positions, ref[i].meshes[0].positions), 2e-6 * diag);
  }
}

TEST_F(CliTest, PoseBvhMatchesTheBlenderReference) {
  ASSERT_EQ(Run("pose -q --rig " + Fixture("bvh/pymo_AV_8Walk_Meredith_HVHA_Rep1.bvh") + " --frames 0:119 --out " +
                Path("joints.json")),
            0)
      << out_;
  std::string text;
  std::vector<JointInfo> ja, jb;
  std::vector<JointFrame> fa, fb;
  ASSERT_TRUE(ReadFileToString(Path("joints.json"), &text).ok());
  ASSERT_TRUE(ParseJointFramesJson(text, "ours", &ja, &fa).ok());
  ASSERT_TRUE(ReadFileToString(Fixture("reference/blender_bvh_pymo_AV_8Walk_Meredith_HVHA_Rep1.json"), &text).ok());
  ASSERT_TRUE(ParseJointFramesJson(text, "ref", &jb, &fb).ok());
  ASSERT_EQ(fa.size(), 120u);
  ASSERT_EQ(ja.size(), jb.size());
  double worst = 0;
  Eigen::Matrix3Xd all(3, 0);
  for (size_t f = 0; f < fa.size(); ++f) {
    worst = std::max(worst, testing::MaxDistance(fa[f].positions, fb[f].positions));
    all.conservativeResize(3, all.cols() + fb[f].positions.cols());
    all.rightCols(fb[f].positions.cols()) = fb[f].positions;
  }
  EXPECT_LT(worst, 1e-6 * BoundingBoxDiagonal(all));
}

TEST_F(CliTest, PoseWritesAnObjForOneTime) {
  ASSERT_EQ(Run("pose -q --rig " + Fixture("gltf/Fox.glb") + " --clip Walk --times 0.3 --out " + Path("fox.obj")), 0)
      << out_;
  Mesh mesh;
  ASSERT_TRUE(ReadObj(Path("fox.obj"), &mesh, nullptr).ok());
  EXPECT_EQ(mesh.vertex_count(), 1728);
  EXPECT_EQ(mesh.triangles.cols(), 576);
  // Two times cannot go into one OBJ: a usage error, and nothing written.
  EXPECT_EQ(Run("pose --rig " + Fixture("gltf/Fox.glb") + " --times 0.1,0.2 --out " + Path("two.obj")), 1);
  EXPECT_FALSE(Exists(Path("two.obj")));
}

TEST_F(CliTest, UsageErrorsExitWith1) {
  EXPECT_EQ(Run(""), 1);
  EXPECT_EQ(Run("frobnicate"), 1);
  EXPECT_EQ(Run("pose --rig " + Fixture("gltf/Fox.glb")), 1);  // no --out
  EXPECT_EQ(Run("pose --rig " + Fixture("gltf/Fox.glb") + " --out " + Path("x.txt")), 1);
  EXPECT_NE(out_.find("error: --out must end in .json or .obj"), std::string::npos) << out_;
  EXPECT_EQ(Run("pose --rig " + Fixture("bvh/bvhpython_test_freebvh.bvh") + " --times 1 --out " + Path("x.json")), 1);
  EXPECT_EQ(Run("pose --rig " + Fixture("gltf/Fox.glb") + " --times 1,x --out " + Path("x.json")), 1);
  EXPECT_EQ(Run("pose --rig " + Fixture("gltf/Fox.glb") + " --deform cubic --out " + Path("x.json")), 1);
  EXPECT_FALSE(Exists(Path("x.json")));
  EXPECT_EQ(Run("--version"), 0);
  EXPECT_NE(out_.find("skinfit 0.1.0"), std::string::npos);
}

struct BadFile {
  const char* name;      // written into the test folder
  std::string contents;  // "" = copy of a fixture cut in half (see below)
  std::string expected;  // in stderr after the file's path
};

TEST_F(CliTest, BadInputsExitWith2NameTheFileAndWriteNothing) {
  std::string glb;
  ASSERT_TRUE(ReadFileToString(Fixture("gltf/CesiumMan.glb"), &glb).ok());
  const std::vector<BadFile> cases = {
      {"cut.glb", glb.substr(0, glb.size() / 2), ": the GLB header declares "},
      {"garbage.gltf", "{\"asset\": {\"version\": ", ": not a valid glTF file"},
      {"brace.bvh", "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\nMOTION\nFrames: 1\nFrame Time: 1\n0\n",
       ":6: missing '}' for joint 'A' before MOTION"},
      {"short.bvh",
       "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 2 Xrotation Yrotation\n}\nMOTION\nFrames: 2\nFrame Time: 1\n0 "
       "0\n0\n",
       ":11: frame 1 has 1 numbers, expected 2"},
  };
  for (const BadFile& c : cases) {
    Write(c.name, c.contents);
    const std::string out = Path(std::string(c.name) + ".json");
    EXPECT_EQ(Run("pose --rig " + Path(c.name) + " --out " + out), 2) << c.name << ": " << out_;
    EXPECT_NE(out_.find("error: " + Path(c.name) + c.expected), std::string::npos) << c.name << ": " << out_;
    EXPECT_FALSE(Exists(out)) << c.name;
    EXPECT_EQ(Run("inspect " + Path(c.name)), 2) << c.name;
  }
  Write("bad.obj", "v 0 0 0\nf 1 2 3\n");
  EXPECT_EQ(Run("inspect " + Path("bad.obj")), 2);
  EXPECT_NE(out_.find("error: " + Path("bad.obj") + ":2: face refers to vertex '2'"), std::string::npos) << out_;
  // Missing files, unknown clips and frames out of range are bad input too.
  EXPECT_EQ(Run("pose --rig " + Path("missing.glb") + " --out " + Path("m.json")), 2);
  EXPECT_NE(out_.find(Path("missing.glb") + ": cannot open"), std::string::npos) << out_;
  EXPECT_EQ(Run("pose --rig " + Fixture("gltf/Fox.glb") + " --clip Swim --out " + Path("m.json")), 2);
  EXPECT_NE(out_.find("no animation 'Swim' (has 'Survey', 'Walk', 'Run')"), std::string::npos) << out_;
  EXPECT_EQ(Run("pose --rig " + Fixture("bvh/bvhpython_test_freebvh.bvh") + " --frames 60:69 --out " + Path("m.json")),
            2);
  EXPECT_NE(out_.find("--frames '60:69': frame 69 is past the last frame, 68 (a half-open end: write 60:68"),
            std::string::npos)
      << out_;
  EXPECT_FALSE(Exists(Path("m.json")));
}

TEST_F(CliTest, UnwritableOutputsExitWith4) {
  EXPECT_EQ(Run("pose -q --rig " + Fixture("gltf/SimpleSkin.gltf") + " --out /nonexistent-dir/out.json"), 4);
  EXPECT_NE(out_.find("error: /nonexistent-dir/out.json"), std::string::npos) << out_;
}

}  // namespace
}  // namespace skinfit
