#include "solver/bind.h"

#include <gtest/gtest.h>

#include <map>

#include "io/gltf_reader.h"
#include "tests/solver/tube_rig.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

// Weight of joint j at vertex v.
double WeightOf(const SkinWeights& w, int v, int j) {
  double s = 0;
  for (int k = 0; k < w.max_influences(); ++k)
    if (w.weights(k, v) > 0 && w.joints(k, v) == j) s += w.weights(k, v);
  return s;
}

void ExpectValidWeights(const SkinWeights& w, int v_count) {
  ASSERT_EQ(w.vertex_count(), v_count);
  for (int v = 0; v < v_count; ++v) {
    EXPECT_GE(w.weights.col(v).minCoeff(), 0) << v;
    EXPECT_NEAR(w.weights.col(v).sum(), 1.0, 1e-12) << v;
  }
}

// A tube around a 3-joint chain: the first bone's vertices follow joint 0,
// the second's joint 1, with a smooth, monotone hand-over at the elbow, the
// same all around each ring.
TEST(BindTest, HeatDiffusesAlongATube) {
  const int rings = 40, around = 12;
  Rig rig = testing::MakeTube(3, rings, around, 0.2);
  SkinWeights w;
  BindSummary summary;
  ASSERT_TRUE(BindWeights(rig, BindOptions(), &w, &summary).ok()) << summary.message;
  ExpectValidWeights(w, rings * around);
  EXPECT_EQ(summary.pieces, 1);
  EXPECT_EQ(summary.unreferenced_vertices, 0);
  EXPECT_EQ(summary.bones, 3);  // j0 -> j1, j1 -> j2, the leaf's point
  double previous = 2;
  for (int r = 0; r < rings; ++r) {
    const double x = rig.mesh.positions(0, r * around);
    const double w0 = WeightOf(w, r * around, 0);
    for (int a = 1; a < around; ++a) EXPECT_NEAR(WeightOf(w, r * around + a, 0), w0, 1e-9) << "ring " << r;
    EXPECT_LE(w0, previous + 1e-12) << "ring " << r;  // monotone along the tube
    previous = w0;
    if (x < 0.6) {
      EXPECT_GT(w0, 0.9) << "x = " << x;
    }
    if (x > 1.4) {
      EXPECT_LT(w0, 0.1) << "x = " << x;
    }
  }
  // The hand-over is gradual, not a step: some ring near the elbow is mixed.
  int mixed = 0;
  for (int r = 0; r < rings; ++r) {
    const double w0 = WeightOf(w, r * around, 0);
    mixed += w0 > 0.2 && w0 < 0.8 ? 1 : 0;
  }
  EXPECT_GE(mixed, 2);
}

// Seams, separate pieces and vertices no triangle uses.
TEST(BindTest, SeamsPiecesAndLooseVertices) {
  const int rings = 20, around = 8;
  Rig tube = testing::MakeTube(3, rings, around, 0.2);
  SkinWeights whole;
  ASSERT_TRUE(BindWeights(tube, BindOptions(), &whole, nullptr).ok());
  // The same tube split along a seam: the vertices of angle 0 duplicated,
  // the triangles of the last column using the duplicates.
  Rig split = tube;
  const int v0 = rings * around;
  split.mesh.positions.conservativeResize(3, v0 + rings);
  for (int r = 0; r < rings; ++r) split.mesh.positions.col(v0 + r) = tube.mesh.positions.col(r * around);
  for (int f = 0; f < split.mesh.triangles.cols(); ++f) {
    const Eigen::Vector3i t = split.mesh.triangles.col(f);
    bool last_column = false;
    for (int c = 0; c < 3; ++c) last_column = last_column || t[c] % around == around - 1;
    if (!last_column) continue;
    for (int c = 0; c < 3; ++c)
      if (t[c] % around == 0) split.mesh.triangles(c, f) = v0 + t[c] / around;
  }
  // A separate triangle near the second bone and a loose vertex near the first.
  const int vt = static_cast<int>(split.mesh.positions.cols());
  split.mesh.positions.conservativeResize(3, vt + 4);
  split.mesh.positions.col(vt) << 1.5, 0.6, 0;
  split.mesh.positions.col(vt + 1) << 1.6, 0.6, 0;
  split.mesh.positions.col(vt + 2) << 1.55, 0.7, 0;
  split.mesh.positions.col(vt + 3) << 0.3, 0.1, 0.5;
  split.mesh.triangles.conservativeResize(3, split.mesh.triangles.cols() + 1);
  split.mesh.triangles.col(split.mesh.triangles.cols() - 1) << vt, vt + 1, vt + 2;
  SkinWeights w;
  BindSummary summary;
  ASSERT_TRUE(BindWeights(split, BindOptions(), &w, &summary).ok()) << summary.message;
  ExpectValidWeights(w, vt + 4);
  EXPECT_EQ(summary.welded_vertices, v0 + 4);
  EXPECT_EQ(summary.pieces, 2);
  EXPECT_EQ(summary.unreferenced_vertices, 1);
  // Welded: the split tube binds exactly as the whole one, duplicates alike.
  for (int v = 0; v < v0; ++v)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(WeightOf(w, v, j), WeightOf(whole, v, j), 1e-12) << v;
  for (int r = 0; r < rings; ++r) EXPECT_EQ(w.weights.col(v0 + r), w.weights.col(r * around));
  // The separate piece follows the bone it sits by; the loose vertex its nearest.
  for (int i = 0; i < 3; ++i) EXPECT_GT(WeightOf(w, vt + i, 1), 0.9);
  EXPECT_EQ(WeightOf(w, vt + 3, 0), 1.0);
}

// Real assets with their weights ignored: valid, smooth weights on the joints
// of the right body part.
TEST(BindTest, CesiumManAndFox) {
  for (const char* file : {"gltf/CesiumMan.glb", "gltf/Fox.glb"}) {
    GltfAsset asset;
    ASSERT_TRUE(ReadGltf(testing::Fixture(file), &asset, nullptr).ok());
    const Rig& rig = asset.skinned_meshes[0].rig;
    SkinWeights w;
    BindSummary summary;
    ASSERT_TRUE(BindWeights(rig, BindOptions(), &w, &summary).ok()) << file << ": " << summary.message;
    ExpectValidWeights(w, rig.mesh.vertex_count());
    // Smooth: along mesh edges the weights change no more than the artist's
    // do, and far less than from one vertex to a random other (the L1
    // distance of weight vectors; Fox is low-poly, so its edges are long).
    auto l1 = [&](const SkinWeights& s, int a, int b) {
      std::map<int, double> d;
      for (int k = 0; k < s.max_influences(); ++k) {
        d[s.joints(k, a)] += s.weights(k, a);
        d[s.joints(k, b)] -= s.weights(k, b);
      }
      double t = 0;
      for (const auto& [j, x] : d) t += std::abs(x);
      return t;
    };
    double along = 0, artist = 0, random = 0;
    const Eigen::Matrix3Xi& t = rig.mesh.triangles;
    for (int f = 0; f < t.cols(); ++f) {
      along += l1(w, t(0, f), t(1, f));
      artist += l1(rig.weights, t(0, f), t(1, f));
    }
    along /= t.cols();
    artist /= t.cols();
    std::mt19937 rng(5);
    for (int i = 0; i < 2000; ++i) random += l1(w, rng() % w.vertex_count(), rng() % w.vertex_count());
    random /= 2000;
    EXPECT_LT(along, 0.5 * random) << file;
    EXPECT_LE(along, artist) << file;
    // Where the artist put most weight on one joint, the bound weights mostly
    // agree on the dominant joint or one next to it in the skeleton.
    int agree = 0, firm = 0;
    for (int v = 0; v < w.vertex_count(); ++v) {
      if (rig.weights.weights(0, v) < 0.9) continue;
      ++firm;
      const int a = rig.weights.joints(0, v), b = w.joints(0, v);
      agree += a == b || rig.skeleton.parents[a] == b || rig.skeleton.parents[b] == a ? 1 : 0;
    }
    EXPECT_GT(agree, 0.8 * firm) << file << ": " << agree << " of " << firm;
    RecordProperty(std::string(file).substr(5), "edge L1 " + testing::Sci(along) + " (artist " + testing::Sci(artist) +
                                                    ") vs random " + testing::Sci(random) +
                                                    "; dominant joint agrees at " + std::to_string(agree) + " of " +
                                                    std::to_string(firm));
  }
}

TEST(BindTest, BadOptionsAndRigs) {
  std::string error;
  EXPECT_TRUE(BindOptions().IsValid(&error)) << error;
  BindOptions o;
  o.max_influences = 0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("max_influences must be 1 to 8, got 0"), std::string::npos) << error;
  o = BindOptions();
  o.heat = -1;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("heat must be > 0, got -1"), std::string::npos) << error;
  Rig rig = testing::MakeTube(2, 4, 4, 0.2);
  for (size_t j = 0; j < rig.skeleton.deforms.size(); ++j) rig.skeleton.deforms[j] = false;
  SkinWeights w;
  BindSummary summary;
  EXPECT_EQ(BindWeights(rig, BindOptions(), &w, &summary).code(), StatusCode::kBadInput);
  EXPECT_EQ(summary.termination, FitTermination::kFailed);
  EXPECT_NE(summary.message.find("no deforming joint"), std::string::npos) << summary.message;
}

}  // namespace
}  // namespace skinfit
