#include "io/obj_io.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "tests/test_util.h"

namespace skinfit {
namespace {

TEST(ObjTest, ReadsVerticesInFileOrderFacesAndNormals) {
  const char* text =
      "# a quad and a triangle\n"
      "mtllib x.mtl\n"
      "o thing\n"
      "v 0 0 0\n"
      "v 1 0 0\n"
      "v 1 1 0\n"
      "v 0 1 0 1.0\n"
      "v 5 5 5\n"  // not used by any face: still a vertex
      "vt 0 0\n"
      "vn 0 0 1\n"
      "f 1/1/1 2/1/1 3/1/1 4/1/1\n"
      "f -2//1 -3//1 -4//1\n"
      "f 5//1 1//1 2//1\n";
  Mesh mesh;
  Warnings w;
  Status s = ParseObj(text, "t.obj", &mesh, &w);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(mesh.vertex_count(), 5);
  EXPECT_EQ(mesh.triangles.cols(), 4);
  EXPECT_EQ(mesh.triangles.col(2), Eigen::Vector3i(3, 2, 1));  // negative indices
  EXPECT_TRUE(mesh.has_normals());
  EXPECT_EQ(mesh.positions.col(4), Eigen::Vector3d(5, 5, 5));
  EXPECT_TRUE(w.empty());
}

// The reader's fast path (a line that starts "v " or "f ") and its careful
// path (any other line: here the same lines with a leading blank) read the
// same mesh from every form a DCC writes: signs, exponents, a w or vertex
// colours, tabs, CRLF and lone CR line ends, v/t/n, v//n and negative
// indices, polygons, comments and other statements between.
TEST(ObjTest, TheFastPathReadsWhatTheCarefulPathReads) {
  const std::string lines[] = {
      "# header",
      "mtllib x.mtl",
      "o Body",
      "v 1 2 3",
      "v +1.5e-3 -2.25E+2 .5",
      "v 0.1\t0.2   0.3   ",
      "v 1 1 1 1.0",
      "v 0.5 0.5 0.5 0.9 0.8 0.7",
      "vn 0 0 1",
      "vn 0 1 0",
      "vt 0.5 0.5",
      "s off",
      "f 1 2 3",
      "f 1/1/1 2/1/1 3/1/1",
      "f -1//2 -2//2 -3//2 -4//2",
      "usemtl skin",
      "f 1/1 2/1 4/1 5/1 3/1",
      "o Other",
      "v 7 8 9",
      "f\t6 5 4",
  };
  for (const char* eol : {"\n", "\r\n", "\r"}) {
    std::string fast, careful;
    for (const std::string& l : lines) {
      fast += l + eol;
      careful += " " + l + eol;
    }
    Mesh a, b;
    Warnings wa, wb;
    std::vector<ObjObject> oa, ob;
    ASSERT_TRUE(ParseObj(fast, "fast.obj", &a, &wa, &oa).ok());
    ASSERT_TRUE(ParseObj(careful, "careful.obj", &b, &wb, &ob).ok());
    ASSERT_EQ(a.vertex_count(), 6);
    EXPECT_EQ(a.positions, b.positions);
    EXPECT_EQ(a.positions(1, 1), -225.0);
    EXPECT_EQ(a.positions(0, 1), 1.5e-3);
    EXPECT_EQ(a.triangles, b.triangles);
    EXPECT_EQ(a.triangles.cols(), 1 + 1 + 2 + 3 + 1);
    EXPECT_EQ(a.normals.cols(), b.normals.cols());
    EXPECT_EQ(wa.size(), wb.size());
    ASSERT_EQ(oa.size(), 2u);
    ASSERT_EQ(ob.size(), 2u);
    EXPECT_EQ(oa[1].first_vertex, 5);
    EXPECT_EQ(ob[1].first_vertex, 5);
  }
  // Errors name the same line either way.
  for (const std::string& bad : {std::string("v 1 2 x"), std::string("f 1 2 9"), std::string("v 1 2 nan"),
                                 std::string("f 1 2"), std::string("v 1 2 3e999")}) {
    const std::string fast = "v 0 0 0\nv 1 0 0\nv 0 1 0\n" + bad + "\n";
    const std::string careful = "v 0 0 0\nv 1 0 0\nv 0 1 0\n " + bad + "\n";
    Mesh m;
    const Status sa = ParseObj(fast, "t.obj", &m, nullptr), sb = ParseObj(careful, "t.obj", &m, nullptr);
    EXPECT_FALSE(sa.ok()) << bad;
    EXPECT_EQ(sa.message(), sb.message()) << bad;
    EXPECT_EQ(sa.message().rfind("t.obj:4: ", 0), 0u) << sa.message();
  }
}

// The fast path's short decimals (mantissa below 2^53, up to 22 fraction
// digits, no exponent) give the correctly rounded double, bit for bit what
// strtod gives, and the longer or exponent forms go to from_chars: random
// numbers in every form exporters write.
TEST(ObjTest, NumbersAreTheCorrectlyRoundedDoubles) {
  std::mt19937_64 rng(7);
  std::string text;
  std::vector<double> expected;
  for (int i = 0; i < 20000; ++i) {
    std::string v = "v";
    for (int k = 0; k < 3; ++k) {
      char buf[64];
      const double x = std::ldexp(static_cast<double>(rng() >> 11), -53) * std::pow(10.0, static_cast<int>(rng() % 9) - 3);
      const int form = static_cast<int>(rng() % 6);
      const bool negative = rng() % 2;
      if (form == 0) std::snprintf(buf, sizeof buf, "%.9g", negative ? -x : x);
      if (form == 1) std::snprintf(buf, sizeof buf, "%.17g", negative ? -x : x);
      if (form == 2) std::snprintf(buf, sizeof buf, "%.6f", negative ? -x : x);
      if (form == 3) std::snprintf(buf, sizeof buf, "%.22f", negative ? -x : x);
      if (form == 4) std::snprintf(buf, sizeof buf, "%.15e", negative ? -x : x);
      if (form == 5) std::snprintf(buf, sizeof buf, "%s%llu.", negative ? "-" : "", static_cast<unsigned long long>(rng() % 100000));
      v += std::string(" ") + buf;
      expected.push_back(std::strtod(buf, nullptr));
    }
    text += v + "\n";
  }
  text += "v -.5 .25 -0\n";
  for (double x : {-0.5, 0.25, -0.0}) expected.push_back(x);
  Mesh m;
  ASSERT_TRUE(ParseObj(text, "numbers.obj", &m, nullptr, nullptr).ok());
  ASSERT_EQ(m.positions.size(), static_cast<long>(expected.size()));
  int differ = 0;
  for (size_t i = 0; i < expected.size(); ++i) {
    const double got = m.positions.data()[i];
    if (std::memcmp(&got, &expected[i], sizeof got) != 0 && ++differ < 5) {
      ADD_FAILURE() << "number " << i << ": " << got << " vs " << expected[i];
    }
  }
  EXPECT_EQ(differ, 0);
}

TEST(ObjTest, FormatAndParseRoundTrip) {
  Eigen::Matrix3Xd p = Eigen::Matrix3Xd::Random(3, 50) * 100;
  Eigen::Matrix3Xi t(3, 2);
  t << 0, 1, 2, 3, 4, 5;
  Mesh mesh;
  ASSERT_TRUE(ParseObj(FormatObj(p, Eigen::Matrix3Xd(3, 0), t, 17), "r.obj", &mesh, nullptr).ok());
  EXPECT_EQ(mesh.positions, p);  // 17 digits: exact
  EXPECT_EQ(mesh.triangles, t);
  ASSERT_TRUE(ParseObj(FormatObj(p, Eigen::Matrix3Xd(3, 0), t, 9), "r.obj", &mesh, nullptr).ok());
  EXPECT_LT(testing::MaxDistance(mesh.positions, p), 1e-6);
}

TEST(ObjTest, InconsistentNormalsAreDroppedWithAWarning) {
  Mesh mesh;
  Warnings w;
  ASSERT_TRUE(ParseObj("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvn 1 0 0\nf 1//1 2//1 3//1\nf 1//2 3//1 2//1\n", "n.obj",
                       &mesh, &w)
                  .ok());
  EXPECT_FALSE(mesh.has_normals());
  ASSERT_EQ(w.size(), 1u);
}

struct BadObj {
  std::string text, message;
};

class BadObjTest : public ::testing::TestWithParam<BadObj> {};

TEST_P(BadObjTest, NamesTheLine) {
  Mesh mesh;
  Status s = ParseObj(GetParam().text, "bad.obj", &mesh, nullptr);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kBadInput);
  EXPECT_NE(s.message().find(GetParam().message), std::string::npos) << s.message();
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BadObjTest,
    ::testing::Values(BadObj{"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "bad.obj:4: face refers to vertex '4' but 3"},
                      BadObj{"v 0 0 0\nf 0 1 1\n", "bad.obj:2: face refers to vertex '0'"},
                      BadObj{"v 0 0 0\nf -2 1 1\n", "bad.obj:2: face refers to vertex '-2'"},
                      BadObj{"v 0 0\n", "bad.obj:1: v needs 3 numbers"},
                      BadObj{"v 0 x 0\n", "bad.obj:1: 'x' is not a finite number"},
                      BadObj{"v 0 inf 0\n", "bad.obj:1: 'inf' is not a finite number"},
                      BadObj{"v 0 0 0\nv 1 0 0\nf 1 2\n", "bad.obj:3: a face needs at least 3 vertices"},
                      BadObj{"v 0 0 0\nf 1//3 1 1\n", "bad.obj:2: face refers to normal '3'"}));

TEST(ObjTest, WriteIsAtomicAndReportsUnwritableFolders) {
  Eigen::Matrix3Xd p = Eigen::Matrix3Xd::Zero(3, 3);
  Status s = WriteObj("/nonexistent-dir/out.obj", p, Eigen::Matrix3Xd(3, 0), Eigen::Matrix3Xi(3, 0));
  EXPECT_EQ(s.code(), StatusCode::kWriteFailed);
  EXPECT_NE(s.message().find("/nonexistent-dir/out.obj"), std::string::npos);
  const std::string path = ::testing::TempDir() + "/skinfit_obj_test_" + std::to_string(getpid()) + ".obj";
  ASSERT_TRUE(WriteObj(path, p, Eigen::Matrix3Xd(3, 0), Eigen::Matrix3Xi(3, 0)).ok());
  Mesh mesh;
  ASSERT_TRUE(ReadObj(path, &mesh, nullptr).ok());
  EXPECT_EQ(mesh.vertex_count(), 3);
  std::remove(path.c_str());
}

}  // namespace
}  // namespace skinfit
