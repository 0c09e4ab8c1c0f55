// Vertex identity (io/control_points.h, io/assimp_reader.h): an FBX or Collada
// rig's vertex i is the file's control point i, checked against Blender's
// own FBX and Collada importers (fixtures/reference/blender_RiggedSimple_*.json
// hold Blender's imported mesh, whose vertex i is the file's control point
// i); the scanners on hand-written files; the Collada checks; and the
// correspondence measure (io/correspondence.h) on known answers.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <numeric>
#include <fstream>
#include <random>
#include <unistd.h>

#include "io/assimp_reader.h"
#include "io/control_points.h"
#include "io/correspondence.h"
#include "io/input_files.h"
#include "io/load_examples.h"
#include "io/sequence.h"
#include "model/lbs.h"
#include "model/pose.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

Eigen::Matrix3Xd BlenderRest(const std::string& file) {
  std::string text;
  EXPECT_TRUE(ReadFileToString(testing::Fixture("reference/" + file), &text).ok());
  const std::vector<double> v = nlohmann::json::parse(text)["rest"].get<std::vector<double>>();
  return Eigen::Map<const Eigen::Matrix3Xd>(v.data(), 3, static_cast<Eigen::Index>(v.size() / 3));
}

struct IdentityCase {
  const char* file;
  const char* reference;
};

class VertexIdentity : public ::testing::TestWithParam<IdentityCase> {};

TEST_P(VertexIdentity, VertexIIsBlendersImportedVertexI) {
  GltfAsset asset;
  Warnings warnings;
  ASSERT_TRUE(ReadAssimpAsset(testing::Fixture(std::string("fbx/") + GetParam().file), &asset, &warnings).ok());
  ASSERT_EQ(asset.skinned_meshes.size(), 1u);
  const Rig& rig = asset.skinned_meshes[0].rig;
  const Eigen::Matrix3Xd blender = BlenderRest(GetParam().reference);
  // Every vertex records its control point, and the control points are
  // Blender's vertices, one for one.
  ASSERT_EQ(static_cast<int>(rig.mesh.source_vertex.size()), rig.mesh.vertex_count());
  ASSERT_EQ(rig.mesh.source_count(), blender.cols());
  Eigen::Matrix3Xd rest;
  SkinLbs(SkinningMatrices(rig.skeleton, rig.CompletePose(RestPose(rig.skeleton))), rig.weights, rig.mesh.positions,
          &rest);
  const double diagonal = BoundingBoxDiagonal(blender);
  double worst = 0;
  for (int v = 0; v < rig.mesh.vertex_count(); ++v) {
    worst = std::max(worst, (rest.col(v) - blender.col(rig.mesh.source_vertex[v])).norm() / diagonal);
  }
  EXPECT_LT(worst, 1e-5);
  // No split: vertex i is control point i.
  for (int v = 0; v < std::min<int>(rig.mesh.vertex_count(), static_cast<int>(blender.cols())); ++v) {
    ASSERT_EQ(rig.mesh.source_vertex[v], v) << v;
  }
}

INSTANTIATE_TEST_SUITE_P(Files, VertexIdentity,
                         ::testing::Values(IdentityCase{"RiggedSimple.fbx", "blender_RiggedSimple_fbx.json"},
                                           IdentityCase{"RiggedSimple.dae", "blender_RiggedSimple_dae.json"}));

TEST(ControlPoints, AsciiFbx7ArraysAnd6xLists) {
  const std::string v7 =
      "; FBX 7.4.0 project file\n"
      "Objects:  {\n"
      "  Geometry: 10, \"Geometry::Quad\", \"Mesh\" {\n"
      "    Vertices: *12 {\n      a: 0,0,0,1,0,0,1,1,0,\n0,1,0\n    }\n"
      "    PolygonVertexIndex: *4 {\n      a: 0,1,2,-4\n    }\n"
      "  }\n"
      "  Geometry: 11, \"Geometry::Shape\", \"Shape\" {\n    Vertices: *3 {\n      a: 1,1,1\n    }\n  }\n"
      "}\n";
  std::vector<ControlPointMesh> meshes;
  ASSERT_TRUE(ReadFbxControlPoints(v7, "q.fbx", &meshes).ok());
  ASSERT_EQ(meshes.size(), 1u);  // the shape has no polygons
  EXPECT_EQ(meshes[0].name, "Quad");
  EXPECT_EQ(meshes[0].point_count(), 4);
  EXPECT_EQ(meshes[0].polygon_sizes, std::vector<int>({4}));
  EXPECT_EQ(meshes[0].corners, std::vector<int>({0, 1, 2, 3}));
  const std::string v6 =
      "Objects:  {\n  Model: \"Model::Tri\", \"Mesh\" {\n    Vertices: 0,0,0,1,0,0,\n 0,1,0\n"
      "    PolygonVertexIndex: 2,1,-1\n  }\n}\n";
  ASSERT_TRUE(ReadFbxControlPoints(v6, "t.fbx", &meshes).ok());
  ASSERT_EQ(meshes.size(), 1u);
  EXPECT_EQ(meshes[0].name, "Tri");
  EXPECT_EQ(meshes[0].corners, std::vector<int>({2, 1, 0}));
  // A corner past the control points is refused, naming the geometry.
  const Status s = ReadFbxControlPoints(Replace(v7, "0,1,2,-4", "0,1,7,-4"), "q.fbx", &meshes);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("Geometry 'Quad' PolygonVertexIndex"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("control point 7 of 4"), std::string::npos) << s.message();
}

TEST(ControlPoints, BinaryFbxCutShortIsAnErrorNotARead) {
  std::string bytes;
  ASSERT_TRUE(ReadFileToString(testing::Fixture("fbx/RiggedSimple.fbx"), &bytes, InputKind::kBinary).ok());
  std::vector<ControlPointMesh> meshes;
  ASSERT_TRUE(ReadFbxControlPoints(bytes, "r.fbx", &meshes).ok());
  ASSERT_EQ(meshes.size(), 1u);
  EXPECT_EQ(meshes[0].point_count(), 96);
  for (size_t cut : {bytes.size() / 3, bytes.size() / 2, bytes.size() - 200}) {
    const Status s = ReadFbxControlPoints(bytes.substr(0, cut), "r.fbx", &meshes);
    EXPECT_FALSE(s.ok()) << cut;
    EXPECT_NE(s.message().find("r.fbx: FBX: "), std::string::npos) << s.message();
  }
}

struct ColladaCase {
  const char* name;
  const char* from;
  const char* to;
  const char* message;
};

class ColladaChecks : public ::testing::TestWithParam<ColladaCase> {};

TEST_P(ColladaChecks, AreRefusedNamingTheElement) {
  std::string text;
  ASSERT_TRUE(ReadFileToString(testing::Fixture("fbx/RiggedSimple.dae"), &text).ok());
  std::vector<ControlPointMesh> meshes;
  ASSERT_TRUE(ReadColladaControlPoints(text, "r.dae", &meshes).ok());
  const ColladaCase& c = GetParam();
  const Status s = ReadColladaControlPoints(Replace(text, c.from, c.to), "r.dae", &meshes);
  ASSERT_FALSE(s.ok()) << c.name;
  EXPECT_NE(s.message().find(c.message), std::string::npos) << s.message();
  EXPECT_EQ(s.message().rfind("r.dae: Collada: ", 0), 0u) << s.message();
}

INSTANTIATE_TEST_SUITE_P(
    Mutations, ColladaChecks,
    ::testing::Values(ColladaCase{"up_axis", "<up_axis>Z_UP</up_axis>", "<up_axis>W_UP</up_axis>",
                                  "'W_UP' is not X_UP, Y_UP or Z_UP"},
                      ColladaCase{"stride 0", "stride=\"3\"", "stride=\"0\"", "is not a whole number of 1 or more"},
                      ColladaCase{"stride NaN", "stride=\"3\"", "stride=\"NaN\"", "is not a whole number of 1 or more"},
                      ColladaCase{"stride -3", "stride=\"3\"", "stride=\"-3\"", "is not a whole number of 1 or more"},
                      ColladaCase{"count past the array", "<accessor source=\"#Cylinder-mesh-positions-array\" count=\"",
                                  "<accessor source=\"#Cylinder-mesh-positions-array\" count=\"9", "read past"},
                      ColladaCase{"array count against its text", "-mesh-positions-array\" count=\"",
                                  "-mesh-positions-array\" count=\"1", "its text holds"},
                      ColladaCase{"bind-shape joint index", "<v>", "<v>-1 ", "the bind shape"},
                      ColladaCase{"NaN key time", "input-array\" count=\"250\">0.04166662", "input-array\" count=\"250\">NaN",
                                  "is 'NaN', not a finite number"}),
    [](const ::testing::TestParamInfo<ColladaCase>& info) {
      std::string n = info.param.name;
      for (char& ch : n)
        if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
      return n;
    });

// ------------------------------------------------------------ correspondence

// A grid of n x n vertices in the z = 0 plane, two triangles per cell.
void Grid(int n, Eigen::Matrix3Xd* points, Eigen::Matrix3Xi* triangles) {
  points->resize(3, n * n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) points->col(i * n + j) = Eigen::Vector3d(i, j, 0) / (n - 1);
  triangles->resize(3, 2 * (n - 1) * (n - 1));
  int t = 0;
  for (int i = 0; i + 1 < n; ++i) {
    for (int j = 0; j + 1 < n; ++j) {
      const int a = i * n + j;
      triangles->col(t++) = Eigen::Vector3i(a, a + n, a + 1);
      triangles->col(t++) = Eigen::Vector3i(a + 1, a + n, a + n + 1);
    }
  }
}

TEST(Correspondence, ShuffledOrdersTearAndPosesOfTheSameMeshDoNot) {
  Eigen::Matrix3Xd rest;
  Eigen::Matrix3Xi tri;
  Grid(40, &rest, &tri);
  const auto edges = MeshEdges(tri);
  EXPECT_EQ(edges.size(), size_t(3 * 39 * 39 + 2 * 39));  // interior diagonals + grid lines
  const double diag = BoundingBoxDiagonal(rest);
  EXPECT_EQ(MeasureCorrespondence(edges, rest, rest, diag).torn, 0);
  // A bend about the x axis by 90 degrees over the grid, a 2x stretch in one
  // half and a region moved by 20% of the diagonal with a sharp border: none
  // is refused.
  Eigen::Matrix3Xd bent = rest, region = rest;
  for (int v = 0; v < rest.cols(); ++v) {
    const double y = rest(1, v), a = y * M_PI / 2;
    bent.col(v) = Eigen::Vector3d(rest(0, v) + std::max(0.0, rest(0, v) - 0.5), std::sin(a) / (M_PI / 2),
                                  (1 - std::cos(a)) / (M_PI / 2));
    if (rest(0, v) < 0.3 && rest(1, v) < 0.3) region.col(v) += Eigen::Vector3d(0, 0, 0.2 * diag);
  }
  EXPECT_EQ(MeasureCorrespondence(edges, rest, bent, diag).torn, 0);
  const Correspondence moved = MeasureCorrespondence(edges, rest, region, diag);
  EXPECT_GT(moved.torn, 0);  // the border tears
  EXPECT_LT(moved.torn_fraction(), 0.05);
  // The same points in another order: nearly every edge tears.
  std::vector<int> perm(rest.cols());
  std::iota(perm.begin(), perm.end(), 0);
  std::mt19937 rng(7);
  std::shuffle(perm.begin(), perm.end(), rng);
  Eigen::Matrix3Xd shuffled(3, rest.cols());
  for (int v = 0; v < rest.cols(); ++v) shuffled.col(v) = rest.col(perm[v]);
  const Correspondence c = MeasureCorrespondence(edges, rest, shuffled, diag);
  EXPECT_GT(c.torn_fraction(), 0.9);
  EXPECT_GT(c.torn_fraction(), kMaxTornFraction);
  const std::string finding = CorrespondenceFinding(c, rest, shuffled);
  EXPECT_NE(finding.find("is vertex i for"), std::string::npos) << finding;
}

// A rig whose vertices record DCC vertices in another order of the same
// count (a glTF exporter's order against the DCC's): a target in the rig's
// order is taken as it is, one in the DCC's order is mapped (the order whose
// edges hold), one in neither is refused.
TEST(Correspondence, TheSameCountInTheDccsOrderIsMapped) {
  Rig rig;
  Grid(12, &rig.mesh.positions, &rig.mesh.triangles);
  rig.skeleton.AddJoint("root", -1, Trs());
  const int n = rig.mesh.vertex_count();
  std::vector<int> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  std::mt19937 rng(11);
  std::shuffle(perm.begin(), perm.end(), rng);
  rig.mesh.source_vertex = perm;  // rig vertex v is DCC vertex perm[v]
  // The pose: the grid lifted into a bowl, z = x^2 + y^2 (edges kept within
  // a factor of 3).
  Eigen::Matrix3Xd posed = rig.mesh.positions;
  for (int v = 0; v < n; ++v) posed(2, v) = posed.col(v).head<2>().squaredNorm();
  const std::string dir = ::testing::TempDir() + "/skinfit_dcc_same_count_" + std::to_string(getpid());
  ASSERT_EQ(system(("mkdir -p '" + dir + "'").c_str()), 0);
  auto write = [&](const std::string& name, const std::vector<int>& order) {
    std::ofstream obj(dir + "/" + name);
    obj.precision(17);
    for (int i = 0; i < n; ++i) obj << "v " << posed(0, order[i]) << " " << posed(1, order[i]) << " " << posed(2, order[i]) << "\n";
  };
  std::vector<int> rig_order(n), dcc_order(n), neither(n);
  std::iota(rig_order.begin(), rig_order.end(), 0);
  for (int v = 0; v < n; ++v) dcc_order[perm[v]] = v;  // DCC vertex i is rig vertex dcc_order[i]
  neither = rig_order;
  std::shuffle(neither.begin(), neither.end(), rng);
  write("rig.obj", rig_order);
  write("dcc.obj", dcc_order);
  write("neither.obj", neither);
  const std::string sequence = R"({"skinfit_sequence": 1, "rest": "rest.obj", "fps": 24, "frames": [
      {"name": "rig", "target": "rig.obj"}, {"name": "dcc", "target": "dcc.obj"}]})";
  SequenceFile file;
  ASSERT_TRUE(ParseSequence(sequence, dir + "/seq.json", &file).ok());
  LoadedExamples le;
  const Status s = LoadExamplesForRig(file.frames, rig, "frame", &le, nullptr, ExternalUris::kAllow);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(le.examples.size(), 2);
  EXPECT_LT((le.examples.Target(0) - posed).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((le.examples.Target(1) - posed).cwiseAbs().maxCoeff(), 1e-12);
  const std::string bad = R"({"skinfit_sequence": 1, "rest": "rest.obj", "fps": 24, "frames": [
      {"name": "neither", "target": "neither.obj"}]})";
  ASSERT_TRUE(ParseSequence(bad, dir + "/seq.json", &file).ok());
  const Status refused = LoadExamplesForRig(file.frames, rig, "frame", &le, nullptr, ExternalUris::kAllow);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.message().find("frame 'neither': target " + dir + "/neither.obj is not the rig's mesh vertex for vertex"),
            std::string::npos)
      << refused.message();
  ASSERT_EQ(system(("rm -rf '" + dir + "'").c_str()), 0);
}

}  // namespace
}  // namespace skinfit
