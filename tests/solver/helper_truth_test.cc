// Helpers on ground truth that no helper type reproduces exactly (issue
// "helper bones that reproduce what the examples show"): the tube arm
// deformed by laws made apart from the helper types, the helpers placed
// automatically, held out on other poses of the same motion and on a motion
// the examples never showed. The bar: held-out erms at most half the LBS
// fit's (same K, same examples) on the four segment laws, below it on DQS.
#include <gtest/gtest.h>

#include "model/deformer.h"
#include "solver/evaluation.h"
#include "solver/helper_fit.h"
#include "solver/mwe_fit.h"
#include "solver/synthesis.h"
#include "solver/weight_fit.h"
#include "tests/solver/arm_examples.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

using Target = testing::TargetLaw;

struct Outcome {
  double lbs = 0, helpers = 0, mwe = 0;
};

Outcome Fit(const Rig& arm, const ExampleSet& ex, std::string* log, const HelperFitOptions& options = {}) {
  Outcome out;
  Rig lbs = arm;
  EXPECT_TRUE(FitWeights(arm, ex, FitOptions(), &lbs.weights, nullptr, nullptr).ok());
  Rig helpers = arm;
  HelperFitSummary summary;
  EXPECT_TRUE(FitHelpersAuto(&helpers, ex, ex.TrainingIndices(), options, &summary).ok());
  Rig mwe = lbs;
  EXPECT_TRUE(FitMwe(lbs, ex, ex.TrainingIndices(), MweFitOptions(), &mwe.mwe, nullptr).ok());
  ErrorMetrics m;
  EXPECT_TRUE(Evaluate(lbs, ex, ex.HoldoutIndices(), Deformer::kLbs, 0, &m).ok());
  out.lbs = m.erms;
  EXPECT_TRUE(Evaluate(helpers, ex, ex.HoldoutIndices(), Deformer::kLbs, 0, &m).ok());
  out.helpers = m.erms;
  EXPECT_TRUE(Evaluate(mwe, ex, ex.HoldoutIndices(), Deformer::kMwe, 0, &m).ok());
  out.mwe = m.erms;
  for (const HelperBone& h : helpers.helpers) *log += h.name + " ";
  return out;
}

// Runs one ground truth on the same motion and on another, checks the bar.
// beat_mwe: the further bar, at or below multi-weight enveloping's
// held-out error (a rig of bones any engine plays).
void CheckLaw(const char* label, const Target& target, bool twist_at_elbow, double bar, bool beat_mwe,
              const HelperFitOptions& options = {}) {
  const Rig arm = MakeTubeArm();
  const std::vector<Pose> train = TubeArmPoses(arm.skeleton, 40, Eigen::Vector2d(0, 100), 70, 3, twist_at_elbow);
  const std::vector<Pose> same = TubeArmPoses(arm.skeleton, 12, Eigen::Vector2d(0, 100), 70, 4, twist_at_elbow);
  const std::vector<Pose> other = TubeArmPoses(arm.skeleton, 12, Eigen::Vector2d(80, 140), 100, 5, twist_at_elbow);
  for (const auto& [motion, held] : {std::make_pair("same motion", same), std::make_pair("other motion", other)}) {
    std::string log;
    const Outcome o = Fit(arm, testing::ExamplesOf(arm, train, held, target), &log, options);
    const std::string what = std::string(label) + ", " + motion;
    EXPECT_LT(o.helpers, bar * o.lbs) << what << ": LBS " << o.lbs << ", helpers " << o.helpers << " (" << log << ")";
    EXPECT_LE(o.helpers, o.lbs) << what;  // never worse than LBS
    if (beat_mwe) EXPECT_LE(o.helpers, o.mwe) << what;
    ::testing::Test::RecordProperty(what, "LBS " + testing::Sci(o.lbs) + ", helpers " + testing::Sci(o.helpers) + " (" +
                             testing::Sci(o.helpers / o.lbs) + "x), MWE " + testing::Sci(o.mwe) + "; " + log);
  }
}

Target SegmentLaw(SegmentEffects fx) {
  return [fx](const Rig& arm, const Pose& p) {
    SegmentEffects e = fx;
    e.joint = arm.skeleton.Find("elbow");
    EXPECT_TRUE(PrepareSegmentEffects(arm, &e).ok());
    return SynthesizeSegmentEffects(arm, p, e);
  };
}

// (1) The twist carried by the elbow itself (a 3-DOF elbow), spread down
// the forearm.
TEST(HelperTruthTest, OwnTwistSpreadDownItsSegment) {
  SegmentEffects fx;
  fx.own_twist = true;
  CheckLaw("own twist", SegmentLaw(fx), true, 0.5, true);
}

// (2) The wrist's twist spread up the forearm.
TEST(HelperTruthTest, ChildTwistSpreadUpTheSegment) {
  SegmentEffects fx;
  fx.spread_twist = true;
  CheckLaw("child twist", SegmentLaw(fx), false, 0.5, true);
}

// (3) A biceps on one side of the upper arm, swelling linearly in the bend.
TEST(HelperTruthTest, OneSidedBulgeLinearInTheBend) {
  SegmentEffects fx;
  fx.muscle = 0.3;
  fx.muscle_one_sided = true;
  CheckLaw("one-sided bulge", SegmentLaw(fx), false, 0.5, true);
}

// (4) The skin over the elbow sliding along the upper arm with the bend.
TEST(HelperTruthTest, SkinSlidingAlongTheBone) {
  SegmentEffects fx;
  fx.slide = 0.08;
  CheckLaw("slide", SegmentLaw(fx), false, 0.5, true);
}

// Free helpers alone (no helper type offered), on the two laws furthest
// from the vocabulary: the sliding skin and DQS (half of LBS on both).
TEST(HelperTruthTest, FreeHelpersAloneTakeWhatNoTypeModels) {
  HelperFitOptions free_only;
  free_only.types.clear();
  free_only.free_helpers = 2;
  SegmentEffects fx;
  fx.slide = 0.08;
  CheckLaw("slide, free helpers only", SegmentLaw(fx), false, 0.5, true, free_only);
  CheckLaw("DQS, free helpers only", [](const Rig& arm, const Pose& p) { return Deform(arm, p, Deformer::kDqs); },
           false, 0.5, false, free_only);
}

// (5) Dual quaternion skinning of the artist's weights.
TEST(HelperTruthTest, DualQuaternionSkinning) {
  CheckLaw("DQS", [](const Rig& arm, const Pose& p) { return Deform(arm, p, Deformer::kDqs); }, false, 1.0, false);
}

}  // namespace
}  // namespace skinfit
