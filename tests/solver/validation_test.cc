#include "solver/validation.h"

#include <gtest/gtest.h>

#include "solver/helper_fit.h"
#include "solver/mwe_fit.h"
#include "solver/option_choice.h"
#include "solver/synthesis.h"
#include "solver/weight_fit.h"
#include "tests/solver/synthetic_rig.h"

namespace skinfit {
namespace {

TEST(ValidationPlanTest, EveryFourthFromEightTrainingExamples) {
  const std::vector<int> training = {0, 2, 3, 5, 7, 8, 9, 11, 12, 13};  // not a range: indices are kept
  const ValidationPlan plan = MakeValidationPlan(training);
  ASSERT_EQ(plan.scheme, ValidationPlan::Scheme::kEveryNth);
  ASSERT_EQ(plan.folds.size(), 1u);
  EXPECT_EQ(plan.folds[0].validation, (std::vector<int>{5, 11}));
  EXPECT_EQ(plan.folds[0].fit, (std::vector<int>{0, 2, 3, 7, 8, 9, 12, 13}));
  EXPECT_EQ(plan.Description(), "every 4th training example");
}

TEST(ValidationPlanTest, LeaveOneOutBelowEightAndNothingBelowTwo) {
  const ValidationPlan loo = MakeValidationPlan({4, 5, 6, 9, 10, 11, 12});
  ASSERT_EQ(loo.scheme, ValidationPlan::Scheme::kLeaveOneOut);
  ASSERT_EQ(loo.folds.size(), 7u);
  EXPECT_EQ(loo.folds[3].validation, (std::vector<int>{9}));
  EXPECT_EQ(loo.folds[3].fit, (std::vector<int>{4, 5, 6, 10, 11, 12}));
  EXPECT_EQ(MakeValidationPlan({3}).scheme, ValidationPlan::Scheme::kNone);
  EXPECT_TRUE(MakeValidationPlan({}).folds.empty());
}

ErrorMetrics WithError(double sum_squared_error, int examples, int vertices, double diagonal) {
  ErrorMetrics m;
  m.sum_squared_error = sum_squared_error;
  m.examples = examples;
  m.vertices = vertices;
  m.diagonal = diagonal;
  return m;
}

TEST(ValidationCurveTest, TiesGoToTheStrongerRegularization) {
  ValidationCurve curve(4);
  const ErrorMetrics fit = WithError(1, 10, 100, 2);
  curve.Add(0, fit, WithError(4.0, 2, 100, 2));
  curve.Add(1, fit, WithError(4.0 * (1 + 1e-12), 2, 100, 2));  // a tie with 0 (relative 5e-13 in erms)
  curve.Add(2, fit, WithError(4.0 * (1 + 1e-6), 2, 100, 2));   // worse by 5e-7: not a tie
  curve.Add(3, fit, WithError(9.0, 2, 100, 2));
  EXPECT_EQ(curve.Choose(), 1);
  // A strictly better value later wins outright.
  ValidationCurve better(3);
  better.Add(0, fit, WithError(4.0, 2, 100, 2));
  better.Add(1, fit, WithError(1.0, 2, 100, 2));
  better.Add(2, fit, WithError(2.0, 2, 100, 2));
  EXPECT_EQ(better.Choose(), 1);
}

// Blocked validation: 4 folds of contiguous training examples that together
// validate each once; below 8 examples, as the plain plan.
TEST(ValidationPlanTest, BlocksAreContiguousQuarters) {
  std::vector<int> training;
  for (int i = 0; i < 10; ++i) training.push_back(3 + 2 * i);  // scattered indices, in order
  const ValidationPlan plan = MakeBlockedValidationPlan(training);
  EXPECT_EQ(plan.scheme, ValidationPlan::Scheme::kBlocks);
  ASSERT_EQ(plan.folds.size(), 4u);
  std::vector<int> seen;
  for (const ValidationFold& f : plan.folds) {
    EXPECT_EQ(f.fit.size() + f.validation.size(), training.size());
    for (size_t i = 1; i < f.validation.size(); ++i) EXPECT_EQ(f.validation[i], f.validation[i - 1] + 2);  // contiguous
    seen.insert(seen.end(), f.validation.begin(), f.validation.end());
  }
  EXPECT_EQ(seen, training);
  EXPECT_EQ(plan.folds[0].validation, std::vector<int>({3, 5}));
  EXPECT_EQ(MakeBlockedValidationPlan({1, 2, 3}).scheme, ValidationPlan::Scheme::kLeaveOneOut);
  EXPECT_EQ(plan.Description(), "4 contiguous blocks of the training examples");
}

// The paired one-standard-error rule: a stronger candidate whose fold-by-fold
// differences from the best average less than their standard error wins; one
// worse on every fold does not; with one fold it is the plain rule.
TEST(ValidationCurveTest, OneStandardErrorPrefersStrongerCandidatesTheFoldsCannotTellApart) {
  const ErrorMetrics fit = WithError(1, 10, 100, 2);
  // Fold difficulty varies far more than the candidates do.
  const double base[4] = {4.0, 9.0, 1.0, 16.0};
  const double tied[4] = {+0.25, -0.25, +0.2, -0.05};  // mean +0.0375, standard error 0.11: a tie
  const double worse[4] = {+0.5, +0.6, +0.4, +0.7};    // worse on every fold
  ValidationCurve curve(3);
  for (int f = 0; f < 4; ++f) {
    curve.Add(0, fit, WithError(base[f], 2, 100, 2));
    curve.Add(1, fit, WithError(base[f] + tied[f], 2, 100, 2));
    curve.Add(2, fit, WithError(base[f] + worse[f], 2, 100, 2));
  }
  EXPECT_EQ(curve.Choose(), 0);
  EXPECT_EQ(curve.ChooseWithinOneStandardError(), 1);
  ValidationCurve one_fold(2);
  one_fold.Add(0, fit, WithError(4.0, 2, 100, 2));
  one_fold.Add(1, fit, WithError(4.1, 2, 100, 2));
  EXPECT_EQ(one_fold.ChooseWithinOneStandardError(), 0);
}

// Karni & Gotsman's distortion against the examples' mean shape; with a
// single example (its own mean) against its motion from the rest mesh.
TEST(EvaluateTest, DistortionAgainstTheMeanOrForOneExampleTheRestMesh) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(6, 300, 12, 0, 3, 0.8, 31);
  Rig off = s.rig;
  off.mesh.positions.array() += 0.01;  // a rig that misses every target a little
  const std::vector<Eigen::Matrix3Xd> fitted = {
      SynthesizeTarget(off, s.examples.examples[2].pose, Deformer::kLbs, 0, nullptr),
      SynthesizeTarget(off, s.examples.examples[5].pose, Deformer::kLbs, 0, nullptr)};
  const Eigen::Matrix3Xd a = s.examples.Target(2), b = s.examples.Target(5);
  const double error = (a - fitted[0]).squaredNorm() + (b - fitted[1]).squaredNorm();
  const Eigen::Matrix3Xd mean = (a + b) / 2;
  ErrorMetrics two, one;
  ASSERT_TRUE(Evaluate(off, s.examples, {2, 5}, Deformer::kLbs, 1, &two).ok());
  EXPECT_NEAR(two.distortion_percent, 100 * std::sqrt(error / ((a - mean).squaredNorm() + (b - mean).squaredNorm())),
              1e-9 * two.distortion_percent);
  ASSERT_TRUE(Evaluate(off, s.examples, {2}, Deformer::kLbs, 1, &one).ok());
  ASSERT_TRUE(std::isfinite(one.distortion_percent));
  EXPECT_NEAR(one.distortion_percent,
              100 * std::sqrt((a - fitted[0]).squaredNorm() / (a - off.mesh.positions).squaredNorm()),
              1e-9 * one.distortion_percent);
}

// Pooling one fold gives Evaluate's erms to the last bit; two folds pool
// their squared errors.
TEST(ValidationCurveTest, PoolsSquaredErrorsOverFolds) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(6, 300, 12, 0, 3, 0.8, 31, 0.01);
  ErrorMetrics a, b, both;
  ASSERT_TRUE(Evaluate(s.rig, s.examples, {0, 1, 2}, Deformer::kLbs, 1, &a).ok());
  ASSERT_TRUE(Evaluate(s.rig, s.examples, {5, 7}, Deformer::kLbs, 1, &b).ok());
  ASSERT_TRUE(Evaluate(s.rig, s.examples, {0, 1, 2, 5, 7}, Deformer::kLbs, 1, &both).ok());
  ASSERT_GT(a.erms, 0);
  ValidationCurve one(1), two(1);
  one.Add(0, a, a);
  EXPECT_EQ(one.ValidationErms(0), a.erms);
  two.Add(0, a, a);
  two.Add(0, b, b);
  EXPECT_NEAR(two.ValidationErms(0), both.erms, 1e-12 * both.erms);
}

// The fit reads only the examples it is given, in their order: fitting on a
// scattered index list equals fitting a set that holds just those examples.
TEST(IndexListTest, ScatteredTrainingEqualsASetOfThoseExamples) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(8, 700, 20, 0, 3, 0.9, 37, 0.005);
  const std::vector<int> pick = {1, 2, 4, 7, 8, 11, 13, 14, 17, 19};
  ExampleSet sub;
  sub.targets.resize(3 * pick.size(), s.examples.vertex_count());
  for (size_t i = 0; i < pick.size(); ++i) {
    sub.examples.push_back(s.examples.examples[pick[i]]);
    sub.targets.middleRows(3 * i, 3) = s.examples.Target(pick[i]);
  }
  sub.training = static_cast<int>(pick.size());
  FitOptions o;
  o.smoothness = 1e-4;
  o.rest_refinement_iterations = 1;
  SkinWeights w_list, w_sub;
  Eigen::Matrix3Xd r_list, r_sub;
  ASSERT_TRUE(FitWeights(s.rig, s.examples, pick, o, &w_list, &r_list, nullptr).ok());
  ASSERT_TRUE(FitWeights(s.rig, sub, o, &w_sub, &r_sub, nullptr).ok());
  EXPECT_EQ(w_list.joints, w_sub.joints);
  EXPECT_EQ((w_list.weights - w_sub.weights).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((r_list - r_sub).cwiseAbs().maxCoeff(), 0.0);
  // MWE the same way.
  Rig lbs = s.rig;
  lbs.weights = w_sub;
  std::vector<MweWeights> m_list, m_sub;
  ASSERT_TRUE(FitMweForLambdas(lbs, s.examples, pick, {1e-4}, 1e-8, 2, &m_list).ok());
  ASSERT_TRUE(FitMweForLambdas(lbs, sub, sub.TrainingIndices(), {1e-4}, 1e-8, 2, &m_sub).ok());
  EXPECT_EQ(m_list[0].coefficients, m_sub[0].coefficients);
}

TEST(IndexListTest, BadIndexListsAreRefused) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(4, 100, 6, 0, 2, 0.8, 41);
  SkinWeights w;
  FitSummary summary;
  Status st = FitWeights(s.rig, s.examples, {0, 6}, FitOptions(), &w, nullptr, &summary);
  EXPECT_EQ(st.code(), StatusCode::kBadInput);
  EXPECT_NE(st.message().find("index 6"), std::string::npos) << st.message();
  EXPECT_EQ(summary.termination, FitTermination::kFailed);
  EXPECT_EQ(summary.message, st.message());
  st = FitWeights(s.rig, s.examples, {1, 1}, FitOptions(), &w, nullptr, nullptr);
  EXPECT_NE(st.message().find("listed twice"), std::string::npos) << st.message();
  EXPECT_EQ(FitWeights(s.rig, s.examples, {}, FitOptions(), &w, nullptr, nullptr).code(), StatusCode::kBadInput);
}

// Options: the defaults are valid, and each rule fails on its own with a
// message that names the field and the bad value.
template <typename Options>
void ExpectRule(const Options& defaults, void (*change)(Options*), const std::string& field, const std::string& value) {
  Options o = defaults;
  change(&o);
  std::string error;
  EXPECT_FALSE(o.IsValid(&error)) << field;
  EXPECT_NE(error.find(field), std::string::npos) << error;
  EXPECT_NE(error.find(value), std::string::npos) << error;
}

TEST(OptionsTest, DefaultsAreValidAndEachRuleFailsOnItsOwn) {
  std::string error;
  EXPECT_TRUE(FitOptions().IsValid(&error)) << error;
  EXPECT_TRUE(HelperFitOptions().IsValid(&error)) << error;
  EXPECT_TRUE(MweFitOptions().IsValid(&error)) << error;
  const FitOptions f;
  ExpectRule<FitOptions>(
      f, [](FitOptions* o) { o->max_influences = 9; }, "max_influences", "9");
  ExpectRule<FitOptions>(
      f, [](FitOptions* o) { o->candidates = 2; }, "candidates", "2");
  ExpectRule<FitOptions>(
      f, [](FitOptions* o) { o->smoothness = -0.5; }, "smoothness", "-0.5");
  ExpectRule<FitOptions>(
      f, [](FitOptions* o) { o->smoothing_passes = -3; }, "smoothing_passes", "-3");
  ExpectRule<FitOptions>(
      f, [](FitOptions* o) { o->rigidity_strain = 0; }, "rigidity_strain", "0");
  ExpectRule<FitOptions>(
      f, [](FitOptions* o) { o->rest_refinement_iterations = -1; }, "rest_refinement", "-1");
  ExpectRule<FitOptions>(
      f, [](FitOptions* o) { o->weld_tolerance = -2e-7; }, "weld_tolerance", "-2e-07");
  ExpectRule<FitOptions>(
      f, [](FitOptions* o) { o->still_joint_degrees = -4; }, "still_joint_degrees", "-4");
  ExpectRule<FitOptions>(
      f, [](FitOptions* o) { o->threads = -2; }, "threads", "-2");
  ExpectRule<FitOptions>(
      f,
      [](FitOptions* o) {
        o->locked_vertices = {3, -7};
      },
      "locked_vertices", "-7");
  const HelperFitOptions h;
  ExpectRule<HelperFitOptions>(
      h, [](HelperFitOptions* o) { o->max_rounds = 0; }, "max_rounds", "0");
  ExpectRule<HelperFitOptions>(
      h, [](HelperFitOptions* o) { o->tolerance = -1; }, "tolerance", "-1");
  ExpectRule<HelperFitOptions>(
      h, [](HelperFitOptions* o) { o->patience = 0; }, "patience", "0");
  ExpectRule<HelperFitOptions>(
      h, [](HelperFitOptions* o) { o->ceres_iterations = 0; }, "ceres_iterations", "0");
  ExpectRule<HelperFitOptions>(
      h, [](HelperFitOptions* o) { o->ridge = -3; }, "ridge", "-3");
  ExpectRule<HelperFitOptions>(
      h, [](HelperFitOptions* o) { o->max_helpers = -1; }, "max_helpers", "-1");
  ExpectRule<HelperFitOptions>(
      h, [](HelperFitOptions* o) { o->keep_threshold = 0; }, "keep_threshold", "0");
  ExpectRule<HelperFitOptions>(
      h, [](HelperFitOptions* o) { o->screen_keep = 0; }, "screen_keep", "0");
  ExpectRule<HelperFitOptions>(
      h, [](HelperFitOptions* o) { o->alpha_range[1] = -1; }, "alpha_range", "-1");
  ExpectRule<HelperFitOptions>(
      h, [](HelperFitOptions* o) { o->min_motion = 0; }, "min_motion", "0");
  ExpectRule<HelperFitOptions>(
      h, [](HelperFitOptions* o) { o->weights.max_influences = 0; }, "max_influences", "0");
  const MweFitOptions m;
  ExpectRule<MweFitOptions>(
      m,
      [](MweFitOptions* o) {
        o->lambdas = {0, -1};
      },
      "lambdas", "-1");
  ExpectRule<MweFitOptions>(
      m,
      [](MweFitOptions* o) {
        o->lambdas = {1, 0.5};
      },
      "lambdas", "0.5");
  ExpectRule<MweFitOptions>(
      m, [](MweFitOptions* o) { o->truncation = -1; }, "truncation", "-1");
  ExpectRule<MweFitOptions>(
      m, [](MweFitOptions* o) { o->threads = -1; }, "threads", "-1");
}

// Every stage's summary says how it ended, failures and cancellations too.
TEST(StageSummaryTest, FilledOnFailureAndCancellation) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(6, 400, 12, 0, 3, 0.8, 43, 0.002);
  // Weights: cancelled as the first pass starts (ParallelFor reports 0 before
  // any work, on the calling thread: no timing involved).
  FitOptions o;
  o.progress = [](const std::string& stage, double) { return stage != "weights"; };
  SkinWeights w;
  FitSummary fs;
  EXPECT_EQ(FitWeights(s.rig, s.examples, o, &w, nullptr, &fs).code(), StatusCode::kCancelled);
  EXPECT_EQ(fs.termination, FitTermination::kCancelled);
  EXPECT_FALSE(fs.message.empty());
  EXPECT_EQ(fs.vertices, 400);
  EXPECT_NE(fs.BriefReport().find("cancelled"), std::string::npos);
  // MWE: a rig without weights fails; cancellation is reported as such.
  MweFitSummary ms;
  Rig bare = s.rig;
  bare.weights = SkinWeights();
  EXPECT_EQ(FitMwe(bare, s.examples, s.examples.TrainingIndices(), MweFitOptions(), &bare.mwe, &ms).code(),
            StatusCode::kBadInput);
  EXPECT_EQ(ms.termination, FitTermination::kFailed);
  EXPECT_NE(ms.message.find("LBS weights"), std::string::npos) << ms.message;
  MweFitOptions mo;
  mo.progress = [](const std::string& stage, double) { return stage != "multi-weight enveloping"; };
  MweWeights mwe;
  EXPECT_EQ(FitMwe(s.rig, s.examples, s.examples.TrainingIndices(), mo, &mwe, &ms).code(), StatusCode::kCancelled);
  EXPECT_EQ(ms.termination, FitTermination::kCancelled);
  EXPECT_EQ(ms.validation, "every 4th training example");
  // Helpers: too few training examples for their validation split.
  HelperFitSummary hs;
  Rig r = s.rig;
  EXPECT_EQ(FitHelpersAuto(&r, s.examples, {0, 1, 2, 3, 4}, HelperFitOptions(), &hs).code(), StatusCode::kBadInput);
  EXPECT_EQ(hs.termination, FitTermination::kFailed);
  EXPECT_NE(hs.message.find("at least 8 training examples"), std::string::npos) << hs.message;
  EXPECT_EQ(hs.validation, "leave-one-out");
  // Smoothness: cancelled, with the stage's name.
  OptionChoice sc;
  FitOptions so;
  so.progress = [](const std::string& stage, double) { return stage != "choosing smoothness"; };
  EXPECT_EQ(ChooseSmoothness(s.rig, s.examples, s.examples.TrainingIndices(), so, DefaultSmoothnessGrid(), &sc).code(),
            StatusCode::kCancelled);
  EXPECT_EQ(sc.termination, FitTermination::kCancelled);
}

}  // namespace
}  // namespace skinfit
