#include "solver/range_of_motion.h"

#include <gtest/gtest.h>

#include "model/deformer.h"
#include "solver/synthesis.h"
#include "tests/solver/synthetic_rig.h"

namespace skinfit {
namespace {

// The same rig: no distance anywhere, nothing flagged.
TEST(RangeOfMotionTest, IdenticalRigsDoNotDiffer) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(6, 300, 8, 0, 3, 0.8, 51);
  RangeOfMotionReport r;
  ASSERT_TRUE(CheckRangeOfMotion(s.rig, s.rig, s.examples, RangeOfMotionOptions(), &r).ok());
  EXPECT_EQ(r.max_relative, 0.0);
  EXPECT_EQ(r.joints.size(), 6u);
  for (const JointMotionCheck& c : r.joints) EXPECT_FALSE(c.flagged);
  EXPECT_TRUE(r.warnings.empty());
}

// Weights moved off a joint the examples never turn are flagged at that
// joint, and only there; moved off a joint the examples turn fully, they show
// in the distances but are not flagged (the examples cover those poses).
TEST(RangeOfMotionTest, FlagsWeightsMovedOffAJointTheExamplesNeverTurn) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(6, 600, 12, 0, 1, 0.9, 53);
  const Skeleton& sk = s.rig.skeleton;
  const int still = 5, moving = 4;  // leaves of the random tree may differ; both have a parent
  ASSERT_GE(sk.parents[still], 0);
  ASSERT_GE(sk.parents[moving], 0);
  for (Example& e : s.examples.examples) {
    e.pose.local[still].rotation = sk.rest[still].rotation;
    // The moving joint turns by 50 degrees in one example at least.
    e.pose.local[moving].rotation =
        sk.rest[moving].rotation * Eigen::Quaterniond(Eigen::AngleAxisd(0.9, Eigen::Vector3d::UnitZ()));
  }
  Rig fitted = s.rig;
  int moved = 0;
  for (int v = 0; v < fitted.weights.vertex_count(); ++v) {
    const int j = fitted.weights.joints(0, v);
    if (j == still || j == moving) {
      fitted.weights.joints(0, v) = sk.parents[j];
      ++moved;
    }
  }
  ASSERT_GT(moved, 0);
  RangeOfMotionReport r;
  ASSERT_TRUE(CheckRangeOfMotion(fitted, s.rig, s.examples, RangeOfMotionOptions(), &r).ok());
  // One check per joint (every joint of the synthetic rig deforms), in
  // joint order: the two joints' checks are there to look at, and every
  // other joint's is not flagged.
  ASSERT_EQ(r.joints.size(), 6u);
  for (int j = 0; j < 6; ++j) {
    ASSERT_EQ(r.joints[j].joint, j);
    if (j != still) EXPECT_FALSE(r.joints[j].flagged) << j;
  }
  const JointMotionCheck& at_still = r.joints[still];
  EXPECT_TRUE(at_still.flagged);
  EXPECT_GT(at_still.max_relative, 0.01);
  EXPECT_EQ(at_still.trained_degrees, 0);
  EXPECT_GT(at_still.vertices_over, 0);
  const JointMotionCheck& at_moving = r.joints[moving];
  EXPECT_GT(at_moving.max_relative, 0.01);
  EXPECT_NEAR(at_moving.trained_degrees, 0.9 * 180 / M_PI, 1e-9);
  EXPECT_FALSE(at_moving.flagged);  // 51.6 degrees in training covers the 45-degree check
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("turning " + sk.names[still] + " by 45 degrees"), std::string::npos) << r.warnings[0];
  EXPECT_GT(r.random_max_relative, 0);
  // Bad options and mismatched rigs.
  RangeOfMotionOptions o;
  o.angle_degrees = 0;
  std::string error;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("angle_degrees must be > 0, got 0"), std::string::npos) << error;
  Rig other = s.rig;
  other.skeleton.names[2] = "renamed";
  EXPECT_NE(CheckRangeOfMotion(other, s.rig, s.examples, RangeOfMotionOptions(), &r).message().find("'renamed'"),
            std::string::npos);
}

// The check compares only the vertices where the rigs differ: against a
// brute-force comparison of every vertex in every joint's six turns (and in
// the random poses), the same largest distance, vertex and count beyond the
// flag level; a rig whose bind matrices differ (as a written file's do, by
// float rounding) is compared on every vertex.
TEST(RangeOfMotionTest, ComparingTheChangedVerticesOnlyIsExact) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(6, 800, 10, 0, 3, 0.9, 57);
  const Skeleton& sk = s.rig.skeleton;
  Rig fitted = s.rig;
  for (int v = 0; v < fitted.weights.vertex_count(); v += 7) {
    fitted.weights.joints(0, v) = (fitted.weights.joints(0, v) + 1) % sk.size();
  }
  RangeOfMotionOptions o;
  o.random_poses = 5;
  RangeOfMotionReport r;
  ASSERT_TRUE(CheckRangeOfMotion(fitted, s.rig, s.examples, o, &r).ok());
  const double diagonal = s.rig.mesh.BoundingBoxDiagonal();
  for (const JointMotionCheck& c : r.joints) {
    double best = 0;
    int vertex = -1;
    Eigen::Array<bool, Eigen::Dynamic, 1> over = Eigen::Array<bool, Eigen::Dynamic, 1>::Zero(800);
    for (int axis = 0; axis < 3; ++axis) {
      for (double sign : {-1.0, 1.0}) {
        Pose pose = RestPose(sk);
        pose.local[c.joint] = TurnedRestLocal(sk, c.joint, axis, sign, o.angle_degrees);
        const Eigen::VectorXd d =
            (Deform(fitted, pose, Deformer::kLbs) - Deform(s.rig, pose, Deformer::kLbs)).colwise().norm();
        int at = 0;
        const double m = d.maxCoeff(&at);
        if (m / diagonal > best) {
          best = m / diagonal;
          vertex = at;
        }
        over = over || (d.array() > o.warn_relative * diagonal);
      }
    }
    EXPECT_NEAR(c.max_relative, best, 1e-15) << c.joint;
    EXPECT_EQ(c.vertex, vertex) << c.joint;
    EXPECT_EQ(c.vertices_over, over.count()) << c.joint;
  }
  double random_best = 0;
  for (const Pose& pose : RandomPoses(sk, o.random_poses, o.angle_degrees, o.seed)) {
    random_best = std::max(random_best, (Deform(fitted, pose, Deformer::kLbs) - Deform(s.rig, pose, Deformer::kLbs))
                                                .colwise()
                                                .norm()
                                                .maxCoeff() /
                                            diagonal);
  }
  EXPECT_NEAR(r.random_max_relative, random_best, 1e-15);
  // Bind matrices a rounding apart: every vertex differs a little.
  Rig rounded = s.rig;
  rounded.skeleton.inverse_bind[1].translation().x() += 1e-9;
  ASSERT_TRUE(CheckRangeOfMotion(rounded, s.rig, s.examples, o, &r).ok());
  EXPECT_GT(r.max_relative, 0);
  EXPECT_LT(r.max_relative, 1e-6);
}

}  // namespace
}  // namespace skinfit
