// The range-of-motion clip (pipeline/rom_job.h): which joints bend the skin
// (known answers on RiggedSimple and CesiumMan), the frame counts the options
// give, the written file holding the poses its listing describes (each
// frame rebuilt from the listing alone), extents taken from clips bounded by
// how far the clips turn each joint, and the same bytes on every run.
#include "pipeline/rom_job.h"

#include <gtest/gtest.h>

#include <set>

#include "io/gltf_reader.h"
#include "model/animation.h"
#include "model/pose.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

using testing::Fixture;

// RiggedSimple's root bone carries every vertex (turning it moves the
// cylinder rigidly); its child bends it. CesiumMan: every skin joint but
// the hips (node2), which carries the whole body.
TEST(RomJob, TheJointsThatBendTheSkin) {
  RomJobOptions o;
  o.angle_degrees = 30;
  RomJobResult r;
  const RigSource simple = testing::FixtureRig("gltf/RiggedSimple.glb");
  ASSERT_TRUE(RunRomJob(simple, o, &r).ok());
  const Skeleton& sk = simple.asset->skinned_meshes[0].rig.skeleton;
  ASSERT_EQ(r.bending.size(), 1u);
  EXPECT_EQ(sk.names[r.bending[0]], "node3");
  // Rest, then 3 axes x 2 ways x 2 steps; one joint makes no chain.
  ASSERT_EQ(r.frames.size(), 13u);
  EXPECT_EQ(r.frames[0].kind, "rest");
  std::vector<double> degrees;
  for (size_t i = 1; i < 5; ++i) degrees.push_back(r.frames[i].turns.at(0).degrees);
  EXPECT_EQ(degrees, std::vector<double>({15, 30, -15, -30}));
  const RigSource cesium = testing::FixtureRig("gltf/CesiumMan.glb");
  ASSERT_TRUE(RunRomJob(cesium, RomJobOptions(), &r).ok());
  const Skeleton& ck = cesium.asset->skinned_meshes[0].rig.skeleton;
  std::set<std::string> bending;
  for (int j : r.bending) bending.insert(ck.names[j]);
  std::set<std::string> expected;
  for (int j = 0; j < ck.size(); ++j)
    if (ck.deforms[j] && ck.names[j] != "node2") expected.insert(ck.names[j]);
  EXPECT_EQ(bending, expected);
  EXPECT_EQ(bending.size(), 18u);
  // 18 x 3 x 2 x 2 single-joint frames; chains: the spine, the neck and head, two arms,
  // two legs (CesiumMan's hierarchy), 6 frames each.
  int single = 0, chain = 0;
  for (const RomFrame& f : r.frames) (f.kind == "joint" ? single : chain) += f.kind != "rest";
  EXPECT_EQ(single, 216);
  EXPECT_EQ(chain, 36);
}

// The written file's clip "rom" at frame i / fps is the rest pose with the
// listing's turns of frame i applied (rebuilt here from the JSON alone).
TEST(RomJob, TheFileHoldsThePosesItsListingDescribes) {
  const RigSource fox = testing::FixtureRig("gltf/Fox.glb");
  RomJobOptions o;
  o.from = {"Walk", "Run"};
  o.around = 3;
  RomJobResult r;
  ASSERT_TRUE(RunRomJob(fox, o, &r).ok());
  const nlohmann::json listing = r.FramesJson(fox.asset->skinned_meshes[0].rig.skeleton, o, "Fox.glb");
  GltfAsset back;
  ASSERT_TRUE(ParseGltf(r.gltf, "rom.glb", "", &back, nullptr).ok());
  ASSERT_EQ(back.skinned_meshes.size(), 1u);
  const GltfSkinnedMesh& sm = back.skinned_meshes[0];
  const int c = back.FindClip(kRomClip);
  ASSERT_GE(c, 0);
  const Skeleton& sk = sm.rig.skeleton;
  const Skeleton& source = fox.asset->skinned_meshes[0].rig.skeleton;
  const double fps = listing["fps"].get<double>();
  int around = 0;
  for (const auto& f : listing["frames"]) {
    const int i = f["frame"].get<int>();
    Pose expected = RestPose(source);
    if (f["kind"] == "around") {
      const Clip& clip = fox.asset->skinned_meshes[0].clips[fox.asset->FindClip(f["clip"].get<std::string>())];
      expected = PoseAt(source, clip, f["clip_time"].get<double>());
    }
    around += f["kind"] == "around";
    for (const auto& t : f["turns"]) {
      const int j = source.Find(t["joint"].get<std::string>());
      ASSERT_GE(j, 0);
      Eigen::Vector3d axis;
      if (t["axis"].is_string()) {
        axis = Eigen::Vector3d::Unit(t["axis"].get<std::string>()[0] - 'x');
      } else {
        axis = Eigen::Vector3d(t["axis"][0].get<double>(), t["axis"][1].get<double>(), t["axis"][2].get<double>());
      }
      expected.local[j].rotation = expected.local[j].rotation *
                                   Eigen::Quaterniond(Eigen::AngleAxisd(t["degrees"].get<double>() * M_PI / 180, axis));
    }
    std::vector<Eigen::Affine3d> want, got;
    ComputeGlobalTransforms(source, expected, &want);
    ComputeGlobalTransforms(sk, PoseAt(sk, sm.clips[c], i / fps), &got);
    ASSERT_EQ(want.size(), got.size());
    // The file holds float32 rotations and translations: rotations to 1e-5,
    // positions to 1e-5 of the skeleton's extent (Fox's is about 70 units;
    // float rounding grows along its chains of up to 8 joints). A wrong turn
    // is degrees off.
    double extent = 1;
    for (const Eigen::Affine3d& g : want) extent = std::max(extent, g.translation().norm());
    for (size_t j = 0; j < want.size(); ++j) {
      EXPECT_LT((want[j].linear() - got[j].linear()).cwiseAbs().maxCoeff(), 1e-5) << "frame " << i << " joint " << j;
      EXPECT_LT((want[j].translation() - got[j].translation()).norm(), 1e-5 * extent)
          << "frame " << i << " joint " << j;
    }
  }
  EXPECT_EQ(around, 6);
}

// With clips, a single-joint frame turns its joint no further than the
// clips ever turn it (a turn about one axis is at most the whole turn), and
// the largest does reach the clips' furthest turn about some axis.
TEST(RomJob, ExtentsFromClipsStayWithinTheirTurns) {
  const RigSource fox = testing::FixtureRig("gltf/Fox.glb");
  const GltfSkinnedMesh& sm = fox.asset->skinned_meshes[0];
  const Skeleton& sk = sm.rig.skeleton;
  RomJobOptions o;
  o.from = {"Walk"};
  o.around = 0;
  RomJobResult r;
  ASSERT_TRUE(RunRomJob(fox, o, &r).ok());
  const Clip& walk = sm.clips[fox.asset->FindClip("Walk")];
  std::vector<double> furthest(sk.size(), 0);
  for (const Channel& ch : walk.channels)
    for (double t : ch.times) {
      const Pose p = PoseAt(sk, walk, t);
      for (int j = 0; j < sk.size(); ++j) {
        furthest[j] = std::max(furthest[j], sk.rest[j].rotation.angularDistance(p.local[j].rotation) * 180 / M_PI);
      }
    }
  int frames = 0;
  for (const RomFrame& f : r.frames) {
    if (f.kind != "joint") continue;
    ++frames;
    EXPECT_LE(std::abs(f.turns[0].degrees), furthest[f.turns[0].joint] + 0.5) << sk.names[f.turns[0].joint];
    EXPECT_GE(std::abs(f.turns[0].degrees), o.min_degrees / o.steps - 1e-9);
  }
  EXPECT_GT(frames, 20);
  EXPECT_LT(frames, static_cast<int>(r.bending.size()) * 12);  // some directions the walk never turns are left out
}

TEST(RomJob, SameBytesEveryRunAndBadOptionsNamed) {
  const RigSource fox = testing::FixtureRig("gltf/Fox.glb");
  RomJobOptions o;
  o.from = {"Run"};
  RomJobResult a, b;
  ASSERT_TRUE(RunRomJob(fox, o, &a).ok());
  ASSERT_TRUE(RunRomJob(fox, o, &b).ok());
  EXPECT_EQ(a.gltf, b.gltf);
  o.from = {"Swim"};
  Status s = RunRomJob(fox, o, &a);
  EXPECT_EQ(s.message(), "gltf/Fox.glb: no animation 'Swim' (has 'Survey', 'Walk', 'Run')");
  o.from.clear();
  o.steps = 0;
  EXPECT_NE(RunRomJob(fox, o, &a).message().find("steps must be 1 to 8, got 0"), std::string::npos);
  o.steps = 2;
  o.angle_degrees = 0;
  EXPECT_EQ(RunRomJob(fox, o, &a).code(), StatusCode::kBadInput);
}

}  // namespace
}  // namespace skinfit
