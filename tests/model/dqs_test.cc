#include "model/dqs.h"

#include <gtest/gtest.h>

#include "model/lbs.h"
#include "model/pose.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

TEST(DqsTest, EqualsLbsWhereAllInfluencesMoveWithOneJoint) {
  // Joints 1 and 2 move together (2 has no local motion relative to 1 beyond
  // its rest offset, and both bind at rest), so a vertex split between them
  // is rigid with one transform.
  Skeleton s;
  s.AddJoint("root", -1, Trs());
  Trs t1;
  t1.translation = Eigen::Vector3d(1, 0, 0);
  s.AddJoint("a", 0, t1);
  s.AddJoint("b", 1, Trs());
  std::vector<Eigen::Affine3d> g;
  ComputeGlobalTransforms(s, RestPose(s), &g);
  for (int j = 0; j < 3; ++j) s.inverse_bind[j] = g[j].inverse();
  Pose p = RestPose(s);
  p.local[0].rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY()));
  p.local[1].rotation = Eigen::Quaterniond(Eigen::AngleAxisd(2.5, Eigen::Vector3d(1, 1, 0).normalized()));
  p.local[1].translation = Eigen::Vector3d(1, 0.3, 0);
  Eigen::MatrixXd dense(3, 3);
  dense << 0, 0.3, 0.7,  //
      0, 1, 0,           //
      1, 0, 0;
  const SkinWeights w = SkinWeights::FromDense(dense, 2);
  Eigen::Matrix3Xd rest = Eigen::Matrix3Xd::Random(3, 3), lbs, dqs;
  const std::vector<Eigen::Affine3d> m = SkinningMatrices(s, p);
  SkinLbs(m, w, rest, &lbs);
  SkinDqs(m, w, rest, &dqs);
  EXPECT_LT(testing::MaxDistance(lbs, dqs), 1e-12);
}

TEST(DqsTest, EqualsLbsForOneScaledInfluence) {
  Skeleton s = testing::MakeChain(2);
  Pose p = RestPose(s);
  p.local[1].scale = Eigen::Vector3d(2, 0.5, 3);
  p.local[1].rotation = Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ()));
  Eigen::MatrixXd dense(4, 2);
  dense << 0, 1, 0, 1, 1, 0, 0, 1;
  const SkinWeights w = SkinWeights::FromDense(dense, 1);
  Eigen::Matrix3Xd rest = Eigen::Matrix3Xd::Random(3, 4), lbs, dqs;
  const std::vector<Eigen::Affine3d> m = SkinningMatrices(s, p);
  SkinLbs(m, w, rest, &lbs);
  SkinDqs(m, w, rest, &dqs);
  EXPECT_LT(testing::MaxDistance(lbs, dqs), 1e-12);
}

TEST(DqsTest, AntipodalQuaternionsBlendAlongTheShortArc) {
  // Two joints rotated by +170 and -170 degrees about z: the short arc between
  // them passes through 180 degrees, so a vertex weighted half and half ends
  // up rotated by 180 degrees with its distance from the axis kept.
  std::vector<Eigen::Affine3d> m(2, Eigen::Affine3d::Identity());
  m[0].linear() = Eigen::AngleAxisd(170 * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  m[1].linear() = Eigen::AngleAxisd(-170 * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const SkinWeights w = SkinWeights::FromDense((Eigen::MatrixXd(1, 2) << 0.5, 0.5).finished(), 2);
  Eigen::Matrix3Xd rest(3, 1), out;
  rest.col(0) = Eigen::Vector3d(1, 0, 0);
  SkinDqs(m, w, rest, &out);
  EXPECT_LT((out.col(0) - Eigen::Vector3d(-1, 0, 0)).norm(), 1e-12);
}

// A closed cylinder along x from 0 to 2 (radius 0.5), joint 0 at x = 0 and
// joint 1 at x = 1, weights blending from joint 0 to joint 1 over x in
// [0.5, 1.5].
struct Cylinder {
  Eigen::Matrix3Xd rest;
  Eigen::Matrix3Xi triangles;
  SkinWeights weights;
  std::vector<int> ring_of;  // ring index of each vertex, -1 for caps
};

Cylinder MakeCylinder(int rings, int sides) {
  Cylinder c;
  const int v_count = rings * sides + 2;
  c.rest.resize(3, v_count);
  Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(v_count, 2);
  c.ring_of.assign(v_count, -1);
  for (int r = 0; r < rings; ++r) {
    const double x = 2.0 * r / (rings - 1);
    const double w1 = std::clamp(x - 0.5, 0.0, 1.0);
    for (int s = 0; s < sides; ++s) {
      const double a = 2 * M_PI * s / sides;
      const int v = r * sides + s;
      c.rest.col(v) = Eigen::Vector3d(x, 0.5 * std::cos(a), 0.5 * std::sin(a));
      dense(v, 0) = 1 - w1;
      dense(v, 1) = w1;
      c.ring_of[v] = r;
    }
  }
  const int cap0 = rings * sides, cap1 = cap0 + 1;
  c.rest.col(cap0) = Eigen::Vector3d(0, 0, 0);
  c.rest.col(cap1) = Eigen::Vector3d(2, 0, 0);
  dense(cap0, 0) = 1;
  dense(cap1, 1) = 1;
  std::vector<int> t;
  for (int r = 0; r + 1 < rings; ++r) {
    for (int s = 0; s < sides; ++s) {
      const int a = r * sides + s, b = r * sides + (s + 1) % sides;
      const int c2 = a + sides, d = b + sides;
      t.insert(t.end(), {a, b, d, a, d, c2});
    }
  }
  for (int s = 0; s < sides; ++s) {
    t.insert(t.end(), {cap0, (s + 1) % sides, s});
    const int base = (rings - 1) * sides;
    t.insert(t.end(), {cap1, base + s, base + (s + 1) % sides});
  }
  c.triangles = Eigen::Map<Eigen::Matrix3Xi>(t.data(), 3, static_cast<int>(t.size() / 3));
  c.weights = SkinWeights::FromDense(dense, 2);
  return c;
}

double Volume(const Eigen::Matrix3Xd& p, const Eigen::Matrix3Xi& tri) {
  double v = 0;
  for (int t = 0; t < tri.cols(); ++t) {
    v += p.col(tri(0, t)).dot(p.col(tri(1, t)).cross(p.col(tri(2, t)))) / 6.0;
  }
  return v;
}

TEST(DqsTest, KeepsTheVolumeOfATwistedCylinderWhereLbsCollapses) {
  const Cylinder c = MakeCylinder(41, 48);
  Skeleton s = testing::MakeChain(2);
  Pose p = RestPose(s);
  p.local[1].rotation = Eigen::Quaterniond(Eigen::AngleAxisd(150 * M_PI / 180, Eigen::Vector3d::UnitX()));
  const std::vector<Eigen::Affine3d> m = SkinningMatrices(s, p);
  Eigen::Matrix3Xd lbs, dqs;
  SkinLbs(m, c.weights, c.rest, &lbs);
  SkinDqs(m, c.weights, c.rest, &dqs);
  const double v0 = Volume(c.rest, c.triangles);
  ASSERT_GT(v0, 0);
  const double lbs_ratio = Volume(lbs, c.triangles) / v0;
  const double dqs_ratio = Volume(dqs, c.triangles) / v0;
  // Smallest distance from the axis over the middle ring (weights 0.5/0.5).
  double lbs_radius = 1, dqs_radius = 1;
  for (int v = 0; v < c.rest.cols(); ++v) {
    if (c.ring_of[v] != 20) continue;
    lbs_radius = std::min(lbs_radius, lbs.col(v).tail<2>().norm() / 0.5);
    dqs_radius = std::min(dqs_radius, dqs.col(v).tail<2>().norm() / 0.5);
  }
  // LBS: the middle ring shrinks to cos(75 deg) = 0.259 of its radius.
  EXPECT_NEAR(lbs_radius, std::cos(75 * M_PI / 180), 1e-9);
  EXPECT_LT(lbs_ratio, 0.8);
  // DQS: every vertex turns rigidly about the axis.
  EXPECT_NEAR(dqs_radius, 1.0, 1e-12);
  EXPECT_NEAR(dqs_ratio, 1.0, 0.02);
  RecordProperty("lbs_volume_ratio", testing::Sci(lbs_ratio));
  RecordProperty("dqs_volume_ratio", testing::Sci(dqs_ratio));
}

}  // namespace
}  // namespace skinfit
