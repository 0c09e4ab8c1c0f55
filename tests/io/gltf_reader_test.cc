#include "io/gltf_reader.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>

#include "model/lbs.h"
#include "tests/io/gltf_builder.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

using testing::GltfBuilder;

Eigen::Affine3d T(double x, double y, double z) { return Eigen::Affine3d(Eigen::Translation3d(x, y, z)); }
Eigen::Affine3d R(double deg, const Eigen::Vector3d& axis) {
  return Eigen::Affine3d(Eigen::AngleAxisd(deg * M_PI / 180, axis));
}
std::vector<double> Quat(double deg, const Eigen::Vector3d& axis) {
  Eigen::Quaterniond q(Eigen::AngleAxisd(deg * M_PI / 180, axis));
  return {q.x(), q.y(), q.z(), q.w()};
}

// Nodes: 0 Root (TRS, animated: a structural ancestor of the joints),
// 1 Hip, 2 Knee, 3 Other (a matrix), 4 MeshA (skin 0: joints [Knee, Hip],
// listed child first), 5 MeshB (skin 1: joints [Other, Hip, Knee], no bind
// matrices).
struct TestAsset {
  GltfBuilder b;
  Eigen::Affine3d ibm_knee, ibm_hip;
};

TestAsset MakeAsset() {
  TestAsset a;
  GltfBuilder& b = a.b;
  const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY(), Z = Eigen::Vector3d::UnitZ();
  const Eigen::Affine3d other = T(1, 0, 0) * R(45, Y);
  std::vector<double> other_m(other.matrix().data(), other.matrix().data() + 16);
  nlohmann::json nodes = nlohmann::json::array();
  nodes.push_back({{"name", "Root"}, {"translation", {0, 1, 0}}, {"rotation", Quat(90, X)}, {"children", {1}}});
  nodes.push_back({{"name", "Hip"}, {"translation", {0, 0, 1}}, {"children", {2, 3}}});
  nodes.push_back({{"name", "Knee"}, {"translation", {0, 0, 1}}, {"rotation", Quat(30, Z)}});
  nodes.push_back({{"name", "Other"}, {"matrix", other_m}});
  nodes.push_back({{"name", "MeshA"}, {"mesh", 0}, {"skin", 0}, {"translation", {100, 0, 0}}});
  nodes.push_back({{"name", "MeshB"}, {"mesh", 1}, {"skin", 1}});
  b.json["nodes"] = nodes;
  nlohmann::json scene;
  scene["nodes"] = {0, 4, 5};
  b.json["scenes"] = nlohmann::json::array({scene});
  b.json["scene"] = 0;
  const Eigen::Affine3d g_root = T(0, 1, 0) * R(90, X), g_hip = g_root * T(0, 0, 1),
                        g_knee = g_hip * T(0, 0, 1) * R(30, Z);
  a.ibm_knee = g_knee.inverse();
  a.ibm_hip = g_hip.inverse();
  std::vector<float> ibm;
  for (const Eigen::Affine3d* m : {&a.ibm_knee, &a.ibm_hip})
    for (int i = 0; i < 16; ++i) ibm.push_back(static_cast<float>(m->matrix().data()[i]));
  const int ibm_acc = b.AddFloats(ibm, "MAT4", 2);
  nlohmann::json skin0, skin1;
  skin0["joints"] = {2, 1};
  skin0["inverseBindMatrices"] = ibm_acc;
  skin1["joints"] = {3, 1, 2};
  b.json["skins"] = nlohmann::json::array({skin0, skin1});

  // Mesh 0, primitive 0: three vertices, ubyte joints, float weights, indices.
  const int p0 = b.AddFloats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3", 3);
  const int j0 = b.AddAccessor(std::vector<uint8_t>{0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0}, 5121, "VEC4", 3);
  const int w0 = b.AddFloats({1, 0, 0, 0, 1, 0, 0, 0, 0.25f, 0.75f, 0, 0}, "VEC4", 3);
  const int i0 = b.AddAccessor(std::vector<uint16_t>{0, 1, 2}, 5123, "SCALAR", 3);
  // Primitive 1: four vertices, vertex 2 replaced by a sparse accessor; u16
  // joints, normalized u8 weights in set 0 and u16 in set 1 (vertex 0's raw
  // weights: Knee 0.4, Hip 0.2, and Knee again 0.4 in the second set).
  const int p1 = b.AddFloats({0, 0, 2, 1, 0, 2, 1, 1, 2, 0, 1, 2}, "VEC3", 4);
  const uint8_t sparse_index = 2;
  const float sparse_value[3] = {5, 5, 5};
  const int si = b.AddView(&sparse_index, 1);
  const int sv = b.AddView(sparse_value, sizeof sparse_value);
  nlohmann::json sparse;
  sparse["count"] = 1;
  sparse["indices"] = {{"bufferView", si}, {"componentType", 5121}};
  sparse["values"] = {{"bufferView", sv}};
  b.json["accessors"][p1]["sparse"] = sparse;
  const int j1a = b.AddAccessor(std::vector<uint16_t>{0, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0}, 5123, "VEC4", 4);
  const int w1a = b.AddAccessor(std::vector<uint8_t>{102, 51, 0, 0, 255, 0, 0, 0, 0, 255, 0, 0, 255, 0, 0, 0}, 5121,
                                "VEC4", 4, true);
  const int j1b = b.AddAccessor(std::vector<uint16_t>(16, 0), 5123, "VEC4", 4);
  std::vector<uint16_t> w1b_data(16, 0);
  w1b_data[0] = 26214;
  // Vertex 0 also gets Knee again (slot 0): merged with its first entry.
  const int w1b = b.AddAccessor(w1b_data, 5123, "VEC4", 4, true);
  b.json["accessors"][j1b]["count"] = 4;
  // Mesh 1: a triangle strip of 4 indices (2 triangles).
  const int p2 = b.AddFloats({0, 0, 0, 0, 1, 0, 0, 0, 1}, "VEC3", 3);
  const int j2 = b.AddAccessor(std::vector<uint8_t>(12, 0), 5121, "VEC4", 3);
  const int w2 = b.AddFloats({1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0}, "VEC4", 3);
  const int i2 = b.AddAccessor(std::vector<uint8_t>{0, 1, 2, 0}, 5121, "SCALAR", 4);
  nlohmann::json prim0, prim1, prim2;
  prim0["attributes"] = {{"POSITION", p0}, {"JOINTS_0", j0}, {"WEIGHTS_0", w0}};
  prim0["indices"] = i0;
  prim1["attributes"] = {
      {"POSITION", p1}, {"JOINTS_0", j1a}, {"WEIGHTS_0", w1a}, {"JOINTS_1", j1b}, {"WEIGHTS_1", w1b}};
  prim2["attributes"] = {{"POSITION", p2}, {"JOINTS_0", j2}, {"WEIGHTS_0", w2}};
  prim2["indices"] = i2;
  prim2["mode"] = 5;
  nlohmann::json mesh_a, mesh_b;
  mesh_a["name"] = "A";
  mesh_a["primitives"] = nlohmann::json::array({prim0, prim1});
  mesh_b["name"] = "B";
  mesh_b["primitives"] = nlohmann::json::array({prim2});
  b.json["meshes"] = nlohmann::json::array({mesh_a, mesh_b});
  // Animation: Hip rotation STEP, Knee translation CUBICSPLINE, Root
  // translation LINEAR, MeshA translation (must not affect skinning).
  const int t01 = b.AddFloats({0, 1}, "SCALAR", 2);
  const int t02 = b.AddFloats({0, 2}, "SCALAR", 2);
  std::vector<float> hip_rot;
  for (double v : Quat(0, X)) hip_rot.push_back(static_cast<float>(v));
  for (double v : Quat(60, X)) hip_rot.push_back(static_cast<float>(v));
  const int hip_out = b.AddFloats(hip_rot, "VEC4", 2);
  const int knee_out = b.AddFloats({9, 9, 9, 0, 0, 1, 1, 0, 0, /*key 1*/ 0, 0, 0, 0, 0, 3, 9, 9, 9}, "VEC3", 6);
  const int root_out = b.AddFloats({0, 1, 0, 0, 3, 0}, "VEC3", 2);
  const int mesh_out = b.AddFloats({0, 0, 0, 50, 0, 0}, "VEC3", 2);
  auto sampler = [](int in, int out, const char* interp) {
    return nlohmann::json{{"input", in}, {"output", out}, {"interpolation", interp}};
  };
  auto channel = [](int sampler, int node, const char* path) {
    nlohmann::json c;
    c["sampler"] = sampler;
    c["target"] = {{"node", node}, {"path", path}};
    return c;
  };
  nlohmann::json anim;
  anim["name"] = "move";
  anim["samplers"] = nlohmann::json::array({sampler(t01, hip_out, "STEP"), sampler(t02, knee_out, "CUBICSPLINE"),
                                            sampler(t01, root_out, "LINEAR"), sampler(t01, mesh_out, "LINEAR")});
  anim["channels"] = nlohmann::json::array({channel(0, 1, "rotation"), channel(1, 2, "translation"),
                                            channel(2, 0, "translation"), channel(3, 4, "translation")});
  b.json["animations"] = nlohmann::json::array({anim});
  return a;
}

TEST(GltfReaderTest, SkinsPrimitivesAncestorsAndWeights) {
  TestAsset t = MakeAsset();
  for (const std::string& data : {t.b.Gltf(), t.b.Glb()}) {
    GltfAsset asset;
    Warnings w;
    Status s = ParseGltf(data, "mem.gltf", ".", &asset, &w);
    ASSERT_TRUE(s.ok()) << s.message();
    ASSERT_EQ(asset.skinned_meshes.size(), 2u);
    const GltfSkinnedMesh& a = asset.skinned_meshes[0];
    // Root (structural), Hip, Knee; Other is neither a joint of skin 0 nor an ancestor.
    ASSERT_EQ(a.rig.skeleton.names, (std::vector<std::string>{"Root", "Hip", "Knee"}));
    EXPECT_EQ(a.rig.skeleton.parents, (std::vector<int>{-1, 0, 1}));
    EXPECT_EQ(a.rig.skeleton.deforms, (std::vector<bool>{false, true, true}));
    EXPECT_EQ(a.skin_slot, (std::vector<int>{-1, 1, 0}));
    EXPECT_EQ(a.joint_nodes, (std::vector<int>{0, 1, 2}));
    EXPECT_EQ(a.rig.mesh.vertex_count(), 7);
    ASSERT_EQ(a.rig.mesh.parts.size(), 2u);
    EXPECT_EQ(a.rig.mesh.parts[1].first_vertex, 3);
    EXPECT_EQ(a.rig.mesh.parts[1].source_primitive, 1);
    EXPECT_EQ(a.rig.mesh.triangles.cols(), 2);  // 1 + 1 (4 non-indexed vertices: the 4th is dropped)
    EXPECT_EQ(a.rig.mesh.positions.col(5), Eigen::Vector3d(5, 5, 5));  // sparse
    EXPECT_EQ(a.source_influences, 8);
    // Vertex 3 (primitive 1, vertex 0): Knee 0.4 + 0.4 merged, Hip 0.2, in
    // skeleton indices (102/255, 51/255, 26214/65535).
    EXPECT_EQ(a.rig.weights.joints(0, 3), 2);
    EXPECT_NEAR(a.rig.weights.weights(0, 3), 0.8, 1e-12);
    EXPECT_EQ(a.rig.weights.joints(1, 3), 1);
    EXPECT_NEAR(a.rig.weights.weights(1, 3), 0.2, 1e-12);
    EXPECT_EQ(a.rig.weights.weights(2, 3), 0);
    EXPECT_EQ(a.rig.weights.joints(0, 2), 1);  // 0.75 on slot 1 = Hip
    // Skin 1 has all four joints; no bind matrices means identity.
    const GltfSkinnedMesh& b = asset.skinned_meshes[1];
    EXPECT_EQ(b.rig.skeleton.size(), 4);
    EXPECT_TRUE(b.rig.skeleton.inverse_bind[b.rig.skeleton.Find("Other")].matrix().isIdentity(0));
    EXPECT_EQ(b.rig.mesh.triangles.cols(), 2);  // strip of 4 indices
    const Trs& other = b.rig.skeleton.rest[b.rig.skeleton.Find("Other")];
    EXPECT_LT(
        (other.ToAffine().matrix() - (T(1, 0, 0) * R(45, Eigen::Vector3d::UnitY())).matrix()).cwiseAbs().maxCoeff(),
        1e-12);
    // Clips: MeshA's channel is not a joint of either skeleton.
    ASSERT_EQ(asset.clips.size(), 1u);
    EXPECT_EQ(asset.clips[0].name, "move");
    EXPECT_DOUBLE_EQ(asset.clips[0].end, 2);
    EXPECT_EQ(a.clips[0].channels.size(), 3u);
    EXPECT_EQ(asset.FindClip("move"), 0);
    EXPECT_EQ(asset.FindClip("0"), 0);
    EXPECT_EQ(asset.FindClip("walk"), -1);
  }
}

TEST(GltfReaderTest, PosedPositionsMatchAnIndependentComputation) {
  TestAsset t = MakeAsset();
  GltfAsset asset;
  ASSERT_TRUE(ParseGltf(t.b.Glb(), "mem.glb", ".", &asset, nullptr).ok());
  const GltfSkinnedMesh& a = asset.skinned_meshes[0];
  const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Z = Eigen::Vector3d::UnitZ();
  for (double time : {0.0, 0.5, 1.0, 1.5, 3.0}) {
    // Root: LINEAR (0,1,0) -> (0,3,0) over [0, 1]; Hip: STEP identity -> Rx60
    // at t = 1; Knee: cubic Hermite over [0, 2].
    const double u = std::min(time, 1.0);
    const Eigen::Affine3d g_root = T(0, 1 + 2 * u, 0) * R(90, X);
    const Eigen::Affine3d g_hip = g_root * T(0, 0, 1) * (time >= 1 ? R(60, X) : R(0, X));
    const double s = std::min(time / 2, 1.0), dt = 2;
    const Eigen::Vector3d p0(0, 0, 1), m0(1, 0, 0), p1(0, 0, 3), m1(0, 0, 0);
    const Eigen::Vector3d knee_t = (2 * s * s * s - 3 * s * s + 1) * p0 + (s * s * s - 2 * s * s + s) * dt * m0 +
                                   (-2 * s * s * s + 3 * s * s) * p1 + (s * s * s - s * s) * dt * m1;
    const Eigen::Affine3d g_knee = g_hip * Eigen::Translation3d(knee_t) * R(30, Z);
    const Eigen::Affine3d s_knee = g_knee * t.ibm_knee, s_hip = g_hip * t.ibm_hip;
    Eigen::Matrix3Xd got;
    SkinLbs(SkinningMatrices(a.rig.skeleton, PoseAt(a.rig.skeleton, a.clips[0], time)), a.rig.weights,
            a.rig.mesh.positions, &got);
    const Eigen::Matrix3Xd& rest = a.rig.mesh.positions;
    // Vertex 2: 0.25 Knee + 0.75 Hip; vertex 3: 0.8 Knee + 0.2 Hip.
    const Eigen::Vector3d v2 = 0.25 * (s_knee * rest.col(2)) + 0.75 * (s_hip * rest.col(2));
    EXPECT_LT((got.col(2) - v2).norm(), 1e-6) << time;
    EXPECT_LT((got.col(0) - s_knee * rest.col(0)).norm(), 1e-6) << time;
    EXPECT_LT((got.col(1) - s_hip * rest.col(1)).norm(), 1e-6) << time;
    const Eigen::Vector3d v3 = 0.8 * (s_knee * rest.col(3)) + 0.2 * (s_hip * rest.col(3));
    EXPECT_LT((got.col(3) - v3).norm(), 1e-6) << time;
  }
}

TEST(GltfReaderTest, RealAssetsAtRestAndUnderARigidMotionOfTheRoot) {
  for (const char* file : {"gltf/CesiumMan.glb", "gltf/Fox.glb", "gltf/RiggedFigure.glb"}) {
    GltfAsset asset;
    ASSERT_TRUE(ReadGltf(testing::Fixture(file), &asset, nullptr).ok());
    const Rig& rig = asset.skinned_meshes[0].rig;
    const double diag = rig.mesh.BoundingBoxDiagonal();
    // Rest pose with the bind matrices made from it gives the rest mesh.
    Rig bound = rig;
    std::vector<Eigen::Affine3d> g;
    ComputeGlobalTransforms(bound.skeleton, RestPose(bound.skeleton), &g);
    for (int j = 0; j < bound.skeleton.size(); ++j) bound.skeleton.inverse_bind[j] = g[j].inverse();
    Eigen::Matrix3Xd rest;
    SkinLbs(SkinningMatrices(bound.skeleton, RestPose(bound.skeleton)), bound.weights, bound.mesh.positions, &rest);
    EXPECT_LT(testing::MaxDistance(rest, rig.mesh.positions), 1e-12 * diag) << file;
    // A rigid motion of the root moves every vertex rigidly, in any pose.
    const Clip& clip = asset.skinned_meshes[0].clips[0];
    Pose pose = PoseAt(rig.skeleton, clip, clip.EndTime() * 0.37);
    Eigen::Matrix3Xd before, after;
    SkinLbs(SkinningMatrices(rig.skeleton, pose), rig.weights, rig.mesh.positions, &before);
    const Eigen::Affine3d motion = T(3 * diag, -diag, 0.5 * diag) * R(77, Eigen::Vector3d(1, 2, 3).normalized());
    pose.local[0] = Trs::FromAffine(motion * pose.local[0].ToAffine());
    SkinLbs(SkinningMatrices(rig.skeleton, pose), rig.weights, rig.mesh.positions, &after);
    EXPECT_LT(testing::MaxDistance(after, motion * before), 1e-12 * 10 * diag) << file;
  }
}

TEST(GltfReaderTest, WarnsAboutUnnormalizedWeightsAndQuaternions) {
  GltfAsset asset;
  Warnings w;
  ASSERT_TRUE(ReadGltf(testing::Fixture("gltf/CesiumMan.glb"), &asset, &w).ok());
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("weights of 210 of 3273 vertices did not sum to 1 (sums from 0.18"), std::string::npos) << w[0];
  EXPECT_NEAR(asset.skinned_meshes[0].weight_stats.min_sum, 0.185, 1e-3);
  EXPECT_TRUE(asset.skinned_meshes[0].rig.weights.Validate(asset.skinned_meshes[0].rig.skeleton.size()).ok());
  w.clear();
  ASSERT_TRUE(ReadGltf(testing::Fixture("gltf/SimpleSkin.gltf"), &asset, &w).ok());
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("8 rotation keys were not unit quaternions"), std::string::npos) << w[0];
  for (const Channel& ch : asset.skinned_meshes[0].clips[0].channels) {
    if (ch.path != ChannelPath::kRotation) continue;
    for (int k = 0; k < ch.key_count(); ++k) {
      EXPECT_NEAR(Eigen::Vector4d(&ch.values[4 * k]).norm(), 1.0, 1e-15);
    }
  }
}

struct BadGltf {
  const char* what;
  std::function<void(TestAsset*)> edit;
  std::string message;
};
std::ostream& operator<<(std::ostream& os, const BadGltf& c) { return os << c.what; }

class BadGltfTest : public ::testing::TestWithParam<BadGltf> {};

TEST_P(BadGltfTest, FailsWithAMessageNamingTheFileAndField) {
  TestAsset t = MakeAsset();
  GetParam().edit(&t);
  for (const std::string& data : {t.b.Gltf(), t.b.Glb()}) {
    GltfAsset asset;
    Status s = ParseGltf(data, "bad.glb", ".", &asset, nullptr);
    ASSERT_FALSE(s.ok()) << GetParam().what;
    EXPECT_EQ(s.code(), StatusCode::kBadInput);
    EXPECT_EQ(s.message().rfind("bad.glb: ", 0), 0u) << s.message();
    EXPECT_NE(s.message().find(GetParam().message), std::string::npos) << GetParam().what << ": " << s.message();
  }
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BadGltfTest,
    ::testing::Values(
        BadGltf{"accessor longer than its view", [](TestAsset* t) { t->b.json["accessors"][1]["count"] = 300; },
                "mesh 0 'A' primitive 0 POSITION (accessor 1): 300 elements do not fit in bufferView 1"},
        BadGltf{"joint index beyond the skin",
                [](TestAsset* t) { t->b.bin[t->b.json["bufferViews"][2]["byteOffset"].get<size_t>()] = 7; },
                "JOINTS_0 of vertex 0 refers to joint 7 but the skin has 2"},
        BadGltf{"no POSITION",
                [](TestAsset* t) { t->b.json["meshes"][0]["primitives"][0]["attributes"].erase("POSITION"); },
                "mesh 0 'A' primitive 0: has no POSITION"},
        BadGltf{"NaN position",
                [](TestAsset* t) {
                  const float nan = std::nanf("");
                  std::memcpy(&t->b.bin[t->b.json["bufferViews"][1]["byteOffset"].get<size_t>() + 4], &nan, 4);
                },
                "POSITION of vertex 0 is not finite"},
        BadGltf{"negative weight",
                [](TestAsset* t) {
                  const float neg = -0.5f;
                  std::memcpy(&t->b.bin[t->b.json["bufferViews"][3]["byteOffset"].get<size_t>()], &neg, 4);
                },
                "WEIGHTS_0 of vertex 0 is negative or not finite"},
        BadGltf{"two parents", [](TestAsset* t) { t->b.json["nodes"][3]["children"] = nlohmann::json::array({2}); },
                "node 2 'Knee' has more than one parent"},
        BadGltf{"skin joint missing", [](TestAsset* t) { t->b.json["skins"][0]["joints"][1] = 17; },
                "skins[0].joints[1] is 17; it must be an index of nodes"},
        BadGltf{"output count",
                [](TestAsset* t) {
                  t->b.json["accessors"][t->b.json["animations"][0]["samplers"][1]["output"].get<int>()]["count"] = 5;
                },
                "animation 0 'move' channel 1: 5 output values for 2 keys (CUBICSPLINE needs 3 per key)"},
        BadGltf{"decreasing times",
                [](TestAsset* t) {
                  const float late = 5;
                  std::memcpy(
                      &t->b.bin[t->b.json["bufferViews"]
                                         [t->b.json["accessors"][t->b.json["animations"][0]["samplers"][0]["input"]
                                                                     .get<int>()]["bufferView"]
                                              .get<int>()]["byteOffset"]
                                             .get<size_t>()],
                      &late, 4);
                },
                "key times decrease at key 1"},
        BadGltf{"bad interpolation",
                [](TestAsset* t) { t->b.json["animations"][0]["samplers"][0]["interpolation"] = "SMOOTH"; },
                "unknown interpolation 'SMOOTH'"},
        BadGltf{"weights without joints",
                [](TestAsset* t) { t->b.json["meshes"][1]["primitives"][0]["attributes"].erase("JOINTS_0"); },
                "has WEIGHTS_0 without its JOINTS_0"},
        BadGltf{"image bufferView past the end of its buffer (found by fuzzing)",
                [](TestAsset* t) {
                  t->b.json["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", 8}, {"byteLength", 1 << 20}});
                  const int view = static_cast<int>(t->b.json["bufferViews"].size()) - 1;
                  t->b.json["images"] = {{{"bufferView", view}, {"mimeType", "image/png"}}};
                },
                "image 0: its bufferView runs past the end of its buffer"},
        BadGltf{"sparse accessor without a bufferView claiming 10^9 elements",
                [](TestAsset* t) {
                  const int p1 = t->b.json["meshes"][0]["primitives"][1]["attributes"]["POSITION"].get<int>();
                  t->b.json["accessors"][p1].erase("bufferView");
                  t->b.json["accessors"][p1]["count"] = 1000000000;
                },
                "primitive 1 POSITION (accessor 5): needs 3000000000 more values than a file of"},
        BadGltf{"float joints",
                [](TestAsset* t) {
                  t->b.json["accessors"][2]["componentType"] = 5126;
                  t->b.json["accessors"][2]["count"] = 0;
                },
                "JOINTS_0/WEIGHTS_0 are not one VEC4 per vertex"}));

// One large sampler referenced by many channels: each channel materializes
// the keys again, so a few kilobytes of JSON could otherwise make the reader
// allocate far beyond the size of the file.
TEST(GltfReaderTest, MemoryStaysBoundedByTheInputWhenOneAccessorIsReadManyTimes) {
  TestAsset t = MakeAsset();
  const size_t keys = 100000;
  std::vector<float> times(keys), rotations(4 * keys, 0.0f);
  for (size_t k = 0; k < keys; ++k) {
    times[k] = static_cast<float>(k);
    rotations[4 * k + 3] = 1;
  }
  const int in = t.b.AddFloats(times, "SCALAR", keys);
  const int out = t.b.AddFloats(rotations, "VEC4", keys);
  nlohmann::json anim;
  anim["samplers"] = {{{"input", in}, {"output", out}}};
  anim["channels"] = nlohmann::json::array();
  const int first_extra = static_cast<int>(t.b.json["nodes"].size());
  const int channels = 64;
  for (int c = 0; c < channels; ++c) {
    t.b.json["nodes"].push_back({{"name", "extra" + std::to_string(c)}});
    anim["channels"].push_back({{"sampler", 0}, {"target", {{"node", first_extra + c}, {"path", "rotation"}}}});
  }
  t.b.json["animations"].push_back(anim);
  const std::string glb = t.b.Glb();
  // 5 values per key and channel: far more than 2 per byte of the file.
  ASSERT_GT(5.0 * keys * channels, 2.0 * 2 * glb.size() + (1 << 24));
  GltfAsset asset;
  Status s = ParseGltf(glb, "many.glb", ".", &asset, nullptr);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_NE(s.message().find("many.glb: animation 1 channel "), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("the file claims far more data than it holds"), std::string::npos) << s.message();
  // A few channels on the same sampler are within the budget.
  while (t.b.json["animations"][1]["channels"].size() > 8) t.b.json["animations"][1]["channels"].erase(8);
  ASSERT_EQ(t.b.json["animations"][1]["channels"].size(), 8u);
  s = ParseGltf(t.b.Glb(), "few.glb", ".", &asset, nullptr);
  EXPECT_TRUE(s.ok()) << s.message();
}

TEST(GltfReaderTest, TruncatedAndMalformedFilesFailCleanly) {
  TestAsset t = MakeAsset();
  const std::string glb = t.b.Glb();
  for (size_t cut : {size_t(0), size_t(3), size_t(12), size_t(20), glb.size() / 2, glb.size() - 1}) {
    GltfAsset asset;
    Status s = ParseGltf(glb.substr(0, cut), "cut.glb", ".", &asset, nullptr);
    EXPECT_FALSE(s.ok()) << cut;
    EXPECT_EQ(s.message().rfind("cut.glb: ", 0), 0u) << s.message();
  }
  GltfAsset asset;
  Status s = ParseGltf("{\"asset\": {\"version\": \"2.0\"}, \"nodes\": [", "broken.gltf", ".", &asset, nullptr);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("broken.gltf: not a valid glTF file"), std::string::npos) << s.message();
  s = ReadGltf("/nonexistent/x.glb", &asset, nullptr);
  EXPECT_NE(s.message().find("/nonexistent/x.glb: cannot open"), std::string::npos);
}

}  // namespace
}  // namespace skinfit
