#include "solver/turn_gram.h"

#include <gtest/gtest.h>

#include "model/pose.h"
#include "solver/synthesis.h"
#include "tests/solver/synthetic_rig.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

// The reference: every turn pose formed, its skinning matrices by forward
// kinematics, D stacked (18J x 4Je) and D^T D, as the prior rule once did.
Eigen::MatrixXd DenseTurnGram(const Rig& rig, const std::vector<int>& eligible, double degrees) {
  const Skeleton& sk = rig.skeleton;
  std::vector<bool> turn(sk.size(), true);
  for (const HelperBone& h : rig.helpers) turn[h.helper_joint] = false;
  const std::vector<Pose> poses = JointTurnPoses(sk, turn, degrees, nullptr);
  const int je = static_cast<int>(eligible.size());
  Eigen::MatrixXd d(3 * poses.size(), 4 * je);
  for (size_t i = 0; i < poses.size(); ++i) {
    const std::vector<Eigen::Affine3d> s = SkinningMatrices(sk, rig.CompletePose(poses[i]));
    for (int a = 0; a < je; ++a) {
      Eigen::Matrix<double, 3, 4> m = s[eligible[a]].matrix().topRows<3>();
      m.leftCols<3>() -= Eigen::Matrix3d::Identity();
      d.block<3, 4>(3 * i, 4 * a) = m;
    }
  }
  return d.transpose() * d;
}

double RelativeDifference(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).cwiseAbs().maxCoeff() / b.cwiseAbs().maxCoeff();
}

// A rig whose rest pose is not its bind pose (skinning matrices at rest are
// not the identity), with turned rest rotations.
Rig OffBindRig(unsigned seed) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(12, 40, 2, 0, 3, 0.5, seed);
  Rig rig = s.rig;
  std::mt19937 rng(seed);
  for (int j = 0; j < rig.skeleton.size(); ++j) {
    rig.skeleton.rest[j].rotation = testing::RandomRotation(&rng);
    rig.skeleton.inverse_bind[j] =
        rig.skeleton.inverse_bind[j] * Eigen::Translation3d(0.1 * j, -0.05, 0.02 * j) *
        Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY());
  }
  return rig;
}

std::vector<int> AllJoints(const Rig& rig) {
  std::vector<int> all(rig.skeleton.size());
  for (int j = 0; j < rig.skeleton.size(); ++j) all[j] = j;
  return all;
}

TEST(TurnGramTest, EqualsTheDenseProductWithoutHelpers) {
  for (unsigned seed : {3u, 17u}) {
    const Rig rig = OffBindRig(seed);
    int poses = 0;
    const Eigen::MatrixXd t = JointTurnGram(rig, AllJoints(rig), 45, &poses);
    EXPECT_EQ(poses, 6 * rig.skeleton.size());
    EXPECT_LT(RelativeDifference(t, DenseTurnGram(rig, AllJoints(rig), 45)), 1e-12) << seed;
    // Only some joints eligible (a locked one, a structural one).
    const std::vector<int> some = {0, 2, 3, 7, 11};
    EXPECT_LT(RelativeDifference(JointTurnGram(rig, some, 30), DenseTurnGram(rig, some, 30)), 1e-12) << seed;
  }
}

// Helpers move as their drivers turn (twist, bulge), and a joint under a
// helper moves with it: those joints are summed from each pose's kinematics.
TEST(TurnGramTest, EqualsTheDenseProductWithHelpersAndJointsUnderThem) {
  Rig rig = OffBindRig(29);
  // Helpers need a joint with a parent and a child (the bone they follow).
  int added = 0;
  for (int j = 1; j < rig.skeleton.size() && added < 2; ++j) {
    if (AddKnownHelper(&rig, added == 0 ? HelperType::kTwist : HelperType::kBulge, j).ok()) ++added;
  }
  ASSERT_EQ(added, 2);
  const int helper = rig.helpers.back().helper_joint;
  Trs offset;
  offset.translation = Eigen::Vector3d(0.3, 0.1, 0);
  rig.skeleton.AddJoint("under_helper", helper, offset);
  rig.skeleton.inverse_bind.back() = Eigen::Affine3d(Eigen::Translation3d(-0.2, 0.4, 0.1));
  ASSERT_TRUE(rig.skeleton.Validate().ok());
  const std::vector<int> all = AllJoints(rig);
  int poses = 0;
  const Eigen::MatrixXd t = JointTurnGram(rig, all, 45, &poses);
  EXPECT_EQ(poses, 6 * (rig.skeleton.size() - 2));  // the two helpers are not turned
  const Eigen::MatrixXd dense = DenseTurnGram(rig, all, 45);
  EXPECT_LT(RelativeDifference(t, dense), 1e-12);
  // The twist helper's block is not its rest value's alone: its driver's
  // turns move it, which the test above would miss if they did not.
  const int h = rig.helpers.front().helper_joint;
  std::vector<Eigen::Affine3d> s0 = SkinningMatrices(rig.skeleton, rig.CompletePose(RestPose(rig.skeleton)));
  Eigen::Matrix<double, 3, 4> d0 = s0[h].matrix().topRows<3>();
  d0.leftCols<3>() -= Eigen::Matrix3d::Identity();
  const Eigen::Matrix4d at_rest = poses * (d0.transpose() * d0);
  EXPECT_GT((dense.block<4, 4>(4 * h, 4 * h) - at_rest).norm(), 1e-3 * at_rest.norm() + 1e-6);
}

}  // namespace
}  // namespace skinfit
