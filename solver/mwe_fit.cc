#include "solver/mwe_fit.h"

#include <Eigen/Eigenvalues>
#include <chrono>
#include <cmath>
#include <limits>

#include "solver/evaluation.h"
#include "solver/parallel.h"

namespace skinfit {

namespace {

constexpr int kBlock = 64;

double ErmsOf(const Rig& rig, const MweWeights& mwe, const ExampleSet& ex, const std::vector<int>& which, int threads,
              double* sq_sum = nullptr) {
  Rig r = rig;
  r.mwe = mwe;
  ErrorMetrics m;
  if (!Evaluate(r, ex, which, Deformer::kMwe, threads, &m).ok()) return std::numeric_limits<double>::infinity();
  if (sq_sum) *sq_sum = m.rmse * m.rmse * m.examples * m.vertices;
  return m.erms;
}

}  // namespace

bool MweFitOptions::IsValid(std::string* error) const {
  if (lambdas.empty()) {
    if (error) *error = "lambdas must not be empty";
    return false;
  }
  for (double l : lambdas) {
    if (!(l >= 0) || !std::isfinite(l)) {
      if (error) *error = "lambdas must be >= 0";
      return false;
    }
  }
  if (!(truncation >= 0) || !std::isfinite(truncation)) {
    if (error) *error = "truncation must be >= 0";
    return false;
  }
  if (threads < 0) {
    if (error) *error = "threads must be >= 0";
    return false;
  }
  return true;
}

Status FitMweForLambdas(const Rig& rig, const ExampleSet& ex, const std::vector<double>& lambdas, double truncation,
                        int threads, std::vector<MweWeights>* out) {
  if (!rig.has_weights()) return Status::BadInput("multi-weight enveloping starts from LBS weights; the rig has none");
  const int v_count = rig.mesh.vertex_count();
  const int e_count = ex.training;
  if (e_count < 1) return Status::BadInput("no training examples");
  const SkinWeights& w = rig.weights;
  const int k_max = w.max_influences();
  const Skeleton& sk = rig.skeleton;
  // Joints used by the weights, and their slot in the per-row matrices.
  std::vector<int> slot(sk.size(), -1), used;
  for (int v = 0; v < v_count; ++v)
    for (int k = 0; k < k_max; ++k)
      if (w.weights(k, v) > 0 && slot[w.joints(k, v)] < 0) {
        slot[w.joints(k, v)] = static_cast<int>(used.size());
        used.push_back(w.joints(k, v));
      }
  const int ju = static_cast<int>(used.size());
  // Per output row r: M_r (E x 4Ju), row e = sqrt(w_e) S_a^e(r, :) for each
  // used joint a. P_r = M_r^T M_r; and Nt_r = (W M_r)^T for the targets.
  double ew = 0;
  Eigen::VectorXd sw(e_count);
  for (int e = 0; e < e_count; ++e) {
    ew += ex.examples[e].weight;
    sw[e] = std::sqrt(ex.examples[e].weight);
  }
  const Eigen::Vector3d centroid = rig.mesh.positions.rowwise().mean();
  const double norm =
      std::max((rig.mesh.positions.colwise() - centroid).squaredNorm() / v_count, 1e-300) * ew;
  std::vector<Eigen::MatrixXd> mr(3, Eigen::MatrixXd(e_count, 4 * ju));
  for (int e = 0; e < e_count; ++e) {
    const std::vector<Eigen::Affine3d> s = SkinningMatrices(sk, rig.CompletePose(ex.examples[e].pose));
    for (int a = 0; a < ju; ++a)
      for (int r = 0; r < 3; ++r) mr[r].block<1, 4>(e, 4 * a) = sw[e] * s[used[a]].matrix().row(r);
  }
  std::vector<Eigen::MatrixXd> pr(3), ntr(3);
  for (int r = 0; r < 3; ++r) {
    pr[r] = mr[r].transpose() * mr[r];
    ntr[r] = (sw.asDiagonal() * mr[r]).transpose();  // 4Ju x E: w_e S(r, :)
  }
  out->assign(lambdas.size(), MweWeights());
  for (MweWeights& m : *out) {
    m.joints = w.joints;
    m.coefficients.assign(static_cast<size_t>(v_count) * k_max * 12, 0.0);
  }
  const int n_blocks = (v_count + kBlock - 1) / kBlock;
  const double* t = ex.targets.data();
  const Eigen::Index ld = ex.targets.rows();
  ParallelFor(n_blocks, 1, threads, [&](int b0, int b1) {
    Eigen::MatrixXd z;
    for (int blk = b0; blk < b1; ++blk) {
      const int v0 = blk * kBlock, nb = std::min(kBlock, v_count - v0);
      for (int r = 0; r < 3; ++r) {
        // Row r of every training example's targets: stride 3 inside a column.
        const Eigen::Map<const Eigen::MatrixXd, 0, Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>> br(
            t + static_cast<size_t>(v0) * ld + r, e_count, nb, Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>(ld, 3));
        z.noalias() = ntr[r] * br;
        for (int i = 0; i < nb; ++i) {
          const int v = v0 + i;
          const Eigen::Vector4d u(rig.mesh.positions(0, v), rig.mesh.positions(1, v), rig.mesh.positions(2, v), 1.0);
          int sup[8], n = 0;
          for (int k = 0; k < k_max; ++k)
            if (w.weights(k, v) > 0) sup[n++] = k;
          const int m = 4 * n;
          Eigen::MatrixXd g(m, m);
          Eigen::VectorXd h(m), x0(m);
          for (int a = 0; a < n; ++a) {
            const int ja = slot[w.joints(sup[a], v)];
            for (int c = 0; c < 4; ++c) {
              h[4 * a + c] = u[c] * z(4 * ja + c, i) / norm;
              x0[4 * a + c] = w.weights(sup[a], v);
              for (int b = 0; b < n; ++b) {
                const int jb = slot[w.joints(sup[b], v)];
                for (int d = 0; d < 4; ++d) g(4 * a + c, 4 * b + d) = u[c] * u[d] * pr[r](4 * ja + c, 4 * jb + d) / norm;
              }
            }
          }
          const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(g);
          const Eigen::VectorXd& sv = eig.eigenvalues();
          const double top = std::max(sv.maxCoeff(), 1e-300);
          const Eigen::VectorXd proj = eig.eigenvectors().transpose() * (h - g * x0);
          for (size_t li = 0; li < lambdas.size(); ++li) {
            Eigen::VectorXd x = x0;
            for (int q = 0; q < m; ++q) {
              if (sv[q] > truncation * top && sv[q] + lambdas[li] > 0) {
                x += eig.eigenvectors().col(q) * (proj[q] / (sv[q] + lambdas[li]));
              }
            }
            for (int a = 0; a < n; ++a)
              for (int c = 0; c < 4; ++c) (*out)[li].At(v, sup[a])[4 * r + c] = x[4 * a + c];
          }
        }
      }
    }
  });
  return Status::Ok();
}

Status FitMwe(const Rig& rig, ExampleSet* ex, const MweFitOptions& options, MweWeights* out, MweFitSummary* summary) {
  std::string error;
  if (!options.IsValid(&error)) return Status::BadInput("multi-weight options: " + error);
  const auto t0 = std::chrono::steady_clock::now();
  MweFitSummary sum;
  const int all = ex->training;
  const std::vector<double>& lambdas = options.lambdas;
  std::vector<double> val_sq(lambdas.size(), 0.0), fit_erms(lambdas.size(), 0.0), val_erms(lambdas.size(), 0.0);
  Status s;
  if (all >= 8) {
    sum.validation = "every 4th training example";
    std::vector<int> val;
    for (int e = 3; e < all; e += 4) val.push_back(e);
    const std::vector<int> perm = ex->MoveToEndOfTraining(val);
    ex->training = all - static_cast<int>(val.size());
    std::vector<int> val_idx;
    for (int e = ex->training; e < all; ++e) val_idx.push_back(e);
    std::vector<MweWeights> fits;
    s = FitMweForLambdas(rig, *ex, lambdas, options.truncation, options.threads, &fits);
    if (s.ok()) {
      for (size_t i = 0; i < lambdas.size(); ++i) {
        fit_erms[i] = ErmsOf(rig, fits[i], *ex, ex->TrainingIndices(), options.threads);
        val_erms[i] = ErmsOf(rig, fits[i], *ex, val_idx, options.threads);
      }
    }
    ex->training = all;
    ex->RestoreOrder(perm);
  } else if (all >= 2) {
    sum.validation = "leave-one-out";
    for (int held = 0; held < all && s.ok(); ++held) {
      const std::vector<int> perm = ex->MoveToEndOfTraining({held});
      ex->training = all - 1;
      std::vector<MweWeights> fits;
      s = FitMweForLambdas(rig, *ex, lambdas, options.truncation, options.threads, &fits);
      if (s.ok()) {
        for (size_t i = 0; i < lambdas.size(); ++i) {
          double sq = 0;
          ErmsOf(rig, fits[i], *ex, {all - 1}, options.threads, &sq);
          val_sq[i] += sq;
          fit_erms[i] += ErmsOf(rig, fits[i], *ex, ex->TrainingIndices(), options.threads) / all;
        }
      }
      ex->training = all;
      ex->RestoreOrder(perm);
    }
    // erms over all held-out folds together.
    const double d = rig.mesh.BoundingBoxDiagonal();
    for (size_t i = 0; i < lambdas.size(); ++i) {
      val_erms[i] = 1000 * std::sqrt(val_sq[i]) / (std::sqrt(3.0 * all * rig.mesh.vertex_count()) * d);
    }
  } else {
    sum.validation = "none (one training example: the largest lambda)";
  }
  if (!s.ok()) return s;
  size_t best = lambdas.size() - 1;
  if (all >= 2) {
    for (size_t i = 0; i < lambdas.size(); ++i) {
      if (val_erms[i] < val_erms[best] || (val_erms[i] == val_erms[best] && lambdas[i] > lambdas[best])) best = i;
    }
    for (size_t i = 0; i < lambdas.size(); ++i) sum.curve.push_back({lambdas[i], fit_erms[i], val_erms[i]});
  }
  sum.lambda = lambdas[best];
  std::vector<MweWeights> final_fit;
  s = FitMweForLambdas(rig, *ex, {sum.lambda}, options.truncation, options.threads, &final_fit);
  if (!s.ok()) return s;
  *out = std::move(final_fit[0]);
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (summary) *summary = sum;
  return Status::Ok();
}

}  // namespace skinfit
