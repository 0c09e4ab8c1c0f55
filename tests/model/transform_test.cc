#include "model/transform.h"

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace skinfit {
namespace {

TEST(TrsTest, ToAffineIsTranslationRotationScale) {
  Trs t;
  t.translation = Eigen::Vector3d(1, 2, 3);
  t.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 2).normalized()));
  t.scale = Eigen::Vector3d(2, 3, 0.5);
  const Eigen::Vector3d p(0.3, -1.2, 4.0);
  const Eigen::Vector3d expected = t.translation + t.rotation * (t.scale.asDiagonal() * p);
  EXPECT_LT((t.ToAffine() * p - expected).norm(), 1e-12);
}

TEST(TrsTest, FromAffineRecoversTrsIncludingNegativeDeterminant) {
  std::mt19937 rng(3);
  for (int i = 0; i < 50; ++i) {
    Trs t;
    t.translation = Eigen::Vector3d::Random() * 10;
    t.rotation = testing::RandomRotation(&rng);
    t.scale = Eigen::Vector3d::Random().cwiseAbs() + Eigen::Vector3d::Constant(0.1);
    if (i % 2) t.scale.x() = -t.scale.x();
    double residual = 1;
    const Trs back = Trs::FromAffine(t.ToAffine(), &residual);
    EXPECT_LT(residual, 1e-12);
    EXPECT_LT((back.ToAffine().matrix() - t.ToAffine().matrix()).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(TrsTest, FromAffineReportsShear) {
  Eigen::Affine3d m = Eigen::Affine3d::Identity();
  m.linear()(0, 1) = 0.5;  // shear
  double residual = 0;
  Trs::FromAffine(m, &residual);
  EXPECT_GT(residual, 0.1);
}

TEST(SlerpTest, EndpointsMidpointAndShortestArc) {
  const Eigen::Quaterniond a = Eigen::Quaterniond::Identity();
  const Eigen::Quaterniond b(Eigen::AngleAxisd(2.0, Eigen::Vector3d::UnitZ()));
  EXPECT_LT(SlerpShortest(a, b, 0).angularDistance(a), 1e-12);
  EXPECT_LT(SlerpShortest(a, b, 1).angularDistance(b), 1e-12);
  const Eigen::Quaterniond mid(Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitZ()));
  EXPECT_LT(SlerpShortest(a, b, 0.3).angularDistance(mid), 1e-12);
  // -b is the same rotation: the shorter arc is still taken.
  Eigen::Quaterniond nb;
  nb.coeffs() = -b.coeffs();
  EXPECT_LT(SlerpShortest(a, nb, 0.3).angularDistance(mid), 1e-12);
  // Nearly equal inputs do not divide by zero.
  const Eigen::Quaterniond c(Eigen::AngleAxisd(1e-14, Eigen::Vector3d::UnitX()));
  EXPECT_TRUE(SlerpShortest(a, c, 0.5).coeffs().allFinite());
}

}  // namespace
}  // namespace skinfit
