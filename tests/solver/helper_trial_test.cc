// Placement's trial fits on part of the mesh (solver/helper_fit_internal.h,
// TrialPart): the rings a part grows by, and a trial on a part against the
// same trial on the whole mesh.
#include <gtest/gtest.h>

#include "io/gltf_reader.h"
#include "model/deformer.h"
#include "model/weld.h"
#include "solver/evaluation.h"
#include "solver/helper_fit.h"
#include "solver/helper_fit_internal.h"
#include "solver/synthesis.h"
#include "solver/vertex_part.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

using helper_fit_internal::FitTowardPrior;
using helper_fit_internal::MakeTrialPart;
using helper_fit_internal::PlacementMesh;
using helper_fit_internal::TrialPart;
using helper_fit_internal::ValidationErms;

std::vector<int> Grown(const VertexNeighbours& nb, const std::vector<int>& cell, int start, int rings) {
  std::vector<char> in(cell.size(), 0);
  in[start] = 1;
  return GrowRings(nb, cell, rings, &in);
}

// A strip 0-1-2 over 3-4-5; vertex 6 lies on 5 (a seam) and starts a
// triangle of its own with 7 and 8.
TEST(VertexPartTest, RingsFollowTrianglesAndWeldCells) {
  Mesh m;
  m.positions.resize(3, 9);
  m.positions << 0, 1, 2, 0, 1, 2, 2, 3, 3,  //
      1, 1, 1, 0, 0, 0, 0, 0, 1,             //
      0, 0, 0, 0, 0, 0, 0, 0, 0;
  m.triangles.resize(3, 5);
  m.triangles << 0, 1, 1, 2, 6,  //
      1, 4, 2, 5, 7,             //
      3, 3, 4, 4, 8;
  const VertexNeighbours nb(m);
  const std::vector<int> cell = WeldRepresentatives(m.positions, 0);
  ASSERT_EQ(cell[6], 5);
  EXPECT_EQ(Grown(nb, cell, 0, 0), (std::vector<int>{0}));
  EXPECT_EQ(Grown(nb, cell, 0, 1), (std::vector<int>{0, 1, 3}));
  EXPECT_EQ(Grown(nb, cell, 0, 2), (std::vector<int>{0, 1, 2, 3, 4}));
  // Vertex 5 brings its seam twin 6 in the same ring; 6's triangle follows.
  EXPECT_EQ(Grown(nb, cell, 0, 3), (std::vector<int>{0, 1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(Grown(nb, cell, 0, 4), (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7, 8}));
  EXPECT_EQ(Grown(nb, cell, 8, 1), (std::vector<int>{5, 6, 7, 8}));
  // Of {0..4}, the vertices whose neighbours are all in it: 0, 1 and 3.
  EXPECT_EQ(InteriorVertices(nb, {0, 1, 2, 3, 4}, 1), (std::vector<int>{0, 1, 3}));
}

// CesiumMan with targets made by DQS of 24 random poses (45 degrees); every
// 4th validates.
struct CesiumManSet {
  Rig rig;
  ExampleSet examples;
  ValidationFold fold;
};

CesiumManSet MakeCesiumManSet() {
  CesiumManSet s;
  GltfAsset asset;
  EXPECT_TRUE(ReadGltf(testing::Fixture("gltf/CesiumMan.glb"), &asset, nullptr).ok());
  s.rig = asset.skinned_meshes[0].rig;
  const std::vector<Pose> poses = RandomPoses(s.rig.skeleton, 24, 45, 5);
  s.examples.targets.resize(3 * poses.size(), s.rig.mesh.vertex_count());
  for (size_t e = 0; e < poses.size(); ++e) {
    Example example;
    example.name = "p" + std::to_string(e);
    example.pose = poses[e];
    s.examples.examples.push_back(example);
    s.examples.Target(static_cast<int>(e)) = Deform(s.rig, poses[e], Deformer::kDqs);
    (e % 4 == 3 ? s.fold.validation : s.fold.fit).push_back(static_cast<int>(e));
  }
  s.examples.training = s.examples.size();
  return s;
}

// CesiumMan's DQS of random poses, the weights fitted (with smoothness, so
// that the part grows by rings); then a twist helper at a joint of the leg
// or arm, its trial fit on the part against the same fit on every vertex.
TEST(HelperTrialTest, APartsTrialFitIsTheWholeMeshsWhereItKeepsIt) {
  const CesiumManSet set = MakeCesiumManSet();
  const Rig& input = set.rig;
  const ExampleSet& ex = set.examples;
  const ValidationFold& fold = set.fold;
  const int v_count = input.mesh.vertex_count();
  FitOptions o;
  o.smoothness = 1e-3;
  o.exact_support = false;
  o.threads = 2;
  const SkinWeights prior = input.weights;
  Rig current = input;
  ASSERT_TRUE(FitTowardPrior(current, prior, ex, fold.fit, o, &current.weights).ok());
  const PlacementMesh mesh(current, o);
  ASSERT_EQ(mesh.rings, 2);
  // Every joint with a parent and a child that takes a part; the smallest part.
  TrialPart part;
  HelperBone helper;
  for (int j = 1; j < current.skeleton.size(); ++j) {
    int child = -1;
    for (int c = j + 1; c < current.skeleton.size() && child < 0; ++c)
      if (current.skeleton.parents[c] == j) child = c;
    if (child < 0 || current.skeleton.parents[j] < 0) continue;
    HelperBone h;
    h.type = HelperType::kTwist;
    h.joint = j;
    h.name = "trial_twist";
    h.axis = BoneAxis(current.skeleton, j);
    h.alpha = 0.5;
    TrialPart p;
    if (MakeTrialPart(mesh, current, prior, ex, o, h, &p) &&
        (part.part.vertices.empty() || p.part.vertices.size() < part.part.vertices.size())) {
      part = std::move(p);
      helper = h;
    }
  }
  ASSERT_FALSE(part.part.vertices.empty());
  const int kept = static_cast<int>(part.kept.size()), solved = static_cast<int>(part.part.vertices.size());
  RecordProperty("part", std::to_string(kept) + " kept, " + std::to_string(solved) + " solved of " +
                             std::to_string(v_count) + " at " + current.skeleton.names[helper.joint]);
  EXPECT_GT(kept, 50);
  EXPECT_LT(kept, solved);
  EXPECT_LT(solved, 0.6 * v_count);
  Rig trial = current;
  ASSERT_TRUE(AddHelperJoint(&helper, &trial.skeleton).ok());
  trial.helpers.push_back(helper);
  SkinWeights whole, on_part;
  ASSERT_TRUE(FitTowardPrior(trial, prior, ex, fold.fit, o, &whole).ok());
  ASSERT_TRUE(FitTowardPrior(trial, prior, ex, fold.fit, o, &on_part, &part, &current.weights).ok());
  const Eigen::MatrixXd dense_whole = whole.ToDense(trial.skeleton.size());
  const Eigen::MatrixXd dense_part = on_part.ToDense(trial.skeleton.size());
  const Eigen::MatrixXd dense_current = current.weights.ToDense(trial.skeleton.size());
  std::vector<char> is_kept(v_count, 0);
  for (int i : part.kept) is_kept[part.part.vertices[i]] = 1;
  double kept_gap = 0, outside_gap = 0, outside_moved = 0;
  int helper_outside = 0;
  for (int v = 0; v < v_count; ++v) {
    if (is_kept[v]) {
      kept_gap = std::max(kept_gap, (dense_part.row(v) - dense_whole.row(v)).cwiseAbs().maxCoeff());
    } else {
      outside_gap = std::max(outside_gap, (dense_part.row(v) - dense_current.row(v)).cwiseAbs().maxCoeff());
      outside_moved = std::max(outside_moved, (dense_whole.row(v) - dense_current.row(v)).cwiseAbs().maxCoeff());
      helper_outside += dense_whole(v, helper.helper_joint) > 0 ? 1 : 0;
    }
  }
  Rig a = trial, b = trial;
  a.weights = whole;
  b.weights = on_part;
  const double erms_whole = ValidationErms(a, ex, fold.validation, 2);
  const double erms_part = ValidationErms(b, ex, fold.validation, 2);
  RecordProperty("kept_gap", testing::Sci(kept_gap));
  RecordProperty("outside_moved", testing::Sci(outside_moved) + " on " + std::to_string(helper_outside));
  RecordProperty("erms", testing::Sci(erms_whole) + " whole, " + testing::Sci(erms_part) + " part");
  // The kept vertices get the whole mesh's weights (measured: equal to the
  // last bit); the others keep the current fit's.
  EXPECT_LE(kept_gap, 1e-12);
  EXPECT_EQ(outside_gap, 0);
  // What the part leaves out: the whole mesh's fit gives the helper a
  // little weight outside it (measured: 79 vertices, at most 0.0019), and
  // the validation erms moves by 2.0e-4 of itself.
  EXPECT_LT(outside_moved, 0.005);
  EXPECT_LT(std::abs(erms_part - erms_whole), 5e-4 * erms_whole) << erms_part << " vs " << erms_whole;
}

// Placement's first step on 1 and 2 threads (screening and trials run in
// parallel, a trial on a part): the same helpers, weights and binds, to the
// bit.
TEST(HelperTrialTest, PlacementDoesNotDependOnTheThreadCount) {
  const CesiumManSet set = MakeCesiumManSet();
  Rig fitted[2];
  for (int t = 0; t < 2; ++t) {
    fitted[t] = set.rig;
    HelperFitOptions o;
    o.weights.smoothness = 1e-3;
    o.weights.threads = t + 1;
    o.max_helpers = 1;
    HelperFitSummary sum;
    ASSERT_TRUE(FitHelpersAuto(&fitted[t], set.examples, set.examples.TrainingIndices(), o, &sum).ok()) << sum.message;
    ASSERT_FALSE(fitted[t].helpers.empty());
    // Trials on a part and on the whole mesh both (measured: 1 of 3 on a
    // part; the bulges at the hips and spine reach more than 60% of the mesh).
    EXPECT_GE(sum.trials_on_part, 1) << sum.trials_on_part << " of " << sum.trials;
    EXPECT_LT(sum.trials_on_part, sum.trials);
    RecordProperty("trials_on_part", std::to_string(sum.trials_on_part) + " of " + std::to_string(sum.trials));
  }
  ASSERT_EQ(fitted[0].helpers.size(), fitted[1].helpers.size());
  for (size_t h = 0; h < fitted[0].helpers.size(); ++h) EXPECT_EQ(fitted[0].helpers[h].name, fitted[1].helpers[h].name);
  EXPECT_TRUE(fitted[0].weights.joints == fitted[1].weights.joints);
  EXPECT_TRUE(fitted[0].weights.weights == fitted[1].weights.weights);
  EXPECT_TRUE(fitted[0].skeleton.inverse_bind.size() == fitted[1].skeleton.inverse_bind.size());
  for (size_t j = 0; j < fitted[0].skeleton.inverse_bind.size(); ++j)
    EXPECT_TRUE(fitted[0].skeleton.inverse_bind[j].matrix() == fitted[1].skeleton.inverse_bind[j].matrix()) << j;
}

}  // namespace
}  // namespace skinfit
