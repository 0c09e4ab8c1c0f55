#include "solver/weight_fit.h"

#include <gtest/gtest.h>

#include "solver/evaluation.h"
#include "solver/simplex_qp.h"
#include "tests/solver/synthetic_rig.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

TEST(SimplexQpTest, MatchesAKnownSolution) {
  // min ||w - c||^2 over the simplex: the Euclidean projection of c.
  Eigen::MatrixXd h = Eigen::MatrixXd::Identity(4, 4);
  Eigen::VectorXd c(4);
  c << 0.9, 0.6, -0.5, 0.1;
  Eigen::VectorXd w;
  Eigen::Array<bool, Eigen::Dynamic, 1> allowed = Eigen::Array<bool, Eigen::Dynamic, 1>::Constant(4, true);
  ASSERT_GT(SolveSimplexQp(h, c, allowed, &w), 0);
  // Projection: subtract tau = (0.9 + 0.6 - 1) / 2 = 0.25 from the top two.
  Eigen::VectorXd expected(4);
  expected << 0.65, 0.35, 0, 0;
  EXPECT_LT((w - expected).cwiseAbs().maxCoeff(), 1e-15);
  allowed[0] = false;
  ASSERT_GT(SolveSimplexQp(h, c, allowed, &w), 0);
  EXPECT_EQ(w[0], 0);
  EXPECT_NEAR(w.sum(), 1, 1e-15);
  EXPECT_NEAR(w[1], 0.75, 1e-15);  // (0.6 + 0.1 - 1)/2 = -0.15 -> 0.75, 0.25
  EXPECT_NEAR(w[3], 0.25, 1e-15);
}

TEST(FitOptionsTest, DefaultsAreValidAndEachRuleFailsAlone) {
  std::string error;
  EXPECT_TRUE(FitOptions().IsValid(&error)) << error;
  auto bad = [](auto edit) {
    FitOptions o;
    edit(&o);
    std::string e;
    return !o.IsValid(&e) && !e.empty();
  };
  EXPECT_TRUE(bad([](FitOptions* o) { o->max_influences = 0; }));
  EXPECT_TRUE(bad([](FitOptions* o) { o->max_influences = 9; }));
  EXPECT_TRUE(bad([](FitOptions* o) { o->candidates = 2; }));
  EXPECT_TRUE(bad([](FitOptions* o) { o->smoothness = -1; }));
  EXPECT_TRUE(bad([](FitOptions* o) { o->smoothing_passes = -1; }));
  EXPECT_TRUE(bad([](FitOptions* o) { o->rigidity_strain = 0; }));
  EXPECT_TRUE(bad([](FitOptions* o) { o->rest_refinement_iterations = -1; }));
  EXPECT_TRUE(bad([](FitOptions* o) { o->weld_tolerance = -1; }));
  EXPECT_TRUE(bad([](FitOptions* o) { o->still_joint_degrees = -1; }));
  EXPECT_TRUE(bad([](FitOptions* o) { o->threads = -1; }));
  EXPECT_TRUE(bad([](FitOptions* o) { o->locked_vertices = {-3}; }));
}

// Exact data, double precision: the fit recovers the true weights and the
// held-out poses to rounding.
TEST(WeightFitTest, RecoversExactWeightsInDoublePrecision) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(12, 2000, 30, 10, 4, 1.0, 7);
  Rig rig = s.rig;
  const SkinWeights truth = rig.weights;
  rig.weights = SkinWeights();  // no input weights
  FitOptions options;
  options.smoothness = 0;
  SkinWeights fitted;
  FitSummary summary;
  Status st = FitWeights(rig, s.examples, options, &fitted, nullptr, &summary);
  ASSERT_TRUE(st.ok()) << st.message();
  ASSERT_TRUE(fitted.Validate(rig.skeleton.size()).ok());
  rig.weights = fitted;
  ErrorMetrics train, held;
  ASSERT_TRUE(Evaluate(rig, s.examples, s.examples.TrainingIndices(), Deformer::kLbs, 0, &train).ok());
  ASSERT_TRUE(Evaluate(rig, s.examples, s.examples.HoldoutIndices(), Deformer::kLbs, 0, &held).ok());
  EXPECT_LT(train.rmse, 1e-9 * train.diagonal);
  EXPECT_LT(held.rmse, 1e-9 * held.diagonal);
  const Eigen::MatrixXd a = truth.ToDense(rig.skeleton.size()), b = fitted.ToDense(rig.skeleton.size());
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-6);
  RecordProperty("train_rmse_rel", testing::Sci(train.rmse / train.diagonal));
  RecordProperty("weights_max_diff", testing::Sci((a - b).cwiseAbs().maxCoeff()));
}

TEST(WeightFitTest, ResultsDoNotDependOnTheThreadCount) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(10, 1500, 20, 0, 4, 0.8, 3, 0.01);
  FitOptions options;
  options.rest_refinement_iterations = 1;
  SkinWeights w1, w2;
  Eigen::Matrix3Xd r1, r2;
  options.threads = 1;
  ASSERT_TRUE(FitWeights(s.rig, s.examples, options, &w1, &r1, nullptr).ok());
  options.threads = 3;
  ASSERT_TRUE(FitWeights(s.rig, s.examples, options, &w2, &r2, nullptr).ok());
  EXPECT_EQ(w1.joints, w2.joints);
  EXPECT_EQ(w1.weights, w2.weights);  // bit for bit
  EXPECT_EQ(r1, r2);
}

TEST(WeightFitTest, CancelsFromTheProgressCallback) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(6, 500, 10, 0, 2, 0.8, 5);
  FitOptions options;
  int calls = 0;
  options.progress = [&](const std::string&, double) { return ++calls < 2; };
  SkinWeights w;
  w.weights.setConstant(1, 1, 42.0);
  Status st = FitWeights(s.rig, s.examples, options, &w, nullptr, nullptr);
  EXPECT_EQ(st.code(), StatusCode::kCancelled);
  EXPECT_EQ(w.weights(0, 0), 42.0);  // untouched
}

}  // namespace
}  // namespace skinfit
