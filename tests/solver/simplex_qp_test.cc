// The per-vertex problem: the simplex QP, its warm start, and the K-sparse
// support search checked against exhaustive search.
#include "solver/simplex_qp.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "model/lbs.h"
#include "solver/product_kernel.h"
#include "solver/weight_fit.h"
#include "tests/solver/synthetic_rig.h"

namespace skinfit {
namespace {

using BoolA = Eigen::Array<bool, Eigen::Dynamic, 1>;

double Objective(const Eigen::MatrixXd& h, const Eigen::VectorXd& g, const Eigen::VectorXd& w) {
  return w.dot(h * w) - 2 * g.dot(w);
}

// A vertex's problem as skinning makes it: one point carried by n joints
// whose motions are correlated (they share an axis per example), its target
// a blend of all n plus noise, so that the cut to k influences matters.
struct RandomProblem {
  Eigen::MatrixXd h;
  Eigen::VectorXd g;
  double bnorm = 0;
};
RandomProblem MakeProblem(int n, int examples, std::mt19937* rng) {
  std::normal_distribution<double> nd;
  Eigen::MatrixXd a(3 * examples, n);
  const Eigen::Vector3d u(nd(*rng), nd(*rng), nd(*rng));
  for (int e = 0; e < examples; ++e) {
    const Eigen::Vector3d shared(nd(*rng), nd(*rng), nd(*rng));
    for (int j = 0; j < n; ++j) {
      const Eigen::Vector3d axis = shared + 0.5 * Eigen::Vector3d(nd(*rng), nd(*rng), nd(*rng));
      const double angle = 0.3 * (j + 1) * nd(*rng);
      a.block(3 * e, j, 3, 1) = Eigen::AngleAxisd(angle, axis.normalized()) * u +
                                0.1 * Eigen::Vector3d(nd(*rng), nd(*rng), nd(*rng));
    }
  }
  Eigen::VectorXd w(n);
  for (int j = 0; j < n; ++j) w[j] = std::abs(nd(*rng));
  Eigen::VectorXd b = a * (w / w.sum());
  for (int i = 0; i < b.size(); ++i) b[i] += 0.05 * nd(*rng);
  RandomProblem p;
  p.h = a.transpose() * a;
  p.h.diagonal().array() += 1e-9 * p.h.trace() / n;
  p.g = a.transpose() * b;
  p.bnorm = b.squaredNorm();
  return p;
}

// The least objective over every support of k entries.
double Exhaustive(const RandomProblem& p, int k) {
  const int n = static_cast<int>(p.g.size());
  double best = 1e300;
  for (int mask = 0; mask < (1 << n); ++mask) {
    if (__builtin_popcount(mask) != k) continue;
    BoolA allowed(n);
    for (int j = 0; j < n; ++j) allowed[j] = (mask >> j) & 1;
    Eigen::VectorXd w(n);
    EXPECT_GT(SolveSimplexQp(p.h, p.g, allowed, w), 0);
    best = std::min(best, Objective(p.h, p.g, w));
  }
  return best;
}

TEST(SimplexQpTest, WarmStartsReachTheColdStartsMinimum) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> uni(0, 1);
  for (int t = 0; t < 300; ++t) {
    const RandomProblem p = MakeProblem(10, 6, &rng);
    const BoolA all = BoolA::Constant(10, true);
    Eigen::VectorXd cold(10), warm(10);
    ASSERT_GT(SolveSimplexQp(p.h, p.g, all, cold), 0);
    for (int j = 0; j < 10; ++j) warm[j] = uni(rng) < 0.5 ? uni(rng) : 0.0;  // any start, even none
    ASSERT_GT(SolveSimplexQpFrom(p.h, p.g, all, warm), 0);
    EXPECT_NEAR(warm.sum(), 1, 1e-14);
    EXPECT_GE(warm.minCoeff(), 0);
    EXPECT_NEAR(Objective(p.h, p.g, warm), Objective(p.h, p.g, cold), 1e-12 * p.bnorm) << t;
  }
}

TEST(SimplexQpTest, SingularBlocksFallBackToThePivotingPath) {
  // Two identical columns: H is singular on them; the solve must still end
  // at a minimum (the pivoting path takes over from the Cholesky factor).
  Eigen::MatrixXd a(6, 3);
  a << 1, 1, 0, 0, 0, 1, 2, 2, 1, 0, 0, 3, 1, 1, 1, 1, 1, 2;
  Eigen::VectorXd b(6);
  b << 0.5, 0.5, 1.9, 0.1, 1.1, 1.4;
  const Eigen::MatrixXd h = a.transpose() * a;
  const Eigen::VectorXd g = a.transpose() * b;
  Eigen::VectorXd w(3);
  ASSERT_GT(SolveSimplexQp(h, g, BoolA::Constant(3, true), w), 0);
  EXPECT_NEAR(w.sum(), 1, 1e-14);
  // The minimum over the simplex of this problem, on the plane w0 + w1 = t:
  // it only sees t = w0 + w1, so compare with the 2-column problem.
  Eigen::MatrixXd a2(6, 2);
  a2.col(0) = a.col(0);
  a2.col(1) = a.col(2);
  Eigen::VectorXd w2(2);
  ASSERT_GT(SolveSimplexQp(a2.transpose() * a2, a2.transpose() * b, BoolA::Constant(2, true), w2), 0);
  EXPECT_NEAR(Objective(h, g, w), Objective(a2.transpose() * a2, a2.transpose() * b, w2), 1e-12);
}

// On 2000 random problems of 8 candidates and K = 4 (every support of four
// enumerated), the search finds the optimum on at least 99.9%; backward
// elimination alone (its first branch) on far fewer, which is what makes
// this test able to fail.
TEST(SparseSimplexQpTest, FindsTheExhaustiveOptimum) {
  std::mt19937 rng(7);
  int optimal = 0, greedy_optimal = 0, complete = 0;
  const int total = 2000, n = 8, k = 4;
  for (int t = 0; t < total; ++t) {
    const RandomProblem p = MakeProblem(n, 10, &rng);
    const BoolA all = BoolA::Constant(n, true);
    Eigen::VectorXd w0(n);
    ASSERT_GT(SolveSimplexQp(p.h, p.g, all, w0), 0);
    const double best = Exhaustive(p, k);
    Eigen::VectorXd w = w0, wg = w0;
    const SparseQpResult r = SolveSparseSimplexQp(p.h, p.g, all, k, 96, w);
    SolveSparseSimplexQp(p.h, p.g, all, k, 0, wg);
    ASSERT_LE((w.array() > 0).count(), k);
    ASSERT_LE((wg.array() > 0).count(), k);
    EXPECT_NEAR(r.objective, Objective(p.h, p.g, w), 1e-12 * p.bnorm);
    const double tol = 1e-9 * p.bnorm;
    optimal += Objective(p.h, p.g, w) <= best + tol;
    greedy_optimal += Objective(p.h, p.g, wg) <= best + tol;
    complete += r.complete;
    // Never worse than elimination.
    EXPECT_LE(Objective(p.h, p.g, w), Objective(p.h, p.g, wg) + tol);
  }
  EXPECT_GE(optimal, 0.999 * total);  // measured 2000 of 2000
  EXPECT_LT(greedy_optimal, 0.7 * total);  // measured ~58%
  EXPECT_GE(complete, 0.99 * total);
}

// With many joints (40) and few candidates per vertex, the input weights'
// support stays among the candidates, so no vertex fits its training
// examples worse than its input weights do (prior rule off, no smoothing:
// the objective is the data term alone).
TEST(SparseSimplexQpTest, NoVertexTrainsWorseThanItsInputWeights) {
  for (int candidates : {4, 8, 16}) {
    testing::SyntheticSet s = testing::MakeSyntheticSet(40, 1000, 12, 0, 4, 1.5, 11, 0.3);
    // Input weights: the truth with its influences shuffled between the
    // nearest joints, so they are far from the fit's optimum.
    std::mt19937 rng(5);
    for (int v = 0; v < s.rig.weights.vertex_count(); ++v) {
      for (int i = 0; i < s.rig.weights.max_influences(); ++i)
        if (s.rig.weights.weights(i, v) > 0 && rng() % 3 == 0) s.rig.weights.joints(i, v) = rng() % 40;
    }
    FitOptions options;
    options.candidates = candidates;
    options.prior_strength = 0;
    SkinWeights w;
    ASSERT_TRUE(FitWeights(s.rig, s.examples, options, &w, nullptr, nullptr).ok());
    const int v_count = s.rig.mesh.vertex_count();
    Eigen::ArrayXd cost_in = Eigen::ArrayXd::Zero(v_count), cost_fit = Eigen::ArrayXd::Zero(v_count);
    for (int e = 0; e < s.examples.size(); ++e) {
      const auto skinning = SkinningMatrices(s.rig.skeleton, s.examples.examples[e].pose);
      Eigen::Matrix3Xd a, b;
      SkinLbs(skinning, s.rig.weights, s.rig.mesh.positions, &a);
      SkinLbs(skinning, w, s.rig.mesh.positions, &b);
      cost_in += (a - s.examples.Target(e)).colwise().squaredNorm().transpose().array();
      cost_fit += (b - s.examples.Target(e)).colwise().squaredNorm().transpose().array();
    }
    int worse = 0;
    for (int v = 0; v < v_count; ++v) worse += cost_fit[v] > cost_in[v] * (1 + 1e-9) + 1e-18;
    EXPECT_EQ(worse, 0) << candidates << " candidates";
    EXPECT_LT(cost_fit.sum(), 0.8 * cost_in.sum()) << candidates;
  }
}

// Every kernel this processor runs gives Eigen's product to rounding, on
// sizes that exercise each tile and edge (rows 4..68, columns 1..13, leading
// dimensions larger than the blocks).
TEST(ProductKernelTest, EveryKernelMatchesTheReferenceProduct) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  int ran = 0;
  for (ProductKernel kernel :
       {ProductKernel::kPortable, ProductKernel::kAvx2, ProductKernel::kAvx512, ProductKernel::kAuto}) {
    if (!ProductKernelSupported(kernel)) continue;
    ++ran;
    for (int m : {4, 8, 12, 16, 20, 32, 44, 64, 68}) {
      for (int n : {1, 2, 3, 5, 6, 7, 12, 13}) {
        const int k = 3 + (m * n) % 29;
        Eigen::MatrixXd a(m + 3, k), b(k + 2, n), c = Eigen::MatrixXd::Constant(m + 1, n, 7.0);
        for (int i = 0; i < a.size(); ++i) a.data()[i] = u(rng);
        for (int i = 0; i < b.size(); ++i) b.data()[i] = u(rng);
        MultiplyBlocks(a.data(), m + 3, m, k, b.data(), k + 2, n, c.data(), m + 1, kernel);
        const Eigen::MatrixXd ref = a.topRows(m) * b.topRows(k);
        EXPECT_LT((c.topRows(m) - ref).cwiseAbs().maxCoeff(), 1e-13 * k) << m << " x " << n;
        EXPECT_EQ(c.row(m).maxCoeff(), 7.0);  // the padding row untouched
      }
    }
  }
  EXPECT_GE(ran, 2);
}

}  // namespace
}  // namespace skinfit
