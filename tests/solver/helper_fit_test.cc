#include "solver/helper_fit.h"

#include <gtest/gtest.h>

#include "solver/evaluation.h"
#include "solver/free_helper.h"
#include "solver/synthesis.h"
#include "tests/solver/arm_examples.h"
#include "tests/solver/synthetic_rig.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

// A synthetic rig plus one helper of `type` with the given (true)
// parameters; a third of every vertex's weight on joint `joint` moves to the
// helper. Targets are remade with the helper.
testing::SyntheticSet WithHelper(HelperBone truth, unsigned seed) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(6, 600, 30, 10, 3, 1.0, seed);
  Rig& rig = s.rig;
  EXPECT_TRUE(AddHelperJoint(&truth, &rig.skeleton).ok());
  rig.helpers.push_back(truth);
  Eigen::MatrixXd dense = rig.weights.ToDense(rig.skeleton.size() - 1);
  dense.conservativeResize(Eigen::NoChange, rig.skeleton.size());
  dense.col(truth.helper_joint).setZero();
  for (int v = 0; v < dense.rows(); ++v) {
    const double w = dense(v, truth.joint) / 3;
    dense(v, truth.joint) -= w;
    dense(v, truth.helper_joint) += w;
  }
  rig.weights = SkinWeights::FromDense(dense, 4);
  for (int e = 0; e < s.examples.size(); ++e)
    s.examples.Target(e) = Deform(rig, s.examples.examples[e].pose, Deformer::kLbs);
  return s;
}

int JointWithChild(const Skeleton& sk) {
  for (int j = 1; j < sk.size(); ++j)
    for (int c = j + 1; c < sk.size(); ++c)
      if (sk.parents[c] == j) return j;
  return 0;
}

TEST(HelperFitTest, EachTypeRecoversItsOwnParameters) {
  // The swing-twist helper twice: its joint's own twist, then its child's.
  for (int variant = 0; variant < 6; ++variant) {
    const HelperType type = std::vector<HelperType>{HelperType::kInterpolated, HelperType::kTwist, HelperType::kBulge,
                                                    HelperType::kPoseDriven, HelperType::kSwingTwist,
                                                    HelperType::kSwingTwist}[variant];
    testing::SyntheticSet probe = testing::MakeSyntheticSet(6, 600, 30, 10, 3, 1.0, 5);
    HelperBone h;
    h.type = type;
    h.name = "helper";
    h.joint = JointWithChild(probe.rig.skeleton);
    h.axis = BoneAxis(probe.rig.skeleton, h.joint);
    h.alpha = 0.7;
    if (type == HelperType::kBulge) {
      for (int c = h.joint + 1; c < probe.rig.skeleton.size(); ++c)
        if (probe.rig.skeleton.parents[c] == h.joint) h.driver = c;
      h.beta = 0.5;
      h.beta_linear = 0.3;
      h.axis = Eigen::Vector3d(0.2, 1, 0.3).normalized();
      h.offset = Eigen::Vector3d(0.3, -0.1, 0.2);
    }
    if (type == HelperType::kPoseDriven) {
      h.drivers = {h.joint};
      h.coefficients = Eigen::MatrixXd::Zero(6, 4);
      h.coefficients(0, 0) = 0.3;
      h.coefficients(4, 2) = -0.8;
      h.bias(5) = 0.05;
    }
    if (type == HelperType::kSwingTwist) {
      h.swing_fraction = 0.8;
      h.alpha = 0.3;
      for (int c = h.joint + 1; c < probe.rig.skeleton.size() && variant == 5; ++c)
        if (probe.rig.skeleton.parents[c] == h.joint) h.driver = c;
    }
    testing::SyntheticSet s = WithHelper(h, 5);
    const HelperBone truth = s.rig.helpers[0];
    // Start away from the truth; weights fixed at the truth.
    HelperBone& start = s.rig.helpers[0];
    start.alpha = type == HelperType::kSwingTwist ? 0.6 : 0.3;
    start.swing_fraction = 0.4;
    start.beta = 0.2;
    start.beta_linear = 0;
    start.axis = type == HelperType::kBulge ? Eigen::Vector3d(0, 1, 0) : start.axis;
    start.offset = Eigen::Vector3d::Zero();
    if (type == HelperType::kPoseDriven) {
      start.coefficients.setZero();
      start.bias.setZero();
    }
    UpdateHelperRest(start, &s.rig.skeleton);
    HelperFitOptions options;
    options.ridge = 0;
    options.ceres_iterations = 100;
    ASSERT_TRUE(FitHelperParameters(&s.rig, 0, s.examples, s.examples.TrainingIndices(), options).ok())
        << HelperTypeName(type);
    const HelperBone& got = s.rig.helpers[0];
    switch (type) {
      case HelperType::kInterpolated:
      case HelperType::kTwist:
        EXPECT_NEAR(got.alpha, truth.alpha, 1e-6) << HelperTypeName(type);
        break;
      case HelperType::kSwingTwist:
        EXPECT_NEAR(got.swing_fraction, truth.swing_fraction, 1e-6) << variant;
        EXPECT_NEAR(got.alpha, truth.alpha, 1e-6) << variant;
        break;
      case HelperType::kBulge:
        EXPECT_NEAR(got.beta, truth.beta, 1e-6);
        EXPECT_NEAR(got.beta_linear, truth.beta_linear, 1e-6);
        EXPECT_NEAR(got.beta_cubic, 0, 1e-6);
        EXPECT_LT(std::min((got.axis - truth.axis).norm(), (got.axis + truth.axis).norm()), 1e-6);
        // Scaling along the axis about a plane through the offset: only the
        // offset's component along the axis changes the deformation.
        EXPECT_LT((got.axis * got.axis.dot(got.offset) - truth.axis * truth.axis.dot(truth.offset)).norm(), 1e-5);
        break;
      case HelperType::kPoseDriven:
        EXPECT_LT((got.coefficients - truth.coefficients).cwiseAbs().maxCoeff(), 1e-5);
        EXPECT_LT((got.bias - truth.bias).cwiseAbs().maxCoeff(), 1e-5);
        break;
    }
    // Held out; for the bulge on the training poses, its gain being held
    // beyond the largest training bend (bend_limit) where the truth's grows.
    ErrorMetrics m;
    ASSERT_TRUE(Evaluate(s.rig, s.examples,
                         type == HelperType::kBulge ? s.examples.TrainingIndices() : s.examples.HoldoutIndices(),
                         Deformer::kLbs, 0, &m)
                    .ok());
    EXPECT_LT(m.rmse, 1e-6 * m.diagonal) << HelperTypeName(type);
  }
}

// Helpers placed automatically beat LBS alone by far on examples made with a
// helper, on held-out poses.
TEST(HelperFitTest, AutoPlacementHalvesTheHeldOutErrorOnHelperMadeExamples) {
  testing::SyntheticSet probe = testing::MakeSyntheticSet(6, 600, 30, 10, 3, 1.0, 9);
  HelperBone h;
  h.type = HelperType::kTwist;
  h.name = "truth_twist";
  h.joint = JointWithChild(probe.rig.skeleton);
  h.axis = BoneAxis(probe.rig.skeleton, h.joint);
  h.alpha = 0.5;
  testing::SyntheticSet s = WithHelper(h, 9);
  // The base rig: no helper, no weights.
  Rig base;
  base.skeleton = probe.rig.skeleton;
  base.mesh = s.rig.mesh;
  ExampleSet ex = s.examples;
  for (Example& e : ex.examples) e.pose.local.resize(base.skeleton.size());
  Rig lbs = base;
  ASSERT_TRUE(FitWeights(base, ex, FitOptions(), &lbs.weights, nullptr, nullptr).ok());
  ErrorMetrics lbs_held, helper_held;
  ASSERT_TRUE(Evaluate(lbs, ex, ex.HoldoutIndices(), Deformer::kLbs, 0, &lbs_held).ok());
  Rig fitted = base;
  HelperFitOptions options;
  options.max_helpers = 2;
  HelperFitSummary summary;
  ASSERT_TRUE(FitHelpersAuto(&fitted, ex, ex.TrainingIndices(), options, &summary).ok());
  ASSERT_FALSE(fitted.helpers.empty());
  ASSERT_TRUE(Evaluate(fitted, ex, ex.HoldoutIndices(), Deformer::kLbs, 0, &helper_held).ok());
  EXPECT_LT(helper_held.erms, 0.5 * lbs_held.erms) << lbs_held.erms << " -> " << helper_held.erms;
  RecordProperty("lbs_vs_helpers", testing::Sci(lbs_held.erms) + " -> " + testing::Sci(helper_held.erms));
  std::string log;
  for (const std::string& l : summary.log) log += l + "; ";
  RecordProperty("log", log);
}

// The tube arm (solver/synthesis.h) posed by `train` poses for training and
// `held` for held-out examples, its targets made by the spread twist and the
// muscle (no helper model); the artist's weights are the input.
ExampleSet ArmExamples(const Rig& arm, const std::vector<Pose>& train, const std::vector<Pose>& held,
                       const SegmentEffects& fx) {
  return testing::ExamplesOf(arm, train, held,
                             [&fx](const Rig& rig, const Pose& p) { return SynthesizeSegmentEffects(rig, p, fx); });
}

SegmentEffects ArmEffects(const Rig& arm, bool twist, double muscle) {
  SegmentEffects fx;
  fx.joint = arm.skeleton.Find("elbow");
  fx.spread_twist = twist;
  fx.muscle = muscle;
  EXPECT_TRUE(PrepareSegmentEffects(arm, &fx).ok());
  return fx;
}

// Ground truth the helpers do not model: a forearm twist spread from elbow
// to wrist and a biceps swelling with the elbow's bend. Placement finds a
// twist chain and bulges, and they beat LBS by far on held-out poses of the
// same motion and on a motion the examples never showed (larger bends and
// twists).
TEST(HelperFitTest, HelpersBeatLbsOnDeformationsTheyDoNotModel) {
  const Rig arm = MakeTubeArm();
  const SegmentEffects fx = ArmEffects(arm, true, 0.3);
  const std::vector<Pose> train = TubeArmPoses(arm.skeleton, 40, Eigen::Vector2d(0, 100), 70, 3);
  const std::vector<Pose> same = TubeArmPoses(arm.skeleton, 12, Eigen::Vector2d(0, 100), 70, 4);
  const std::vector<Pose> other = TubeArmPoses(arm.skeleton, 12, Eigen::Vector2d(80, 140), 100, 5);
  for (const auto& [label, held] : {std::make_pair("same motion", same), std::make_pair("other motion", other)}) {
    const ExampleSet ex = ArmExamples(arm, train, held, fx);
    Rig lbs = arm;
    ASSERT_TRUE(FitWeights(arm, ex, FitOptions(), &lbs.weights, nullptr, nullptr).ok());
    Rig helpers = arm;
    HelperFitSummary summary;
    ASSERT_TRUE(FitHelpersAuto(&helpers, ex, ex.TrainingIndices(), HelperFitOptions(), &summary).ok());
    ErrorMetrics lbs_held, helper_held;
    ASSERT_TRUE(Evaluate(lbs, ex, ex.HoldoutIndices(), Deformer::kLbs, 0, &lbs_held).ok());
    ASSERT_TRUE(Evaluate(helpers, ex, ex.HoldoutIndices(), Deformer::kLbs, 0, &helper_held).ok());
    int twists = 0, bulges = 0;
    for (const HelperBone& h : helpers.helpers) {
      twists += h.type == HelperType::kTwist && arm.skeleton.names[h.joint] == "wrist";
      bulges += h.type == HelperType::kBulge && arm.skeleton.names[h.joint] == "shoulder";
      EXPECT_GE(h.alpha, 0);
      EXPECT_LE(h.alpha, 1);
    }
    EXPECT_GE(twists, 1) << label;
    EXPECT_GE(bulges, 1) << label;
    EXPECT_LT(helper_held.erms, 0.5 * lbs_held.erms) << label << ": " << lbs_held.erms << " -> " << helper_held.erms;
    RecordProperty(std::string(label) + " lbs_vs_helpers",
                   testing::Sci(lbs_held.erms) + " -> " + testing::Sci(helper_held.erms));
  }
}

// Procrustes: a known rigid motion of a point cloud comes back exactly,
// whatever the (positive) weights; a reflection is never returned.
TEST(FreeHelperTest, WeightedProcrustesRecoversARigidMotion) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(3, 50, 1, 0, 3, 1.0, 11);
  const Eigen::Matrix3Xd& x = s.rig.mesh.positions;
  Eigen::Affine3d t = Eigen::Affine3d::Identity();
  t.linear() = Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(0.4, -2, 0.7);
  const Eigen::Matrix3Xd y = t * x;
  Eigen::VectorXd w = Eigen::VectorXd::LinSpaced(x.cols(), 0.1, 3.0);
  const Eigen::Affine3d got = WeightedProcrustes(x, y, w);
  EXPECT_LT((got.matrix() - t.matrix()).cwiseAbs().maxCoeff(), 1e-10);
  // A mirror image: the best rotation, not the reflection.
  Eigen::Matrix3Xd mirrored = x;
  mirrored.row(0) *= -1;
  EXPECT_GT(WeightedProcrustes(x, mirrored, w).linear().determinant(), 0.999);
}

// A known answer for free helpers: examples made with a pose-driven helper
// (a bone the skeleton does not have, turning and sliding with its joint),
// fitted with no helper type offered. The free helper found in the residual
// takes nearly all of the error LBS leaves, on held-out poses.
TEST(FreeHelperTest, FindsAHiddenPoseDrivenBone) {
  testing::SyntheticSet probe = testing::MakeSyntheticSet(6, 600, 30, 10, 3, 1.0, 5);
  HelperBone h;
  h.type = HelperType::kPoseDriven;
  h.name = "hidden";
  h.joint = JointWithChild(probe.rig.skeleton);
  h.drivers = {h.joint};
  h.coefficients = Eigen::MatrixXd::Zero(6, 4);
  h.coefficients(0, 0) = 0.6;
  h.coefficients(1, 2) = -0.4;
  h.coefficients(5, 1) = 1.2;
  testing::SyntheticSet s = WithHelper(h, 5);
  Rig start = s.rig;  // the skeleton without the hidden bone, its weights
  start.skeleton = probe.rig.skeleton;
  start.helpers.clear();
  start.weights = probe.rig.weights;
  Rig lbs = start;
  ASSERT_TRUE(FitWeights(start, s.examples, FitOptions(), &lbs.weights, nullptr, nullptr).ok());
  HelperFitOptions o;
  o.types.clear();
  o.max_helpers = 2;
  Rig fitted = start;
  HelperFitSummary summary;
  ASSERT_TRUE(FitHelpersAuto(&fitted, s.examples, s.examples.TrainingIndices(), o, &summary).ok());
  ASSERT_FALSE(fitted.helpers.empty()) << summary.BriefReport();
  EXPECT_EQ(fitted.helpers[0].type, HelperType::kPoseDriven);
  EXPECT_EQ(fitted.helpers[0].joint, h.joint) << fitted.helpers[0].name;
  ASSERT_FALSE(summary.contributions.empty());
  EXPECT_TRUE(summary.contributions[0].free);
  ErrorMetrics before, after;
  ASSERT_TRUE(Evaluate(lbs, s.examples, s.examples.HoldoutIndices(), Deformer::kLbs, 0, &before).ok());
  ASSERT_TRUE(Evaluate(fitted, s.examples, s.examples.HoldoutIndices(), Deformer::kLbs, 0, &after).ok());
  EXPECT_LT(after.erms, 0.1 * before.erms) << before.erms << " -> " << after.erms;
  // At the rest pose a free helper sits at its bind: the rig at rest is the
  // rest mesh.
  Pose rest = RestPose(fitted.skeleton);
  ApplyHelpers(fitted.helpers, fitted.skeleton, &rest);
  for (const HelperBone& f : fitted.helpers) {
    const Eigen::Affine3d m = SkinningMatrices(fitted.skeleton, rest)[f.helper_joint];
    EXPECT_LT((m.matrix() - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff(), 1e-12) << f.name;
  }
  RecordProperty("lbs_vs_free", testing::Sci(before.erms) + " -> " + testing::Sci(after.erms));
}

// The alternation is a descent: neither the weight fit nor the helpers'
// parameters raise the error on the examples they are fitted to.
TEST(HelperFitTest, TheAlternationNeverRaisesTheFitError) {
  const Rig arm = MakeTubeArm();
  const SegmentEffects fx = ArmEffects(arm, true, 0);
  const ExampleSet ex = ArmExamples(arm, TubeArmPoses(arm.skeleton, 32, Eigen::Vector2d(0, 100), 80, 6), {}, fx);
  Rig rig = arm;
  HelperBone h;
  h.type = HelperType::kTwist;
  h.name = "twist";
  h.joint = arm.skeleton.Find("wrist");
  h.axis = Eigen::Vector3d::UnitX();
  h.alpha = 0.9;  // far from where the data want it
  ASSERT_TRUE(AddHelperJoint(&h, &rig.skeleton).ok());
  rig.helpers.push_back(h);
  HelperFitOptions o;
  o.weights.prior_strength = 0;  // the weight step is the plain least-squares fit
  o.weights.smoothness = 0;
  o.tolerance = 1e-9;  // run until it stops improving
  HelperFitSummary summary;
  ASSERT_TRUE(FitWeightsAndHelpers(&rig, ex, ex.TrainingIndices(), o, &summary).ok());
  const std::vector<double>& trace = summary.fit_erms_trace;
  ASSERT_GE(trace.size(), 4u);
  for (size_t i = 1; i < trace.size(); ++i) EXPECT_LE(trace[i], trace[i - 1] * (1 + 1e-9)) << "step " << i;
  EXPECT_LT(trace.back(), 0.95 * trace.front());  // one helper takes part of the spread twist
  EXPECT_GT(rig.helpers[0].alpha, 0.2);
  EXPECT_LT(rig.helpers[0].alpha, 0.8);
}

// A helper whose transform never changes does nothing a joint does not do:
// with no twist in any example, no twist helper is kept, and every kept
// helper moves.
TEST(HelperFitTest, AHelperThatDoesNotMoveIsNotKept) {
  const Rig arm = MakeTubeArm();
  const SegmentEffects fx = ArmEffects(arm, true, 0.3);
  const ExampleSet ex = ArmExamples(arm, TubeArmPoses(arm.skeleton, 32, Eigen::Vector2d(0, 100), 0, 7),
                                    TubeArmPoses(arm.skeleton, 8, Eigen::Vector2d(0, 100), 0, 8), fx);
  Rig rig = arm;
  HelperFitSummary summary;
  ASSERT_TRUE(FitHelpersAuto(&rig, ex, ex.TrainingIndices(), HelperFitOptions(), &summary).ok());
  ASSERT_FALSE(rig.helpers.empty());
  for (const HelperBone& h : rig.helpers) {
    EXPECT_NE(h.type, HelperType::kTwist) << h.name;
    EXPECT_GE(HelperMotion(rig, h, ex, ex.TrainingIndices()), HelperFitOptions().min_motion) << h.name;
  }
}

}  // namespace
}  // namespace skinfit
