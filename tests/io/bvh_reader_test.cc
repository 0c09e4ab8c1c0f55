#include "io/bvh_reader.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>

#include "io/rig_reader.h"
#include "model/lbs.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

constexpr double kDeg = M_PI / 180;

const char* kTwoJoints =
    "HIERARCHY\n"
    "ROOT Hips\n"
    "{\n"
    "\tOFFSET 1 2 3\n"
    "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    "\tJOINT Arm\n"
    "\t{\n"
    "\t\tOFFSET 0 5 0\n"
    "\t\tCHANNELS 4 Yrotation Xposition Zrotation Xrotation\n"
    "\t\tEnd Site\n"
    "\t\t{\n"
    "\t\t\tOFFSET 0 1 0\n"
    "\t\t}\n"
    "\t}\n"
    "}\n"
    "MOTION\n"
    "Frames: 2\n"
    "Frame Time: 0.5\n"
    "10 20 30 30 40 50 60 7 70 80\n"
    "0 0 0 0 0 0 0 0 0 0\n";

Status Parse(const std::string& text, Bvh* bvh) { return ParseBvh(text, "test.bvh", bvh, nullptr); }

TEST(BvhReaderTest, ChannelsApplyInTheOrderListed) {
  Bvh bvh;
  ASSERT_TRUE(Parse(kTwoJoints, &bvh).ok());
  ASSERT_EQ(bvh.skeleton.size(), 3);
  EXPECT_EQ(bvh.skeleton.names[2], "Arm_EndSite");
  EXPECT_TRUE(bvh.end_site[2]);
  EXPECT_FALSE(bvh.skeleton.deforms[2]);
  EXPECT_EQ(bvh.channel_count, 10);
  EXPECT_EQ(bvh.frame_count, 2);
  EXPECT_DOUBLE_EQ(bvh.frame_time, 0.5);
  const Pose p = bvh.FramePose(0);
  const Eigen::Matrix3d rz = Eigen::AngleAxisd(30 * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix3d rx = Eigen::AngleAxisd(40 * kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d ry = Eigen::AngleAxisd(50 * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix();
  EXPECT_LT((p.local[0].rotation.toRotationMatrix() - rz * rx * ry).cwiseAbs().maxCoeff(), 1e-12);
  // Position channels replace the OFFSET.
  EXPECT_LT((p.local[0].translation - Eigen::Vector3d(10, 20, 30)).norm(), 1e-12);
  // Arm: Yrotation 60, Xposition 7, Zrotation 70, Xrotation 80; only x has a
  // position channel, the other axes are 0 (the OFFSET is replaced).
  const Eigen::Matrix3d arm = Eigen::AngleAxisd(60 * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix() *
                              Eigen::AngleAxisd(70 * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                              Eigen::AngleAxisd(80 * kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix();
  EXPECT_LT((p.local[1].rotation.toRotationMatrix() - arm).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((p.local[1].translation - Eigen::Vector3d(7, 0, 0)).norm(), 1e-12);
  // The rest pose keeps the offsets and the bind matrices invert it.
  EXPECT_EQ(bvh.skeleton.rest[1].translation, Eigen::Vector3d(0, 5, 0));
  EXPECT_LT((bvh.skeleton.inverse_bind[2].translation() + Eigen::Vector3d(1, 8, 3)).norm(), 1e-12);
}

TEST(BvhReaderTest, CrlfTabsAndSeveralRoots) {
  std::string text = kTwoJoints;
  // Add a second root before MOTION and use CRLF line endings.
  const size_t motion = text.find("MOTION");
  text.insert(motion, "ROOT Prop\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\nEnd Site\n{\nOFFSET 1 0 0\n}\n}\n");
  std::string crlf;
  for (char c : text) {
    if (c == '\n')
      crlf += "\r\n";
    else
      crlf += c;
  }
  crlf.replace(crlf.find("10 20 30 30 40 50 60 7 70 80"), 28, "10 20 30 30 40 50 60 7 70 80 90");
  crlf.replace(crlf.find("0 0 0 0 0 0 0 0 0 0\r\n"), 19, "0 0 0 0 0 0 0 0 0 0 0");
  Bvh bvh;
  Status s = Parse(crlf, &bvh);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(bvh.skeleton.size(), 5);
  EXPECT_EQ(bvh.skeleton.parents[3], -1);
  EXPECT_EQ(bvh.channel_count, 11);
  EXPECT_LT(bvh.FramePose(0).local[3].rotation.angularDistance(
                Eigen::Quaterniond(Eigen::AngleAxisd(90 * kDeg, Eigen::Vector3d::UnitX()))),
            1e-12);
}

TEST(BvhReaderTest, ReadsTheFixtures) {
  struct {
    const char* file;
    int joints, end_sites, frames;
  } cases[] = {{"bvh/bvhpython_test_freebvh.bvh", 55, 15, 69},
               {"bvh/bvhpython_test_mocapbank.bvh", 19, 5, 455},
               {"bvh/pymo_AV_8Walk_Meredith_HVHA_Rep1.bvh", 23, 7, 1064}};
  for (const auto& c : cases) {
    Bvh bvh;
    Status s = ReadBvh(testing::Fixture(c.file), &bvh, nullptr);
    ASSERT_TRUE(s.ok()) << s.message();
    int ends = 0;
    for (bool e : bvh.end_site) ends += e;
    EXPECT_EQ(bvh.skeleton.size() - ends, c.joints) << c.file;
    EXPECT_EQ(ends, c.end_sites) << c.file;
    EXPECT_EQ(bvh.frame_count, c.frames) << c.file;
  }
}

struct BadBvh {
  const char* what;
  std::string from, to;  // replace `from` in kTwoJoints by `to`
  std::string message;   // expected in the error
};

std::ostream& operator<<(std::ostream& os, const BadBvh& c) { return os << c.what; }

class BadBvhTest : public ::testing::TestWithParam<BadBvh> {};

TEST_P(BadBvhTest, GivesALineAndAReason) {
  const BadBvh& c = GetParam();
  std::string text = kTwoJoints;
  const size_t at = text.find(c.from);
  ASSERT_NE(at, std::string::npos) << c.what;
  text.replace(at, c.from.size(), c.to);
  Bvh bvh;
  Status s = Parse(text, &bvh);
  ASSERT_FALSE(s.ok()) << c.what;
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_NE(s.message().find(c.message), std::string::npos) << c.what << ": " << s.message();
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BadBvhTest,
    ::testing::Values(
        BadBvh{"missing closing brace", "\t}\n}\nMOTION", "\t}\nMOTION",
               "test.bvh:15: missing '}' for joint 'Hips' before MOTION"},
        BadBvh{"missing opening brace", "ROOT Hips\n{\n", "ROOT Hips\n", "test.bvh:3: expected '{'"},
        BadBvh{"too few channel names", "CHANNELS 4 Yrotation Xposition Zrotation Xrotation",
               "CHANNELS 4 Yrotation Xposition Zrotation", "test.bvh:10:"},
        BadBvh{"channel count out of range", "CHANNELS 4", "CHANNELS 9", "test.bvh:9: CHANNELS count '9'"},
        BadBvh{"unknown channel", "Zrotation Xrotation\n", "Zrotation Wrotation\n", "'Wrotation' is not a channel"},
        BadBvh{"too few numbers in a frame", "60 7 70 80", "60 7 70",
               "test.bvh:19: frame 0 has 9 numbers, expected 10"},
        BadBvh{"not a number", "60 7 70 80", "60 7 seventy 80", "test.bvh:19: frame 0: 'seventy' is not a number"},
        BadBvh{"nan", "60 7 70 80", "60 7 nan 80", "'nan' is not a number"},
        BadBvh{"more frames declared than given", "Frames: 2", "Frames: 3", "declares 3 frames"},
        BadBvh{"huge frame count", "Frames: 2", "Frames: 1000000000", "declares 1000000000 frames"},
        BadBvh{"bad frame time", "Frame Time: 0.5", "Frame Time: 0", "frame time must be positive"},
        BadBvh{"missing MOTION", "MOTION\n", "", "expected 'MOTION'"},
        BadBvh{"bad offset", "OFFSET 0 5 0", "OFFSET 0 five 0", "test.bvh:8: OFFSET value 'five'"},
        BadBvh{"duplicate joint", "JOINT Arm", "JOINT Hips", "test.bvh:6: duplicate joint name 'Hips'"},
        BadBvh{"not a BVH", "HIERARCHY", "HIERARCH", "test.bvh:1: expected 'HIERARCHY'"}));

// A BVH skeleton with an OBJ rest mesh is a rig: bound at rest, so with all
// weight on one joint the mesh follows that joint rigidly.
TEST(BvhObjRigTest, RestMeshFollowsItsJoint) {
  const std::string dir = ::testing::TempDir() + "/skinfit_bvh_obj_" + std::to_string(getpid());
  std::string ignored;
  testing::RunCommand("mkdir -p '" + dir + "'", &ignored);
  std::ofstream(dir + "/rig.bvh") << kTwoJoints;
  std::ofstream(dir + "/rest.obj") << "v 0 8 3\nv 1 8 3\nv 0 9 3\nf 1 2 3\n";
  Rig rig;
  Bvh bvh;
  Status s = ReadBvhObjRig(dir + "/rig.bvh", dir + "/rest.obj", &rig, &bvh, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(rig.skeleton.size(), 3);
  EXPECT_FALSE(rig.has_weights());
  EXPECT_EQ(rig.mesh.vertex_count(), 3);
  rig.weights = SkinWeights::FromDense((Eigen::MatrixXd(3, 3) << 0, 1, 0, 0, 1, 0, 0, 1, 0).finished(), 1);
  ASSERT_TRUE(rig.Validate().ok());
  const Pose pose = bvh.FramePose(0);
  std::vector<Eigen::Affine3d> g;
  ComputeGlobalTransforms(rig.skeleton, pose, &g);
  Eigen::Matrix3Xd out;
  SkinLbs(SkinningMatrices(rig.skeleton, pose), rig.weights, rig.mesh.positions, &out);
  // All weight on Arm: out = G_arm(pose) * G_arm(rest)^-1 * v.
  for (int v = 0; v < 3; ++v) {
    const Eigen::Vector3d expected = g[1] * (bvh.skeleton.inverse_bind[1] * rig.mesh.positions.col(v));
    EXPECT_LT((out.col(v) - expected).norm(), 1e-12);
  }
  // A joint of an End Site cannot take weight.
  rig.weights.joints(0, 0) = 2;
  EXPECT_NE(rig.Validate().message().find("not in the skin"), std::string::npos);
  EXPECT_FALSE(ReadBvhObjRig(dir + "/rig.bvh", dir + "/missing.obj", &rig, &bvh, nullptr).ok());
}

TEST(BvhReaderTest, EmptyAndMissingFiles) {
  Bvh bvh;
  EXPECT_FALSE(Parse("", &bvh).ok());
  Status s = ReadBvh("/nonexistent/x.bvh", &bvh, nullptr);
  EXPECT_NE(s.message().find("/nonexistent/x.bvh: cannot open"), std::string::npos);
}

// --frames ranges are 0-based and inclusive at both ends, as the Blender
// tool's; the half-open spelling of a whole file is refused with the fix.
TEST(BvhFrameRangeTest, InclusiveRangesAndTheirErrors) {
  std::vector<int> f;
  ASSERT_TRUE(BvhFrameRange("0:9", 10, "a.bvh", &f).ok());
  EXPECT_EQ(f, std::vector<int>({0, 1, 2, 3, 4, 5, 6, 7, 8, 9}));
  ASSERT_TRUE(BvhFrameRange("2:8:3", 10, "a.bvh", &f).ok());
  EXPECT_EQ(f, std::vector<int>({2, 5, 8}));
  ASSERT_TRUE(BvhFrameRange("2:9:3", 10, "a.bvh", &f).ok());
  EXPECT_EQ(f, std::vector<int>({2, 5, 8}));
  ASSERT_TRUE(BvhFrameRange("5", 10, "a.bvh", &f).ok());
  EXPECT_EQ(f, std::vector<int>({5}));
  ASSERT_TRUE(BvhFrameRange(":2", 10, "a.bvh", &f).ok());
  EXPECT_EQ(f, std::vector<int>({0, 1, 2}));
  ASSERT_TRUE(BvhFrameRange("7:", 10, "a.bvh", &f).ok());
  EXPECT_EQ(f, std::vector<int>({7, 8, 9}));
  ASSERT_TRUE(BvhFrameRange("4:4", 10, "a.bvh", &f).ok());
  EXPECT_EQ(f, std::vector<int>({4}));
  Status s = BvhFrameRange("0:10", 10, "a.bvh", &f);
  EXPECT_EQ(s.message(),
            "a.bvh: --frames '0:10': frame 10 is past the last frame, 9 (a half-open end: write 0:9 for the frames up "
            "to the last) (ranges are FIRST:LAST[:STEP], 0-based and inclusive; this file's frames are 0:9)");
  s = BvhFrameRange("3:40", 10, "a.bvh", &f);
  EXPECT_NE(s.message().find("frame 40 is past the last frame, 9 (ranges"), std::string::npos) << s.message();
  for (const char* bad : {"4:2", "0:9:0", "0:9:-1", "-1:3", "a:3", "1:b", "1:2:3:4", "", "1.5:3", "10"}) {
    EXPECT_EQ(BvhFrameRange(bad, 10, "a.bvh", &f).code(), StatusCode::kBadInput) << bad;
  }
  EXPECT_NE(BvhFrameRange("4:2", 10, "a.bvh", &f).message().find("FIRST is after LAST"), std::string::npos);
}

}  // namespace
}  // namespace skinfit
