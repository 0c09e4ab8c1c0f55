// The jobs in process (pipeline/): synth, the flat decomposition, the
// decomposition on a skeleton and bind, each run from valid options on a
// rig with a known answer, then with each rule broken alone: the job refuses
// it (kBadInput) naming what broke, and nothing else does.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <functional>
#include <sstream>
#include <limits>
#include <string>
#include <vector>

#include "io/load_examples.h"
#include "io/rig_reader.h"
#include "model/lbs.h"
#include "model/pose.h"
#include "model/work_limits.h"
#include "pipeline/bind_job.h"
#include "pipeline/decompose_job.h"
#include "pipeline/rig_job.h"
#include "pipeline/synth_job.h"
#include "tests/pipeline/option_table_checks.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

using testing::Fixture;

// A rule broken alone: its name, the change, the words the error must hold.
template <typename O>
struct Rule {
  const char* name;
  std::function<void(O*)> change;
  const char* message;
};

// `run` on `good` passes; on `good` with each rule's change alone, it fails
// with kBadInput and the rule's words.
template <typename O>
void EachRuleFailsAlone(const O& good, const std::vector<Rule<O>>& rules, const std::function<Status(const O&)>& run) {
  ASSERT_TRUE(run(good).ok()) << run(good).message();
  for (const Rule<O>& r : rules) {
    O o = good;
    r.change(&o);
    const Status s = run(o);
    EXPECT_EQ(s.code(), StatusCode::kBadInput) << r.name << ": " << s.message();
    EXPECT_NE(s.message().find(r.message), std::string::npos) << r.name << ": " << s.message();
  }
}

// The frames of a synth result as a loaded sequence of the rig's rest mesh
// (what LoadSequence gives for a sequence file of them).
LoadedSequence SequenceOf(const RigSource& source, const SynthJobResult& synth) {
  const Rig& rig = source.rig();
  std::vector<char> held_out;
  EXPECT_TRUE(HeldOut(synth.manifest, source.asset.get(), "manifest", &held_out).ok());
  LoadedSequence in;
  in.file.frames.path = "frames";
  in.name = "mesh";
  in.rest = rig.mesh;
  const int f_count = static_cast<int>(synth.targets.size());
  in.frames.targets.resize(3 * f_count, rig.mesh.vertex_count());
  for (int pass = 0; pass < 2; ++pass) {
    for (int f = 0; f < f_count; ++f) {
      const bool held = held_out[f] != 0;
      if (held != (pass == 1)) continue;
      Example e;
      e.name = synth.manifest.examples[f].name;
      e.holdout = held;
      e.pose = RestPose(rig.skeleton);
      in.frames.Target(in.frames.size()) = synth.targets[f];
      in.frames.examples.push_back(e);
      in.order.push_back(f);
      in.frames.training += held ? 0 : 1;
    }
  }
  return in;
}

SynthJobResult Synth(const RigSource& rig, int count) {
  SynthJobOptions o;
  o.clip = "0";
  o.count = count;
  SynthJobResult r;
  EXPECT_TRUE(RunSynthJob(rig, rig.path, "", o, &r).ok());
  return r;
}

// Synth's targets are the rig's own LBS at its poses (the known answer), and
// every rule of its options is refused alone, named as the options spell it.
TEST(SynthJob, TheTargetsAreTheRigsLbsAndEachRuleFailsAlone) {
  const RigSource rig = testing::FixtureRig("gltf/RiggedSimple.glb");
  SynthJobOptions good;
  good.clip = "0";
  good.count = 6;
  SynthJobResult r;
  ASSERT_TRUE(RunSynthJob(rig, "rig.glb", "", good, &r).ok());
  ASSERT_EQ(r.targets.size(), 6u);
  ASSERT_EQ(r.poses.size(), 6u);
  double worst = 0;
  for (size_t e = 0; e < r.targets.size(); ++e) {
    Eigen::Matrix3Xd lbs;
    SkinLbs(SkinningMatrices(rig.rig().skeleton, r.poses[e]), rig.rig().weights, rig.rig().mesh.positions, &lbs);
    worst = std::max(worst, (lbs - r.targets[e]).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-12);
  std::vector<char> held;
  ASSERT_TRUE(HeldOut(r.manifest, rig.asset.get(), "manifest", &held).ok());
  EXPECT_EQ(std::count(held.begin(), held.end(), 1), 1);  // every 5th of 6
  EXPECT_EQ(r.manifest.rig_gltf, "rig.glb");
  using O = SynthJobOptions;
  EachRuleFailsAlone<O>(
      good,
      {{"no pose source", [](O* o) { o->clip.clear(); }, "give exactly one of clip, bvh or random"},
       {"two pose sources", [](O* o) { o->random = 3; }, "give exactly one of clip, bvh or random"},
       {"an unknown deformer", [](O* o) { o->deform = "squash"; }, "deform must be lbs, dqs"},
       {"negative noise", [](O* o) { o->noise = -1e-3; }, "noise must be >= 0"},
       {"no examples", [](O* o) { o->count = 0; }, "count must be 1 to 100000"},
       {"more examples than the limit", [](O* o) { o->count = kMaxSynthExamples + 1; }, "count must be 1 to 100000"},
       {"a negative holdout", [](O* o) { o->holdout_every = -1; }, "holdout_every must be 0 to 100000"},
       {"BVH without frames",
        [](O* o) {
          o->clip.clear();
          o->bvh = "walk.bvh";
        },
        "bvh needs frames"},
       {"holdout clips without a clip",
        [](O* o) {
          o->clip.clear();
          o->random = 4;
          o->holdout_clips = {"1"};
        },
        "holdout_clips goes with clip"},
       {"a zero turn", [](O* o) { o->max_angle = 0; }, "max_angle must be > 0"},
       {"a negative still angle", [](O* o) { o->still_angle = -1; }, "still_angle must be >= 0"},
       {"still joints without random poses", [](O* o) { o->still_joints = {"node3"}; }, "still_joints goes with random"},
       {"a clip the rig does not have", [](O* o) { o->clip = "Swim"; }, "RiggedSimple.glb: no animation 'Swim'"}},
      [&](const O& o) {
        SynthJobResult x;
        return RunSynthJob(rig, "rig.glb", "", o, &x);
      });
  RigSource none = rig;
  none.skinned_mesh = 3;
  EXPECT_NE(RunSynthJob(none, "rig.glb", "", good, &r).message().find("RiggedSimple.glb: no skinned mesh 3 (it has 1)"),
            std::string::npos);
}

// RiggedSimple's clip made by LBS with its two bones: two bones play it back
// (the LBS model is exact), and every rule of the job is refused alone.
TEST(DecomposeJob, TwoBonesPlayATwoBoneLbsSequenceAndEachRuleFailsAlone) {
  const RigSource rig = testing::FixtureRig("gltf/RiggedSimple.glb");
  const SynthJobResult synth = Synth(rig, 10);
  const LoadedSequence in = SequenceOf(rig, synth);
  DecomposeJobOptions good;
  good.solve.bones = 2;
  good.solve.max_iterations = 100;
  DecomposeJobResult r;
  ASSERT_TRUE(RunDecomposeJob(in, good, &r).ok()) << r.message;
  const double diag = BoundingBoxDiagonal(rig.rig().mesh.positions);
  EXPECT_EQ(r.bones, 2);
  EXPECT_EQ(r.bones_rule, "given");
  // The file as read back plays the held-out frames (their transforms solved
  // with the weights fixed) within 1e-4 of the diagonal: the sequence has an
  // exact two-bone answer (measured: 5.7e-6 of the diagonal held out; 2e-6 on
  // a bending cylinder in the user guide, section 9).
  ASSERT_TRUE(r.metrics.lbs.holdout.examples > 0);
  EXPECT_LT(r.metrics.lbs.holdout.rmse, 1e-4 * diag);
  EXPECT_LT(r.metrics.lbs.training.rmse, 1e-4 * diag);
  using O = DecomposeJobOptions;
  EachRuleFailsAlone<O>(
      good,
      {{"no bones", [](O* o) { o->solve.bones = 0; }, "bones is 0; it must be 1 to 256"},
       {"more bones than vertices", [&](O* o) { o->solve.bones = 256; }, "256 bones for"},
       {"K of 9", [](O* o) { o->solve.max_influences = 9; }, "max_influences (K) is 9"},
       {"no iterations", [](O* o) { o->solve.max_iterations = 0; }, "max_iterations is 0"},
       {"a negative tolerance", [](O* o) { o->solve.tolerance = -1; }, "tolerance is -1"},
       {"a negative smoothness", [](O* o) { o->solve.smoothness = -1; }, "smoothness is -1"},
       {"the solve's own threads", [](O* o) { o->solve.threads = 2; }, "the solve's threads and progress are the job's"},
       {"an empty grid with auto",
        [](O* o) {
          o->choose_bones = true;
          o->bone_grid.clear();
        },
        "the bone grid is empty"},
       {"a grid out of order",
        [](O* o) {
          o->choose_bones = true;
          o->bone_grid = {4, 2};
        },
        "the bone grid must be ascending"},
       {"a bone gain above 1", [](O* o) { o->bone_gain = 2; }, "bone_gain is 2"},
       {"no vertex-frames", [](O* o) { o->max_vertex_frames = 0; }, "max_vertex_frames is 0"}},
      [&](const O& o) {
        DecomposeJobResult x;
        return RunDecomposeJob(in, o, &x);
      });
  // The input's own rules, each alone.
  LoadedSequence all_held = in;
  for (Example& e : all_held.frames.examples) e.holdout = true;
  all_held.frames.training = 0;
  EXPECT_NE(RunDecomposeJob(all_held, good, &r).message().find("no training frame"), std::string::npos);
  LoadedSequence not_finite = in;
  not_finite.frames.targets(4, 7) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(RunDecomposeJob(not_finite, good, &r).message().find("a position is not finite"), std::string::npos);
  LoadedSequence short_rest = in;
  short_rest.rest.positions.conservativeResize(3, 10);
  short_rest.rest.triangles.resize(3, 0);
  EXPECT_EQ(RunDecomposeJob(short_rest, good, &r).code(), StatusCode::kBadInput);
}

// The same sequence on RiggedSimple's own skeleton: the poses are solved
// back (the frames are the rig's LBS at its clip's poses) and the rules of
// the skeleton form are refused alone.
TEST(DecomposeRigJob, TheRigsOwnPosesAreSolvedBackAndEachRuleFailsAlone) {
  const RigSource rig = testing::FixtureRig("gltf/RiggedSimple.glb");
  const SynthJobResult synth = Synth(rig, 10);
  const LoadedSequence in = SequenceOf(rig, synth);
  DecomposeRigJobOptions good;
  good.fit.choose_smoothness = false;
  good.fit.choose_prior_strength = false;
  DecomposeRigJobResult r;
  ASSERT_TRUE(RunDecomposeRigJob(in, rig, good, &r).ok()) << r.message;
  const double diag = BoundingBoxDiagonal(rig.rig().mesh.positions);
  ASSERT_FALSE(r.poses.training_rmse.empty());
  // Exact up to the solve's tolerance and the file's float32 (measured 8e-11
  // and 1.3e-10 of the diagonal).
  EXPECT_LT(r.poses.training_rmse.back(), 1e-6 * diag);
  EXPECT_LT(r.fit.metrics.lbs.holdout.rmse, 1e-6 * diag);
  using O = DecomposeRigJobOptions;
  EachRuleFailsAlone<O>(
      good,
      {{"free helpers beyond the limit", [](O* o) { o->free_helpers = kMaxHelpers + 1; }, "free_helpers is 257"},
       {"negative threads", [](O* o) { o->threads = -1; }, "threads is -1"},
       {"K of 0", [](O* o) { o->fit.weights.max_influences = 0; }, "max_influences"},
       {"no vertex-frames", [](O* o) { o->max_vertex_frames = 0; }, "max_vertex_frames is 0"}},
      [&](const O& o) {
        DecomposeRigJobResult x;
        return RunDecomposeRigJob(in, rig, o, &x);
      });
  RigSource none = rig;
  none.skinned_mesh = -1;
  EXPECT_NE(RunDecomposeRigJob(in, none, good, &r).message().find("RiggedSimple.glb: no skinned mesh -1"),
            std::string::npos);
  const RigSource cesium = testing::FixtureRig("gltf/CesiumMan.glb");
  EXPECT_NE(RunDecomposeRigJob(in, cesium, good, &r).message().find("the rig gltf/CesiumMan.glb 3273"),
            std::string::npos)
      << r.message;
}

// bind's weights are a partition of unity with at most K influences on
// every vertex, written into the rig's asset; each rule fails alone.
TEST(BindJob, WeightsSumToOneWithinKAndEachRuleFailsAlone) {
  const RigSource rig = testing::FixtureRig("gltf/CesiumMan.glb");
  BindJobOptions good;
  good.bind.max_influences = 3;
  BindJobResult r;
  ASSERT_TRUE(RunBindJob(rig, good, &r).ok());
  const SkinWeights& w = r.weights;
  ASSERT_EQ(w.vertex_count(), rig.rig().mesh.vertex_count());
  double worst = 0;
  int most = 0;
  for (int v = 0; v < w.vertex_count(); ++v) {
    int used = 0;
    for (int k = 0; k < w.weights.rows(); ++k) used += w.weights(k, v) > 0 ? 1 : 0;
    most = std::max(most, used);
    worst = std::max(worst, std::abs(w.weights.col(v).sum() - 1));
    EXPECT_GE(w.weights.col(v).minCoeff(), 0) << v;
  }
  EXPECT_LT(worst, 1e-6);
  EXPECT_EQ(most, 3);
  EXPECT_EQ(r.asset.skinned_meshes[rig.skinned_mesh].rig.weights.joints, w.joints);
  EXPECT_FALSE(r.gltf.empty());
  using O = BindJobOptions;
  EachRuleFailsAlone<O>(good,
                        {{"K of 0", [](O* o) { o->bind.max_influences = 0; }, "max_influences must be 1 to 8, got 0"},
                         {"K of 9", [](O* o) { o->bind.max_influences = 9; }, "max_influences must be 1 to 8, got 9"},
                         {"no heat", [](O* o) { o->bind.heat = 0; }, "heat must be > 0, got 0"},
                         {"a weld beyond 1%", [](O* o) { o->bind.weld_tolerance = 0.02; }, "weld_tolerance must be"}},
                        [&](const O& o) {
                          BindJobResult x;
                          return RunBindJob(rig, o, &x);
                        });
  RigSource none = rig;
  none.skinned_mesh = 2;
  EXPECT_NE(RunBindJob(none, good, &r).message().find("gltf/CesiumMan.glb: no skinned mesh 2 (it has 1)"),
            std::string::npos);
}

// The tables of synth, bind and eval: their integer ranges are what the
// library accepts (each end passes IsValid, one past it fails it alone), and
// their defaults round trip (synth's with a pose source, which it needs).
TEST(JobOptionTables, RangesAreTheLibrarysAndDefaultsRoundTrip) {
  // seed is a uint64 (its range, the integers a double holds exactly);
  // random's validity depends on the other pose sources (one of three).
  // count, holdout_every, on a clip:
  EXPECT_EQ(testing::CheckIntegerRanges<SynthJobOptions>(SynthOptionTable(), {"seed", "random"},
                                                         [](SynthJobOptions* o) { o->clip = "0"; }),
            2 * 2);
  EXPECT_EQ(testing::CheckIntegerRanges<BindJobOptions>(BindOptionTable(), {}), 2 * 1);  // max_influences
  for (const auto& o : BindOptionTable().options()) EXPECT_FALSE(o.Default().empty()) << o.name;
  testing::CheckDefaultsRoundTrip(BindOptionTable());
  EXPECT_EQ(SynthOptionTable().Find("count")->Default(), "20");
  EXPECT_EQ(SynthOptionTable().Find("max_angle")->Default(), "45");
  EXPECT_EQ(SynthOptionTable().Find("holdout_every")->Default(), "5");
  EXPECT_EQ(BindOptionTable().Find("heat")->Accepts(), "a number > 0");
  // docs/user_guide.md lists synth's table as it is.
  std::ifstream in(std::string(SKINFIT_SOURCE_DIR) + "/docs/user_guide.md");
  std::stringstream doc;
  doc << in.rdbuf();
  const std::string text = doc.str(), begin = "<!-- synth-options:begin -->\n", end = "<!-- synth-options:end -->";
  const size_t b = text.find(begin), e = text.find(end);
  ASSERT_TRUE(b != std::string::npos && e != std::string::npos);
  EXPECT_EQ(text.substr(b + begin.size(), e - b - begin.size()), SynthOptionTable().Markdown())
      << "docs/user_guide.md's synth option table is out of date; between the markers it should read:\n"
      << SynthOptionTable().Markdown();
}

// rig's table: bind's options after its own, defaults that read back, the
// user guide's list as it is.
TEST(RigJobTest, OptionTableAndTheUserGuidesList) {
  const auto& table = RigOptionTable();
  EXPECT_EQ(table.Names(), (std::vector<std::string>{"up", "front", "weld_tolerance", "template_up", "template_front",
                                                     "max_influences", "heat", "weights_format"}));
  EXPECT_EQ(testing::CheckIntegerRanges<RigJobOptions>(table, {}), 2 * 1);  // max_influences
  testing::CheckDefaultsRoundTrip(table);
  EXPECT_EQ(table.Find("up")->Accepts(), "auto, +x, -x, +y, -y, +z or -z");
  RigJobOptions o;
  std::string error;
  o.embed.up = "+y";
  o.embed.front = "-y";
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_EQ(error, "up and front must be different axes");
  std::ifstream in(std::string(SKINFIT_SOURCE_DIR) + "/docs/user_guide.md");
  std::stringstream doc;
  doc << in.rdbuf();
  const std::string text = doc.str(), begin = "<!-- rig-options:begin -->\n", end = "<!-- rig-options:end -->";
  const size_t b = text.find(begin), e = text.find(end);
  ASSERT_TRUE(b != std::string::npos && e != std::string::npos);
  EXPECT_EQ(text.substr(b + begin.size(), e - b - begin.size()), table.Markdown())
      << "docs/user_guide.md's rig option table is out of date; between the markers it should read:\n"
      << table.Markdown();
}

}  // namespace
}  // namespace skinfit
