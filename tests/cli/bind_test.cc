// skinfit bind through the command line: a glTF rig rebound to a valid
// file, and a BVH skeleton with an OBJ rest mesh bound so that each
// triangle follows the bone it sits on; usage and input errors write
// nothing.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "io/bvh_reader.h"
#include "io/gltf_reader.h"
#include "io/obj_io.h"
#include "model/pose.h"
#include "tests/cli/cli_fixture.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

using testing::Fixture;

// skinfit bind: a glTF rig rebound (valid file, weights that sum to one), and
// a BVH skeleton with an OBJ of small triangles at the middle of each bone:
// each triangle follows the joint whose bone it sits on.
TEST_F(FitCliTest, BindWritesASkinnedGltf) {
  ASSERT_EQ(Run("bind --rig " + Fixture("gltf/CesiumMan.glb") + " --out " + Path("bound.glb") + " --report " +
                Path("bind.json")),
            0)
      << out_;
  EXPECT_NE(out_.find("skinfit bind: 3273 vertices (2338 after welding"), std::string::npos) << out_;
  GltfAsset bound;
  ASSERT_TRUE(ReadGltf(Path("bound.glb"), &bound, nullptr).ok());
  const SkinWeights& w = bound.skinned_meshes[0].rig.weights;
  EXPECT_EQ(bound.skinned_meshes[0].weight_stats.rows_rescaled, 0);  // the file's rows already sum to one
  EXPECT_EQ(w.vertex_count(), 3273);
  EXPECT_EQ(Report("bind.json")["summary"]["welded_vertices"], 2338);
  if (testing::HaveGltfValidator()) {
    std::string out;
    EXPECT_EQ(testing::ValidateGltf({Path("bound.glb")}, &out), 0) << out;
  }
  Bvh bvh;
  ASSERT_TRUE(ReadBvh(Fixture("bvh/bvhpython_test_mocapbank.bvh"), &bvh, nullptr).ok());
  const Skeleton& sk = bvh.skeleton;
  std::vector<Eigen::Affine3d> g;
  ComputeGlobalTransforms(sk, RestPose(sk), &g);
  std::vector<Eigen::Vector3d> points;
  std::vector<std::string> owner;
  for (int j = 0; j < sk.size(); ++j) {
    const int p = sk.parents[j];
    if (p < 0 || (g[j].translation() - g[p].translation()).norm() < 1) continue;
    const Eigen::Vector3d mid = 0.5 * (g[p].translation() + g[j].translation());
    const Eigen::Vector3d axis = (g[j].translation() - g[p].translation()).normalized();
    const Eigen::Vector3d u = axis.unitOrthogonal(), v = axis.cross(u);
    for (const Eigen::Vector3d& d : {u, v, Eigen::Vector3d(-u)}) points.push_back(mid + 0.05 * d);
    owner.push_back(sk.names[p]);
  }
  Eigen::Matrix3Xd rest(3, points.size());
  Eigen::Matrix3Xi tris(3, points.size() / 3);
  for (size_t i = 0; i < points.size(); ++i) rest.col(i) = points[i];
  for (int f = 0; f < tris.cols(); ++f) tris.col(f) << 3 * f, 3 * f + 1, 3 * f + 2;
  ASSERT_TRUE(WriteObj(Path("rest.obj"), rest, Eigen::Matrix3Xd(3, 0), tris, 17).ok());
  ASSERT_EQ(Run("bind -q --skeleton " + Fixture("bvh/bvhpython_test_mocapbank.bvh") + " --rest " + Path("rest.obj") +
                " -k 2 --out " + Path("bvh.glb")),
            0)
      << out_;
  GltfAsset from_bvh;
  ASSERT_TRUE(ReadGltf(Path("bvh.glb"), &from_bvh, nullptr).ok());
  const Rig& rig = from_bvh.skinned_meshes[0].rig;
  ASSERT_EQ(rig.mesh.vertex_count(), static_cast<int>(points.size()));
  int right = 0;
  for (int v = 0; v < rig.mesh.vertex_count(); ++v)
    right += rig.skeleton.names[rig.weights.joints(0, v)] == owner[v / 3];
  EXPECT_EQ(right, rig.mesh.vertex_count());
  // Usage and input errors write nothing.
  EXPECT_EQ(Run("bind --out " + Path("x.glb")), 1);
  EXPECT_EQ(Run("bind --rig " + Fixture("gltf/CesiumMan.glb") + " -k 9 --out " + Path("x.glb")), 1);
  EXPECT_NE(out_.find("--max-influences must be an integer from 1 to 8, got 9"), std::string::npos) << out_;
  EXPECT_EQ(Run("bind --rig " + Path("missing.glb") + " --out " + Path("x.glb")), 2);
  EXPECT_FALSE(Exists(Path("x.glb")));
  // Last: a missing validator skips the test visibly after its other checks.
  SKINFIT_SKIP_UNLESS(testing::HaveGltfValidator(), "glTF-Validator not configured: the outputs were not validated");
}

}  // namespace
}  // namespace skinfit
