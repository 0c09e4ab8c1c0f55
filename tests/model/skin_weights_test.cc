#include "model/skin_weights.h"

#include <gtest/gtest.h>

namespace skinfit {
namespace {

TEST(SkinWeightsTest, NormalizeMergesSortsAndRescales) {
  // Vertex 0: joint 3 twice (0.1 + 0.2), joint 1 0.5 -> sum 0.8.
  // Vertex 1: no weight -> joint of its first slot, weight 1.
  MatrixXi j(4, 2);
  Eigen::MatrixXd w(4, 2);
  j << 3, 7, 1, 2, 3, 0, 0, 0;
  w << 0.1, 0, 0.5, 0, 0.2, 0, 0, 0;
  WeightNormalizationStats stats;
  SkinWeights sw = NormalizeRawWeights(j, w, 4, &stats);
  ASSERT_TRUE(sw.Validate(8).ok()) << sw.Validate(8).message();
  EXPECT_EQ(sw.joints(0, 0), 1);
  EXPECT_NEAR(sw.weights(0, 0), 0.5 / 0.8, 1e-15);
  EXPECT_EQ(sw.joints(1, 0), 3);
  EXPECT_NEAR(sw.weights(1, 0), 0.3 / 0.8, 1e-15);
  EXPECT_EQ(sw.weights(2, 0), 0);
  EXPECT_EQ(sw.joints(0, 1), 7);
  EXPECT_EQ(sw.weights(0, 1), 1.0);
  EXPECT_EQ(stats.rows_rescaled, 1);
  EXPECT_EQ(stats.zero_rows, 1);
  EXPECT_DOUBLE_EQ(stats.min_sum, 0.0);
  EXPECT_NEAR(stats.max_sum, 0.8, 1e-15);
}

TEST(SkinWeightsTest, TruncatesToKLargest) {
  MatrixXi j(8, 1);
  Eigen::MatrixXd w(8, 1);
  for (int s = 0; s < 8; ++s) {
    j(s, 0) = s;
    w(s, 0) = (s + 1) / 36.0;
  }
  WeightNormalizationStats stats;
  SkinWeights sw = NormalizeRawWeights(j, w, 4, &stats);
  EXPECT_EQ(stats.rows_truncated, 1);
  EXPECT_EQ(sw.joints(0, 0), 7);
  EXPECT_EQ(sw.joints(3, 0), 4);
  EXPECT_NEAR(sw.weights.col(0).sum(), 1.0, 1e-15);
  EXPECT_NEAR(sw.weights(0, 0), 8.0 / 26.0, 1e-15);
}

TEST(SkinWeightsTest, DenseRoundTrip) {
  Eigen::MatrixXd dense(3, 5);
  dense << 0.5, 0.5, 0, 0, 0,  //
      0, 0.2, 0.3, 0.5, 0,     //
      0, 0, 0, 0, 1;
  SkinWeights sw = SkinWeights::FromDense(dense, 4);
  ASSERT_TRUE(sw.Validate(5).ok());
  EXPECT_LT((sw.ToDense(5) - dense).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(sw.InfluenceCount(1), 3);
  // Ties go to the lower joint index.
  EXPECT_EQ(sw.joints(0, 0), 0);
}

TEST(SkinWeightsTest, ValidateCatchesEachRule) {
  SkinWeights sw = SkinWeights::FromDense(Eigen::MatrixXd::Identity(2, 2), 2);
  EXPECT_TRUE(sw.Validate(2).ok());
  SkinWeights range = sw;
  range.joints(0, 1) = 5;
  EXPECT_NE(range.Validate(2).message().find("refers to joint 5"), std::string::npos);
  SkinWeights neg = sw;
  neg.weights(1, 0) = -0.1;
  EXPECT_NE(neg.Validate(2).message().find("invalid weight"), std::string::npos);
  SkinWeights sum = sw;
  sum.weights(0, 0) = 0.9;
  EXPECT_NE(sum.Validate(2).message().find("summing to"), std::string::npos);
  SkinWeights order = sw;
  order.weights(0, 0) = 0.4;
  order.weights(1, 0) = 0.6;
  EXPECT_NE(order.Validate(2).message().find("out of order"), std::string::npos);
}

}  // namespace
}  // namespace skinfit
