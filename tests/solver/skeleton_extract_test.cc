// A skeleton from meshes alone, on known answers: a chain of rigid boxes
// turning about known pivots (solver/skeleton_extract.h finds them, the
// chain and its root), and a skeleton whose joints were moved off their
// places (solver/joint_positions.h puts them back). The LBS-made CesiumMan
// and Fox sequences are in tests/solver/decompose_test.cc (one
// decomposition serves both), `decompose --skeleton` end to end in
// tests/cli/decompose_test.cc.
#include "solver/skeleton_extract.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "model/lbs.h"
#include "model/pose.h"
#include "solver/joint_positions.h"
#include "solver/skeleton_poses.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

// Three boxes of points along x ([0, 1], [1, 2], [2, 3] by [-0.2, 0.2]^2),
// a chain with ball joints at x = 1 and x = 2: per frame the first box
// translates and turns a little (up to 3 degrees), each next one turns about
// its joint by up to 40 degrees about a random axis, relative to the one
// before.
struct Chain {
  Rig rig;  // the three joints (at 0.5, 1 and 2 on the axis), one influence per point
  ExampleSet frames;
  std::vector<Pose> poses;
};

Chain MakeChain(int frames, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  const int per = 80;
  Chain c;
  Rig& rig = c.rig;
  const double at[3] = {0.5, 1, 2};
  for (int j = 0; j < 3; ++j) {
    Trs rest;
    rest.translation = Eigen::Vector3d(j == 0 ? at[0] : at[j] - at[j - 1], 0, 0);
    Eigen::Affine3d bind = Eigen::Affine3d::Identity();
    bind.translation() = Eigen::Vector3d(-at[j], 0, 0);
    rig.skeleton.AddJoint("j" + std::to_string(j), j - 1, rest, bind, true);
  }
  rig.mesh.positions.resize(3, 3 * per);
  rig.weights.joints = MatrixXi::Zero(1, 3 * per);
  rig.weights.weights = Eigen::MatrixXd::Ones(1, 3 * per);
  for (int b = 0; b < 3; ++b) {
    for (int i = 0; i < per; ++i) {
      rig.mesh.positions.col(b * per + i) = Eigen::Vector3d(b + 0.5 + 0.5 * u(rng), 0.2 * u(rng), 0.2 * u(rng));
      rig.weights.joints(0, b * per + i) = b;
    }
  }
  c.frames.training = frames;
  c.frames.targets.resize(3 * frames, 3 * per);
  for (int f = 0; f < frames; ++f) {
    Pose p = RestPose(rig.skeleton);
    p.local[0].translation += Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.3;
    p.local[0].rotation = Eigen::AngleAxisd(3 * M_PI / 180 * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized());
    for (int j = 1; j < 3; ++j) {
      p.local[j].rotation =
          Eigen::AngleAxisd(40 * M_PI / 180 * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized());
    }
    Example e;
    e.name = "f" + std::to_string(f);
    c.frames.examples.push_back(e);
    Eigen::Matrix3Xd y;
    SkinLbs(SkinningMatrices(rig.skeleton, p), rig.weights, rig.mesh.positions, &y);
    c.frames.Target(f) = y;
    c.poses.push_back(p);
  }
  return c;
}

// The chain decomposed into three rigid bones (exact), then its skeleton:
// the two joints at the pivots (without the pull to the boundary, which
// only the hinge case needs: these joints turn about every axis), a
// chain from the box that turns least, the pivots agreeing exactly.
TEST(SkeletonExtractTest, RigidChainsJointsAtItsPivots) {
  const Chain c = MakeChain(12, 5);
  DecomposeOptions o;
  o.bones = 3;
  o.max_influences = 1;
  Decomposition d;
  ASSERT_TRUE(Decompose(c.rig.mesh, c.frames, o, &d, nullptr).ok());
  SkeletonExtractOptions xo;
  xo.boundary_pull = 0;
  ExtractedSkeleton x;
  ASSERT_TRUE(ExtractSkeleton(d, c.frames.training, xo, &x).ok());
  ASSERT_EQ(x.rig.skeleton.size(), 3);
  EXPECT_EQ(x.depth, 3);
  // The root: the first box (its points' centroid, about 0.5 on the axis).
  EXPECT_NEAR(x.joints[0].position.x(), 0.5, 0.05);
  EXPECT_LT(x.joints[0].turn_degrees, 3.0);
  EXPECT_EQ(x.joints[1].parent, 0);
  EXPECT_EQ(x.joints[2].parent, 1);
  EXPECT_LT((x.joints[1].position - Eigen::Vector3d(1, 0, 0)).norm(), 1e-8);
  EXPECT_LT((x.joints[2].position - Eigen::Vector3d(2, 0, 0)).norm(), 1e-8);
  EXPECT_LT(x.joints[1].disagreement, 1e-8);
  EXPECT_LT(x.joints[2].disagreement, 1e-8);
  // Each point keeps its box's bone, now its joint.
  const int per = 80;
  for (int b = 0; b < 3; ++b) EXPECT_EQ(x.rig.weights.joints(0, b * per + 7), b);
  EXPECT_TRUE(x.rig.Validate().ok());
}

// The chain's own rig with its two child joints moved 0.1 off their places
// (the skin, the weights and the poses' rotations as they were): the joint
// positions come back, and the frames are played exactly again.
TEST(SkeletonExtractTest, JointPositionsComeBackToThePivots) {
  Chain c = MakeChain(10, 9);
  const Eigen::Vector3d move[3] = {{0, 0, 0}, {0.1, -0.05, 0.03}, {-0.04, 0.08, 0.1}};
  Rig moved = c.rig;
  std::vector<Eigen::Vector3d> at = {{0.5, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  for (int j = 0; j < 3; ++j) at[j] += move[j];
  for (int j = 0; j < 3; ++j) {
    moved.skeleton.rest[j].translation = j == 0 ? at[0] : Eigen::Vector3d(at[j] - at[j - 1]);
    moved.skeleton.inverse_bind[j].translation() = -at[j];
  }
  std::vector<Pose> poses = c.poses;
  for (Pose& p : poses)
    for (int j = 1; j < 3; ++j) p.local[j].translation = moved.skeleton.rest[j].translation;
  JointPositionSummary sum;
  ASSERT_TRUE(SolveJointPositions(c.frames, 1e-9, &moved, &poses, &sum).ok());
  RecordProperty("before_rmse", testing::Sci(sum.before_rmse));
  RecordProperty("after_rmse", testing::Sci(sum.after_rmse));
  EXPECT_GT(sum.before_rmse, 0.02);
  EXPECT_LT(sum.after_rmse, 1e-7);
  for (int j = 1; j < 3; ++j) {
    EXPECT_LT((-moved.skeleton.inverse_bind[j].translation() - Eigen::Vector3d(j, 0, 0)).norm(), 1e-6) << j;
  }
  // The poses, with the re-solved root translations, play the frames.
  for (int f = 0; f < c.frames.size(); ++f) {
    Eigen::Matrix3Xd y;
    SkinLbs(SkinningMatrices(moved.skeleton, poses[f]), moved.weights, moved.mesh.positions, &y);
    EXPECT_LT((y - c.frames.Target(f)).cwiseAbs().maxCoeff(), 1e-6) << f;
  }
  // A rig with a rest rotation is refused, naming the joint.
  Rig turned = c.rig;
  turned.skeleton.rest[1].rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  const Status s = SolveJointPositions(c.frames, 1e-9, &turned, &poses, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_NE(s.message().find("joint j1 has a rest rotation"), std::string::npos) << s.message();
}

// The pose solve going on from given poses (SkeletonPoseOptions::start):
// from the chain's true poses it stays there, through a weight fit between
// its two alternations; a start of another length is refused.
TEST(SkeletonExtractTest, PoseSolveGoesOnFromGivenPoses) {
  const Chain c = MakeChain(6, 11);
  SkeletonPoseOptions o;
  o.iterations = 2;
  o.sweeps = 2;
  o.start = &c.poses;
  std::vector<Pose> poses;
  SkinWeights w;
  SkeletonPoseSummary sum;
  ASSERT_TRUE(SolveSkeletonPoses(c.rig, c.frames, o, &poses, &w, &sum).ok()) << sum.message;
  ASSERT_EQ(sum.training_rmse.size(), 2u);
  EXPECT_LT(sum.training_rmse.back(), 1e-9);
  const std::vector<Pose> short_start(c.poses.begin(), c.poses.end() - 1);
  o.start = &short_start;
  const Status s = SolveSkeletonPoses(c.rig, c.frames, o, &poses, &w, &sum);
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_NE(s.message().find("5 start poses for 6 frames"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace skinfit
