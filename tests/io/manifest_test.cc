#include "io/load_examples.h"
#include "io/manifest.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <functional>
#include <map>
#include <regex>
#include <sstream>

#include "io/obj_io.h"
#include "model/lbs.h"
#include "tests/io/gltf_builder.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

// A folder with RiggedSimple (2 joints, 96 vertices, its own weights) and
// target OBJs made from its clip and from an explicit pose.
class ManifestTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::testing::TempDir() + "/skinfit_manifest_" + std::to_string(getpid()) + "_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::string ignored;
    testing::RunCommand("rm -rf '" + dir_ + "' && mkdir -p '" + dir_ + "/targets'", &ignored);
    testing::RunCommand("cp '" + testing::Fixture("gltf/RiggedSimple.glb") + "' '" + dir_ + "/rig.glb'", &ignored);
    testing::RunCommand("cp '" + testing::Fixture("bvh/bvhpython_test_mocapbank.bvh") + "' '" + dir_ + "/take.bvh'",
                        &ignored);
    ASSERT_TRUE(ReadGltf(dir_ + "/rig.glb", &asset_, nullptr).ok());
    const GltfSkinnedMesh& sm = asset_.skinned_meshes[0];
    for (double t : {0.5, 1.0, 1.5})
      WriteTarget("t" + std::to_string(int(t * 10)), PoseAt(sm.rig.skeleton, sm.clips[0], t));
  }
  void TearDown() override {
    std::string ignored;
    testing::RunCommand("rm -rf '" + dir_ + "'", &ignored);
  }
  void WriteTarget(const std::string& name, const Pose& pose) {
    const Rig& rig = asset_.skinned_meshes[0].rig;
    Eigen::Matrix3Xd out;
    SkinLbs(SkinningMatrices(rig.skeleton, pose), rig.weights, rig.mesh.positions, &out);
    ASSERT_TRUE(WriteObj(dir_ + "/targets/" + name + ".obj", out, Eigen::Matrix3Xd(3, 0), rig.mesh.triangles, 17).ok());
  }
  std::string Write(const nlohmann::json& j) {
    const std::string path = dir_ + "/manifest.json";
    std::ofstream(path) << j.dump(2);
    return path;
  }
  nlohmann::json Base() const {
    return nlohmann::json::parse(R"({
      "skinfit_examples": 1, "rig": "rig.glb",
      "examples": [
        {"name": "a", "clip": 0, "time": 0.5, "target": "targets/t5.obj"},
        {"name": "b", "clip": "0", "time": 1.0, "target": "targets/t10.obj", "weight": 2},
        {"name": "c", "time": 1.5, "target": "targets/t15.obj"}
      ],
      "holdout": {"names": ["b"]}
    })");
  }
  std::string dir_;
  GltfAsset asset_;
};

TEST_F(ManifestTest, LoadsPosesTargetsAndTheHoldout) {
  LoadedExamples le;
  Status s = LoadExamples(Write(Base()), "", &le, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  const ExampleSet& ex = le.examples;
  ASSERT_EQ(ex.size(), 3);
  EXPECT_EQ(ex.training, 2);
  EXPECT_EQ(ex.examples[0].name, "a");
  EXPECT_EQ(ex.examples[1].name, "c");  // training first, manifest order kept
  EXPECT_EQ(ex.examples[2].name, "b");
  EXPECT_TRUE(ex.examples[2].holdout);
  EXPECT_EQ(ex.examples[2].weight, 2);
  EXPECT_EQ(le.manifest_index, (std::vector<int>{0, 2, 1}));
  // The rig's own weights reproduce the targets: poses and targets agree.
  for (int e = 0; e < ex.size(); ++e) {
    Eigen::Matrix3Xd out;
    SkinLbs(SkinningMatrices(le.rig.skeleton, ex.examples[e].pose), le.rig.weights, le.rig.mesh.positions, &out);
    EXPECT_LT(testing::MaxDistance(out, ex.Target(e)), 1e-12);
  }
}

TEST_F(ManifestTest, ExplicitPosesAndHoldoutRules) {
  const Rig& rig = asset_.skinned_meshes[0].rig;
  Pose pose = RestPose(rig.skeleton);
  const int j = rig.skeleton.Find("node3");
  ASSERT_GE(j, 0);
  pose.local[j].rotation = Eigen::Quaterniond(0.9238795, 0, 0, 0.3826834).normalized();
  WriteTarget("explicit", pose);
  nlohmann::json m = Base();
  m["examples"].push_back(nlohmann::json::parse(
      R"({"name": "d", "pose": {"node3": {"rotation": [0, 0, 0.3826834, 0.9238795]}}, "target": "targets/explicit.obj"})"));
  m["holdout"] = {{"every", 2}};  // the 2nd and 4th
  LoadedExamples le;
  Status s = LoadExamples(Write(m), "", &le, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(le.examples.training, 2);
  EXPECT_EQ(le.examples.examples[2].name, "b");
  EXPECT_EQ(le.examples.examples[3].name, "d");
  Eigen::Matrix3Xd out;
  SkinLbs(SkinningMatrices(le.rig.skeleton, le.examples.examples[3].pose), le.rig.weights, le.rig.mesh.positions, &out);
  EXPECT_LT(testing::MaxDistance(out, le.examples.Target(3)), 1e-6);
  // A seeded fraction is the same every time.
  m["holdout"] = {{"fraction", 0.5}, {"seed", 7}};
  LoadedExamples a, b;
  ASSERT_TRUE(LoadExamples(Write(m), "", &a, nullptr).ok());
  ASSERT_TRUE(LoadExamples(Write(m), "", &b, nullptr).ok());
  EXPECT_EQ(a.examples.training, 2);
  EXPECT_EQ(a.manifest_index, b.manifest_index);
}

// Holding out whole motions and name patterns.
TEST_F(ManifestTest, HoldoutByClipAndByPattern) {
  const Rig& rig = asset_.skinned_meshes[0].rig;
  Pose pose = RestPose(rig.skeleton);
  pose.local[rig.skeleton.Find("node3")].rotation = Eigen::Quaterniond(0.9238795, 0, 0, 0.3826834).normalized();
  WriteTarget("explicit", pose);
  nlohmann::json m = Base();
  m["examples"].push_back(nlohmann::json::parse(
      R"({"name": "d", "pose": {"node3": {"rotation": [0, 0, 0.3826834, 0.9238795]}}, "target": "targets/explicit.obj"})"));
  // Clip 0 by index: "a" (0), "b" ("0") and "c" (no clip: the first) are held out.
  m["holdout"] = {{"clips", {0}}};
  LoadedExamples le;
  Status s = LoadExamples(Write(m), "", &le, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(le.examples.training, 1);
  EXPECT_EQ(le.examples.examples[0].name, "d");
  EXPECT_EQ(le.manifest_index, (std::vector<int>{3, 0, 1, 2}));
  // By the clip's name as the rig's glTF has it: the same examples.
  const std::string clip_name = asset_.clips[0].name.empty() ? "0" : asset_.clips[0].name;
  m["holdout"] = {{"clips", {clip_name}}};
  ASSERT_TRUE(LoadExamples(Write(m), "", &le, nullptr).ok());
  EXPECT_EQ(le.examples.training, 1);
  // A clip no example uses is an error that lists the rig's clips.
  m["holdout"] = {{"clips", {"Swim"}}};
  s = LoadExamples(Write(m), "", &le, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_NE(s.message().find("holdout: no example is posed from clip 'Swim' (the rig has"), std::string::npos)
      << s.message();
  // Patterns match example names, shell-style.
  m["holdout"] = {{"pattern", "[bd]"}};
  ASSERT_TRUE(LoadExamples(Write(m), "", &le, nullptr).ok());
  EXPECT_EQ(le.manifest_index, (std::vector<int>{0, 2, 1, 3}));
  EXPECT_EQ(le.examples.training, 2);
  m["holdout"] = {{"pattern", "zz*"}};
  s = LoadExamples(Write(m), "", &le, nullptr);
  EXPECT_NE(s.message().find("no example name matches the pattern 'zz*'"), std::string::npos) << s.message();
  m["holdout"] = {{"clips", nlohmann::json::array()}};
  s = LoadExamples(Write(m), "", &le, nullptr);
  EXPECT_NE(s.message().find("'clips' must be a non-empty array"), std::string::npos) << s.message();
  // Written back as read.
  Manifest parsed;
  m["holdout"] = {{"clips", {"0"}}};
  ASSERT_TRUE(ParseManifest(m.dump(), "m.json", &parsed).ok());
  EXPECT_EQ(ManifestToJson(parsed)["holdout"], m["holdout"]);
}

// glTF poses by frame: frame / fps seconds into the clip (fps per example,
// per manifest, or 24), the same poses as by time.
TEST_F(ManifestTest, GltfPosesByFrameAndFps) {
  nlohmann::json m = Base();
  m["examples"][0] = nlohmann::json::parse(R"({"name": "a", "clip": 0, "frame": 12, "target": "targets/t5.obj"})");
  m["examples"][1] =
      nlohmann::json::parse(R"({"name": "b", "frame": 30, "fps": 30, "target": "targets/t10.obj", "weight": 2})");
  LoadedExamples by_frame, by_time;
  ASSERT_TRUE(LoadExamples(Write(Base()), "", &by_time, nullptr).ok());
  Status s = LoadExamples(Write(m), "", &by_frame, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  for (int e = 0; e < 3; ++e) {
    for (size_t j = 0; j < by_time.examples.examples[e].pose.local.size(); ++j) {
      EXPECT_LT((by_frame.examples.examples[e].pose.local[j].rotation.coeffs() -
                 by_time.examples.examples[e].pose.local[j].rotation.coeffs())
                    .norm(),
                1e-12)
          << e;
    }
  }
  // A manifest-wide rate.
  m["fps"] = 12;
  m["examples"][0]["frame"] = 6;
  ASSERT_TRUE(LoadExamples(Write(m), "", &by_frame, nullptr).ok());
  EXPECT_LT((by_frame.examples.examples[0].pose.local[1].rotation.coeffs() -
             by_time.examples.examples[0].pose.local[1].rotation.coeffs())
                .norm(),
            1e-12);
  Manifest parsed;
  ASSERT_TRUE(ParseManifest(m.dump(), "m.json", &parsed).ok());
  const nlohmann::json back = ManifestToJson(parsed);
  EXPECT_EQ(back["fps"], 12);
  EXPECT_EQ(back["examples"][1]["fps"], 30);
  EXPECT_EQ(back["examples"][0]["frame"], 6);
}

// Blender's OBJ export writes a normal per face corner: the warning that
// they are ignored comes once for the whole set, not once per target.
TEST_F(ManifestTest, AWarningComesOncePerKindNotPerTarget) {
  for (const char* name : {"t5", "t10", "t15"}) {
    const std::string path = dir_ + "/targets/" + name + ".obj";
    std::ifstream in(path);
    std::string line, text = "vn 1 0 0\nvn 0 1 0\n";
    while (std::getline(in, line)) {
      if (line.rfind("f ", 0) == 0) {
        std::istringstream f(line.substr(2));
        std::string a, b, c;
        f >> a >> b >> c;
        line = "f " + a + "//1 " + b + "//2 " + c + "//1";
      }
      text += line + "\n";
    }
    std::ofstream(path) << text;
  }
  Warnings warnings;
  LoadedExamples le;
  ASSERT_TRUE(LoadExamples(Write(Base()), "", &le, &warnings).ok());
  int normals = 0;
  for (const std::string& w : warnings) {
    if (w.find("normals are not one per vertex") == std::string::npos) continue;
    ++normals;
    EXPECT_NE(w.find("(and in 2 more targets)"), std::string::npos) << w;
  }
  EXPECT_EQ(normals, 1);
}

// A target far from the rig's posed mesh that no axis swap or unit scale
// explains (here: moved by the rig's size) is loaded with one warning that
// says how far, not refused; one within reach of the posed rig is not warned.
TEST_F(ManifestTest, AFarTargetNothingExplainsIsWarnedAboutOnce) {
  const Rig& rig = asset_.skinned_meshes[0].rig;
  const double diagonal = rig.mesh.BoundingBoxDiagonal();
  for (const char* name : {"t5", "t10", "t15"}) {
    Mesh target;
    ASSERT_TRUE(ReadObj(dir_ + "/targets/" + name + ".obj", &target, nullptr).ok());
    target.positions.row(0).array() += diagonal;
    ASSERT_TRUE(WriteObj(dir_ + "/targets/" + std::string(name) + "_far.obj", target.positions, Eigen::Matrix3Xd(3, 0),
                         rig.mesh.triangles, 17)
                    .ok());
  }
  auto far_warnings = [&](const nlohmann::json& m) {
    Warnings warnings;
    LoadedExamples le;
    Status s = LoadExamples(Write(m), "", &le, &warnings);
    EXPECT_TRUE(s.ok()) << s.message();
    std::vector<std::string> far;
    for (const std::string& w : warnings)
      if (w.find("is far from the rig's posed mesh") != std::string::npos) far.push_back(w);
    return far;
  };
  EXPECT_TRUE(far_warnings(Base()).empty());
  nlohmann::json m = Base();
  for (auto& e : m["examples"]) e["target"] = std::regex_replace(e["target"].get<std::string>(), std::regex("\\.obj$"), "_far.obj");
  const std::vector<std::string> far = far_warnings(m);
  ASSERT_EQ(far.size(), 1u);
  EXPECT_NE(far[0].find("(RMS distance "), std::string::npos) << far[0];
  EXPECT_NE(far[0].find(", 100% of the diagonal)"), std::string::npos) << far[0];
  EXPECT_NE(far[0].find("is it in the rig's space, posed as its example says? (and in 2 more targets)"),
            std::string::npos)
      << far[0];
}

// DCC exports write the scene's other objects too: the target is the object
// named like the rig's mesh, or the one with its vertex count, or the one
// the manifest names; otherwise the error lists the objects.
TEST_F(ManifestTest, MultiObjectTargetsPickTheRigsObject) {
  LoadedExamples plain;
  ASSERT_TRUE(LoadExamples(Write(Base()), "", &plain, nullptr).ok());
  const std::string rig_name = asset_.skinned_meshes[0].rig.name;
  std::map<std::string, std::string> original;  // each target's v lines
  for (const char* name : {"t5", "t10", "t15"}) {
    std::ifstream in(dir_ + "/targets/" + name + ".obj");
    std::string line;
    while (std::getline(in, line))
      if (line.rfind("v ", 0) == 0) original[name] += line + "\n";
  }
  auto rewrite = [&](const std::string& first, const std::string& second, bool cube_has_rig_count) {
    for (const char* name : {"t5", "t10", "t15"}) {
      const std::string path = dir_ + "/targets/" + name + ".obj";
      const std::string& v = original[name];
      const int count = static_cast<int>(std::count(v.begin(), v.end(), '\n'));
      std::string cube = "o " + first + "\n";
      for (int i = 0; i < (cube_has_rig_count ? count : 8); ++i) cube += "v 0 0 " + std::to_string(i) + "\n";
      std::ofstream(path) << cube << "o " << second << "\n" << v;
    }
  };
  rewrite("Cube", rig_name.empty() ? "Body" : rig_name, false);
  LoadedExamples le;
  Status s = LoadExamples(Write(Base()), "", &le, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(le.examples.targets, plain.examples.targets);
  rewrite("Cube", "Body_export", false);  // not the rig's name: the only one with its vertex count
  s = LoadExamples(Write(Base()), "", &le, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(le.examples.targets, plain.examples.targets);
  nlohmann::json m = Base();
  m["target_object"] = "Body_export";
  ASSERT_TRUE(LoadExamples(Write(m), "", &le, nullptr).ok());
  EXPECT_EQ(le.examples.targets, plain.examples.targets);
  m["target_object"] = "Lamp";
  s = LoadExamples(Write(m), "", &le, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_NE(s.message().find("example 'a': "), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("t5.obj: has no object 'Lamp'; it has 'Cube' (8 vertices), 'Body_export' ("),
            std::string::npos)
      << s.message();
  rewrite("Cube", "Body_export", true);  // two objects with the rig's count and neither named like it
  s = LoadExamples(Write(Base()), "", &le, nullptr);
  EXPECT_NE(s.message().find("has several objects with the rig's"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("set \"target_object\""), std::string::npos) << s.message();
}

// A DCC's glTF export of the posed mesh as a target: the mesh node named like
// the rig's (or the one the manifest names), in world space; the same targets
// as the OBJ ones to float precision.
TEST_F(ManifestTest, GltfTargetsAreThePosedMeshNode) {
  LoadedExamples plain;
  ASSERT_TRUE(LoadExamples(Write(Base()), "", &plain, nullptr).ok());
  const std::string rig_name = asset_.skinned_meshes[0].rig.name;
  const Eigen::Vector3d offset(1, 2, 3);
  nlohmann::json m = Base();
  for (int e = 0; e < 3; ++e) {
    const std::string obj = m["examples"][e]["target"];
    Mesh mesh;
    ASSERT_TRUE(ReadObj(dir_ + "/" + obj, &mesh, nullptr).ok());
    testing::GltfBuilder b;
    std::vector<float> cube, body;
    for (int i = 0; i < 8; ++i) cube.insert(cube.end(), {float(i & 1), float((i >> 1) & 1), float(i >> 2)});
    for (int v = 0; v < mesh.vertex_count(); ++v) {
      const Eigen::Vector3d p = mesh.positions.col(v) - offset;  // the node's translation puts it back
      body.insert(body.end(), {float(p.x()), float(p.y()), float(p.z())});
    }
    const int a0 = b.AddFloats(cube, "VEC3", 8), a1 = b.AddFloats(body, "VEC3", mesh.vertex_count());
    b.json["meshes"] = {{{"name", "CubeMesh"}, {"primitives", {{{"attributes", {{"POSITION", a0}}}}}}},
                        {{"name", "BodyMesh"}, {"primitives", {{{"attributes", {{"POSITION", a1}}}}}}}};
    b.json["nodes"] = {{{"name", "Cube"}, {"mesh", 0}},
                       {{"name", rig_name.empty() ? "Body" : rig_name},
                        {"mesh", 1},
                        {"translation", {offset.x(), offset.y(), offset.z()}}}};
    b.json["scenes"] = {{{"nodes", {0, 1}}}};
    b.json["scene"] = 0;
    const std::string glb = "targets/posed" + std::to_string(e) + ".glb";
    std::ofstream(dir_ + "/" + glb, std::ios::binary) << b.Glb();
    m["examples"][e]["target"] = glb;
  }
  LoadedExamples from_gltf;
  Status s = LoadExamples(Write(m), "", &from_gltf, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_LT((from_gltf.examples.targets - plain.examples.targets).cwiseAbs().maxCoeff(), 1e-5);
  m["target_object"] = "BodyMesh";  // by the mesh's name
  ASSERT_TRUE(LoadExamples(Write(m), "", &from_gltf, nullptr).ok());
  EXPECT_LT((from_gltf.examples.targets - plain.examples.targets).cwiseAbs().maxCoeff(), 1e-5);
  m["target_object"] = "Lamp";
  s = LoadExamples(Write(m), "", &from_gltf, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_NE(s.message().find("posed0.glb: no mesh node 'Lamp'; it has 'Cube' (8 vertices), '"), std::string::npos)
      << s.message();
}

// A blend shape of the rig's mesh is an example: the mesh with the morph
// target at full weight, posed by the rig's own skin (glTF applies morph
// targets before skinning).
TEST_F(ManifestTest, AMorphTargetOfTheRigsMeshIsAnExample) {
  std::ifstream in(dir_ + "/rig.glb", std::ios::binary);
  const std::string glb((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  testing::GltfBuilder b;
  ASSERT_TRUE(b.FromGlb(glb));
  const Rig& rig = asset_.skinned_meshes[0].rig;
  const int mesh = asset_.skinned_meshes[0].mesh;
  Eigen::Matrix3Xd delta = Eigen::Matrix3Xd::Zero(3, rig.mesh.vertex_count());
  int first = 0;
  for (auto& primitive : b.json["meshes"][mesh]["primitives"]) {
    const int count = b.json["accessors"][primitive["attributes"]["POSITION"].get<int>()]["count"];
    std::vector<float> d;
    for (int v = first; v < first + count; ++v) {
      delta.col(v) = Eigen::Vector3d(0.02 * (v % 7), 0.01 * (v % 3), -0.03 * (v % 5));
      d.insert(d.end(), {float(delta(0, v)), float(delta(1, v)), float(delta(2, v))});
    }
    first += count;
    primitive["targets"] = {{{"POSITION", b.AddFloats(d, "VEC3", count)}}};
  }
  ASSERT_EQ(first, rig.mesh.vertex_count());
  b.json["meshes"][mesh]["extras"] = {{"targetNames", {"Bulge"}}};
  std::ofstream(dir_ + "/shapes.glb", std::ios::binary) << b.Glb();

  nlohmann::json m = Base();
  m["examples"].push_back(
      {{"name", "bulge"}, {"pose", nlohmann::json::object()}, {"morph", "Bulge"}, {"target", "shapes.glb"}});
  m["examples"].push_back(
      {{"name", "bulge_posed"}, {"clip", 0}, {"time", 1.0}, {"morph", 0}, {"target", "shapes.glb"}});
  LoadedExamples le;
  Status s = LoadExamples(Write(m), "", &le, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  const Eigen::Matrix3Xd shaped = rig.mesh.positions + delta;
  for (const auto& [name, pose] :
       {std::make_pair(std::string("bulge"), RestPose(rig.skeleton)),
        std::make_pair(std::string("bulge_posed"), PoseAt(rig.skeleton, asset_.skinned_meshes[0].clips[0], 1.0))}) {
    Eigen::Matrix3Xd expected;
    SkinLbs(SkinningMatrices(rig.skeleton, rig.CompletePose(pose)), rig.weights, shaped, &expected);
    int i = 0;
    while (i < le.examples.size() && le.examples.examples[i].name != name) ++i;
    ASSERT_LT(i, le.examples.size());
    EXPECT_LT((le.examples.Target(i) - expected).cwiseAbs().maxCoeff(), 1e-5) << name;
    // It is not the shape without the blend shape.
    Eigen::Matrix3Xd plain;
    SkinLbs(SkinningMatrices(rig.skeleton, rig.CompletePose(pose)), rig.weights, rig.mesh.positions, &plain);
    EXPECT_GT((le.examples.Target(i) - plain).cwiseAbs().maxCoeff(), 0.01) << name;
  }
  // Errors name the file and list what it has.
  m["examples"][3]["morph"] = "Smile";
  s = LoadExamples(Write(m), "", &le, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_NE(s.message().find("shapes.glb: node '"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("has no morph target 'Smile' (it has 'Bulge')"), std::string::npos) << s.message();
  m["examples"][3].erase("target");  // the rig's own file, which has none
  s = LoadExamples(Write(m), "", &le, nullptr);
  EXPECT_NE(s.message().find("rig.glb: node '"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("(it has no morph targets)"), std::string::npos) << s.message();
  m["examples"][3]["target"] = "targets/t5.obj";
  s = LoadExamples(Write(m), "", &le, nullptr);
  EXPECT_NE(s.message().find("t5.obj: morph target 'Smile': morph targets are read from glTF files"), std::string::npos)
      << s.message();
  // A morph target of another mesh (a cube named like the rig's mesh).
  testing::GltfBuilder cube;
  std::vector<float> corners;
  for (int i = 0; i < 8; ++i) corners.insert(corners.end(), {float(i & 1), float((i >> 1) & 1), float(i >> 2)});
  const int position = cube.AddFloats(corners, "VEC3", 8), shift = cube.AddFloats(corners, "VEC3", 8);
  cube.json["meshes"] = {
      {{"name", "CubeMesh"},
       {"primitives", {{{"attributes", {{"POSITION", position}}}, {"targets", {{{"POSITION", shift}}}}}}},
       {"extras", {{"targetNames", {"Bulge"}}}}}};
  cube.json["nodes"] = {{{"name", rig.name.empty() ? "Body" : rig.name}, {"mesh", 0}}};
  cube.json["scenes"] = {{{"nodes", {0}}}};
  cube.json["scene"] = 0;
  std::ofstream(dir_ + "/cube.glb", std::ios::binary) << cube.Glb();
  m["examples"][3]["target"] = "cube.glb";
  m["examples"][3]["morph"] = "Bulge";
  s = LoadExamples(Write(m), "", &le, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_NE(s.message().find("example 'bulge': morph target 'Bulge' of "), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("cube.glb is of a mesh with 8 vertices, the rig has 96: a morph target must be of the "
                             "rig's mesh"),
            std::string::npos)
      << s.message();
}

struct BadManifest {
  const char* what;
  std::function<void(nlohmann::json*)> edit;
  std::string message;
};
std::ostream& operator<<(std::ostream& os, const BadManifest& c) { return os << c.what; }

class BadManifestTest : public ManifestTest, public ::testing::WithParamInterface<BadManifest> {};

TEST_P(BadManifestTest, NamesTheExampleAndTheFile) {
  nlohmann::json m = Base();
  GetParam().edit(&m);
  const std::string path = Write(m);
  LoadedExamples le;
  Status s = LoadExamples(path, "", &le, nullptr);
  ASSERT_FALSE(s.ok()) << GetParam().what;
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_NE(s.message().find(path), std::string::npos) << s.message();
  EXPECT_NE(s.message().find(GetParam().message), std::string::npos) << GetParam().what << ": " << s.message();
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BadManifestTest,
    ::testing::Values(
        BadManifest{"vertex count", [](nlohmann::json* m) { (*m)["examples"][1]["target"] = "targets/short.obj"; },
                    "example 'b': "},
        BadManifest{"unknown joint",
                    [](nlohmann::json* m) {
                      (*m)["examples"][0] = nlohmann::json::parse(
                          R"({"name": "a", "pose": {"Elbow": {"rotation": [0,0,0,1]}}, "target": "targets/t5.obj"})");
                    },
                    "example 'a': unknown joint 'Elbow'"},
        BadManifest{"missing clip", [](nlohmann::json* m) { (*m)["examples"][0]["clip"] = "Dance"; },
                    "example 'a': " /* then the file, then the clips it has: */},
        BadManifest{"missing clip lists the clips", [](nlohmann::json* m) { (*m)["examples"][0]["clip"] = "Dance"; },
                    "has no animation 'Dance' (has "},
        BadManifest{"glTF frame beyond the clip, default fps",
                    [](nlohmann::json* m) {
                      (*m)["examples"][0] =
                          nlohmann::json::parse(R"({"name": "a", "frame": 240, "target": "targets/t5.obj"})");
                    },
                    "(frame 240 at 24 fps, the default; set \"fps\") is outside animation"},
        BadManifest{
            "clip with a BVH frame",
            [](nlohmann::json* m) {
              (*m)["examples"][0] = nlohmann::json::parse(
                  R"({"name": "a", "pose_source": "take.bvh", "clip": 1, "frame": 4, "target": "targets/t5.obj"})");
            },
            "example 'a': 'clip' is for glTF pose sources"},
        BadManifest{"glTF target without that mesh node",
                    [](nlohmann::json* m) {
                      (*m)["examples"][0]["target"] = "rig.glb";
                      (*m)["examples"][0]["target_object"] = "Lamp";
                    },
                    "example 'a': "},
        BadManifest{"glTF target without that mesh node lists them",
                    [](nlohmann::json* m) {
                      (*m)["examples"][0]["target"] = "rig.glb";
                      (*m)["examples"][0]["target_object"] = "Lamp";
                    },
                    "rig.glb: no mesh node 'Lamp'; it has '"},
        BadManifest{"fps not positive", [](nlohmann::json* m) { (*m)["fps"] = 0; },
                    "field 'fps' is 0; frames per second must be from 0.001 to 1e6"},
        BadManifest{"fps too small for float times", [](nlohmann::json* m) { (*m)["fps"] = 1e-40; },
                    "field 'fps' is 1e-40; frames per second must be from 0.001 to 1e6"},
        BadManifest{"time out of range", [](nlohmann::json* m) { (*m)["examples"][2]["time"] = 9.0; },
                    "example 'c': time 9.000000 is outside animation"},
        BadManifest{"frame out of range",
                    [](nlohmann::json* m) {
                      (*m)["examples"][0] = nlohmann::json::parse(
                          R"({"name": "a", "pose_source": "take.bvh", "frame": 455, "target": "targets/t5.obj"})");
                    },
                    "example 'a': frame 455 is out of range"},
        BadManifest{"duplicate name", [](nlohmann::json* m) { (*m)["examples"][2]["name"] = "a"; },
                    "examples[2] 'a': duplicate example name"},
        BadManifest{"missing target", [](nlohmann::json* m) { (*m)["examples"][0]["target"] = "targets/none.obj"; },
                    "example 'a': "},
        BadManifest{"two pose kinds", [](nlohmann::json* m) { (*m)["examples"][0]["frame"] = 3; },
                    "examples[0] 'a': give exactly one pose"},
        BadManifest{"zero weight", [](nlohmann::json* m) { (*m)["examples"][0]["weight"] = 0; },
                    "examples[0] 'a': field 'weight' must be > 0"},
        BadManifest{"version", [](nlohmann::json* m) { (*m)["skinfit_examples"] = 2; }, "this skinfit reads version 1"},
        BadManifest{"holdout name",
                    [](nlohmann::json* m) {
                      (*m)["holdout"] = {{"names", {"zz"}}};
                    },
                    "holdout: no example named 'zz'"},
        BadManifest{"holdout everything",
                    [](nlohmann::json* m) {
                      (*m)["holdout"] = {{"every", 1}};
                    },
                    "leaves no training example"},
        BadManifest{"no rig", [](nlohmann::json* m) { m->erase("rig"); }, "missing field 'rig'"},
        BadManifest{"rig file missing", [](nlohmann::json* m) { (*m)["rig"] = "nope.glb"; }, "nope.glb: cannot open"}));

// Regression (found by the manifest fuzzer): a number beyond double's range
// made the JSON parser throw an exception that terminated the process.
TEST(ManifestParseTest, OutOfRangeNumbersAreBadInputNotACrash) {
  Manifest m;
  for (const char* text : {"{\"skinfit_examples\": 1e999}",
                           "{\"skinfit_examples\": 1, \"rig\": \"a.glb\", \"examples\": "
                           "[{\"name\": \"a\", \"time\": -1e400, \"target\": \"t.obj\"}]}"}) {
    Status s = ParseManifest(text, "big.json", &m);
    EXPECT_EQ(s.code(), StatusCode::kBadInput) << text;
    EXPECT_NE(s.message().find("big.json: invalid JSON"), std::string::npos) << s.message();
  }
}

TEST_F(ManifestTest, SyntaxErrorsNameTheLineAndShortTargetsTheCounts) {
  const std::string path = dir_ + "/broken.json";
  std::ofstream(path) << "{\n  \"skinfit_examples\": 1,\n  \"rig\": \"rig.glb\"\n  \"examples\": []\n}\n";
  LoadedExamples le;
  Status s = LoadExamples(path, "", &le, nullptr);
  EXPECT_NE(s.message().find(path + ":4: invalid JSON"), std::string::npos) << s.message();
  std::ofstream(dir_ + "/targets/short.obj") << "v 0 0 0\nv 1 0 0\n";
  nlohmann::json m = Base();
  m["examples"][1]["target"] = "targets/short.obj";
  s = LoadExamples(Write(m), "", &le, nullptr);
  EXPECT_NE(s.message().find("example 'b': target " + dir_ + "/targets/short.obj has 2 vertices, the rig has 96"),
            std::string::npos)
      << s.message();
}

}  // namespace
}  // namespace skinfit
