#include "solver/mwe_fit.h"

#include <gtest/gtest.h>

#include "model/lbs.h"
#include "solver/evaluation.h"
#include "solver/synthesis.h"
#include "solver/validation.h"
#include "solver/weight_fit.h"
#include "tests/solver/synthetic_rig.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

TEST(MweTest, LbsIsTheSpecialCaseOfEqualEntries) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(6, 300, 3, 0, 4, 1.0, 2);
  const MweWeights mwe = MweWeights::FromLbs(s.rig.weights);
  ASSERT_TRUE(mwe.Validate(s.rig.skeleton.size()).ok());
  for (const Example& e : s.examples.examples) {
    const std::vector<Eigen::Affine3d> m = SkinningMatrices(s.rig.skeleton, e.pose);
    Eigen::Matrix3Xd a, b;
    SkinLbs(m, s.rig.weights, s.rig.mesh.positions, &a);
    SkinMwe(m, mwe, s.rig.mesh.positions, &b);
    EXPECT_LT(testing::MaxDistance(a, b), 1e-12);
  }
}

// Targets of a synthetic rig made by `deformer` (+ noise, scene units); the
// rig's weights are then refitted by LBS (the MWE support and prior).
struct Case {
  Rig rig;  // fitted LBS weights
  ExampleSet examples;
};

Case MakeCase(int training, int holdout, Deformer deformer, double noise, unsigned seed) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(8, 800, training, holdout, 3, 1.2, seed);
  SeededRandom random(seed);
  for (int e = 0; e < s.examples.size(); ++e) {
    s.examples.Target(e) = SynthesizeTarget(s.rig, s.examples.examples[e].pose, deformer, noise, &random);
  }
  Case c;
  c.rig = s.rig;
  c.examples = s.examples;
  EXPECT_TRUE(FitWeights(s.rig, c.examples, FitOptions(), &c.rig.weights, nullptr, nullptr).ok());
  return c;
}

double Held(const Rig& rig, const ExampleSet& ex, Deformer d) {
  ErrorMetrics m;
  EXPECT_TRUE(Evaluate(rig, ex, ex.HoldoutIndices(), d, 0, &m).ok());
  return m.erms;
}

TEST(MweFitTest, ReproducesLbsOnLbsMadeExamples) {
  Case c = MakeCase(20, 10, Deformer::kLbs, 0, 3);
  MweFitSummary summary;
  ASSERT_TRUE(FitMwe(c.rig, c.examples, c.examples.TrainingIndices(), MweFitOptions(), &c.rig.mwe, &summary).ok());
  EXPECT_LE(Held(c.rig, c.examples, Deformer::kMwe), Held(c.rig, c.examples, Deformer::kLbs) + 1e-6);
  EXPECT_LT(Held(c.rig, c.examples, Deformer::kMwe), 1e-6);
}

TEST(MweFitTest, BeatsLbsOnDqsMadeExamples) {
  Case c = MakeCase(40, 10, Deformer::kDqs, 0, 4);
  MweFitSummary summary;
  ASSERT_TRUE(FitMwe(c.rig, c.examples, c.examples.TrainingIndices(), MweFitOptions(), &c.rig.mwe, &summary).ok());
  const double lbs = Held(c.rig, c.examples, Deformer::kLbs), mwe = Held(c.rig, c.examples, Deformer::kMwe);
  // Measured 13.0 -> 12.0 (lambda 1): a gain of 7.7% of LBS's held-out
  // error. The bound asks for half that gain (4%): MWE that barely beats
  // LBS (a support, prior or lambda choice gone wrong) fails it.
  EXPECT_LT(mwe, 0.96 * lbs) << lbs << " -> " << mwe;
  RecordProperty("lbs_vs_mwe",
                 testing::Sci(lbs) + " -> " + testing::Sci(mwe) + " lambda " + testing::Sci(summary.lambda));
}

// With few examples the chosen regularization keeps MWE within 5% of the LBS
// fit on held-out poses, while the unregularized fit is many times worse than
// LBS.
TEST(MweFitTest, TheRegularizationGuardsAgainstOverfitting) {
  for (int e : {3, 5, 10}) {
    Case c = MakeCase(e, 20, Deformer::kDqs, 0.002, 10 + e);
    const double lbs = Held(c.rig, c.examples, Deformer::kLbs);
    MweFitSummary summary;
    ASSERT_TRUE(FitMwe(c.rig, c.examples, c.examples.TrainingIndices(), MweFitOptions(), &c.rig.mwe, &summary).ok());
    const double guarded = Held(c.rig, c.examples, Deformer::kMwe);
    std::vector<MweWeights> raw;
    ASSERT_TRUE(FitMweForLambdas(c.rig, c.examples, c.examples.TrainingIndices(), {0.0}, 0.0, 0, &raw).ok());
    Rig unreg = c.rig;
    unreg.mwe = raw[0];
    const double unguarded = Held(unreg, c.examples, Deformer::kMwe);
    EXPECT_LE(guarded, 1.05 * lbs) << "E = " << e;
    // Unregularized, 3 to 10 examples leave most of MWE's 12 coefficients
    // per influence undetermined: measured 480 to 5000 times LBS's error
    // (9.58e4, 4.24e3, 4.42e3 against 18.6, 17.7, 9.17). Ten times is far
    // inside that; a lambda of 0 that did not reach the solve (the fit
    // regularized anyway) would fall under it, and the test would then show
    // no overfitting for the chosen lambda to guard against.
    EXPECT_GT(unguarded, 10 * lbs) << "E = " << e;
    RecordProperty("E" + std::to_string(e), "lbs " + testing::Sci(lbs) + ", mwe chosen " + testing::Sci(guarded) +
                                                " (lambda " + testing::Sci(summary.lambda) + "), unregularized " +
                                                testing::Sci(unguarded));
  }
}

// The ridge curve is measured without forming each lambda's coefficients
// (the error at the unregularized solution plus its quadratic change): it
// must equal Evaluate() on the coefficients FitMweForLambdas forms.
TEST(MweFitTest, TheCurveEqualsEvaluatingEachLambdasFit) {
  for (double noise : {0.0, 0.002}) {
    Case c = MakeCase(12, 20, Deformer::kDqs, noise, 31);
    const MweFitOptions options;
    MweFitSummary summary;
    MweWeights chosen;
    ASSERT_TRUE(FitMwe(c.rig, c.examples, c.examples.TrainingIndices(), options, &chosen, &summary).ok());
    const ValidationPlan plan = MakeValidationPlan(c.examples.TrainingIndices());
    ASSERT_EQ(plan.folds.size(), 1u);
    std::vector<MweWeights> fits;
    ASSERT_TRUE(FitMweForLambdas(c.rig, c.examples, plan.folds[0].fit, options.lambdas, options.truncation, 0, &fits)
                    .ok());
    ASSERT_EQ(summary.curve.size(), options.lambdas.size());
    for (size_t i = 0; i < fits.size(); ++i) {
      Rig r = c.rig;
      r.mwe = fits[i];
      ErrorMetrics fit, val;
      ASSERT_TRUE(Evaluate(r, c.examples, plan.folds[0].fit, Deformer::kMwe, 0, &fit).ok());
      ASSERT_TRUE(Evaluate(r, c.examples, plan.folds[0].validation, Deformer::kMwe, 0, &val).ok());
      EXPECT_NEAR(summary.curve[i].training_erms, fit.erms, 1e-7 * fit.erms + 1e-9) << noise << " " << i;
      EXPECT_NEAR(summary.curve[i].validation_erms, val.erms, 1e-7 * val.erms + 1e-9) << noise << " " << i;
    }
  }
}

}  // namespace
}  // namespace skinfit
