#include "model/pose.h"

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace skinfit {
namespace {

TEST(ForwardKinematicsTest, ChainComposesParentFirst) {
  Skeleton s = testing::MakeChain(3);
  Pose pose = RestPose(s);
  pose.local[1].rotation = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  std::vector<Eigen::Affine3d> g;
  ComputeGlobalTransforms(s, pose, &g);
  // Joint 2 sits one unit along the rotated x axis of joint 1: (1, 1, 0).
  EXPECT_LT((g[2].translation() - Eigen::Vector3d(1, 1, 0)).norm(), 1e-12);
  EXPECT_LT((g[1].translation() - Eigen::Vector3d(1, 0, 0)).norm(), 1e-12);
}

TEST(ForwardKinematicsTest, RestPoseGivesIdentitySkinningMatrices) {
  Skeleton s = testing::MakeChain(5);
  for (const Eigen::Affine3d& m : SkinningMatrices(s, RestPose(s))) {
    EXPECT_LT((m.matrix() - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(SkeletonTest, ValidateRejectsBadOrderDuplicatesAndEmptyNames) {
  Skeleton s = testing::MakeChain(3);
  EXPECT_TRUE(s.Validate().ok());
  Skeleton bad_order = s;
  bad_order.parents[1] = 2;
  EXPECT_NE(bad_order.Validate().message().find("after its parent"), std::string::npos);
  Skeleton dup = s;
  dup.names[2] = "j0";
  EXPECT_NE(dup.Validate().message().find("duplicate joint name 'j0'"), std::string::npos);
  Skeleton empty = s;
  empty.names[1].clear();
  EXPECT_FALSE(empty.Validate().ok());
  Skeleton singular = s;
  singular.inverse_bind[1].linear().setZero();
  EXPECT_NE(singular.Validate().message().find("singular"), std::string::npos);
  EXPECT_EQ(s.Find("j2"), 2);
  EXPECT_EQ(s.Find("nope"), -1);
}

}  // namespace
}  // namespace skinfit
