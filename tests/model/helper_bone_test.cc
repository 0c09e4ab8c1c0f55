#include "model/helper_bone.h"

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace skinfit {
namespace {

TEST(SwingTwistTest, SplitsIntoATwistAboutTheAxisAndASwingOrthogonalToIt) {
  std::mt19937 rng(3);
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, -1).normalized();
  for (int i = 0; i < 100; ++i) {
    const Eigen::Quaterniond q = testing::RandomRotation(&rng);
    Eigen::Quaterniond swing, twist;
    SwingTwist(q, axis, &swing, &twist);
    EXPECT_LT((swing * twist).angularDistance(q), 1e-12);
    EXPECT_LT(twist.vec().cross(axis).norm(), 1e-12);   // twist turns about the axis
    EXPECT_LT(std::abs(swing.vec().dot(axis)), 1e-12);  // swing has no part about it
  }
  const Eigen::Quaterniond pure(Eigen::AngleAxisd(0.7, axis));
  EXPECT_NEAR(TwistAngle(pure, axis), 0.7, 1e-12);
  EXPECT_NEAR(TwistAngle(pure, -axis), -0.7, 1e-12);
}

TEST(HelperBoneTest, EachTypeFollowsItsDefinition) {
  Skeleton sk = testing::MakeChain(3);
  Pose pose = RestPose(sk);
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX();
  // Joint 1 turns 1.0 rad about z and twists 0.6 rad about its bone (x).
  pose.local[1].rotation = Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ())) *
                           Eigen::Quaterniond(Eigen::AngleAxisd(0.6, x));
  pose.local[2].rotation = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 3, Eigen::Vector3d::UnitY()));
  HelperBone interp;
  interp.type = HelperType::kInterpolated;
  interp.name = "interp";
  interp.joint = 1;
  interp.alpha = 0.25;
  ASSERT_TRUE(AddHelperJoint(&interp, &sk).ok());
  HelperBone twist;
  twist.type = HelperType::kTwist;
  twist.name = "twist";
  twist.joint = 1;
  twist.alpha = 0.5;
  twist.axis = BoneAxis(sk, 1);
  ASSERT_TRUE(AddHelperJoint(&twist, &sk).ok());
  HelperBone bulge;
  bulge.type = HelperType::kBulge;
  bulge.name = "bulge";
  bulge.joint = 1;
  bulge.driver = 2;
  bulge.beta = 0.4;
  bulge.axis = Eigen::Vector3d::UnitY();
  bulge.offset = Eigen::Vector3d(0.5, 0, 0);
  ASSERT_TRUE(AddHelperJoint(&bulge, &sk).ok());
  pose.local.resize(sk.size(), Trs());
  const std::vector<HelperBone> helpers = {interp, twist, bulge};
  ApplyHelpers(helpers, sk, &pose);
  const Eigen::AngleAxisd rel(RelativeRotation(sk, pose, 1));
  EXPECT_NEAR(Eigen::AngleAxisd(pose.local[interp.helper_joint].rotation).angle(), 0.25 * rel.angle(), 1e-12);
  EXPECT_NEAR(Eigen::AngleAxisd(pose.local[twist.helper_joint].rotation).angle(), 0.5 * 0.6, 1e-12);
  EXPECT_LT((pose.local[twist.helper_joint].rotation * x - x).norm(), 1e-12);  // no swing
  EXPECT_NEAR(pose.local[bulge.helper_joint].scale.x(), 1 + 0.4 * (1 - std::cos(M_PI / 3)), 1e-12);
  // At rest every helper coincides with its bind: identity skinning matrices.
  for (const Eigen::Affine3d& m : SkinningMatrices(sk, [&] {
         Pose r = RestPose(sk);
         ApplyHelpers(helpers, sk, &r);
         return r;
       }())) {
    EXPECT_LT((m.matrix() - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  }
  EXPECT_FALSE(AddHelperJoint(&interp, &sk).ok());  // the name is taken
}

// Swing-twist: the swing and twist of the joint's own rotation, each by its
// fraction, or the slerped rotation and the child's twist; the bulge's gain
// linear in the bend and held beyond its limit.
TEST(HelperBoneTest, SwingTwistAndTheBulgeGainFollowTheirDefinitions) {
  Skeleton sk = testing::MakeChain(3);
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), z = Eigen::Vector3d::UnitZ();
  Pose pose = RestPose(sk);
  // Joint 1: swing 1.0 rad about z after a twist of 0.6 about its bone (x);
  // joint 2: a twist of 0.8 about its bone.
  pose.local[1].rotation = Eigen::Quaterniond(Eigen::AngleAxisd(1.0, z)) * Eigen::Quaterniond(Eigen::AngleAxisd(0.6, x));
  pose.local[2].rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.8, x));
  HelperBone own;
  own.type = HelperType::kSwingTwist;
  own.name = "own";
  own.joint = 1;
  own.axis = BoneAxis(sk, 1);
  own.swing_fraction = 1.0;
  own.alpha = 0.5;
  ASSERT_TRUE(AddHelperJoint(&own, &sk).ok());
  HelperBone child = own;
  child.name = "child";
  child.driver = 2;
  child.swing_fraction = 0.5;
  child.alpha = 0.25;
  ASSERT_TRUE(AddHelperJoint(&child, &sk).ok());
  HelperBone bulge;
  bulge.type = HelperType::kBulge;
  bulge.name = "bulge";
  bulge.joint = 0;
  bulge.driver = 1;
  bulge.beta_linear = 0.4;
  bulge.bend_limit = M_PI / 4;
  bulge.axis = Eigen::Vector3d::UnitY();
  ASSERT_TRUE(AddHelperJoint(&bulge, &sk).ok());
  pose.local.resize(sk.size(), Trs());
  ApplyHelpers({own, child, bulge}, sk, &pose);
  const Eigen::Quaterniond want_own =
      Eigen::Quaterniond(Eigen::AngleAxisd(1.0, z)) * Eigen::Quaterniond(Eigen::AngleAxisd(0.3, x));
  EXPECT_LT(pose.local[own.helper_joint].rotation.angularDistance(want_own), 1e-12);
  const Eigen::Quaterniond want_child =
      Eigen::Quaterniond::Identity().slerp(0.5, pose.local[1].rotation) * Eigen::Quaterniond(Eigen::AngleAxisd(0.2, x));
  EXPECT_LT(pose.local[child.helper_joint].rotation.angularDistance(want_child), 1e-12);
  // Joint 1 turns by more than pi / 4: the bulge holds its gain at the limit.
  EXPECT_GT(Eigen::AngleAxisd(pose.local[1].rotation).angle(), M_PI / 4);
  EXPECT_NEAR(pose.local[bulge.helper_joint].scale.x(), 1 + 0.4 * 0.5, 1e-12);
  EXPECT_NEAR(BulgeGain(bulge, 0.1), 0.4 * 0.1 / (M_PI / 2), 1e-15);
  // A child that is not the joint's is refused.
  HelperBone wrong = own;
  wrong.name = "wrong";
  wrong.driver = 1;
  EXPECT_FALSE(AddHelperJoint(&wrong, &sk).ok());
}

}  // namespace
}  // namespace skinfit
