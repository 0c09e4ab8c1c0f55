#include "solver/weight_fit.h"

#include <gtest/gtest.h>

#include <limits>

#include "solver/evaluation.h"
#include "solver/range_of_motion.h"
#include "solver/simplex_qp.h"
#include "solver/synthesis.h"
#include "tests/solver/synthetic_rig.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

TEST(SimplexQpTest, MatchesAKnownSolution) {
  // min ||w - c||^2 over the simplex: the Euclidean projection of c.
  Eigen::MatrixXd h = Eigen::MatrixXd::Identity(4, 4);
  Eigen::VectorXd c(4);
  c << 0.9, 0.6, -0.5, 0.1;
  Eigen::VectorXd w(4);
  Eigen::Array<bool, Eigen::Dynamic, 1> allowed = Eigen::Array<bool, Eigen::Dynamic, 1>::Constant(4, true);
  ASSERT_GT(SolveSimplexQp(h, c, allowed, w), 0);
  // Projection: subtract tau = (0.9 + 0.6 - 1) / 2 = 0.25 from the top two.
  Eigen::VectorXd expected(4);
  expected << 0.65, 0.35, 0, 0;
  EXPECT_LT((w - expected).cwiseAbs().maxCoeff(), 1e-15);
  allowed[0] = false;
  ASSERT_GT(SolveSimplexQp(h, c, allowed, w), 0);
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
  EXPECT_TRUE(bad([](FitOptions* o) { o->prior_threshold = -1; }));
  EXPECT_TRUE(bad([](FitOptions* o) { o->prior_strength = -1; }));
  EXPECT_TRUE(bad([](FitOptions* o) { o->prior_turn_degrees = 0; }));
  EXPECT_TRUE(bad([](FitOptions* o) { o->prior_turn_degrees = 181; }));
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

// The prior rule leaves what the examples determine alone: with a wrong
// prior (every vertex rigid on its largest influence) and examples that turn
// every joint far, the fit still recovers the true weights exactly, and where
// no example moves a joint the weights stay at the prior.
TEST(WeightFitTest, APriorChangesNothingTheExamplesDetermine) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(12, 2000, 30, 10, 4, 1.0, 7);
  Rig rig = s.rig;
  const SkinWeights truth = rig.weights;
  SkinWeights rigid = truth;
  for (int v = 0; v < rigid.vertex_count(); ++v) {
    rigid.weights.col(v).setZero();
    rigid.weights(0, v) = 1;
  }
  rig.weights = rigid;
  FitOptions options;
  options.smoothness = 0;
  ASSERT_GT(options.prior_strength, 0);
  SkinWeights fitted;
  FitSummary summary;
  ASSERT_TRUE(FitWeights(rig, s.examples, options, &fitted, nullptr, &summary).ok());
  EXPECT_TRUE(summary.prior_rule);
  Rig out = rig;
  out.weights = fitted;
  ErrorMetrics train;
  ASSERT_TRUE(Evaluate(out, s.examples, s.examples.TrainingIndices(), Deformer::kLbs, 0, &train).ok());
  EXPECT_LT(train.rmse, 1e-9 * train.diagonal);
  const Eigen::MatrixXd a = truth.ToDense(rig.skeleton.size()), b = fitted.ToDense(rig.skeleton.size());
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-6);  // the limit of RecoversExactWeightsInDoublePrecision
  EXPECT_GT(summary.determined.minCoeff(), 0.999f);
  // The same examples with one leaf joint turned by 1 degree at most and a
  // little noise, twice (two noise draws): the leaf's share of its vertices is
  // barely determined. Without the rule the fit follows the noise there, so
  // the two fits disagree when the leaf turns 45 degrees; with it they agree
  // far better, and the report marks the leaf's vertices as undetermined.
  int leaf = -1;
  for (int j = rig.skeleton.size() - 1; j > 0 && leaf < 0; --j) {
    bool parent = false;
    for (int k = 0; k < rig.skeleton.size(); ++k) parent = parent || rig.skeleton.parents[k] == j;
    if (!parent) leaf = j;
  }
  ASSERT_GT(leaf, 0);
  auto leaf_still = [&](uint64_t seed) {
    ExampleSet still = s.examples;
    SeededRandom random(seed);
    for (int e = 0; e < still.size(); ++e) {
      const double angle = M_PI / 180 * random.Uniform();
      still.examples[e].pose.local[leaf].rotation =
          rig.skeleton.rest[leaf].rotation * Eigen::Quaterniond(Eigen::AngleAxisd(angle, random.UnitVector()));
      still.targets.middleRows(3 * e, 3) = SynthesizeTarget(s.rig, still.examples[e].pose, Deformer::kLbs,
                                                            1e-4 * rig.mesh.BoundingBoxDiagonal(), &random);
    }
    return still;
  };
  const ExampleSet draw1 = leaf_still(1), draw2 = leaf_still(2);
  RangeOfMotionOptions ro;
  ro.random_poses = 0;
  // The largest distance between the fits of the two draws with the leaf turned.
  auto disagreement = [&](const FitOptions& o) {
    Rig r1 = rig, r2 = rig;
    EXPECT_TRUE(FitWeights(rig, draw1, o, &r1.weights, nullptr, nullptr).ok());
    EXPECT_TRUE(FitWeights(rig, draw2, o, &r2.weights, nullptr, nullptr).ok());
    RangeOfMotionReport report;
    EXPECT_TRUE(CheckRangeOfMotion(r1, r2, ExampleSet(), ro, &report).ok());
    return report.joints[leaf].max_relative;
  };
  FitOptions free_options = options;
  free_options.prior_strength = 0;
  const double with_rule = disagreement(options), without = disagreement(free_options);
  std::printf(
      "leaf turned 45 degrees: two noise draws' fits differ by %.4g of the diagonal with the rule, %.4g "
      "without\n",
      with_rule, without);
  EXPECT_LT(with_rule, 0.5 * without);
  ASSERT_TRUE(FitWeights(rig, draw1, options, &fitted, nullptr, &summary).ok());
  int on_leaf = 0, undetermined = 0;
  for (int v = 0; v < rig.mesh.vertex_count(); ++v) {
    if (a(v, leaf) <= 0.05) continue;
    ++on_leaf;
    undetermined += summary.determined[v] < 0.99f ? 1 : 0;
  }
  ASSERT_GT(on_leaf, 10);
  EXPECT_GT(undetermined, 0) << undetermined << " of " << on_leaf;
}

// FitOptions::held_joints: on noisy examples every weight direction of a
// vertex weighted to a held joint is pulled to the prior (the examples here
// determine them all, so without the hold nothing is pulled); vertices the
// fit reproduces exactly are left to the examples.
TEST(WeightFitTest, HeldJointsHoldTheirVerticesAtThePriorUnlessExact) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(12, 2000, 30, 10, 4, 1.0, 7);
  Rig rig = s.rig;
  const int j_count = rig.skeleton.size();
  const Eigen::MatrixXd truth = rig.weights.ToDense(j_count);
  SkinWeights rigid = rig.weights;
  for (int v = 0; v < rigid.vertex_count(); ++v) {
    rigid.weights.col(v).setZero();
    rigid.weights(0, v) = 1;
  }
  rig.weights = rigid;
  const Eigen::MatrixXd prior = rigid.ToDense(j_count);
  int held = 1;  // the joint with the most vertices in the true weights
  for (int j = 1; j < j_count; ++j)
    if ((truth.col(j).array() > 0).count() > (truth.col(held).array() > 0).count()) held = j;
  FitOptions options;
  options.smoothness = 0;
  options.prior_strength = 10;  // strong enough to show the hold plainly
  FitOptions holding = options;
  holding.held_joints = {rig.skeleton.names[held]};
  SkinWeights a, b;
  ASSERT_TRUE(FitWeights(rig, s.examples, options, &a, nullptr, nullptr).ok());
  ASSERT_TRUE(FitWeights(rig, s.examples, holding, &b, nullptr, nullptr).ok());
  EXPECT_LT((a.ToDense(j_count) - b.ToDense(j_count)).cwiseAbs().maxCoeff(), 1e-9);  // exact: left alone
  EXPECT_LT((b.ToDense(j_count) - truth).cwiseAbs().maxCoeff(), 1e-6);
  // Noise of 1e-3 of the diagonal.
  ExampleSet noisy = s.examples;
  SeededRandom random(3);
  for (int e = 0; e < noisy.size(); ++e) {
    noisy.targets.middleRows(3 * e, 3) = SynthesizeTarget(s.rig, noisy.examples[e].pose, Deformer::kLbs,
                                                          1e-3 * rig.mesh.BoundingBoxDiagonal(), &random);
  }
  FitSummary sa, sb;
  ASSERT_TRUE(FitWeights(rig, noisy, options, &a, nullptr, &sa).ok());
  ASSERT_TRUE(FitWeights(rig, noisy, holding, &b, nullptr, &sb).ok());
  const Eigen::MatrixXd da = a.ToDense(j_count) - prior, db = b.ToDense(j_count) - prior;
  double free_departure = 0, held_departure = 0;
  int on_held = 0;
  for (int v = 0; v < rig.mesh.vertex_count(); ++v) {
    if (truth(v, held) > 0.2) {
      free_departure += da.row(v).cwiseAbs().sum();
      held_departure += db.row(v).cwiseAbs().sum();
      ++on_held;
    }
  }
  std::printf("held joint %d: its %d vertices depart from the prior by %.4g (free) and %.4g (held)\n", held, on_held,
              free_departure / on_held, held_departure / on_held);
  ASSERT_GT(on_held, 50);
  EXPECT_EQ(sa.pulled_vertices, 0);  // the examples determine every direction
  EXPECT_GT(sb.pulled_vertices, on_held / 2);
  EXPECT_LT(held_departure, 0.2 * free_departure);  // measured 0.060 against 0.979 a vertex
  holding.held_joints = {"NoSuchJoint"};
  const Status bad = FitWeights(rig, noisy, holding, &b, nullptr, nullptr);
  EXPECT_EQ(bad.code(), StatusCode::kBadInput);
  EXPECT_NE(bad.message().find("held joint 'NoSuchJoint' is not a joint of the rig"), std::string::npos);
}

TEST(WeightFitTest, ResultsDoNotDependOnTheThreadCount) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(10, 1500, 20, 0, 4, 0.8, 3, 0.01);
  FitOptions options;
  options.rest_refinement_iterations = 1;
  options.smoothness = 1e-4;  // smoothing passes, and the prior rule in every pass (the rig has weights)
  SkinWeights w1, w2;
  Eigen::Matrix3Xd r1, r2;
  FitSummary s1, s2;
  options.threads = 1;
  ASSERT_TRUE(FitWeights(s.rig, s.examples, options, &w1, &r1, &s1).ok());
  options.threads = 3;
  ASSERT_TRUE(FitWeights(s.rig, s.examples, options, &w2, &r2, &s2).ok());
  EXPECT_EQ(w1.joints, w2.joints);
  EXPECT_EQ(w1.weights, w2.weights);  // bit for bit
  EXPECT_EQ(r1, r2);
  ASSERT_TRUE(s1.prior_rule);
  EXPECT_EQ(s1.determined, s2.determined);
  EXPECT_EQ(s1.pulled_vertices, s2.pulled_vertices);
}

TEST(WeightFitTest, CancelsFromTheProgressCallback) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(6, 500, 10, 0, 2, 0.8, 5);
  FitOptions options;
  int calls = 0;
  options.progress = [&](const std::string&, double) {
    ++calls;
    return false;
  };
  SkinWeights w;
  w.weights.setConstant(1, 1, 42.0);
  Status st = FitWeights(s.rig, s.examples, options, &w, nullptr, nullptr);
  EXPECT_EQ(st.code(), StatusCode::kCancelled);
  EXPECT_EQ(w.weights(0, 0), 42.0);  // untouched
  EXPECT_EQ(calls, 1);
}

bool AllFinite(const SkinWeights& w) { return w.weights.allFinite(); }

// A non-finite target (found in the one pass over the targets) is refused
// with the example and the vertex; nothing is written.
TEST(WeightFitTest, ANonFiniteTargetNamesItsExampleAndVertex) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(6, 300, 5, 0, 3, 0.8, 11);
  s.examples.targets(3 * 2 + 1, 123) = std::numeric_limits<double>::quiet_NaN();
  SkinWeights w;
  w.joints.setConstant(4, 1, 7);
  const Status st = FitWeights(s.rig, s.examples, FitOptions(), &w, nullptr, nullptr);
  ASSERT_EQ(st.code(), StatusCode::kBadInput);
  EXPECT_NE(st.message().find("example 'pose2': the target of vertex 123 is not finite"), std::string::npos)
      << st.message();
  EXPECT_EQ(w.joints.cols(), 1);
  s.examples.targets(3 * 2 + 1, 123) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(FitWeights(s.rig, s.examples, FitOptions(), &w, nullptr, nullptr).code(), StatusCode::kBadInput);
}

TEST(WeightFitTest, AVertexNoExampleMovesGetsATieBreakNotNaN) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(6, 300, 5, 0, 3, 0.8, 11);
  for (Example& e : s.examples.examples) e.pose = RestPose(s.rig.skeleton);
  for (int e = 0; e < s.examples.size(); ++e) s.examples.Target(e) = s.rig.mesh.positions;
  Rig rig = s.rig;
  rig.weights = SkinWeights();
  SkinWeights w;
  FitSummary summary;
  ASSERT_TRUE(FitWeights(rig, s.examples, FitOptions(), &w, nullptr, &summary).ok());
  EXPECT_TRUE(AllFinite(w));
  EXPECT_TRUE(w.Validate(rig.skeleton.size()).ok());
  EXPECT_EQ(summary.undetermined_vertices, 300);
  bool warned = false;
  for (const std::string& m : summary.warnings) warned = warned || m.find("tie-break") != std::string::npos;
  EXPECT_TRUE(warned);
  // The tie-break without input weights: all weight on the nearest joint.
  std::vector<Eigen::Affine3d> g;
  ComputeGlobalTransforms(rig.skeleton, RestPose(rig.skeleton), &g);
  for (int v = 0; v < 300; v += 37) {
    int nearest = 0;
    for (int j = 1; j < rig.skeleton.size(); ++j) {
      if ((g[j].translation() - rig.mesh.positions.col(v)).norm() <
          (g[nearest].translation() - rig.mesh.positions.col(v)).norm()) {
        nearest = j;
      }
    }
    EXPECT_EQ(w.joints(0, v), nearest);
    EXPECT_NEAR(w.weights(0, v), 1.0, 1e-6);
  }
}

TEST(WeightFitTest, FewerExamplesThanUnknownsIsReportedAndStaysFinite) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(12, 400, 1, 0, 4, 0.8, 13);
  SkinWeights w;
  FitSummary summary;
  ASSERT_TRUE(FitWeights(s.rig, s.examples, FitOptions(), &w, nullptr, &summary).ok());
  EXPECT_TRUE(AllFinite(w));
  bool warned = false;
  for (const std::string& m : summary.warnings)
    warned = warned || m.find("only 1 training examples") != std::string::npos;
  EXPECT_TRUE(warned);
}

TEST(WeightFitTest, StillAndIdenticalJointsAreReported) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(6, 300, 10, 0, 2, 0.8, 17);
  // Joint 5 never turns; joint 4 gets a child that sits on it and never turns,
  // so the two move identically.
  for (Example& e : s.examples.examples) e.pose.local[5].rotation = s.rig.skeleton.rest[5].rotation;
  Skeleton& sk = s.rig.skeleton;
  const int twin = sk.AddJoint("twin", 4, Trs(), sk.inverse_bind[4]);
  for (Example& e : s.examples.examples) e.pose.local.push_back(Trs());
  SkinWeights w;
  FitSummary summary;
  ASSERT_TRUE(FitWeights(s.rig, s.examples, FitOptions(), &w, nullptr, &summary).ok());
  std::string all;
  for (const std::string& m : summary.warnings) all += m + "\n";
  EXPECT_NE(all.find("(joint5"), std::string::npos) << all;
  // joint5 never turns relative to its parent, so it moves as its parent
  // does; twin moves as joint4: two pairs.
  const int p5 = s.rig.skeleton.parents[5];
  EXPECT_NE(all.find("2 pairs of joints move identically"), std::string::npos) << all;
  EXPECT_NE(all.find(s.rig.skeleton.names[p5] + " and joint5"), std::string::npos) << all;
  // twin is the seventh joint, appended after the rig's six; it sits on
  // joint4 at rest and never turns, so it is also a still joint.
  EXPECT_EQ(twin, 6);
  EXPECT_NE(all.find("2 joints rotate less than 5 degrees from rest in every training example (joint5, twin)"),
            std::string::npos)
      << all;
  // The second pair is twin's: turned by 30 degrees in one example, it no
  // longer moves as joint4 does (nor is it still), and one pair is left.
  s.examples.examples[0].pose.local[twin].rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 6, Eigen::Vector3d::UnitX()));
  FitSummary turned;
  ASSERT_TRUE(FitWeights(s.rig, s.examples, FitOptions(), &w, nullptr, &turned).ok());
  all.clear();
  for (const std::string& m : turned.warnings) all += m + "\n";
  EXPECT_NE(all.find("1 pairs of joints move identically in every training example (" + s.rig.skeleton.names[p5] +
                     " and joint5)"),
            std::string::npos)
      << all;
  EXPECT_NE(all.find("1 joints rotate less than 5 degrees from rest in every training example (joint5)"),
            std::string::npos)
      << all;
}

TEST(WeightFitTest, LockedJointsGetNoWeightAndLockedVerticesKeepTheirs) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(8, 500, 15, 0, 3, 0.8, 19);
  FitOptions options;
  options.locked_joints = {"joint3"};
  options.locked_vertices = {0, 10, 20};
  SkinWeights w;
  ASSERT_TRUE(FitWeights(s.rig, s.examples, options, &w, nullptr, nullptr).ok());
  for (int v = 0; v < 500; ++v) {
    if (v == 0 || v == 10 || v == 20) continue;
    for (int k = 0; k < w.max_influences(); ++k) {
      if (w.weights(k, v) > 0) EXPECT_NE(w.joints(k, v), 3) << v;
    }
  }
  for (int v : {0, 10, 20}) {
    const Eigen::MatrixXd a = s.rig.weights.ToDense(8), b = w.ToDense(8);
    EXPECT_LT((a.row(v) - b.row(v)).cwiseAbs().maxCoeff(), 1e-15);
  }
  options.locked_joints = {"nope"};
  EXPECT_NE(FitWeights(s.rig, s.examples, options, &w, nullptr, nullptr).message().find("locked joint 'nope'"),
            std::string::npos);
}

TEST(WeightFitTest, RestRefinementRecoversPerturbedRestPositions) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(8, 800, 20, 0, 3, 0.8, 23);
  Rig rig = s.rig;
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0, 1);
  const double d = rig.mesh.BoundingBoxDiagonal();
  for (int v = 0; v < 800; ++v)
    for (int c = 0; c < 3; ++c) rig.mesh.positions(c, v) += 0.005 * d * n(rng);
  auto fit_rmse = [&](int iterations) {
    FitOptions options;
    options.rest_refinement_iterations = iterations;
    Rig r = rig;
    EXPECT_TRUE(FitWeights(rig, s.examples, options, &r.weights, &r.mesh.positions, nullptr).ok());
    ErrorMetrics m;
    EXPECT_TRUE(Evaluate(r, s.examples, s.examples.TrainingIndices(), Deformer::kLbs, 0, &m).ok());
    return m.rmse / d;
  };
  const double without = fit_rmse(0), with = fit_rmse(5);
  EXPECT_LT(with, 0.01 * without) << without << " " << with;
  RecordProperty("rmse_without", testing::Sci(without));
  RecordProperty("rmse_with", testing::Sci(with));
}

TEST(WeightFitTest, CoincidentVerticesWithEqualDataShareWeights) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(6, 200, 10, 0, 3, 0.8, 29);
  // Duplicate vertex 7 as a seam copy (same rest, same targets) and vertex 9
  // as a copy whose targets differ (the examples say otherwise).
  Rig& rig = s.rig;
  auto append = [&](int from, bool same_targets) {
    const int v = rig.mesh.vertex_count();
    rig.mesh.positions.conservativeResize(3, v + 1);
    rig.mesh.positions.col(v) = rig.mesh.positions.col(from);
    rig.weights.joints.conservativeResize(Eigen::NoChange, v + 1);
    rig.weights.weights.conservativeResize(Eigen::NoChange, v + 1);
    rig.weights.joints.col(v) = rig.weights.joints.col(from);
    rig.weights.weights.col(v) = rig.weights.weights.col(from);
    s.examples.targets.conservativeResize(Eigen::NoChange, v + 1);
    s.examples.targets.col(v) = s.examples.targets.col(from);
    if (!same_targets) s.examples.targets.col(v).array() += 0.05;
  };
  append(7, true);
  append(9, false);
  rig.mesh.parts[0].vertex_count = rig.mesh.vertex_count();
  SkinWeights w;
  FitSummary summary;
  ASSERT_TRUE(FitWeights(rig, s.examples, FitOptions(), &w, nullptr, &summary).ok());
  EXPECT_EQ(summary.solved_vertices, 201);
  EXPECT_EQ(w.joints.col(200), w.joints.col(7));
  EXPECT_EQ(w.weights.col(200), w.weights.col(7));
}

// The grids the option choices fit share their first pass; each value's
// result is exactly FitWeights' with that value (noisy examples, input
// weights as the prior, smoothing on: every stage runs).
TEST(WeightFitTest, SharedPassGridsEqualSeparateFits) {
  testing::SyntheticSet s = testing::MakeSyntheticSet(12, 600, 6, 0, 4, 0.5, 17, 3e-3);
  for (int v = 0; v < 600; v += 7) s.rig.weights.joints(0, v) = (s.rig.weights.joints(0, v) + 1) % 12;
  FitOptions o;
  o.threads = 2;
  o.smoothness = 1e-4;
  const std::vector<double> strengths = {1e-3, 1e-2, 1e-1, 0.0};
  std::vector<SkinWeights> w;
  std::vector<FitSummary> sums;
  ASSERT_TRUE(FitWeightsForPriorStrengths(s.rig, s.examples, s.examples.TrainingIndices(), o, strengths, &w, nullptr,
                                          &sums)
                  .ok());
  int pulled = 0;
  for (size_t i = 0; i < strengths.size(); ++i) {
    FitOptions one = o;
    one.prior_strength = strengths[i];
    SkinWeights alone;
    FitSummary sum;
    ASSERT_TRUE(FitWeights(s.rig, s.examples, one, &alone, nullptr, &sum).ok());
    EXPECT_EQ(alone.joints, w[i].joints) << strengths[i];
    EXPECT_EQ(alone.weights, w[i].weights) << strengths[i];
    EXPECT_EQ(sum.pulled_vertices, sums[i].pulled_vertices) << strengths[i];
    EXPECT_EQ(sum.prior_rule, sums[i].prior_rule) << strengths[i];
    pulled += sum.pulled_vertices;
  }
  EXPECT_GT(pulled, 0);  // the rule ran
  const std::vector<double> lambdas = {0.0, 1e-5, 1e-3};
  o.prior_strength = 1e-2;
  ASSERT_TRUE(FitWeightsForSmoothness(s.rig, s.examples, s.examples.TrainingIndices(), o, lambdas, &w, nullptr, &sums)
                  .ok());
  for (size_t i = 0; i < lambdas.size(); ++i) {
    FitOptions one = o;
    one.smoothness = lambdas[i];
    SkinWeights alone;
    ASSERT_TRUE(FitWeights(s.rig, s.examples, one, &alone, nullptr, nullptr).ok());
    EXPECT_EQ(alone.joints, w[i].joints) << lambdas[i];
    EXPECT_EQ(alone.weights, w[i].weights) << lambdas[i];
  }
}

}  // namespace
}  // namespace skinfit
