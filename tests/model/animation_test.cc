#include "model/animation.h"

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace skinfit {
namespace {

Channel Translation(Interpolation interp, std::vector<double> times, std::vector<double> values) {
  Channel c;
  c.joint = 0;
  c.path = ChannelPath::kTranslation;
  c.interpolation = interp;
  c.times = std::move(times);
  c.values = std::move(values);
  return c;
}

double SampleX(const Channel& ch, double t) {
  Skeleton s = testing::MakeChain(1);
  Clip clip;
  clip.channels.push_back(ch);
  return PoseAt(s, clip, t).local[0].translation.x();
}

TEST(AnimationTest, LinearInterpolatesAndClampsOutsideTheKeys) {
  const Channel ch = Translation(Interpolation::kLinear, {1, 2}, {0, 0, 0, 10, 0, 0});
  EXPECT_DOUBLE_EQ(SampleX(ch, 0.0), 0);  // before the first key
  EXPECT_DOUBLE_EQ(SampleX(ch, 1.25), 2.5);
  EXPECT_DOUBLE_EQ(SampleX(ch, 5.0), 10);  // after the last key
}

TEST(AnimationTest, StepHoldsTheEarlierKey) {
  const Channel ch = Translation(Interpolation::kStep, {0, 1, 2}, {1, 0, 0, 2, 0, 0, 3, 0, 0});
  EXPECT_DOUBLE_EQ(SampleX(ch, 0.99), 1);
  EXPECT_DOUBLE_EQ(SampleX(ch, 1.0), 2);
  EXPECT_DOUBLE_EQ(SampleX(ch, 1.5), 2);
}

TEST(AnimationTest, CubicSplineFollowsTheGltfHermiteForm) {
  // Keys at t = 0 and 2, values 0 and 1, out-tangent of key 0 = 0.5, in-tangent
  // of key 1 = 0.25 (per second). glTF: p(s) = h00 p0 + h10 dt m0 + h01 p1 + h11 dt m1.
  const Channel ch = Translation(Interpolation::kCubicSpline, {0, 2},
                                 {/*in*/ 9, 9, 9, /*v*/ 0, 0, 0, /*out*/ 0.5, 0, 0,
                                  /*in*/ 0.25, 0, 0, /*v*/ 1, 0, 0, /*out*/ 9, 9, 9});
  const double s = 0.3, dt = 2;
  const double expected =
      (s * s * s - 2 * s * s + s) * dt * 0.5 + (-2 * s * s * s + 3 * s * s) * 1 + (s * s * s - s * s) * dt * 0.25;
  EXPECT_NEAR(SampleX(ch, 0.6), expected, 1e-15);
  EXPECT_DOUBLE_EQ(SampleX(ch, 2.0), 1);  // the value, not a tangent
}

TEST(AnimationTest, RotationsAreSlerpedAlongTheShorterArc) {
  Channel ch;
  ch.joint = 0;
  ch.path = ChannelPath::kRotation;
  const Eigen::Quaterniond b(Eigen::AngleAxisd(1.5, Eigen::Vector3d::UnitY()));
  // Store -b: the same rotation on the far hemisphere.
  ch.times = {0, 1};
  ch.values = {0, 0, 0, 1, -b.x(), -b.y(), -b.z(), -b.w()};
  Skeleton s = testing::MakeChain(1);
  Clip clip;
  clip.channels.push_back(ch);
  const Eigen::Quaterniond q = PoseAt(s, clip, 0.4).local[0].rotation;
  EXPECT_LT(q.angularDistance(Eigen::Quaterniond(Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitY()))), 1e-12);
}

TEST(AnimationTest, ValidateNamesTheChannelAndTheProblem) {
  Clip clip;
  clip.name = "walk";
  clip.channels.push_back(Translation(Interpolation::kLinear, {0, 1}, {0, 0, 0, 1, 1, 1}));
  EXPECT_TRUE(clip.Validate(1).ok());
  EXPECT_NE(clip.Validate(0).message().find("clip 'walk' channel 0: joint"), std::string::npos);
  Clip bad_count = clip;
  bad_count.channels[0].values.pop_back();
  EXPECT_NE(bad_count.Validate(1).message().find("5 values for 2 keys"), std::string::npos);
  Clip bad_time = clip;
  bad_time.channels[0].times = {1, 0};
  EXPECT_NE(bad_time.Validate(1).message().find("not increasing"), std::string::npos);
  EXPECT_DOUBLE_EQ(clip.EndTime(), 1);
  EXPECT_EQ(clip.MaxKeyCount(), 2);
}

}  // namespace
}  // namespace skinfit
