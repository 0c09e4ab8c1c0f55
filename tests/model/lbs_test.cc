#include "model/lbs.h"

#include <gtest/gtest.h>

#include <limits>
#include <tuple>

#include "model/mesh.h"
#include "model/pose.h"
#include "tests/test_util.h"

namespace skinfit {
namespace {

struct RandomRig {
  Skeleton skeleton;
  SkinWeights weights;
  Eigen::Matrix3Xd rest;
};

RandomRig MakeRandomRig(int joints, int vertices, int k, unsigned seed) {
  std::mt19937 rng(seed);
  RandomRig r;
  r.skeleton = testing::MakeChain(joints);
  r.rest = Eigen::Matrix3Xd::Random(3, vertices) * 2 + Eigen::Vector3d(joints / 2.0, 0, 0).replicate(1, vertices);
  Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(vertices, joints);
  std::uniform_real_distribution<double> u(0.05, 1.0);
  std::uniform_int_distribution<int> pick(0, joints - 1);
  for (int v = 0; v < vertices; ++v)
    for (int s = 0; s < k; ++s) dense(v, pick(rng)) += u(rng);
  r.weights = SkinWeights::FromDense(dense, k);
  return r;
}

Pose RandomPose(const Skeleton& s, std::mt19937* rng) {
  Pose p = RestPose(s);
  for (Trs& t : p.local) {
    t.rotation = testing::RandomRotation(rng);
    t.translation += Eigen::Vector3d::Random() * 0.2;
  }
  return p;
}

TEST(LbsTest, RestPoseGivesTheRestMesh) {
  RandomRig r = MakeRandomRig(6, 200, 4, 1);
  Eigen::Matrix3Xd out;
  SkinLbs(SkinningMatrices(r.skeleton, RestPose(r.skeleton)), r.weights, r.rest, &out);
  EXPECT_LT(testing::MaxDistance(out, r.rest), 1e-12);
}

TEST(LbsTest, RigidMotionOfTheRootMovesEveryVertexRigidly) {
  RandomRig r = MakeRandomRig(6, 200, 4, 2);
  std::mt19937 rng(5);
  Pose pose = RandomPose(r.skeleton, &rng);
  Eigen::Matrix3Xd before, after;
  SkinLbs(SkinningMatrices(r.skeleton, pose), r.weights, r.rest, &before);
  Eigen::Affine3d motion = Eigen::Affine3d::Identity();
  motion.linear() = testing::RandomRotation(&rng).toRotationMatrix();
  motion.translation() = Eigen::Vector3d(3, -1, 2);
  pose.local[0] = Trs::FromAffine(motion * pose.local[0].ToAffine());
  SkinLbs(SkinningMatrices(r.skeleton, pose), r.weights, r.rest, &after);
  EXPECT_LT(testing::MaxDistance(after, motion * before), 1e-12);
}

TEST(LbsTest, SingleInfluenceIsTheJointTransform) {
  RandomRig r = MakeRandomRig(3, 50, 1, 3);
  std::mt19937 rng(7);
  const std::vector<Eigen::Affine3d> s = SkinningMatrices(r.skeleton, RandomPose(r.skeleton, &rng));
  Eigen::Matrix3Xd out;
  SkinLbs(s, r.weights, r.rest, &out);
  for (int v = 0; v < 50; ++v) {
    EXPECT_LT((out.col(v) - s[r.weights.joints(0, v)] * r.rest.col(v)).norm(), 1e-12);
  }
}

TEST(LbsTest, NormalsUseTheInverseTransposeUnderNonUniformScale) {
  Skeleton s = testing::MakeChain(1);
  Pose p = RestPose(s);
  p.local[0].scale = Eigen::Vector3d(2, 1, 1);
  SkinWeights w = SkinWeights::FromDense(Eigen::MatrixXd::Ones(1, 1), 1);
  // A plane x + y = 0 has normal (1, 1, 0)/sqrt2; stretched by 2 along x it
  // becomes x/2 + y = 0, normal (1, 2, 0)/sqrt5.
  Eigen::Matrix3Xd n(3, 1), out;
  n.col(0) = Eigen::Vector3d(1, 1, 0).normalized();
  SkinLbsNormals(SkinningMatrices(s, p), w, n, &out);
  EXPECT_LT((out.col(0) - Eigen::Vector3d(1, 2, 0).normalized()).norm(), 1e-12);
}

const char* KernelName(LbsKernel k) {
  switch (k) {
    case LbsKernel::kAuto:
      return "Auto";
    case LbsKernel::kPortable:
      return "Portable";
    case LbsKernel::kAvx2:
      return "Avx2";
  }
  return "?";
}

class LbsJobTest : public ::testing::TestWithParam<std::tuple<int, LbsKernel>> {};

TEST_P(LbsJobTest, FastPathMatchesTheReference) {
  const int k = std::get<0>(GetParam());
  const LbsKernel kernel = std::get<1>(GetParam());
  if (!LbsKernelSupported(kernel)) GTEST_SKIP() << "kernel not supported on this processor";
  const int v_count = 1001;
  RandomRig r = MakeRandomRig(9, v_count, k, 10 + k);
  std::mt19937 rng(11);
  const std::vector<Eigen::Affine3d> s = SkinningMatrices(r.skeleton, RandomPose(r.skeleton, &rng));
  const Eigen::Matrix3Xd normals = Eigen::Matrix3Xd::Random(3, v_count).colwise().normalized();
  std::vector<SkinMatrixF> packed;
  PackSkinningMatrices(s, &packed);
  std::vector<uint16_t> idx(static_cast<size_t>(v_count) * k);
  std::vector<float> w(idx.size()), pos(3 * v_count), nrm(3 * v_count), out(3 * v_count), out_n(3 * v_count);
  for (int v = 0; v < v_count; ++v) {
    for (int i = 0; i < k; ++i) {
      idx[v * k + i] = static_cast<uint16_t>(r.weights.joints(i, v));
      w[v * k + i] = static_cast<float>(r.weights.weights(i, v));
    }
    for (int c = 0; c < 3; ++c) {
      pos[3 * v + c] = static_cast<float>(r.rest(c, v));
      nrm[3 * v + c] = static_cast<float>(normals(c, v));
    }
  }
  // Oracle: the same blend in double from the float inputs the kernel reads,
  // so only the kernel's float arithmetic separates the two.
  Eigen::Matrix3Xd ref(3, v_count), ref_n(3, v_count);
  for (int v = 0; v < v_count; ++v) {
    Eigen::Matrix<double, 3, 4> a = Eigen::Matrix<double, 3, 4>::Zero();
    for (int i = 0; i < k; ++i) {
      const float* m = packed[idx[v * k + i]].m;
      for (int c = 0; c < 4; ++c)
        for (int row = 0; row < 3; ++row) a(row, c) += double(w[v * k + i]) * m[4 * c + row];
    }
    const Eigen::Vector3d p(pos[3 * v], pos[3 * v + 1], pos[3 * v + 2]);
    const Eigen::Vector3d n(nrm[3 * v], nrm[3 * v + 1], nrm[3 * v + 2]);
    ref.col(v) = a.leftCols<3>() * p + a.col(3);
    ref_n.col(v) = a.leftCols<3>() * n;  // blended 3 x 3, not renormalized
  }
  LbsJob job;
  job.vertex_count = v_count;
  job.influences = k;
  job.matrices = packed.data();
  job.matrix_count = static_cast<int>(packed.size());
  job.joint_indices = idx.data();
  job.weights = w.data();
  job.in_positions = pos.data();
  job.out_positions = out.data();
  job.in_normals = nrm.data();
  job.out_normals = out_n.data();
  job.kernel = kernel;
  ASSERT_TRUE(job.Run());
  const double diag = BoundingBoxDiagonal(ref);
  double worst = 0, worst_n = 0;
  for (int v = 0; v < v_count; ++v) {
    const Eigen::Vector3d p(out[3 * v], out[3 * v + 1], out[3 * v + 2]);
    const Eigen::Vector3d n(out_n[3 * v], out_n[3 * v + 1], out_n[3 * v + 2]);
    worst = std::max(worst, (p - ref.col(v)).norm());
    worst_n = std::max(worst_n, (n - ref_n.col(v)).norm());
  }
  EXPECT_LT(worst, 1e-6 * diag);
  // Each output is a float sum of 3K + 3 products of magnitude <= 1 (unit
  // normals, rotation entries, weights): a few ulps per term.
  EXPECT_LT(worst_n, 4 * (k + 3) * std::numeric_limits<float>::epsilon());

  // In place: the output may overwrite the input.
  job.out_positions = pos.data();
  job.in_normals = job.out_normals = nullptr;
  ASSERT_TRUE(job.Run());
  for (size_t i = 0; i < pos.size(); ++i) ASSERT_EQ(pos[i], out[i]) << i;
}

INSTANTIATE_TEST_SUITE_P(AllInfluenceCountsAndKernels, LbsJobTest,
                         ::testing::Combine(::testing::Range(1, 9),
                                            ::testing::Values(LbsKernel::kAuto, LbsKernel::kPortable,
                                                              LbsKernel::kAvx2)),
                         [](const auto& info) {
                           return "K" + std::to_string(std::get<0>(info.param)) + "_" +
                                  KernelName(std::get<1>(info.param));
                         });

TEST(LbsJobValidateTest, RejectsInconsistentJobs) {
  LbsJob job;
  EXPECT_TRUE(job.Validate() == false);  // influences 0
  job.influences = 4;
  EXPECT_TRUE(job.Validate());  // no vertices: nothing to do
  job.vertex_count = 10;
  EXPECT_FALSE(job.Validate());  // no arrays
  job.influences = 9;
  EXPECT_FALSE(job.Validate());
  EXPECT_FALSE(job.Run());
}

}  // namespace
}  // namespace skinfit
