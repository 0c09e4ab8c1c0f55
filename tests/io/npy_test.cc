#include "io/npy.h"

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace skinfit {
namespace {

// What numpy itself writes (fixtures/npy, format 1.0 and 2.0) reads back to
// the values numpy was given.
TEST(NpyTest, ReadsWhatNumpyWrites) {
  NpyArray a;
  ASSERT_TRUE(ReadNpy(testing::Fixture("npy/stacked_f4.npy"), &a).ok());
  EXPECT_TRUE(a.float32);
  EXPECT_EQ(a.targets(), 2);
  EXPECT_EQ(a.vertices(), 4);
  Eigen::Matrix3Xd p;
  ASSERT_TRUE(NpyTarget(a, "stacked_f4.npy", 1, &p).ok());
  ASSERT_EQ(p.cols(), 4);
  for (int v = 0; v < 4; ++v)
    for (int c = 0; c < 3; ++c) EXPECT_EQ(p(c, v), 12 + 3 * v + c);
  NpyArray b;
  ASSERT_TRUE(ReadNpy(testing::Fixture("npy/v2.npy"), &b).ok());
  EXPECT_EQ(b.targets(), 1);
  EXPECT_EQ(b.vertices(), 3);
  ASSERT_TRUE(NpyTarget(b, "v2.npy", 0, &p).ok());
  EXPECT_EQ(p.cwiseAbs().maxCoeff(), 0.0);
}

TEST(NpyTest, FormatAndParseRoundTripBothPrecisions) {
  std::vector<Eigen::Matrix3Xd> targets(3, Eigen::Matrix3Xd::Random(3, 7));
  targets[1] *= 2;
  targets[2] *= -3.25;
  for (bool f32 : {false, true}) {
    NpyArray a;
    ASSERT_TRUE(ParseNpy(FormatNpy(targets, f32, true), "x.npy", &a).ok());
    EXPECT_EQ(a.data_offset % 64, 0u);  // numpy's alignment
    ASSERT_EQ(a.targets(), 3);
    for (int t = 0; t < 3; ++t) {
      Eigen::Matrix3Xd p;
      ASSERT_TRUE(NpyTarget(a, "x.npy", t, &p).ok());
      EXPECT_LE((p - targets[t]).cwiseAbs().maxCoeff(), f32 ? 4e-7 : 0.0) << t;
    }
    Eigen::Matrix3Xd p;
    EXPECT_FALSE(NpyTarget(a, "x.npy", 3, &p).ok());
    EXPECT_FALSE(NpyTarget(a, "x.npy", -1, &p).ok());
  }
  NpyArray one;
  ASSERT_TRUE(ParseNpy(FormatNpy({targets[0]}, false, false), "one.npy", &one).ok());
  EXPECT_EQ(one.shape.size(), 2u);
  EXPECT_EQ(one.targets(), 1);
}

TEST(NpyTest, RefusesWhatItCannotRead) {
  const std::string good = FormatNpy({Eigen::Matrix3Xd::Zero(3, 2)}, false, false);
  auto message = [](std::string bytes) {
    NpyArray a;
    const Status s = ParseNpy(std::move(bytes), "b.npy", &a);
    return s.ok() ? std::string("ok") : s.message();
  };
  EXPECT_NE(message("").find("not a .npy file"), std::string::npos);
  std::string v9 = good;
  v9[6] = 9;
  EXPECT_NE(message(v9).find(".npy version 9 is not supported"), std::string::npos);
  std::string big_endian = good;
  big_endian.replace(big_endian.find("<f8"), 3, ">f8");
  EXPECT_NE(message(big_endian).find("dtype '>f8' is not supported"), std::string::npos);
  std::string fortran = good;
  fortran.replace(fortran.find("False"), 5, "True ");
  EXPECT_NE(message(fortran).find("fortran_order must be False"), std::string::npos);
  std::string short_header = good.substr(0, 20);
  EXPECT_NE(message(short_header).find("truncated header"), std::string::npos);
  // A shape whose value count does not fit a 64-bit signed integer.
  std::string huge = good;
  huge.replace(huge.find("(2, 3)"), 6, "(2000000000, 2000000000, 3)");
  EXPECT_NE(message(huge).find("its shape needs 12000000000000000000 (truncated)"), std::string::npos)
      << message(huge);
  std::string shape = good;
  shape.replace(shape.find("(2, 3)"), 6, "(2, x)");
  EXPECT_NE(message(shape).find("no readable 'shape'"), std::string::npos);
}

}  // namespace
}  // namespace skinfit
