#include "solver/mwe_fit.h"

#include <Eigen/Eigenvalues>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "solver/evaluation.h"
#include "solver/parallel.h"
#include "solver/validation.h"

namespace skinfit {

namespace {

constexpr int kBlock = 64;
// Per vertex and output row: 4 coefficients per influence, at most 8.
using MatM = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 32, 32>;
using VecM = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 32, 1>;
constexpr int kMaxLambdas = 64;

}  // namespace

bool MweFitOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (lambdas.empty()) return fail("lambdas must not be empty");
  if (lambdas.size() > static_cast<size_t>(kMaxLambdas)) {
    return fail("at most " + std::to_string(kMaxLambdas) + " lambdas, got " + std::to_string(lambdas.size()));
  }
  for (size_t i = 0; i < lambdas.size(); ++i) {
    if (!(lambdas[i] >= 0) || !std::isfinite(lambdas[i])) {
      return fail("lambdas must be >= 0, got " + NumberText(lambdas[i]) + " at " + std::to_string(i));
    }
    if (i > 0 && !(lambdas[i] > lambdas[i - 1])) {
      return fail("lambdas must increase, got " + NumberText(lambdas[i]) + " after " + NumberText(lambdas[i - 1]));
    }
  }
  if (!(truncation >= 0) || !std::isfinite(truncation)) {
    return fail("truncation must be >= 0, got " + NumberText(truncation));
  }
  if (threads < 0) return fail("threads must be >= 0, got " + std::to_string(threads));
  return true;
}

std::string MweFitSummary::BriefReport() const {
  std::ostringstream ss;
  ss << BriefCommon("multi-weight enveloping");
  ss << "  ridge " << lambda << " (validation: " << validation << ")\n";
  return ss.str();
}

namespace {

// Row r of the targets of examples `which` for vertices [v0, v0 + nb):
// E x nb, a strided view when the examples are one contiguous range, else
// gathered into *buffer.
using Strided = Eigen::Map<const Eigen::MatrixXd, 0, Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>>;
Strided TargetRows(const ExampleSet& ex, const std::vector<int>& which, int r, int v0, int nb,
                   Eigen::MatrixXd* buffer) {
  const int e_count = static_cast<int>(which.size());
  int first = e_count > 0 ? which[0] : -1;
  for (int e = 1; e < e_count && first >= 0; ++e)
    if (which[e] != which[0] + e) first = -1;
  const Eigen::Index ld = ex.targets.rows();
  if (first >= 0) {
    return Strided(ex.targets.data() + static_cast<size_t>(v0) * ld + 3 * first + r, e_count, nb,
                   Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>(ld, 3));
  }
  buffer->resize(e_count, nb);
  for (int e = 0; e < e_count; ++e) buffer->row(e) = ex.targets.block(3 * which[e] + r, v0, 1, nb);
  return Strided(buffer->data(), e_count, nb, Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>(e_count, 1));
}

// A set of examples the curve measures (unweighted, as Evaluate does): per
// output row, M (E x 4Ju: S_a^e(r, :) of each used joint) and M^T M.
struct CurveSet {
  const std::vector<int>* which = nullptr;
  std::vector<Eigen::MatrixXd> m, p;
};

// The fit, and (curve_sse not null) for each lambda the squared error of its
// coefficients on the training examples and on `validation`, without
// forming them: per vertex and row, the error at the unregularized solution
// x* is summed directly, and for x = x* + d the error is
// err(x*) + 2 d^T q + d^T G d with q = sum_e res*_e (S^e(r, :) o u) and G the
// set's normal matrix (no cancellation: d and res* are the small terms).
// curve_sse receives 2 x lambdas: [2 i] training, [2 i + 1] validation.
Status FitMweImpl(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training,
                  const std::vector<int>& validation, const std::vector<double>& lambdas, double truncation,
                  int threads, std::vector<MweWeights>* out, std::vector<double>* curve_sse,
                  const ProgressCallback& progress) {
  if (!rig.has_weights()) return Status::BadInput("multi-weight enveloping starts from LBS weights; the rig has none");
  if (Status valid = rig.Validate(); !valid.ok()) return valid.WithPrefix("rig");
  const int v_count = rig.mesh.vertex_count();
  const int e_count = static_cast<int>(training.size());
  if (e_count < 1) return Status::BadInput("no training examples");
  if (ex.vertex_count() != v_count) {
    return Status::BadInput("examples have " + std::to_string(ex.vertex_count()) + " vertices, the rig has " +
                            std::to_string(v_count));
  }
  for (int e : training) {
    if (e < 0 || e >= ex.size())
      return Status::BadInput("training example index " + std::to_string(e) + " out of range");
  }
  // The training examples as one contiguous range of the set, or -1.
  int first = training[0];
  for (int e = 1; e < e_count && first >= 0; ++e)
    if (training[e] != training[0] + e) first = -1;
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
    ew += ex.examples[training[e]].weight;
    sw[e] = std::sqrt(ex.examples[training[e]].weight);
  }
  const Eigen::Vector3d centroid = rig.mesh.positions.rowwise().mean();
  const double norm = std::max((rig.mesh.positions.colwise() - centroid).squaredNorm() / v_count, 1e-300) * ew;
  std::vector<Eigen::MatrixXd> mr(3, Eigen::MatrixXd(e_count, 4 * ju));
  for (int e = 0; e < e_count; ++e) {
    const std::vector<Eigen::Affine3d> s = SkinningMatrices(sk, rig.CompletePose(ex.examples[training[e]].pose));
    for (int a = 0; a < ju; ++a)
      for (int r = 0; r < 3; ++r) mr[r].block<1, 4>(e, 4 * a) = sw[e] * s[used[a]].matrix().row(r);
  }
  std::vector<Eigen::MatrixXd> pr(3), ntr(3);
  for (int r = 0; r < 3; ++r) {
    pr[r] = mr[r].transpose() * mr[r];
    ntr[r] = (sw.asDiagonal() * mr[r]).transpose();  // 4Ju x E: w_e S(r, :)
  }
  const int n_lambda = static_cast<int>(lambdas.size());
  if (curve_sse && n_lambda > kMaxLambdas) {
    return Status::BadInput("at most " + std::to_string(kMaxLambdas) + " ridge values per curve");
  }
  if (out) {
    out->assign(lambdas.size(), MweWeights());
    for (MweWeights& m : *out) {
      m.joints = w.joints;
      m.coefficients.assign(static_cast<size_t>(v_count) * k_max * 12, 0.0);
    }
  }
  CurveSet sets[2];
  bool unit_weights = true;  // every training example of weight 1
  for (int e = 0; e < e_count; ++e) unit_weights = unit_weights && sw[e] == 1.0;
  std::vector<double> vertex_sse;  // V x lambdas x 2, summed in vertex order at the end
  if (curve_sse) {
    sets[0].which = &training;
    sets[1].which = &validation;
    for (CurveSet& cs : sets) {
      const int n_set = static_cast<int>(cs.which->size());
      cs.m.assign(3, Eigen::MatrixXd(n_set, 4 * ju));
      for (int e = 0; e < n_set; ++e) {
        const std::vector<Eigen::Affine3d> sm = SkinningMatrices(sk, rig.CompletePose(ex.examples[(*cs.which)[e]].pose));
        for (int a = 0; a < ju; ++a)
          for (int r = 0; r < 3; ++r) cs.m[r].block<1, 4>(e, 4 * a) = sm[used[a]].matrix().row(r);
      }
      cs.p.resize(3);
      for (int r = 0; r < 3; ++r) cs.p[r] = cs.m[r].transpose() * cs.m[r];
    }
    vertex_sse.assign(static_cast<size_t>(v_count) * n_lambda * 2, 0.0);
  }
  const int n_blocks = (v_count + kBlock - 1) / kBlock;
  const bool ok = ParallelFor(
      n_blocks, 1, threads,
      [&](int b0, int b1) {
        Eigen::MatrixXd z, gathered, set_rows[2], set_buffer[2];
        for (int blk = b0; blk < b1; ++blk) {
          const int v0 = blk * kBlock, nb = std::min(kBlock, v_count - v0);
          for (int r = 0; r < 3; ++r) {
            const Strided br = TargetRows(ex, training, r, v0, nb, &gathered);
            z.noalias() = ntr[r] * br;
            if (curve_sse) {
              for (int si = 0; si < 2; ++si) set_rows[si] = TargetRows(ex, *sets[si].which, r, v0, nb, &set_buffer[si]);
            }
            for (int i = 0; i < nb; ++i) {
              const int v = v0 + i;
              const Eigen::Vector4d u(rig.mesh.positions(0, v), rig.mesh.positions(1, v), rig.mesh.positions(2, v),
                                      1.0);
              int sup[8], n = 0;
              for (int k = 0; k < k_max; ++k)
                if (w.weights(k, v) > 0) sup[n++] = k;
              const int m = 4 * n;
              MatM g(m, m);
              VecM h(m), x0(m);
              for (int a = 0; a < n; ++a) {
                const int ja = slot[w.joints(sup[a], v)];
                for (int c = 0; c < 4; ++c) {
                  h[4 * a + c] = u[c] * z(4 * ja + c, i) / norm;
                  x0[4 * a + c] = w.weights(sup[a], v);
                  for (int b = 0; b < n; ++b) {
                    const int jb = slot[w.joints(sup[b], v)];
                    for (int d = 0; d < 4; ++d)
                      g(4 * a + c, 4 * b + d) = u[c] * u[d] * pr[r](4 * ja + c, 4 * jb + d) / norm;
                  }
                }
              }
              const Eigen::SelfAdjointEigenSolver<MatM> eig(g);
              const VecM& sv = eig.eigenvalues();
              const double top = std::max(sv.maxCoeff(), 1e-300);
              const VecM proj = eig.eigenvectors().transpose() * (h - g * x0);
              // The solution's coordinate along eigenvector q for a lambda.
              auto step = [&](int q, double lambda) {
                return sv[q] > truncation * top && sv[q] + lambda > 0 ? proj[q] / (sv[q] + lambda) : 0.0;
              };
              auto solve = [&](double lambda) {
                VecM x = x0;
                for (int q = 0; q < m; ++q) {
                  const double c = step(q, lambda);
                  if (c != 0) x += eig.eigenvectors().col(q) * c;
                }
                return x;
              };
              if (out) {
                for (int li = 0; li < n_lambda; ++li) {
                  const VecM x = solve(lambdas[li]);
                  for (int a = 0; a < n; ++a)
                    for (int c = 0; c < 4; ++c) (*out)[li].At(v, sup[a])[4 * r + c] = x[4 * a + c];
                }
              }
              if (curve_sse) {
                const VecM xs = solve(0.0);
                VecM ds[kMaxLambdas];
                for (int li = 0; li < n_lambda; ++li) ds[li] = solve(lambdas[li]) - xs;
                int col[32];  // the support's columns of M
                for (int a = 0; a < n; ++a)
                  for (int c = 0; c < 4; ++c) col[4 * a + c] = 4 * slot[w.joints(sup[a], v)] + c;
                double* vs = &vertex_sse[static_cast<size_t>(v) * n_lambda * 2];
                for (int si = 0; si < 2; ++si) {
                  const CurveSet& cs = sets[si];
                  const Eigen::MatrixXd& mm = cs.m[r];
                  double sse0 = 0;
                  VecM q = VecM::Zero(m);
                  for (int e = 0; e < mm.rows(); ++e) {
                    double pred = 0;
                    for (int i2 = 0; i2 < m; ++i2) pred += mm(e, col[i2]) * u[i2 % 4] * xs[i2];
                    const double res = pred - set_rows[si](e, i);
                    sse0 += res * res;
                    for (int i2 = 0; i2 < m; ++i2) q[i2] += res * mm(e, col[i2]) * u[i2 % 4];
                  }
                  if (si == 0 && unit_weights) {
                    // The fit's own examples, unweighted: their normal matrix is
                    // norm * g, diagonal in g's eigenbasis, where d has the
                    // coordinates step(lambda) - step(0).
                    for (int li = 0; li < n_lambda; ++li) {
                      double quad = 0;
                      for (int qi = 0; qi < m; ++qi) {
                        const double t = step(qi, lambdas[li]) - step(qi, 0.0);
                        quad += sv[qi] * t * t;
                      }
                      vs[2 * li] += std::max(0.0, sse0 + 2 * ds[li].dot(q) + norm * quad);
                    }
                    continue;
                  }
                  MatM gs(m, m);
                  for (int i2 = 0; i2 < m; ++i2)
                    for (int j2 = 0; j2 < m; ++j2) gs(i2, j2) = u[i2 % 4] * u[j2 % 4] * cs.p[r](col[i2], col[j2]);
                  for (int li = 0; li < n_lambda; ++li) {
                    const VecM& d = ds[li];
                    vs[2 * li + si] += std::max(0.0, sse0 + 2 * d.dot(q) + d.dot(gs * d));
                  }
                }
              }
            }
          }
        }
      },
      [&](double f) { return !progress || progress("multi-weight enveloping", f); });
  if (!ok) return Status::Cancelled("multi-weight enveloping cancelled");
  if (curve_sse) {
    curve_sse->assign(2 * n_lambda, 0.0);
    for (int v = 0; v < v_count; ++v)
      for (int i = 0; i < 2 * n_lambda; ++i) (*curve_sse)[i] += vertex_sse[static_cast<size_t>(v) * 2 * n_lambda + i];
  }
  return Status::Ok();
}

}  // namespace

Status FitMweForLambdas(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training,
                        const std::vector<double>& lambdas, double truncation, int threads,
                        std::vector<MweWeights>* out, const ProgressCallback& progress) {
  return FitMweImpl(rig, ex, training, {}, lambdas, truncation, threads, out, nullptr, progress);
}

namespace {

Status FitMweStages(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training,
                    const MweFitOptions& options, MweWeights* out, MweFitSummary* sum) {
  std::string error;
  if (!options.IsValid(&error)) return Status::BadInput("multi-weight options: " + error);
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<double>& lambdas = options.lambdas;
  const ValidationPlan plan = MakeValidationPlan(training);
  sum->validation = plan.Description();
  const int steps = static_cast<int>(plan.folds.size()) + 1;  // the folds, then the final fit
  int step = 0;
  const ProgressCallback progress = [&](const std::string& stage, double f) {
    return !options.progress || options.progress(stage, (step + f) / steps);
  };
  ValidationCurve curve(static_cast<int>(lambdas.size()));
  const double diagonal = rig.mesh.BoundingBoxDiagonal();
  for (const ValidationFold& fold : plan.folds) {
    // The curve's errors without forming each lambda's coefficients.
    std::vector<double> sse;
    Status s = FitMweImpl(rig, ex, fold.fit, fold.validation, lambdas, options.truncation, options.threads, nullptr,
                          &sse, progress);
    if (!s.ok()) return s;
    for (size_t i = 0; i < lambdas.size(); ++i) {
      ErrorMetrics fit, val;
      fit.examples = static_cast<int>(fold.fit.size());
      val.examples = static_cast<int>(fold.validation.size());
      fit.vertices = val.vertices = rig.mesh.vertex_count();
      fit.diagonal = val.diagonal = diagonal;
      fit.sum_squared_error = sse[2 * i];
      val.sum_squared_error = sse[2 * i + 1];
      curve.Add(static_cast<int>(i), fit, val);
    }
    ++step;
  }
  size_t best = lambdas.size() - 1;
  if (!plan.folds.empty()) {
    best = curve.Choose();
    for (size_t i = 0; i < lambdas.size(); ++i) {
      sum->curve.push_back({lambdas[i], curve.FitErms(static_cast<int>(i)), curve.ValidationErms(static_cast<int>(i))});
    }
  } else {
    sum->validation += " (fewer than 2 training examples: the largest lambda)";
  }
  sum->lambda = lambdas[best];
  std::vector<MweWeights> final_fit;
  Status s =
      FitMweForLambdas(rig, ex, training, {sum->lambda}, options.truncation, options.threads, &final_fit, progress);
  if (!s.ok()) return s;
  *out = std::move(final_fit[0]);
  sum->timings.emplace_back("mwe", SecondsSince(t0));
  return Status::Ok();
}

}  // namespace

Status FitMwe(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training, const MweFitOptions& options,
              MweWeights* out, MweFitSummary* summary) {
  MweFitSummary sum;
  const Status s = FitMweStages(rig, ex, training, options, out, &sum);
  sum.Close(s);
  if (summary) *summary = std::move(sum);
  return s;
}

}  // namespace skinfit
