// The whole fit in process (RunFitJob): the same numbers and bytes as
// `skinfit fit`, cancellation and bad options reported in the summary.
#include "pipeline/fit_job.h"

#include <gtest/gtest.h>

#include <sstream>

#include <nlohmann/json.hpp>

#include "io/input_files.h"
#include "pipeline/report.h"
#include "tests/cli/cli_fixture.h"

namespace skinfit {
namespace {

using testing::Fixture;

class FitJobTest : public CliTest {
 protected:
  // The README's main job: 30 poses of CesiumMan's walk made by DQS, every
  // 5th held out.
  void MakeDemoSet() { SynthSet("gltf/CesiumMan.glb", "--clip 0 --count 30 --deform dqs", "set", &le_); }
  // `synth` on the fixture `rig` with `args` into `dir`, loaded into *le.
  void SynthSet(const std::string& rig, const std::string& args, const std::string& dir, LoadedExamples* le) {
    ASSERT_EQ(Run("synth -q --rig " + Fixture(rig) + " " + args + " --out " + Path(dir)), 0) << out_;
    Warnings w;
    ASSERT_TRUE(LoadExamples(Path(dir + "/manifest.json"), "", le, &w).ok());
  }
  nlohmann::json ReadJson(const std::string& name) {
    std::string text;
    EXPECT_TRUE(ReadFileToString(Path(name), &text).ok());
    return nlohmann::json::parse(text);
  }
  LoadedExamples le_;
};

// Every number of two reports agrees to 1e-12 relative (timings aside).
void ExpectSameNumbers(const nlohmann::json& a, const nlohmann::json& b, const std::string& path, int* compared) {
  if (path.find("timings") != std::string::npos || path.find("seconds") != std::string::npos) return;
  if (a.is_object()) {
    for (auto it = a.begin(); it != a.end(); ++it) {
      ASSERT_TRUE(b.contains(it.key())) << path << "/" << it.key();
      ExpectSameNumbers(it.value(), b[it.key()], path + "/" + it.key(), compared);
    }
  } else if (a.is_array()) {
    ASSERT_EQ(a.size(), b.size()) << path;
    for (size_t i = 0; i < a.size(); ++i) ExpectSameNumbers(a[i], b[i], path + "[" + std::to_string(i) + "]", compared);
  } else if (a.is_number() && b.is_number()) {
    const double x = a.get<double>(), y = b.get<double>();
    EXPECT_NEAR(x, y, 1e-12 * std::abs(x)) << path;
    ++*compared;
  }
}

TEST_F(FitJobTest, SameNumbersAndBytesAsTheCommandLine) {
  MakeDemoSet();
  ASSERT_EQ(Run("fit -q " + Path("set/manifest.json") + " --out " + Path("cli.glb") + " --report " + Path("cli.json")),
            0)
      << out_;
  FitJobOptions options;  // the CLI's defaults
  FitJobResult result;
  ASSERT_TRUE(RunFitJob(le_, options, &result).ok()) << result.message;
  EXPECT_EQ(result.termination, FitTermination::kSuccess);
  std::string cli_bytes;
  ASSERT_TRUE(ReadFileToString(Path("cli.glb"), &cli_bytes).ok());
  EXPECT_TRUE(result.gltf == cli_bytes) << "the in-process glTF differs from the CLI's";
  const nlohmann::json cli = ReadJson("cli.json");
  ReportContext context;
  const nlohmann::json lib = FitReportJson(result, options, le_, context);
  int compared = 0;
  for (const char* key : {"fitted", "baseline_input_weights", "smoothness_curve", "summary", "options"}) {
    ExpectSameNumbers(cli[key], lib[key], key, &compared);
  }
  EXPECT_GT(compared, 100);
  // The fit improves on CesiumMan's own weights on the held-out poses
  // (0.4934 against 0.6223 erms when this was written).
  EXPECT_LT(result.metrics.lbs.holdout.erms, 0.9 * result.baseline.holdout.erms);
  EXPECT_EQ(result.smoothness.validation, "every 4th training example");
  EXPECT_EQ(result.smoothness.curve.size(), DefaultSmoothnessGrid().size());
  // eval of the written rig in process: the same evaluation code, the same numbers.
  LoadedExamples fitted;
  Warnings w;
  ASSERT_TRUE(LoadExamples(Path("set/manifest.json"), Path("cli.glb"), &fitted, &w).ok());
  EvalJobResult eval;
  ASSERT_TRUE(RunEvalJob(fitted, EvalJobOptions(), &eval).ok());
  EXPECT_NEAR(eval.metrics.lbs.holdout.erms, result.metrics.lbs.holdout.erms, 1e-12 * result.metrics.lbs.holdout.erms);
  ASSERT_TRUE(eval.has_baseline);
  EXPECT_NEAR(eval.baseline.holdout.erms, result.baseline.holdout.erms, 1e-12 * result.baseline.holdout.erms);
  RecordProperty("held_out_erms", testing::Sci(result.metrics.lbs.holdout.erms) + " (input weights " +
                                      testing::Sci(result.baseline.holdout.erms) + ")");
}

// Cancelled in the final weight fit, after the smoothness was chosen: each
// stage says how it ended.
// A rig without weights gets bound ones as its prior: on DQS-made examples,
// the fit from them comes within 10% (held-out erms) of the fit from the
// artist's weights, on CesiumMan's walk and on Fox's Survey.
TEST_F(FitJobTest, ABoundPriorFitsAsWellAsTheArtistsWeights) {
  for (const std::string rig : {"gltf/CesiumMan.glb --clip 0", "gltf/Fox.glb --clip Survey"}) {
    const std::string dir = "set" + std::to_string(rig.size());
    ASSERT_EQ(Run("synth -q --rig " + Fixture(rig) + " --count 30 --deform dqs --out " + Path(dir)), 0) << out_;
    LoadedExamples artist;
    Warnings w;
    ASSERT_TRUE(LoadExamples(Path(dir + "/manifest.json"), "", &artist, &w).ok());
    LoadedExamples bare = artist;
    bare.rig.weights = SkinWeights();
    FitJobOptions o;
    FitJobResult from_artist, from_bind;
    ASSERT_TRUE(RunFitJob(artist, o, &from_artist).ok()) << from_artist.message;
    ASSERT_TRUE(RunFitJob(bare, o, &from_bind).ok()) << from_bind.message;
    EXPECT_EQ(from_artist.prior, PriorSource::kInputWeights);
    EXPECT_EQ(from_bind.prior, PriorSource::kBound);
    EXPECT_TRUE(from_bind.prior_weights.Validate(bare.rig.skeleton.size()).ok());
    const double a = from_artist.metrics.lbs.holdout.erms, b = from_bind.metrics.lbs.holdout.erms;
    std::printf("%s: held-out erms %.4g from the artist's weights, %.4g from bound ones (strength %g)\n", rig.c_str(),
                a, b, from_bind.prior_strength_used);
    EXPECT_LE(b, 1.1 * a) << rig;
    // The bound weights alone are far from the examples: the fit did the work.
    EXPECT_GT(from_bind.baseline.holdout.erms, 2 * b) << rig;
  }
}

TEST_F(FitJobTest, CancellationMidwayLeavesAFilledSummary) {
  MakeDemoSet();
  FitJobOptions options;
  int calls = 0;
  options.progress = [&](const std::string& stage, double) {
    ++calls;
    return stage != "weights";
  };
  FitJobResult result;
  const Status s = RunFitJob(le_, options, &result);
  EXPECT_EQ(s.code(), StatusCode::kCancelled);
  EXPECT_EQ(result.termination, FitTermination::kCancelled);
  EXPECT_EQ(result.message, s.message());
  EXPECT_EQ(result.smoothness.termination, FitTermination::kSuccess);
  EXPECT_EQ(result.smoothness.curve.size(), DefaultSmoothnessGrid().size());
  EXPECT_EQ(result.weights.termination, FitTermination::kCancelled);
  EXPECT_EQ(result.weights.vertices, le_.rig.mesh.vertex_count());
  ASSERT_FALSE(result.timings.empty());
  EXPECT_EQ(result.timings.front().first, "choose smoothness");
  EXPECT_TRUE(result.gltf.empty());
  EXPECT_GT(calls, 6);
  EXPECT_NE(result.BriefReport().find("fit was cancelled"), std::string::npos) << result.BriefReport();
  // Cancelled while choosing: nothing after it ran.
  FitJobResult early;
  options.progress = [](const std::string& stage, double f) { return !(stage == "choosing smoothness" && f > 0.5); };
  EXPECT_EQ(RunFitJob(le_, options, &early).code(), StatusCode::kCancelled);
  EXPECT_EQ(early.smoothness.termination, FitTermination::kCancelled);
  EXPECT_EQ(early.weights.termination, FitTermination::kFailed);  // never started
  EXPECT_EQ(early.weights.vertices, 0);
}

TEST_F(FitJobTest, AnInvalidOptionFailsWithAMessageNamingTheValue) {
  MakeDemoSet();
  FitJobOptions options;
  options.choose_smoothness = false;
  options.weights.smoothness = -0.25;
  FitJobResult result;
  Status s = RunFitJob(le_, options, &result);
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_NE(s.message().find("smoothness must be >= 0, got -0.25"), std::string::npos) << s.message();
  EXPECT_EQ(result.termination, FitTermination::kFailed);
  EXPECT_EQ(result.message, s.message());
  options = FitJobOptions();
  options.auto_helpers = -2;
  s = RunFitJob(le_, options, &result);
  EXPECT_NE(s.message().find("auto_helpers must be from 0 to 256, got -2"), std::string::npos) << s.message();
  options = FitJobOptions();
  options.mwe = true;
  options.mwe_options.truncation = -1e-3;
  s = RunFitJob(le_, options, &result);
  EXPECT_NE(s.message().find("truncation must be >= 0, got -0.001"), std::string::npos) << s.message();
}

// Work limits: the joint budget (helpers to be placed included) and the
// grids, refused before any work with the count, the limit and the way out.
TEST_F(FitJobTest, TheJointBudgetAndGridSizesAreRefusedBeforeWork) {
  MakeDemoSet();
  FitJobOptions options;
  options.max_joints = 20;
  options.auto_helpers = 4;
  FitJobResult result;
  Status s = RunFitJob(le_, options, &result);
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_NE(s.message().find("the fit would have 25 joints (21 in the rig, 0 listed helpers, up to 4 placed ones); "
                             "the limit is 20 (--max-joints raises it"),
            std::string::npos)
      << s.message();
  EXPECT_TRUE(result.timings.empty());  // no stage ran
  options = FitJobOptions();
  options.prior_strength_grid.assign(16, 1.0);
  s = RunFitJob(le_, options, &result);
  EXPECT_NE(s.message().find("prior_strength_grid has 16 values; at most 15"), std::string::npos) << s.message();
  options = FitJobOptions();
  options.weights.weld_tolerance = 0.5;
  s = RunFitJob(le_, options, &result);
  EXPECT_NE(s.message().find("weld_tolerance must be from 0 (identical positions only) to 0.01"), std::string::npos)
      << s.message();
}

// An allocation that fails in a stage ends the job with kFitFailed naming
// the stage; the process and the caller go on (here the progress callback
// throws, as an allocation inside the stage would).
TEST_F(FitJobTest, OutOfMemoryEndsTheJobNamingTheStage) {
  MakeDemoSet();
  FitJobOptions options;
  options.progress = [](const std::string& stage, double) {
    if (stage == "choosing prior strength") throw std::bad_alloc();
    return true;
  };
  FitJobResult result;
  const Status s = RunFitJob(le_, options, &result);
  EXPECT_EQ(s.code(), StatusCode::kFitFailed);
  EXPECT_NE(s.message().find("out of memory in the stage 'choosing prior strength' (21 joints, 3273 vertices, 30 "
                             "examples)"),
            std::string::npos)
      << s.message();
  EXPECT_EQ(result.termination, FitTermination::kFailed);
}

// A LoadedExamples built in memory is checked before the fit uses it.
TEST_F(FitJobTest, InconsistentInputsBuiltInMemoryAreRefused) {
  MakeDemoSet();
  FitJobResult result;
  LoadedExamples bad = le_;
  bad.skinned_mesh = 3;
  Status s = RunFitJob(bad, FitJobOptions(), &result);
  EXPECT_NE(s.message().find("skinned_mesh 3 is not a skinned mesh of the asset (1)"), std::string::npos)
      << s.message();
  bad = le_;
  bad.examples.training = 0;
  s = RunFitJob(bad, FitJobOptions(), &result);
  EXPECT_NE(s.message().find("training is 0 of 30 examples"), std::string::npos) << s.message();
  bad = le_;
  bad.rig.weights.joints(0, 7) = 999;
  s = RunFitJob(bad, FitJobOptions(), &result);
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_NE(s.message().find("rig: "), std::string::npos) << s.message();
  EvalJobResult eval;
  s = RunEvalJob(bad, EvalJobOptions(), &eval);
  EXPECT_EQ(s.code(), StatusCode::kBadInput) << s.message();
  bad = le_;
  bad.examples.targets.conservativeResize(bad.examples.targets.rows() - 3, Eigen::NoChange);
  s = RunEvalJob(bad, EvalJobOptions(), &eval);
  EXPECT_NE(s.message().find("example targets are 87 x 3273, not 3E x V = 90 x 3273"), std::string::npos)
      << s.message();
}

// A field the job sets in a stage's options is refused there, not silently
// replaced; the eval job checks its options and reports its warnings.
TEST_F(FitJobTest, StageFieldsTheJobSetsAreRefusedAndEvalChecksItsOptions) {
  MakeDemoSet();
  FitJobResult result;
  FitJobOptions options;
  options.weights.threads = 2;
  Status s = RunFitJob(le_, options, &result);
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_NE(s.message().find("weights.threads is set by the job: set threads instead"), std::string::npos)
      << s.message();
  options = FitJobOptions();
  options.helpers.max_helpers = 7;
  s = RunFitJob(le_, options, &result);
  EXPECT_NE(s.message().find("helpers.max_helpers is set by the job"), std::string::npos) << s.message();
  options = FitJobOptions();
  options.range_of_motion.threads = 1;
  s = RunFitJob(le_, options, &result);
  EXPECT_NE(s.message().find("range_of_motion.threads is set by the job"), std::string::npos) << s.message();
  EvalJobOptions eval_options;
  eval_options.threads = -1;
  std::string error;
  EXPECT_FALSE(eval_options.IsValid(&error));
  EXPECT_NE(error.find("threads must be from 0 (all cores) to 1024, got -1"), std::string::npos) << error;
  EvalJobResult eval;
  s = RunEvalJob(le_, eval_options, &eval);
  EXPECT_NE(s.message().find("eval options: threads must be"), std::string::npos) << s.message();
  // The rig's own weights evaluated against themselves: the baseline is the
  // same rig, so the brief report shows the same held-out erms twice, and
  // the range of motion flags nothing (no warnings).
  eval_options = EvalJobOptions();
  eval_options.check_range_of_motion = true;
  ASSERT_TRUE(RunEvalJob(le_, eval_options, &eval).ok());
  ASSERT_TRUE(eval.has_baseline);
  EXPECT_EQ(eval.metrics.lbs.holdout.erms, eval.baseline.holdout.erms);
  EXPECT_TRUE(eval.warnings.empty());
  const std::string brief = eval.BriefReport();
  EXPECT_NE(brief.find("held-out erms " + [&] {
              std::ostringstream ss;
              ss << eval.metrics.lbs.holdout.erms;
              return ss.str();
            }()),
            std::string::npos)
      << brief;
  EXPECT_NE(brief.find("baseline:"), std::string::npos) << brief;
  EXPECT_NE(brief.find("range of motion: 0 joints flagged"), std::string::npos) << brief;
}

// LoadedExamples::Validate: what a caller who builds one in memory must fill.
TEST_F(FitJobTest, LoadedExamplesValidateNamesWhatIsMissing) {
  MakeDemoSet();
  EXPECT_TRUE(le_.Validate().ok()) << le_.Validate().message();
  LoadedExamples bad = le_;
  bad.examples = ExampleSet();
  EXPECT_EQ(bad.Validate().code(), StatusCode::kBadInput);
  bad = le_;
  bad.manifest_index.pop_back();
  EXPECT_EQ(bad.Validate().code(), StatusCode::kBadInput);
  bad = le_;
  bad.asset = nullptr;  // optional: the output is then a new glTF
  bad.skinned_mesh = -1;
  EXPECT_TRUE(bad.Validate().ok()) << bad.Validate().message();
}

}  // namespace
}  // namespace skinfit

namespace skinfit {
namespace {

// The option choices fit their trials on a sample of the mesh (patches,
// scored where the trial gives the whole mesh's fit): on sets made four
// ways, the chosen values are the full search's, or the fit's held-out error
// is within 1% of the full search's.
TEST_F(FitJobTest, ChoicesOnAVertexSampleMatchTheFullSearch) {
  const std::vector<std::pair<std::string, std::string>> sets = {
      {"gltf/CesiumMan.glb", "--clip 0 --count 30 --deform dqs"},
      {"gltf/Fox.glb", "--clip Survey --count 30 --deform dqs"},
      {"gltf/Fox.glb", "--random 40 --deform dqs --noise 0.002"},
      {"gltf/CesiumMan.glb", "--random 24 --max-angle 60 --still-joints node3,node7 --deform dqs"}};
  for (size_t i = 0; i < sets.size(); ++i) {
    const std::string name = sets[i].first + " " + sets[i].second;
    LoadedExamples le;
    SynthSet(sets[i].first, sets[i].second, "sample" + std::to_string(i), &le);
    if (HasFatalFailure()) return;
    FitJobOptions full, sampled;
    full.choice_sample = -1;
    FitJobResult a, b;
    ASSERT_TRUE(RunFitJob(le, full, &a).ok()) << a.message;
    ASSERT_TRUE(RunFitJob(le, sampled, &b).ok()) << b.message;
    EXPECT_EQ(a.smoothness.sample_vertices, le.rig.mesh.vertex_count());
    EXPECT_LT(b.smoothness.sample_vertices, le.rig.mesh.vertex_count()) << name;
    EXPECT_GT(b.smoothness.scored_vertices, 0);
    const double ea = a.metrics.lbs.holdout.erms, eb = b.metrics.lbs.holdout.erms;
    const bool same = a.smoothness_used == b.smoothness_used && a.prior_strength_used == b.prior_strength_used;
    EXPECT_TRUE(same || std::abs(eb - ea) <= 0.01 * ea)
        << name << ": smoothness " << a.smoothness_used << " / " << b.smoothness_used << ", strength "
        << a.prior_strength_used << " / " << b.prior_strength_used << ", held-out " << ea << " / " << eb;
    RecordProperty("set" + std::to_string(i) + "_full_vs_sample",
                   testing::Sci(ea) + " vs " + testing::Sci(eb) + (same ? " (same choices)" : ""));
  }
}

// The prior strength the range of motion vouches for: on a narrow motion
// (the legs still, a twist no LBS weight reaches), the validation allows
// every strength, the weakest leaves joints flagged, and the fit takes the
// first stronger one the check vouches for, says so, and its own range of
// motion check flags nothing; the validation's rule alone takes the
// strongest.
TEST_F(FitJobTest, ThePriorStrengthIsOneTheRangeOfMotionVouchesFor) {
  LoadedExamples le;
  SynthSet("gltf/CesiumMan.glb", "--random 18 --max-angle 60 --still-joints node3,node7 --deform own-twist", "idle",
           &le);
  if (HasFatalFailure()) return;
  FitJobOptions rom, validation;
  rom.check_range_of_motion = true;
  validation.vouch_prior_strength = false;
  FitJobResult a, b;
  ASSERT_TRUE(RunFitJob(le, rom, &a).ok()) << a.message;
  ASSERT_TRUE(RunFitJob(le, validation, &b).ok()) << b.message;
  ASSERT_GE(a.prior_strength.allowed.size(), 2u);
  ASSERT_GE(a.prior_strength_checks.size(), 2u);
  EXPECT_EQ(a.prior_strength_checks[0].strength, a.prior_strength.allowed.front());
  EXPECT_FALSE(a.prior_strength_checks[0].flagged.empty());
  EXPECT_TRUE(a.prior_strength_checks.back().flagged.empty());
  EXPECT_EQ(a.prior_strength_rule, "range of motion");
  EXPECT_EQ(a.prior_strength_used, a.prior_strength_checks.back().strength);
  EXPECT_LT(a.prior_strength_used, b.prior_strength_used);
  EXPECT_EQ(b.prior_strength_rule, "validation");
  EXPECT_EQ(b.prior_strength_used, b.prior_strength.allowed.back());
  ASSERT_TRUE(a.has_range_of_motion);
  for (const JointMotionCheck& c : a.range_of_motion.joints) EXPECT_FALSE(c.flagged) << c.joint;
  // Where nothing is flagged the in-clip gain is kept: no worse held out
  // than the validation's stronger choice, and better than the prior.
  EXPECT_LE(a.metrics.lbs.holdout.erms, b.metrics.lbs.holdout.erms * 1.001);
  EXPECT_LT(a.metrics.lbs.holdout.erms, a.baseline.holdout.erms);
  // The report says which rule decided and what the check found.
  const nlohmann::json report = FitReportJson(a, rom, le, ReportContext());
  EXPECT_EQ(report["prior"]["strength_decided_by"], "range of motion");
  EXPECT_EQ(report["prior"]["strength_range_of_motion"].size(), a.prior_strength_checks.size());
  EXPECT_EQ(report["prior"]["strength_range_of_motion"][0]["flagged_joints"].size(),
            a.prior_strength_checks[0].flagged.size());
  EXPECT_EQ(report["prior"]["strength_allowed_by_validation"].size(), a.prior_strength.allowed.size());
  EXPECT_EQ(FitReportJson(b, validation, le, ReportContext())["prior"]["strength_decided_by"], "validation");
  RecordProperty("strengths_rom_vs_validation",
                 testing::Sci(a.prior_strength_used) + " vs " + testing::Sci(b.prior_strength_used));
}

// When no strength of the grid clears the range-of-motion check, the
// flagged joints are held: CesiumMan's walk (DQS, 24 training poses) never
// turns node12 (the arms and head hang from it) by 45 degrees, and at every
// strength the fit departs there; holding node12 clears the check at a small
// cost in training error, still well under the input weights held out.
TEST_F(FitJobTest, FlaggedJointsAreHeldWhenNoStrengthClearsTheCheck) {
  LoadedExamples le;
  SynthSet("gltf/CesiumMan.glb", "--clip 0 --count 30 --deform dqs", "walk", &le);
  if (HasFatalFailure()) return;
  FitJobOptions o;
  o.check_range_of_motion = true;
  FitJobResult r;
  ASSERT_TRUE(RunFitJob(le, o, &r).ok()) << r.message;
  EXPECT_EQ(r.prior_strength_rule, "range of motion, flagged joints held");
  EXPECT_EQ(r.prior_held_joints, std::vector<std::string>({"node12"}));
  const auto& checks = r.prior_strength_checks;
  ASSERT_GE(checks.size(), 2u);
  const auto& unheld = checks[checks.size() - 2];
  EXPECT_TRUE(unheld.held.empty());
  EXPECT_EQ(unheld.flagged, std::vector<std::string>({"node12"}));
  EXPECT_EQ(checks.back().strength, unheld.strength);
  EXPECT_TRUE(checks.back().flagged.empty());
  ASSERT_TRUE(r.has_range_of_motion);
  for (const JointMotionCheck& c : r.range_of_motion.joints) EXPECT_FALSE(c.flagged) << c.joint;
  // The cost: within a tenth of the gain over the input weights (training).
  const double gain = r.baseline.training.erms - unheld.training_erms;
  EXPECT_GT(checks.back().training_erms, unheld.training_erms);
  EXPECT_LE(checks.back().training_erms - unheld.training_erms, 0.1 * gain);
  EXPECT_NEAR(r.metrics.lbs.training.erms, checks.back().training_erms, 1e-6 * checks.back().training_erms);
  EXPECT_LT(r.metrics.lbs.holdout.erms, 0.9 * r.baseline.holdout.erms);
  const nlohmann::json report = FitReportJson(r, o, le, ReportContext());
  EXPECT_EQ(report["prior"]["held_joints"], nlohmann::json({"node12"}));
  EXPECT_EQ(report["prior"]["strength_range_of_motion"].back()["held_joints"], nlohmann::json({"node12"}));
}

// synth --still-joints: those joints and the joints under them turn by at
// most --still-angle in every pose; the others by up to --max-angle.
TEST_F(FitJobTest, SynthStillJointsStayWithinTheirAngle) {
  LoadedExamples le;
  SynthSet("gltf/CesiumMan.glb", "--random 12 --max-angle 60 --still-joints node3 --still-angle 3", "still", &le);
  if (HasFatalFailure()) return;
  const Skeleton& sk = le.rig.skeleton;
  std::vector<char> still(sk.size(), 0);
  still[sk.Find("node3")] = 1;
  for (int j = 0; j < sk.size(); ++j)
    if (sk.parents[j] >= 0 && still[sk.parents[j]]) still[j] = 1;
  double most_still = 0, most_moving = 0;
  for (const Example& e : le.examples.examples) {
    for (int j = 0; j < sk.size(); ++j) {
      if (!sk.deforms[j]) continue;
      const Eigen::Quaterniond d = sk.rest[j].rotation.conjugate() * e.pose.local[j].rotation;
      const double deg = 2 * std::acos(std::min(1.0, std::abs(d.w()))) * 180 / M_PI;
      (still[j] ? most_still : most_moving) = std::max(still[j] ? most_still : most_moving, deg);
    }
  }
  EXPECT_EQ(std::count(still.begin(), still.end(), 1), 4);  // node3 .. node6
  EXPECT_LE(most_still, 3 + 1e-6);
  EXPECT_GT(most_still, 1);
  EXPECT_GT(most_moving, 30);
  EXPECT_EQ(Run("synth -q --rig " + Fixture("gltf/CesiumMan.glb") + " --random 3 --still-joints nope --out " +
                Path("still2")),
            2);
  EXPECT_NE(out_.find("still joint 'nope'"), std::string::npos) << out_;
}

}  // namespace
}  // namespace skinfit
