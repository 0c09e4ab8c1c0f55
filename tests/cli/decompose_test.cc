// `skinfit decompose` end to end: sequences made by LBS and DQS from
// CesiumMan and Fox (targets written by `skinfit synth`), the written glTF
// played by three.js as an independent scorer, the bone count chosen on
// held-out frames, thread independence, .npy frames with an OBJ rest, and
// the catalogue rows of bad sequences (docs/bad_inputs.md 94-104, 112-114,
// 117, 118, 122); --skeleton, a skeleton from the sequence alone.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "io/gltf_reader.h"
#include "io/input_files.h"
#include "io/npy.h"
#include "io/obj_io.h"
#include "io/reference_json.h"
#include "model/lbs.h"
#include "model/mesh.h"
#include "model/pose.h"
#include "solver/skeleton_extract.h"
#include "tests/cli/bad_input.h"
#include "tests/cli/cli_fixture.h"
#include "tests/solver/joint_match.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

using testing::Fixture;

// A sequence file from a `skinfit synth` set in `set`: the rig's file is the
// rest, its examples (in order) the frames; `extra` is merged in.
std::string SequenceFromSynth(const std::string& set, const std::string& rest, nlohmann::json extra) {
  std::string text;
  EXPECT_TRUE(ReadFileToString(set + "/manifest.json", &text).ok());
  const nlohmann::json m = nlohmann::json::parse(text);
  nlohmann::json q = {{"skinfit_sequence", 1}, {"rest", rest}, {"fps", 24}, {"frames", nlohmann::json::array()}};
  for (const auto& e : m["examples"]) q["frames"].push_back({{"name", e["name"]}, {"target", e["target"]}});
  q.update(extra);
  const std::string path = set + "/sequence.json";
  std::ofstream(path) << q.dump(1);
  return path;
}

class DecomposeCliTest : public CliTest {
 protected:
  nlohmann::json Report(const std::string& name) {
    std::string text;
    EXPECT_TRUE(ReadFileToString(Path(name), &text).ok()) << name;
    return nlohmann::json::parse(text);
  }
  // three.js playing `glb`'s animation "decomposed" at every frame's time
  // (i / 24 s) against the frame's target, as far as the report says: the
  // largest difference of per-frame RMS errors, over the diagonal.
  double ThreeVersusReport(const std::string& glb, const std::string& seq, const nlohmann::json& r, int count) {
    std::string times;
    for (int i = 0; i < count; ++i) times += (i ? "," : "") + std::to_string(i / 24.0);
    std::string out;
    EXPECT_EQ(testing::RunThreeSkin("'" + glb + "' --clip decomposed --times " + times + " --out '" +
                                        Path("three.json") + "'",
                                    &out),
              0)
        << out;
    std::string text;
    EXPECT_TRUE(ReadFileToString(Path("three.json"), &text).ok());
    std::vector<PosedSample> three;
    EXPECT_TRUE(ParseSkinSamplesJson(text, "three", &three).ok());
    if (static_cast<int>(three.size()) != count) return 1;
    std::map<std::string, double> reported;
    for (const char* set : {"training", "holdout"}) {
      for (const auto& e : r["fitted"][set]["per_example"]) reported[e["name"].get<std::string>()] = e["rmse"];
    }
    const double diag = BoundingBoxDiagonal(three[0].meshes[0].positions);
    double worst = 0;
    EXPECT_TRUE(ReadFileToString(seq, &text).ok());
    const nlohmann::json frames = nlohmann::json::parse(text)["frames"];
    for (int i = 0; i < count; ++i) {
      const std::string name = frames[i]["name"];
      Mesh target;
      EXPECT_TRUE(ReadObj(Path("set/") + frames[i]["target"].get<std::string>(), &target, nullptr).ok()) << name;
      const Eigen::Matrix3Xd& p = three[i].meshes[0].positions;
      if (p.cols() != target.positions.cols() || !reported.count(name)) return 1;
      const double rmse = std::sqrt((p - target.positions).squaredNorm() / p.cols());
      worst = std::max(worst, std::abs(rmse - reported[name]) / diag);
    }
    return worst;
  }
  // synth (LBS unless `deform`) of `clip` at `count` times, as a sequence
  // with every 5th frame held out.
  std::string Sequence(const std::string& rig, const std::string& clip, int count, const std::string& deform = "lbs") {
    EXPECT_EQ(Run("synth -q --rig " + Fixture(rig) + " --clip " + clip + " --count " + std::to_string(count) +
                  " --deform " + deform + " --holdout-every 0 --out " + Path("set")),
              0)
        << out_;
    return SequenceFromSynth(Path("set"), Fixture(rig), {{"holdout", {{"every", 5}}}});
  }
};

// LBS-made sequences of CesiumMan (19 joints) and Fox (24), decomposed into
// as many bones: the errors are the solver's (tests/solver/decompose_test.cc
// says why they are not 0); the file plays as the report says: three.js,
// sampling its animation "decomposed" at i / 24 s, is as far from each
// frame's target as the report's per-frame RMS error (to 1e-6 of the
// diagonal: float32).
TEST_F(DecomposeCliTest, LbsMadeSequencesAndThreeJsPlaysTheResult) {
  struct Case {
    const char* rig;
    const char* clip;
    int bones;
    double bound;  // held-out erms
  };
  for (const Case& c : {Case{"gltf/CesiumMan.glb", "0", 19, 0.35}, Case{"gltf/Fox.glb", "Walk", 24, 0.5}}) {
    std::string ignored;
    testing::RunCommand("rm -rf '" + Path("set") + "'", &ignored);
    const std::string seq = Sequence(c.rig, c.clip, 40);
    ASSERT_EQ(Run("decompose -q " + seq + " --bones " + std::to_string(c.bones) + " --out " + Path("d.glb") +
                  " --report " + Path("d.json") + " --html " + Path("d.html")),
              0)
        << out_;
    const nlohmann::json r = Report("d.json");
    EXPECT_EQ(r["command"], "decompose");
    EXPECT_EQ(r["summary"]["bones"], c.bones);
    EXPECT_EQ(r["summary"]["training_frames"], 32);
    EXPECT_EQ(r["summary"]["holdout_frames"], 8);
    const double held = r["fitted"]["holdout"]["erms"].get<double>();
    RecordProperty(std::string(c.rig) + "_holdout_erms", testing::Sci(held));
    EXPECT_LT(held, c.bound) << c.rig;
    EXPECT_LT(r["fitted"]["training"]["erms"].get<double>(), c.bound) << c.rig;
    EXPECT_TRUE(Exists(Path("d.html")));
    // The file: N joints under one root, one animation "decomposed" with 40 keys.
    GltfAsset asset;
    ASSERT_TRUE(ReadGltf(Path("d.glb"), &asset, nullptr).ok());
    ASSERT_EQ(asset.skinned_meshes.size(), 1u);
    const Skeleton& sk = asset.skinned_meshes[0].rig.skeleton;
    EXPECT_EQ(sk.size(), c.bones + 1);
    for (int j = 1; j < sk.size(); ++j) EXPECT_EQ(sk.parents[j], 0);
    ASSERT_EQ(asset.clips.size(), 1u);
    EXPECT_EQ(asset.clips[0].name, "decomposed");
    EXPECT_EQ(asset.clips[0].max_keys, 40);
    EXPECT_NEAR(asset.clips[0].end, 39 / 24.0, 1e-6);
    if (testing::HaveGltfValidator()) {
      std::string out;
      EXPECT_EQ(testing::ValidateGltf({Path("d.glb")}, &out), 0) << out;
    }
    if (!testing::HaveThree()) continue;
    const double worst = ThreeVersusReport(Path("d.glb"), seq, r, 40);
    RecordProperty(std::string(c.rig) + "_three_vs_report", testing::Sci(worst));
    EXPECT_LT(worst, 1e-6) << c.rig;
  }
  SKINFIT_SKIP_UNLESS(testing::HaveThree(), "three.js not installed: the decomposed glTF was not played by three.js");
}

// The skeleton given (--rig): CesiumMan's LBS-made sequence posed on its
// own skeleton, bone lengths kept (its clip also moves joints along their
// bones by up to 3 mm, which fixed lengths cannot follow: not 0), then fit's
// weights; three.js plays the solved animation "decomposed" of the fitted
// file as the report scores it. Two free helper bones on top lower the
// error further.
TEST_F(DecomposeCliTest, OnTheRigsSkeletonAndWithFreeHelpers) {
  const std::string seq = Sequence("gltf/CesiumMan.glb", "0", 40);
  const std::string rig = " --rig " + Fixture("gltf/CesiumMan.glb");
  ASSERT_EQ(Run("decompose -q " + seq + rig + " --out " + Path("d.glb") + " --report " + Path("d.json")), 0) << out_;
  const nlohmann::json r = Report("d.json");
  EXPECT_EQ(r["command"], "decompose");
  const double held = r["fitted"]["holdout"]["erms"].get<double>();
  RecordProperty("rig_holdout_erms", testing::Sci(held));
  EXPECT_LT(held, 0.08);
  EXPECT_LT(r["skeleton_poses"]["training_rmse"].back().get<double>(), 3e-4 * 1.914);
  GltfAsset asset;
  ASSERT_TRUE(ReadGltf(Path("d.glb"), &asset, nullptr).ok());
  EXPECT_GE(asset.FindClip("decomposed"), 0) << asset.ClipList();
  ASSERT_EQ(Run("decompose -q " + seq + rig + " --bones 2 --out " + Path("h.glb") + " --report " + Path("h.json")),
            0)
      << out_;
  const nlohmann::json h = Report("h.json");
  EXPECT_EQ(h["free_helpers"], 2);
  EXPECT_LE(h["fitted"]["holdout"]["erms"].get<double>(), held);
  RecordProperty("rig_free_helpers_holdout_erms", testing::Sci(h["fitted"]["holdout"]["erms"].get<double>()));
  SKINFIT_SKIP_UNLESS(testing::HaveThree(), "three.js not installed: the decomposed glTF was not played by three.js");
  const double worst = ThreeVersusReport(Path("d.glb"), seq, r, 40);
  RecordProperty("rig_three_vs_report", testing::Sci(worst));
  EXPECT_LT(worst, 1e-6);
}

// --skeleton on an LBS-made sequence of RiggedFigure (19 joints, 370
// vertices): a hierarchy of 19 joints (not one root over free bones), the
// clip "decomposed" keyed as joint rotations with the root's translation
// alone, the held-out error near exact as the flat decomposition's it was
// made from, the joints against the asset's
// own (which the command never sees), and three.js playing the file as the
// report says. (The CesiumMan and Fox sequences' joints are measured in
// tests/solver/decompose_test.cc.)
TEST_F(DecomposeCliTest, SkeletonFromTheSequenceAlone) {
  const std::string seq = Sequence("gltf/RiggedFigure.glb", "0", 40);
  ASSERT_EQ(Run("decompose -q " + seq + " --skeleton --bones 19 --out " + Path("d.glb") + " --report " +
                Path("d.json")),
            0)
      << out_;
  const nlohmann::json r = Report("d.json");
  EXPECT_EQ(r["command"], "decompose");
  const double held = r["fitted"]["holdout"]["erms"].get<double>(), flat = r["flat"]["holdout_erms"].get<double>();
  RecordProperty("skeleton_holdout_erms", testing::Sci(held));
  RecordProperty("flat_holdout_erms", testing::Sci(flat));
  // Both near exact (erms 0.01 is 1e-5 of the diagonal): measured 0.0093
  // and 0.0039.
  EXPECT_LT(held, 0.015);
  EXPECT_LT(flat, 0.006);
  const nlohmann::json& joints = r["skeleton"]["joints"];
  ASSERT_EQ(joints.size(), 19u);
  EXPECT_TRUE(joints[0]["parent"].is_null());
  for (size_t j = 1; j < joints.size(); ++j) {
    EXPECT_TRUE(joints[j]["parent"].is_string()) << j;
    EXPECT_LT(joints[j]["pivot_disagreement_relative"].get<double>(), 0.02) << j;
  }
  EXPECT_EQ(r["skeleton"]["joint_rounds"].size(), 6u);
  GltfAsset asset;
  ASSERT_TRUE(ReadGltf(Path("d.glb"), &asset, nullptr).ok());
  ASSERT_EQ(asset.skinned_meshes.size(), 1u);
  const Skeleton& sk = asset.skinned_meshes[0].rig.skeleton;
  ASSERT_EQ(sk.size(), 19);
  const int depth = DeformingDepth(sk);
  EXPECT_EQ(depth, r["skeleton"]["depth"].get<int>());
  EXPECT_GE(depth, 4);
  // The clip: every joint's rotation, the root's translation, no other.
  const int clip = asset.FindClip("decomposed");
  ASSERT_GE(clip, 0) << asset.ClipList();
  int rotations = 0, translations = 0;
  for (const Channel& c : asset.skinned_meshes[0].clips[clip].channels) {
    if (c.path == ChannelPath::kRotation) ++rotations;
    if (c.path == ChannelPath::kTranslation) {
      ++translations;
      EXPECT_EQ(c.joint, 0);
    }
  }
  EXPECT_EQ(rotations, 19);
  EXPECT_EQ(translations, 1);
  // The joints against RiggedFigure's own.
  GltfAsset truth;
  ASSERT_TRUE(ReadGltf(Fixture("gltf/RiggedFigure.glb"), &truth, nullptr).ok());
  const Rig& true_rig = truth.skinned_meshes[0].rig;
  const JointMatch m = MatchJoints(true_rig, RestJointPositions(true_rig.skeleton), RestJointPositions(sk),
                                   asset.skinned_meshes[0].rig.mesh.BoundingBoxDiagonal());
  const int heavy = m.heavy, near = m.near;
  RecordProperty("joints_near", near);
  RecordProperty("joints_heavy", heavy);
  // The clip moves only the arms and the head (the legs keep still; the
  // elbows do not bend): the shoulders and the neck are the joints its
  // motion shows, and they are found (measured 3 of 19).
  EXPECT_GE(near, 3);
  if (testing::HaveGltfValidator()) {
    std::string out;
    EXPECT_EQ(testing::ValidateGltf({Path("d.glb")}, &out), 0) << out;
  }
  SKINFIT_SKIP_UNLESS(testing::HaveThree(), "three.js not installed: the skeleton's glTF was not played by three.js");
  const double worst = ThreeVersusReport(Path("d.glb"), seq, r, 40);
  RecordProperty("three_vs_report", testing::Sci(worst));
  EXPECT_LT(worst, 1e-6);
}

// A DQS-made sequence (LBS cannot reproduce it): with --bones auto the
// bones double while the held-out error falls by 10%; the curve falls, the
// chosen count is where it stopped, and the held-out error is far below one
// bone's.
TEST_F(DecomposeCliTest, BonesAutoChoosesTheCountOnHeldOutFrames) {
  const std::string seq = Sequence("gltf/CesiumMan.glb", "0", 30, "dqs");
  ASSERT_EQ(Run("decompose -q " + seq + " --bones auto --max-bones 64 --out " + Path("d.glb") + " --report " +
                Path("d.json")),
            0)
      << out_;
  const nlohmann::json r = Report("d.json");
  const nlohmann::json& curve = r["bone_curve"];
  ASSERT_GE(curve.size(), 3u) << curve.dump();
  int chosen = -1;
  for (size_t i = 0; i + 1 < curve.size(); ++i) {
    EXPECT_EQ(curve[i + 1]["bones"].get<int>(), 2 * curve[i]["bones"].get<int>());
  }
  for (size_t i = 1; i < curve.size(); ++i) {
    const double before = curve[i - 1]["holdout_rmse"].get<double>(), now = curve[i]["holdout_rmse"].get<double>();
    if (now < 0.9 * before) {
      chosen = curve[i]["bones"].get<int>();
    } else {
      EXPECT_EQ(i + 1, curve.size()) << "the choice went on after a step that gained less than 10%";
      break;
    }
  }
  EXPECT_EQ(r["summary"]["bones"].get<int>(), chosen) << curve.dump();
  EXPECT_EQ(r["summary"]["bones_rule"], "validation");
  EXPECT_LT(curve.back()["holdout_rmse"].get<double>(), 0.1 * curve[0]["holdout_rmse"].get<double>());
  RecordProperty("bone_curve", curve.dump());
}

// RiggedSimple's clip sampled at 6 times, the 6th back at the start: the
// frame --bones auto holds out (every 5th) is played exactly by one bone,
// so the training error chooses the count (and the report says so), not a
// held-out error that is 0 for every count.
TEST_F(DecomposeCliTest, BonesAutoWhenOneBonePlaysTheHeldOutFrame) {
  ASSERT_EQ(Run("synth -q --rig " + Fixture("gltf/RiggedSimple.glb") + " --clip 0 --count 5 --holdout-every 0 --out " +
                Path("set")),
            0)
      << out_;
  const std::string seq = SequenceFromSynth(Path("set"), Fixture("gltf/RiggedSimple.glb"), nlohmann::json::object());
  ASSERT_EQ(Run("decompose -q " + seq + " --bones auto --max-bones 4 --out " + Path("d.glb") + " --report " +
                Path("d.json")),
            0)
      << out_;
  const nlohmann::json r = Report("d.json");
  ASSERT_EQ(r["bone_curve"][0]["holdout_rmse"].get<double>(), 0.0) << r["bone_curve"].dump();
  EXPECT_EQ(r["summary"]["bones_rule"].get<std::string>().rfind("training error", 0), 0u);
  EXPECT_GE(r["summary"]["bones"].get<int>(), 2);
}

TEST_F(DecomposeCliTest, ThreadCountDoesNotChangeTheOutput) {
  const std::string seq = Sequence("gltf/Fox.glb", "Survey", 20);
  for (const char* t : {"1", "2"}) {
    ASSERT_EQ(Run("decompose -q " + seq + " --bones 12 --threads " + t + " --out " + Path(std::string(t) + ".glb")),
              0)
        << out_;
  }
  std::string a, b;
  ASSERT_TRUE(ReadFileToString(Path("1.glb"), &a).ok());
  ASSERT_TRUE(ReadFileToString(Path("2.glb"), &b).ok());
  EXPECT_TRUE(a == b) << "outputs differ";
}

// The report's termination says why the solve stopped: "success" when the
// error stopped falling (with --restarts 1, after one restart: the count was
// once never kept, and the solve ran to its cap), "iteration limit" when the
// cap stopped it first (still exit 0, and said on stdout).
TEST_F(DecomposeCliTest, TheTerminationSaysWhyTheSolveStopped) {
  const std::string seq = Sequence("gltf/Fox.glb", "Survey", 20);
  ASSERT_EQ(Run("decompose -q " + seq + " --bones 8 --max-iterations 3 --out " + Path("c.glb") + " --report " +
                Path("c.json")),
            0)
      << out_;
  nlohmann::json r = Report("c.json");
  EXPECT_EQ(r["summary"]["termination"].get<std::string>(), "iteration limit");
  EXPECT_EQ(r["summary"]["iterations"].get<int>(), 3);
  EXPECT_NE(out_.find("3 iterations (the iteration limit: still improving)"), std::string::npos) << out_;
  ASSERT_EQ(Run("decompose -q " + seq + " --bones 8 --max-iterations 200 --restarts 1 --out " + Path("d.glb") +
                " --report " + Path("d.json")),
            0)
      << out_;
  r = Report("d.json");
  EXPECT_EQ(r["summary"]["termination"].get<std::string>(), "success");
  EXPECT_LT(r["summary"]["iterations"].get<int>(), 200);
  std::printf("Fox Survey, 8 bones, --restarts 1: converged in %d iterations\n", r["summary"]["iterations"].get<int>());
}

// Frames as one stacked .npy (target_index), the rest as an OBJ: the same
// decomposition as from the OBJ frames and the glTF rest (the OBJ targets
// hold 9 digits, the .npy float64: to 1e-6 of the error).
TEST_F(DecomposeCliTest, NpyFramesAndAnObjRest) {
  const std::string seq = Sequence("gltf/CesiumMan.glb", "0", 20);
  ASSERT_EQ(Run("decompose -q " + seq + " --bones 8 --out " + Path("a.glb") + " --report " + Path("a.json")), 0)
      << out_;
  GltfAsset asset;
  ASSERT_TRUE(ReadGltf(Fixture("gltf/CesiumMan.glb"), &asset, nullptr).ok());
  const Rig& rig = asset.skinned_meshes[0].rig;
  Eigen::Matrix3Xd rest;
  SkinLbs(SkinningMatrices(rig.skeleton, rig.CompletePose(RestPose(rig.skeleton))), rig.weights, rig.mesh.positions,
          &rest);
  ASSERT_TRUE(WriteObj(Path("rest.obj"), rest, Eigen::Matrix3Xd(3, 0), rig.mesh.triangles).ok());
  std::vector<Eigen::Matrix3Xd> frames;
  nlohmann::json q = {{"skinfit_sequence", 1}, {"rest", "rest.obj"}, {"holdout", {{"every", 5}}}};
  for (int i = 0; i < 20; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "clip0_%03d", i);
    Mesh m;
    ASSERT_TRUE(ReadObj(Path("set/targets/") + name + ".obj", &m, nullptr).ok());
    frames.push_back(m.positions);
    q["frames"].push_back({{"name", name}, {"target", "frames.npy"}, {"target_index", i}});
  }
  std::ofstream(Path("frames.npy"), std::ios::binary) << FormatNpy(frames, false, true);
  std::ofstream(Path("npy.json")) << q.dump();
  ASSERT_EQ(Run("decompose -q " + Path("npy.json") + " --bones 8 --out " + Path("b.glb") + " --report " +
                Path("b.json")),
            0)
      << out_;
  const double a = Report("a.json")["fitted"]["holdout"]["erms"].get<double>();
  const double b = Report("b.json")["fitted"]["holdout"]["erms"].get<double>();
  EXPECT_NEAR(a, b, 1e-3 * a);
}

// A small sequence (RiggedSimple, 6 frames) as rows edit it.
std::string SmallSequence(CliTest* t, const std::function<std::string(const std::string&)>& path,
                          nlohmann::json extra = nlohmann::json::object()) {
  t->Run("synth -q --rig " + Fixture("gltf/RiggedSimple.glb") + " --clip 0 --count 6 --out " + path("set"));
  return SequenceFromSynth(path("set"), Fixture("gltf/RiggedSimple.glb"), extra);
}

std::string Decompose(const std::string& seq, const std::function<std::string(const std::string&)>& path,
                      const std::string& flags = "--bones 2") {
  return "decompose '" + seq + "' " + flags + " --out '" + path("out.glb") + "' --report '" + path("report.json") +
         "'";
}

INSTANTIATE_TEST_SUITE_P(
    Decompose, BadInputTest,
    ::testing::Values(
        Row{"a sequence of another version",
            [](CliTest* t, auto path) { return Decompose(SmallSequence(t, path, {{"skinfit_sequence", 2}}), path); },
            2, "set/sequence.json: field 'skinfit_sequence' is 2; this skinfit reads version 1"},
        Row{"a sequence field misspelled",
            [](CliTest* t, auto path) { return Decompose(SmallSequence(t, path, {{"holdout_evry", 5}}), path); }, 2,
            "set/sequence.json: unknown field 'holdout_evry'"},
        Row{"a sequence holding out clips",
            [](CliTest* t, auto path) {
              return Decompose(SmallSequence(t, path, {{"holdout", {{"clips", {"0"}}}}}), path);
            },
            2, "set/sequence.json: holdout: a sequence has no clips"},
        Row{"a frame with a pose",
            [](CliTest* t, auto path) {
              const std::string seq = SmallSequence(t, path);
              nlohmann::json q = nlohmann::json::parse(Read(seq));
              q["frames"][2]["time"] = 0.5;
              std::ofstream(seq) << q.dump();
              return Decompose(seq, path);
            },
            2, "set/sequence.json: frames\\[2\\] 'clip0_002': unknown field 'time'"},
        Row{"a frame target of another vertex count",
            [](CliTest* t, auto path) {
              const std::string seq = SmallSequence(t, path);
              std::ofstream(path("set/targets/clip0_003.obj")) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
              return Decompose(seq, path);
            },
            2, "set/sequence.json: frame 'clip0_003': target .*clip0_003.obj has 3 vertices, the rig has"},
        Row{"a frame target that does not exist",
            [](CliTest* t, auto path) {
              const std::string seq = SmallSequence(t, path);
              std::remove(path("set/targets/clip0_004.obj").c_str());
              return Decompose(seq, path);
            },
            2, "frame 'clip0_004'.*clip0_004.obj"},
        Row{"--bones that is not a count",
            [](CliTest* t, auto path) { return Decompose(SmallSequence(t, path), path, "--bones many"); }, 1,
            "--bones must be auto or a count from 1 to 256, got 'many'"},
        Row{"more bones than vertices",
            [](CliTest* t, auto path) { return Decompose(SmallSequence(t, path), path, "--bones 200"); }, 2,
            "set/sequence.json: decomposition: 200 bones for 96 vertices"},
        Row{"--bones auto on two frames",
            [](CliTest* t, auto path) {
              const std::string seq = SmallSequence(t, path);
              nlohmann::json q = nlohmann::json::parse(Read(seq));
              // A copy first: assigning elements of q["frames"] to it in place leaks (nlohmann aliasing).
              const nlohmann::json two = nlohmann::json::array({q["frames"][0], q["frames"][1]});
              q["frames"] = two;
              std::ofstream(seq) << q.dump();
              return Decompose(seq, path, "--bones auto");
            },
            2, "--bones auto: the sequence has 2 frames; choosing the bone count needs at least 3"},
        Row{"a rest .npy holding several arrays",
            [](CliTest* t, auto path) {
              std::ofstream(path("rest.npy"), std::ios::binary)
                  << FormatNpy({Eigen::Matrix3Xd::Zero(3, 4), Eigen::Matrix3Xd::Zero(3, 4)}, false, true);
              std::ofstream(path("seq.json"))
                  << R"({"skinfit_sequence": 1, "rest": "rest.npy", "frames": [{"name": "a", "target": "rest.npy"}]})";
              return Decompose(path("seq.json"), path);
            },
            2, "seq.json: rest: .*rest.npy: a rest mesh .npy holds one \\(V, 3\\) array; this one holds 2"},
        Row{"--out naming the sequence",
            [](CliTest* t, auto path) {
              const std::string seq = SmallSequence(t, path);
              return "decompose '" + seq + "' --bones 2 --out '" + path("set/targets/clip0_000.obj") + "'";
            },
            1, "--out must end in .glb, .gltf or .fbx"},
        Row{"an fps a frame's float time cannot hold",
            [](CliTest* t, auto path) { return Decompose(SmallSequence(t, path, {{"fps", 1e-40}}), path); }, 2,
            "set/sequence.json: field 'fps' is 1e-40; frames per second must be from 0.001 to 1e6"},
        Row{"more vertex-frames than the limit (refused before a frame is read: a missing one is not reached)",
            [](CliTest* t, auto path) {
              const std::string seq = SmallSequence(t, path);
              std::remove(path("set/targets/clip0_004.obj").c_str());
              return Decompose(seq, path, "--bones 2 --max-vertex-frames 500");
            },
            2,
            "set/sequence.json: 6 frames of 96 vertices are 576 vertex-frames, more than the limit of 500 "
            ".*raise the limit with --max-vertex-frames"},
        Row{"--rig naming a BVH",
            [](CliTest* t, auto path) {
              return Decompose(SmallSequence(t, path), path,
                               "--rig '" + Fixture("bvh/bvhpython_test_freebvh.bvh") + "'");
            },
            2, "bvhpython_test_freebvh.bvh: not a rig file: a rig is a glTF .* a BVH is a skeleton without a mesh"},
        // On a rig's skeleton the flat decomposition's options do not apply:
        // refused, not ignored (each of the eight the same way).
        Row{"--rig with --restarts",
            [](CliTest* t, auto path) {
              return Decompose(SmallSequence(t, path), path,
                               "--rig '" + Fixture("gltf/RiggedSimple.glb") + "' --restarts 2");
            },
            1, "--restarts does not apply with --rig \\(on a skeleton: --bones, --max-influences, --weights-format, "
               "--max-vertex-frames, --threads\\)"},
        Row{"--rig with --smoothness and --start",
            [](CliTest* t, auto path) {
              return Decompose(SmallSequence(t, path), path,
                               "--rig '" + Fixture("gltf/RiggedSimple.glb") + "' --smoothness 1e-3 --start kmeans");
            },
            1, "--smoothness does not apply with --rig"},
        Row{"--mesh without --rig",
            [](CliTest* t, auto path) { return Decompose(SmallSequence(t, path), path, "--bones 2 --mesh Body"); }, 1,
            "--mesh requires --rig"},
        Row{"--rig with a --mesh it does not have",
            [](CliTest* t, auto path) {
              return Decompose(SmallSequence(t, path), path,
                               "--rig '" + Fixture("gltf/RiggedSimple.glb") + "' --mesh Body");
            },
            2, "RiggedSimple.glb: no skinned mesh 'Body' \\(has 'Cylinder'\\)"},
        Row{"--skeleton with --rig",
            [](CliTest* t, auto path) {
              return Decompose(SmallSequence(t, path), path, "--skeleton --rig '" + Fixture("gltf/RiggedSimple.glb") + "'");
            },
            1, "--rig excludes --skeleton"}));

}  // namespace
}  // namespace skinfit
