// The skinning decomposition on sequences with known answers: rigid bodies
// (exact), LBS-made sequences of CesiumMan and Fox with their joint count,
// a DQS-made one (error against the bone count), and its contracts
// (threads, bad input).
#include "solver/decompose.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "io/gltf_reader.h"
#include "model/animation.h"
#include "model/deformer.h"
#include "model/lbs.h"
#include "model/mesh.h"
#include "model/pose.h"
#include "solver/skeleton_extract.h"
#include "tests/solver/asset_sequence.h"
#include "tests/solver/joint_match.h"
#include "tests/solver/synthetic_rig.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

// RMS error of the decomposition on frames [first, last), over the rest
// mesh's diagonal, by a plain LBS of its rig at its poses.
double RelativeRms(const Decomposition& d, const ExampleSet& frames, int first, int last) {
  double sse = 0;
  for (int f = first; f < last; ++f) {
    Eigen::Matrix3Xd p;
    SkinLbs(SkinningMatrices(d.rig.skeleton, d.poses[f]), d.rig.weights, d.rig.mesh.positions, &p);
    sse += (p - frames.Target(f)).squaredNorm();
  }
  return std::sqrt(sse / ((last - first) * static_cast<double>(frames.vertex_count()))) /
         d.rig.mesh.BoundingBoxDiagonal();
}

// Three rigid boxes of points moving independently: a decomposition into
// three bones with one influence reproduces them exactly and gives every
// point all of its weight on one bone, the same bone for a box.
TEST(DecomposeTest, RigidBodiesExactly) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  const int per = 60, bodies = 3, frames = 12;
  Mesh rest;
  rest.positions.resize(3, per * bodies);
  for (int b = 0; b < bodies; ++b)
    for (int i = 0; i < per; ++i)
      rest.positions.col(b * per + i) = Eigen::Vector3d(3.0 * b + u(rng), u(rng), u(rng));
  ExampleSet set;
  set.training = frames;
  set.targets.resize(3 * frames, per * bodies);
  for (int f = 0; f < frames; ++f) {
    Example e;
    e.name = "f" + std::to_string(f);
    set.examples.push_back(e);
    for (int b = 0; b < bodies; ++b) {
      const Eigen::Affine3d m = Eigen::Translation3d(u(rng), u(rng), u(rng)) * testing::RandomRotation(&rng);
      for (int i = 0; i < per; ++i) set.Target(f).col(b * per + i) = m * rest.positions.col(b * per + i);
    }
  }
  DecomposeOptions o;
  o.bones = 3;
  o.max_influences = 1;
  Decomposition d;
  DecomposeSummary sum;
  ASSERT_TRUE(Decompose(rest, set, o, &d, &sum).ok()) << sum.message;
  EXPECT_LT(RelativeRms(d, set, 0, frames), 1e-12);
  for (int b = 0; b < bodies; ++b) {
    for (int i = 0; i < per; ++i) {
      EXPECT_EQ(d.rig.weights.weights(0, b * per + i), 1.0);
      EXPECT_EQ(d.rig.weights.joints(0, b * per + i), d.rig.weights.joints(0, b * per));
    }
  }
  // Three bones under the root, bound at their bodies' centroids.
  ASSERT_EQ(d.rig.skeleton.size(), 4);
  EXPECT_FALSE(d.rig.skeleton.deforms[0]);
  for (int j = 1; j < 4; ++j) EXPECT_EQ(d.rig.skeleton.parents[j], 0);
}

// Sequences made by LBS from CesiumMan (19 joints) and Fox (24) with their
// own weights, decomposed into as many bones: the figures are what the
// solve reaches (docs/measured.md); exact recovery (0) would need the start
// to find every joint's territory, which clustering the paths does not.
// Dem Bones with its defaults, measured on the same sequences, reaches
// 9.4e-3 and 7.9e-2 of the diagonal. The skeleton made of the bones is
// measured as issue 42 asks (of the asset's joints carrying >= 2% of the
// skin, those within 2% of the diagonal of an extracted joint): 3 of 6 and
// 10 of 17, medians 0.0195 and 0.0084 of the diagonal; the bones' centres
// 3 of 6 and 3 of 17, 0.0206 and 0.036 (on CesiumMan, whose six heavy
// joints include the two toes, the pivots barely beat the centres). What
// the extraction cannot find is
// where the flat bones are not the asset's parts (CesiumMan's toes never
// bend in its walk: each foot is one bone, its toe joint nowhere).
TEST(DecomposeTest, LbsMadeCesiumManAndFox) {
  struct Case {
    const char* file;
    int clip;
    double bound;
    int near;              // of the heavy joints, within 2% of the diagonal of an extracted joint
    double median;         // their median distance, of the diagonal
    double centre_ratio;   // the bones' centres' median over it, at least
  };
  for (const Case& c :
       {Case{"gltf/CesiumMan.glb", 0, 5e-4, 3, 0.0205, 1.03}, Case{"gltf/Fox.glb", 2, 6.5e-4, 10, 0.009, 4}}) {
    const Sequence s = AssetSequence(c.file, c.clip, Deformer::kLbs);
    DecomposeOptions o;
    o.bones = s.joints;
    Decomposition d;
    DecomposeSummary sum;
    ASSERT_TRUE(Decompose(s.rest, s.frames, o, &d, &sum).ok()) << sum.message;
    const double train = RelativeRms(d, s.frames, 0, s.frames.training);
    const double held = RelativeRms(d, s.frames, s.frames.training, s.frames.size());
    RecordProperty(std::string(c.file) + "_training", testing::Sci(train));
    RecordProperty(std::string(c.file) + "_holdout", testing::Sci(held));
    EXPECT_LT(train, c.bound) << c.file;
    EXPECT_LT(held, c.bound) << c.file;
    // The summary's history is the same error.
    EXPECT_NEAR(sum.history[sum.best_iteration - 1].training_rmse / s.rest.BoundingBoxDiagonal(), train, 1e-3 * train);
    // The skeleton made of these bones (solver/skeleton_extract.h), against
    // the asset's own joints, which it never sees: its joints at the pivots
    // lie where the asset's are, the bones' centres do not; its hierarchy
    // is as deep as the asset's, to one joint.
    ExtractedSkeleton x;
    ASSERT_TRUE(ExtractSkeleton(d, s.frames.training, {}, &x).ok());
    Eigen::Matrix3Xd joints(3, x.joints.size());
    for (size_t j = 0; j < x.joints.size(); ++j) joints.col(j) = x.joints[j].position;
    const Eigen::Matrix3Xd centres = JointPositions(d.rig.skeleton).rightCols(d.rig.skeleton.size() - 1);
    const double diag = s.rest.BoundingBoxDiagonal();
    const Eigen::Matrix3Xd truth = RestJointPositions(s.rig.skeleton);
    const JointMatch m = MatchJoints(s.rig, truth, joints, diag), by_centre = MatchJoints(s.rig, truth, centres, diag);
    RecordProperty(std::string(c.file) + "_joints_near", m.near);
    RecordProperty(std::string(c.file) + "_joints_heavy", m.heavy);
    RecordProperty(std::string(c.file) + "_joints_median", testing::Sci(m.median));
    RecordProperty(std::string(c.file) + "_centres_near", by_centre.near);
    RecordProperty(std::string(c.file) + "_centres_median", testing::Sci(by_centre.median));
    EXPECT_GE(m.near, c.near) << c.file;
    EXPECT_LT(m.median, c.median) << c.file;
    EXPECT_GT(by_centre.median, c.centre_ratio * m.median) << c.file;
    EXPECT_LE(by_centre.near, m.near) << c.file;
    EXPECT_LE(std::abs(x.depth - DeformingDepth(s.rig.skeleton)), 1) << c.file;
    ASSERT_EQ(x.rig.skeleton.size(), s.joints);
    EXPECT_TRUE(x.rig.Validate().ok());
  }
}

// RiggedSimple, a cylinder bending at one joint, LBS-made: two bones with
// K = 4 reproduce it. The anchor (bones first held to the vertices they
// carry most) is what gets there before the stop: without it the
// alternation creeps (the two bones trade the blended middle back and
// forth) and stops, converged, far from it. Dem Bones, on the same sequence: 1.1e-4 of the diagonal.
TEST(DecomposeTest, BendingCylinderWithTwoBones) {
  const Sequence s = AssetSequence("gltf/RiggedSimple.glb", 0, Deformer::kLbs);
  DecomposeOptions o;
  o.bones = 2;
  Decomposition d;
  ASSERT_TRUE(Decompose(s.rest, s.frames, o, &d, nullptr).ok());
  const double anchored = RelativeRms(d, s.frames, 0, s.frames.training);
  o.anchor = 0;
  ASSERT_TRUE(Decompose(s.rest, s.frames, o, &d, nullptr).ok());
  const double plain = RelativeRms(d, s.frames, 0, s.frames.training);
  RecordProperty("anchored", testing::Sci(anchored));
  RecordProperty("without_anchor", testing::Sci(plain));
  EXPECT_LT(anchored, 1e-5);
  EXPECT_GT(plain, 10 * anchored);
}

// A DQS-made sequence (a deformer LBS cannot reproduce): the held-out error
// falls as bones are added.
TEST(DecomposeTest, DqsMadeErrorFallsWithBones) {
  const Sequence s = AssetSequence("gltf/CesiumMan.glb", 0, Deformer::kDqs);
  double previous = 1;
  for (int bones : {2, 4, 8, 16, 32}) {
    DecomposeOptions o;
    o.bones = bones;
    Decomposition d;
    ASSERT_TRUE(Decompose(s.rest, s.frames, o, &d, nullptr).ok());
    const double held = RelativeRms(d, s.frames, s.frames.training, s.frames.size());
    RecordProperty("bones_" + std::to_string(bones), testing::Sci(held));
    EXPECT_LT(held, 0.8 * previous) << bones << " bones";
    previous = held;
  }
}

// Threads 1 and 2 give the same bytes: the weights, the bind and every
// frame's bone transforms (held-out frames too), the solve run to
// convergence with the default stop (it stops on its tolerance, not the
// cap, after the same iterations). The targets carry noise: without it
// this LBS-made set creeps toward exact recovery past the cap.
TEST(DecomposeTest, ResultsDoNotDependOnThreads) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(6, 800, 20, 4, 3, 0.8, 11, 0.01);
  Decomposition d1, d2;
  DecomposeSummary s1, s2;
  DecomposeOptions o;
  o.bones = 6;
  o.threads = 1;
  ASSERT_TRUE(Decompose(s.rig.mesh, s.examples, o, &d1, &s1).ok());
  o.threads = 2;
  ASSERT_TRUE(Decompose(s.rig.mesh, s.examples, o, &d2, &s2).ok());
  EXPECT_EQ(s1.termination, FitTermination::kSuccess);
  EXPECT_EQ(s1.iterations, s2.iterations);
  EXPECT_EQ(s1.best_iteration, s2.best_iteration);
  EXPECT_GT(s1.iterations, 30);
  EXPECT_LT(s1.iterations, o.max_iterations);
  RecordProperty("iterations", s1.iterations);
  for (int j = 0; j < d1.rig.skeleton.size(); ++j)
    EXPECT_EQ(d1.rig.skeleton.inverse_bind[j].matrix(), d2.rig.skeleton.inverse_bind[j].matrix());
  EXPECT_EQ(d1.rig.weights.weights, d2.rig.weights.weights);
  EXPECT_EQ(d1.rig.weights.joints, d2.rig.weights.joints);
  for (size_t f = 0; f < d1.poses.size(); ++f)
    for (size_t j = 0; j < d1.poses[f].local.size(); ++j)
      EXPECT_EQ(d1.poses[f].local[j].ToAffine().matrix(), d2.poses[f].local[j].ToAffine().matrix());
}

// A mesh of 5000 vertices (at least twice DecomposeOptions::sample_vertices):
// the alternation converges on every 2nd vertex first, then on all of them
// from there. Against every vertex from the start: the held-out error
// within 3%, and the same bytes on 1 and 2 threads.
TEST(DecomposeTest, TheSampleStartsTheWholeMeshsAlternation) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(8, 5000, 20, 4, 3, 0.8, 13, 0.01);
  DecomposeOptions o;
  o.bones = 8;
  Decomposition d[3];
  DecomposeSummary sum[3];
  for (int i = 0; i < 3; ++i) {
    o.threads = i == 1 ? 1 : 2;
    o.sample_vertices = i == 2 ? 0 : DecomposeOptions().sample_vertices;
    ASSERT_TRUE(Decompose(s.rig.mesh, s.examples, o, &d[i], &sum[i]).ok()) << sum[i].message;
    EXPECT_EQ(sum[i].termination, FitTermination::kSuccess) << i;
  }
  EXPECT_EQ(sum[0].sample_vertices, 2500);
  EXPECT_GT(sum[0].sample_iterations, 0);
  EXPECT_GT(sum[0].iterations, sum[0].sample_iterations);
  EXPECT_GT(sum[0].best_iteration, sum[0].sample_iterations);
  EXPECT_EQ(sum[2].sample_vertices, 0);
  EXPECT_EQ(sum[2].sample_iterations, 0);
  const double sampled = RelativeRms(d[0], s.examples, s.examples.training, s.examples.size());
  const double whole = RelativeRms(d[2], s.examples, s.examples.training, s.examples.size());
  RecordProperty("held_out", testing::Sci(sampled) + " sampled, " + testing::Sci(whole) + " whole");
  RecordProperty("iterations", std::to_string(sum[0].sample_iterations) + " + " +
                                   std::to_string(sum[0].iterations - sum[0].sample_iterations) + " against " +
                                   std::to_string(sum[2].iterations));
  // Measured: 4.92e-3 against 4.84e-3 (another local minimum, 1.8% higher;
  // on the horse of docs/measured.md 0.02% higher), after 42 + 4 iterations
  // against 25.
  EXPECT_LT(sampled, 1.03 * whole) << sampled << " vs " << whole;
  EXPECT_EQ(sum[0].iterations, sum[1].iterations);
  EXPECT_EQ(d[0].rig.weights.weights, d[1].rig.weights.weights);
  EXPECT_EQ(d[0].rig.weights.joints, d[1].rig.weights.joints);
  for (size_t f = 0; f < d[0].poses.size(); ++f)
    for (size_t j = 0; j < d[0].poses[f].local.size(); ++j)
      EXPECT_EQ(d[0].poses[f].local[j].ToAffine().matrix(), d[1].poses[f].local[j].ToAffine().matrix());
}

TEST(DecomposeTest, BadInputIsRefused) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(3, 50, 4, 0, 2, 0.5, 1);
  Decomposition d;
  DecomposeOptions o;
  o.bones = 0;
  Status st = Decompose(s.rig.mesh, s.examples, o, &d, nullptr);
  EXPECT_EQ(st.code(), StatusCode::kBadInput);
  EXPECT_NE(st.message().find("bones is 0"), std::string::npos) << st.message();
  o.bones = 51;
  st = Decompose(s.rig.mesh, s.examples, o, &d, nullptr);
  EXPECT_NE(st.message().find("51 bones for 50 vertices"), std::string::npos) << st.message();
  o.bones = 2;
  o.max_influences = 9;
  EXPECT_EQ(Decompose(s.rig.mesh, s.examples, o, &d, nullptr).code(), StatusCode::kBadInput);
  o.max_influences = 2;
  ExampleSet bad = s.examples;
  bad.targets(0, 3) = std::nan("");
  st = Decompose(s.rig.mesh, bad, o, &d, nullptr);
  EXPECT_NE(st.message().find("not finite"), std::string::npos) << st.message();
}

}  // namespace
}  // namespace skinfit

#include "solver/skeleton_poses.h"

namespace skinfit {
namespace {

// The skeleton given: frames made by LBS from CesiumMan turned at every
// joint (rotations only, so its bone lengths hold), posed from the frames
// alone with the rig's weights: played to 1e-6 of the diagonal (the poses
// are found, not read). The rig's own clip also moves joints along their
// bones (up to 3.9 cm at the hip, 3 mm at others): with the bone lengths
// fixed, the error is what that leaves.
TEST(SkeletonPosesTest, CesiumManFramesGiveItsPoses) {
  GltfAsset asset;
  ASSERT_TRUE(ReadGltf(testing::Fixture("gltf/CesiumMan.glb"), &asset, nullptr).ok());
  const Rig& rig = asset.skinned_meshes[0].rig;
  const double diag = BoundingBoxDiagonal(Deform(rig, RestPose(rig.skeleton), Deformer::kLbs));
  std::mt19937 rng(5);
  ExampleSet turned;
  turned.training = 16;
  turned.targets.resize(3 * 20, rig.mesh.vertex_count());
  std::vector<Pose> truth;
  for (int f = 0; f < 20; ++f) {
    Pose p = RestPose(rig.skeleton);
    for (int j = 0; j < rig.skeleton.size(); ++j) {
      if (!rig.skeleton.deforms[j]) continue;
      const Eigen::Quaterniond turn(Eigen::AngleAxisd(0.5 * std::uniform_real_distribution<double>(0, 1)(rng),
                                                      testing::RandomRotation(&rng) * Eigen::Vector3d::UnitX()));
      p.local[j].rotation = (p.local[j].rotation * turn).normalized();
    }
    Example e;
    e.name = "f" + std::to_string(f);
    e.holdout = f >= 16;
    turned.examples.push_back(e);
    turned.Target(f) = Deform(rig, p, Deformer::kLbs);
  }
  SkeletonPoseOptions o;
  o.iterations = 1;
  std::vector<Pose> poses;
  SkinWeights w;
  SkeletonPoseSummary sum;
  ASSERT_TRUE(SolveSkeletonPoses(rig, turned, o, &poses, &w, &sum).ok()) << sum.message;
  RecordProperty("turned_training", testing::Sci(sum.training_rmse[0] / diag));
  EXPECT_LT(sum.training_rmse[0], 1e-6 * diag);
  EXPECT_LT(sum.holdout_rmse[0], 1e-6 * diag);
  double worst = 0;
  for (int f = 0; f < turned.size(); ++f) {
    worst = std::max(worst, testing::MaxDistance(Deform(rig, poses[f], Deformer::kLbs), turned.Target(f)));
  }
  EXPECT_LT(worst, 1e-5 * diag);
  // The clip: bone lengths that change.
  const Sequence s = AssetSequence("gltf/CesiumMan.glb", 0, Deformer::kLbs);
  ASSERT_TRUE(SolveSkeletonPoses(rig, s.frames, o, &poses, &w, &sum).ok()) << sum.message;
  RecordProperty("clip_training", testing::Sci(sum.training_rmse[0] / diag));
  EXPECT_LT(sum.training_rmse[0], 3e-4 * diag);
}

}  // namespace
}  // namespace skinfit
