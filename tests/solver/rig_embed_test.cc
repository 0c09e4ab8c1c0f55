#include "solver/rig_embed.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "io/rig_reader.h"
#include "model/animation.h"
#include "model/lbs.h"
#include "model/pose.h"
#include "pipeline/rig_job.h"
#include "tests/solver/joint_match.h"
#include "tests/solver/rig_shapes.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

// The clip's error of the embedded rig (each embedded joint moved by the
// asset joint nearest to it, the bound weights) against the asset's own
// skin, RMS over vertices and `frames` frames of clip 0, / diagonal.
double ClipError(const Rig& asset, const Clip& clip, const Skeleton& embedded, const SkinWeights& bound, int frames) {
  const Eigen::Matrix3Xd truth = JointPositions(asset.skeleton), rig = JointPositions(embedded);
  std::vector<int> source(embedded.size());
  for (int r = 0; r < embedded.size(); ++r) {
    double best = 1e300;
    for (int a = 0; a < asset.skeleton.size(); ++a) {
      const double d = (truth.col(a) - rig.col(r)).norm();
      if (asset.skeleton.deforms[a] && d < best) best = d, source[r] = a;
    }
  }
  double sum = 0;
  long count = 0;
  for (int f = 0; f < frames; ++f) {
    const double t = clip.StartTime() + (clip.EndTime() - clip.StartTime()) * f / std::max(1, frames - 1);
    const std::vector<Eigen::Affine3d> m = SkinningMatrices(asset.skeleton, PoseAt(asset.skeleton, clip, t));
    std::vector<Eigen::Affine3d> mr(embedded.size());
    for (int r = 0; r < embedded.size(); ++r) mr[r] = m[source[r]];
    Eigen::Matrix3Xd own, ours;
    SkinLbs(m, asset.weights, asset.mesh.positions, &own);
    SkinLbs(mr, bound, asset.mesh.positions, &ours);
    sum += (own - ours).colwise().squaredNorm().sum();
    count += own.cols();
  }
  return std::sqrt(sum / count) / asset.mesh.BoundingBoxDiagonal();
}

TEST(RigEmbedTest, BuiltInTemplatesAreValidAndMirrored) {
  for (const RigTemplate& t : {BipedTemplate(), QuadrupedTemplate()}) {
    ASSERT_TRUE(t.Validate().ok()) << t.name;
    for (int j = 0; j < t.size(); ++j) {
      const std::string& n = t.names[j];
      if (n.size() < 2 || n.substr(n.size() - 2) != "_L") continue;
      const int r = std::find(t.names.begin(), t.names.end(), n.substr(0, n.size() - 2) + "_R") - t.names.begin();
      ASSERT_LT(r, t.size()) << n;
      EXPECT_EQ(t.joints(0, j), -t.joints(0, r)) << n;
      EXPECT_EQ(t.joints.col(j).tail<2>(), t.joints.col(r).tail<2>()) << n;
    }
  }
  EXPECT_EQ(BipedTemplate().size(), 21);
  EXPECT_EQ(QuadrupedTemplate().size(), 23);
}

// A figure made around the biped template scaled (1.7 tall, arms 20
// degrees further down, Z up and facing +X): the embedding finds its
// frame and its joints, left and right exact mirror images.
TEST(RigEmbedTest, FindsTheJointsOfAFigureMadeAroundThem) {
  Eigen::Matrix3Xd truth;
  const Mesh mesh = testing::BipedFigure(1.7, 1.5, 0.42, 20 * M_PI / 180, 0.045, 0.03, &truth);
  Skeleton sk;
  EmbedSummary sum;
  ASSERT_TRUE(EmbedTemplate(mesh, BipedTemplate(), EmbedOptions(), &sk, &sum).ok()) << sum.message;
  EXPECT_EQ(sum.topology.piece_sizes.size(), 1u);
  EXPECT_EQ(sum.up, "+z");
  EXPECT_EQ(sum.front, "+x");
  EXPECT_EQ(sum.lateral, "+y");
  EXPECT_EQ(sum.mirror_pairs, 8);
  EXPECT_EQ(sum.outside_after, 0);
  const Eigen::Matrix3Xd p = JointPositions(sk);
  const double diagonal = mesh.BoundingBoxDiagonal();
  double worst = 0;
  for (int j = 0; j < sk.size(); ++j) worst = std::max(worst, (p.col(j) - truth.col(j)).norm() / diagonal);
  std::printf("figure: worst joint %.4f of the diagonal\n", worst);
  EXPECT_LT(worst, 0.019);  // measured 0.0172 (the head, placed where the neck's section widens)
  // Mirror pairs: exact.
  const int l = sk.Find("Hand_L"), r = sk.Find("Hand_R");
  const double mid = 0.5 * (mesh.positions.row(1).maxCoeff() + mesh.positions.row(1).minCoeff());
  EXPECT_NEAR(p(1, l) - mid, mid - p(1, r), 1e-12);
  EXPECT_EQ(p(0, l), p(0, r));
  EXPECT_EQ(p(2, l), p(2, r));
  EXPECT_NEAR(p(1, sk.Find("Head")), mid, 1e-12);
  // Up given, front auto: the same frame and joints; up given as the mirror
  // axis: a frame with that up.
  EmbedOptions given;
  given.up = "+z";
  Skeleton again;
  ASSERT_TRUE(EmbedTemplate(mesh, BipedTemplate(), given, &again, &sum).ok()) << sum.message;
  EXPECT_EQ(sum.front, "+x");
  EXPECT_EQ(JointPositions(again), p);
  given.up = "+y";
  ASSERT_TRUE(EmbedTemplate(mesh, BipedTemplate(), given, &again, &sum).ok()) << sum.message;
  EXPECT_EQ(sum.up, "+y");
}

TEST(RigEmbedTest, OpenAndSeveralPieceMeshesAreBadInput) {
  Eigen::Matrix3Xd truth;
  Mesh mesh = testing::BipedFigure(1, 1, 0.25, 0, 0.05, 0.035, &truth);
  Mesh open = mesh;
  open.triangles.conservativeResize(3, mesh.triangles.cols() - 2);  // the last two triangles (one hole or two)
  MeshTopology topo;
  Status s = CheckClosedOnePiece(open, 1e-7, &topo);
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_GE(topo.boundary_edges, 4);
  EXPECT_NE(s.message().find("the mesh is not closed: " + std::to_string(topo.boundary_edges) + " boundary edges in"),
            std::string::npos)
      << s.message();
  Mesh two = mesh;
  const int v = mesh.vertex_count(), t = mesh.triangles.cols();
  two.positions.conservativeResize(3, 2 * v);
  two.positions.rightCols(v) = mesh.positions.colwise() + Eigen::Vector3d(3, 0, 0);
  two.triangles.conservativeResize(3, 2 * t);
  two.triangles.rightCols(t) = mesh.triangles.array() + v;
  s = CheckClosedOnePiece(two, 1e-7, &topo);
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  const std::string n = std::to_string(v);
  EXPECT_NE(s.message().find("the mesh is 2 pieces (" + n + ", " + n + " welded vertices)"), std::string::npos)
      << s.message();
  Skeleton sk;
  EXPECT_EQ(EmbedTemplate(two, BipedTemplate(), EmbedOptions(), &sk, nullptr).code(), StatusCode::kBadInput);
  EXPECT_TRUE(CheckClosedOnePiece(mesh, 1e-7, &topo).ok());
}

// The acceptance runs: the asset's rest mesh only (its joints are the
// known answer), the built-in template, bind's weights.
struct Acceptance {
  JointMatch joints;
  double clip_error = 0, own_skeleton_bind_error = 0;
};

Acceptance RunAcceptance(const std::string& fixture, const std::string& tmpl_name) {
  const RigSource src = testing::FixtureRig(fixture);
  const Rig& asset = src.rig();
  RigTemplate tmpl;
  RigJobOptions options;
  EXPECT_TRUE(ResolveTemplate(tmpl_name, options, ExternalUris::kInsideAssetFolder, &tmpl, nullptr).ok());
  Mesh mesh;
  mesh.positions = asset.mesh.positions;
  mesh.triangles = asset.mesh.triangles;
  RigJobResult result;
  const Status s = RunRigJob(mesh, tmpl, options, tmpl.name, &result);
  EXPECT_TRUE(s.ok()) << s.message();
  Acceptance a;
  if (!s.ok()) return a;
  a.joints = MatchJoints(asset, JointPositions(asset.skeleton), JointPositions(result.skeleton),
                         asset.mesh.BoundingBoxDiagonal());
  const Clip& clip = src.mesh().clips.at(0);
  a.clip_error = ClipError(asset, clip, result.skeleton, result.bind.weights, 12);
  SkinWeights own_bind;
  EXPECT_TRUE(BindWeights(asset, BindOptions(), &own_bind, nullptr).ok());
  a.own_skeleton_bind_error = ClipError(asset, clip, asset.skeleton, own_bind, 12);
  std::printf("%s: frame up %s front %s; %d significant joints, %.3f within 2%%, median %.4f; clip error %.5f "
              "(bind on its own skeleton %.5f) of the diagonal; outside %d\n",
              fixture.c_str(), result.embed.up.c_str(), result.embed.front.c_str(), a.joints.heavy,
              static_cast<double>(a.joints.near) / a.joints.heavy, a.joints.median, a.clip_error, a.own_skeleton_bind_error, result.embed.outside_after);
  EXPECT_EQ(result.embed.outside_after, 0);
  return a;
}

TEST(RigEmbedTest, CesiumManWithTheBipedTemplate) {
  // Measured: 6 joints carry >= 2% of the skin; 3 of them within 2% of the
  // diagonal, median 0.0157; clip error 0.00391 (bind on CesiumMan's own
  // skeleton: 0.00636). Before the neck / head / ankle features and the
  // leaves' end joints: 1, 0.0234, 0.00572.
  const Acceptance a = RunAcceptance("gltf/CesiumMan.glb", "biped");
  EXPECT_EQ(a.joints.heavy, 6);
  EXPECT_GE(a.joints.near, 3);
  EXPECT_LT(a.joints.median, 0.0165);
  EXPECT_LT(a.clip_error, 0.0042);
}

TEST(RigEmbedTest, FoxWithTheQuadrupedTemplate) {
  // Measured: 17 joints carry >= 2% of the skin; 11 of them within 2% of
  // the diagonal, median 0.0099; clip error 0.00566 (bind on the Fox's own
  // skeleton: 0.01365; 0.00602 before the leaves' end joints).
  const Acceptance a = RunAcceptance("gltf/Fox.glb", "quadruped");
  EXPECT_EQ(a.joints.heavy, 17);
  EXPECT_GE(a.joints.near, 11);
  EXPECT_LT(a.joints.median, 0.0104);
  EXPECT_LT(a.clip_error, 0.0059);
}

}  // namespace
}  // namespace skinfit
