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

// What every vertex's solve shares: the joints the LBS weights use (and
// their slots), the training set's per-row matrices and the normalization.
struct MweProblem {
  const Rig* rig = nullptr;
  int v_count = 0, k_max = 0;
  std::vector<int> slot, used;  // skeleton joint -> slot among `used`, or -1
  Eigen::VectorXd sw;           // per training example: sqrt(w_e)
  double norm = 1;              // s^2 E_W
  // Per output row r: P_r = M_r^T M_r and Nt_r = (W M_r)^T, where row e of
  // M_r (E x 4Ju) is sqrt(w_e) S_a^e(r, :) for each used joint a.
  std::vector<Eigen::MatrixXd> pr, ntr;
  std::vector<double> lambdas;
  double truncation = 0;
  bool curve = false;        // the curve's sets below are filled
  CurveSet sets[2];          // training, validation
  bool unit_weights = true;  // every training example of weight 1
};

Status CheckMweInputs(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training) {
  if (!rig.has_weights()) return Status::BadInput("multi-weight enveloping starts from LBS weights; the rig has none");
  if (Status valid = rig.Validate(); !valid.ok()) return valid.WithPrefix("rig");
  const int v_count = rig.mesh.vertex_count();
  if (training.empty()) return Status::BadInput("no training examples");
  if (ex.vertex_count() != v_count) {
    return Status::BadInput("examples have " + std::to_string(ex.vertex_count()) + " vertices, the rig has " +
                            std::to_string(v_count));
  }
  for (int e : training) {
    if (e < 0 || e >= ex.size())
      return Status::BadInput("training example index " + std::to_string(e) + " out of range");
  }
  return Status::Ok();
}

// Per output row, the rows S_a^e(r, :) (times `scale[e]`, when given) of the
// used joints for the examples `which`: 3 matrices of |which| x 4Ju.
std::vector<Eigen::MatrixXd> RowMatrices(const MweProblem& p, const ExampleSet& ex, const std::vector<int>& which,
                                         const Eigen::VectorXd* scale) {
  const Skeleton& sk = p.rig->skeleton;
  const int ju = static_cast<int>(p.used.size());
  std::vector<Eigen::MatrixXd> m(3, Eigen::MatrixXd(which.size(), 4 * ju));
  for (size_t e = 0; e < which.size(); ++e) {
    const std::vector<Eigen::Affine3d> s = SkinningMatrices(sk, p.rig->CompletePose(ex.examples[which[e]].pose));
    for (int a = 0; a < ju; ++a)
      for (int r = 0; r < 3; ++r) {
        if (scale)
          m[r].block<1, 4>(e, 4 * a) = (*scale)[e] * s[p.used[a]].matrix().row(r);
        else
          m[r].block<1, 4>(e, 4 * a) = s[p.used[a]].matrix().row(r);
      }
  }
  return m;
}

MweProblem MakeMweProblem(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training,
                          const std::vector<int>& validation, const std::vector<double>& lambdas, double truncation,
                          bool curve) {
  MweProblem p;
  p.rig = &rig;
  p.v_count = rig.mesh.vertex_count();
  p.lambdas = lambdas;
  p.truncation = truncation;
  const SkinWeights& w = rig.weights;
  p.k_max = w.max_influences();
  p.slot.assign(rig.skeleton.size(), -1);
  for (int v = 0; v < p.v_count; ++v)
    for (int k = 0; k < p.k_max; ++k)
      if (w.weights(k, v) > 0 && p.slot[w.joints(k, v)] < 0) {
        p.slot[w.joints(k, v)] = static_cast<int>(p.used.size());
        p.used.push_back(w.joints(k, v));
      }
  const int e_count = static_cast<int>(training.size());
  double ew = 0;
  p.sw.resize(e_count);
  for (int e = 0; e < e_count; ++e) {
    ew += ex.examples[training[e]].weight;
    p.sw[e] = std::sqrt(ex.examples[training[e]].weight);
  }
  p.norm = std::max(MeanSquaredRadius(rig.mesh.positions), 1e-300) * ew;
  const std::vector<Eigen::MatrixXd> mr = RowMatrices(p, ex, training, &p.sw);
  p.pr.resize(3);
  p.ntr.resize(3);
  for (int r = 0; r < 3; ++r) {
    p.pr[r] = mr[r].transpose() * mr[r];
    p.ntr[r] = (p.sw.asDiagonal() * mr[r]).transpose();  // 4Ju x E: w_e S(r, :)
  }
  for (int e = 0; e < e_count; ++e) p.unit_weights = p.unit_weights && p.sw[e] == 1.0;
  p.curve = curve;
  if (curve) {
    p.sets[0].which = &training;
    p.sets[1].which = &validation;
    for (CurveSet& cs : p.sets) {
      cs.m = RowMatrices(p, ex, *cs.which, nullptr);
      cs.p.resize(3);
      for (int r = 0; r < 3; ++r) cs.p[r] = cs.m[r].transpose() * cs.m[r];
    }
  }
  return p;
}

// One vertex's system for output row r over its support (sup, n
// influences): g, h and the LBS solution x0, from z = Nt_r b.
void MweRowSystem(const MweProblem& p, int v, int r, const Eigen::Vector4d& u, const int* sup, int n,
                  const Eigen::MatrixXd& z, int i, MatM* g_out, VecM* h_out, VecM* x0_out) {
  const SkinWeights& w = p.rig->weights;
  const int m = 4 * n;
  MatM& g = *g_out;
  VecM &h = *h_out, &x0 = *x0_out;
  g.resize(m, m);
  h.resize(m);
  x0.resize(m);
  for (int a = 0; a < n; ++a) {
    const int ja = p.slot[w.joints(sup[a], v)];
    for (int c = 0; c < 4; ++c) {
      h[4 * a + c] = u[c] * z(4 * ja + c, i) / p.norm;
      x0[4 * a + c] = w.weights(sup[a], v);
      for (int b = 0; b < n; ++b) {
        const int jb = p.slot[w.joints(sup[b], v)];
        for (int d = 0; d < 4; ++d) g(4 * a + c, 4 * b + d) = u[c] * u[d] * p.pr[r](4 * ja + c, 4 * jb + d) / p.norm;
      }
    }
  }
}

// The truncated eigen-solution of one vertex's row system for any lambda.
struct MweRowSolution {
  Eigen::SelfAdjointEigenSolver<MatM> eig;
  VecM proj, x0;
  double top = 0, truncation = 0;

  MweRowSolution(const MatM& g, const VecM& h, const VecM& x0_in, double trunc)
      : eig(g), x0(x0_in), truncation(trunc) {
    top = std::max(eig.eigenvalues().maxCoeff(), 1e-300);
    proj = eig.eigenvectors().transpose() * (h - g * x0);
  }
  // The solution's coordinate along eigenvector q for a lambda.
  double Step(int q, double lambda) const {
    const VecM& sv = eig.eigenvalues();
    return sv[q] > truncation * top && sv[q] + lambda > 0 ? proj[q] / (sv[q] + lambda) : 0.0;
  }
  VecM Solve(double lambda) const {
    VecM x = x0;
    for (int q = 0; q < x0.size(); ++q) {
      const double c = Step(q, lambda);
      if (c != 0) x += eig.eigenvectors().col(q) * c;
    }
    return x;
  }
};

// The curve's squared errors of one vertex's row r for every lambda, added
// to vs (lambdas x 2: training, validation); set_rows[si] are the sets'
// targets of row r for the block, the vertex at column i.
void AddRowCurve(const MweProblem& p, int v, int r, const Eigen::Vector4d& u, const int* sup, int n,
                 const MweRowSolution& sol, const Eigen::MatrixXd* set_rows, int i, double* vs) {
  const SkinWeights& w = p.rig->weights;
  const int m = 4 * n;
  const int n_lambda = static_cast<int>(p.lambdas.size());
  const VecM xs = sol.Solve(0.0);
  VecM ds[kMaxLambdas];
  for (int li = 0; li < n_lambda; ++li) ds[li] = sol.Solve(p.lambdas[li]) - xs;
  int col[32];  // the support's columns of M
  for (int a = 0; a < n; ++a)
    for (int c = 0; c < 4; ++c) col[4 * a + c] = 4 * p.slot[w.joints(sup[a], v)] + c;
  for (int si = 0; si < 2; ++si) {
    const CurveSet& cs = p.sets[si];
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
    if (si == 0 && p.unit_weights) {
      // The fit's own examples, unweighted: their normal matrix is norm * g,
      // diagonal in g's eigenbasis, where d has the coordinates
      // step(lambda) - step(0).
      const VecM& sv = sol.eig.eigenvalues();
      for (int li = 0; li < n_lambda; ++li) {
        double quad = 0;
        for (int qi = 0; qi < m; ++qi) {
          const double t = sol.Step(qi, p.lambdas[li]) - sol.Step(qi, 0.0);
          quad += sv[qi] * t * t;
        }
        vs[2 * li] += std::max(0.0, sse0 + 2 * ds[li].dot(q) + p.norm * quad);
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

// The vertices [v0, v0 + nb) of one block: every row's solve, the
// coefficients for each lambda into *out (if not null), the curve's errors
// into vertex_sse (when p.curve).
void FitMweBlock(const MweProblem& p, const ExampleSet& ex, const std::vector<int>& training, int v0, int nb,
                 std::vector<MweWeights>* out, std::vector<double>* vertex_sse) {
  const SkinWeights& w = p.rig->weights;
  const int n_lambda = static_cast<int>(p.lambdas.size());
  Eigen::MatrixXd z, gathered, set_rows[2], set_buffer[2];
  for (int r = 0; r < 3; ++r) {
    const Strided br = TargetRows(ex, training, r, v0, nb, &gathered);
    z.noalias() = p.ntr[r] * br;
    if (p.curve) {
      for (int si = 0; si < 2; ++si) set_rows[si] = TargetRows(ex, *p.sets[si].which, r, v0, nb, &set_buffer[si]);
    }
    for (int i = 0; i < nb; ++i) {
      const int v = v0 + i;
      const Eigen::Matrix3Xd& rest = p.rig->mesh.positions;
      const Eigen::Vector4d u(rest(0, v), rest(1, v), rest(2, v), 1.0);
      int sup[8], n = 0;
      for (int k = 0; k < p.k_max; ++k)
        if (w.weights(k, v) > 0) sup[n++] = k;
      MatM g;
      VecM h, x0;
      MweRowSystem(p, v, r, u, sup, n, z, i, &g, &h, &x0);
      const MweRowSolution sol(g, h, x0, p.truncation);
      if (out) {
        for (int li = 0; li < n_lambda; ++li) {
          const VecM x = sol.Solve(p.lambdas[li]);
          for (int a = 0; a < n; ++a)
            for (int c = 0; c < 4; ++c) (*out)[li].At(v, sup[a])[4 * r + c] = x[4 * a + c];
        }
      }
      if (p.curve) {
        AddRowCurve(p, v, r, u, sup, n, sol, set_rows, i, &(*vertex_sse)[static_cast<size_t>(v) * n_lambda * 2]);
      }
    }
  }
}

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
  Status s = CheckMweInputs(rig, ex, training);
  if (!s.ok()) return s;
  const int v_count = rig.mesh.vertex_count();
  const int n_lambda = static_cast<int>(lambdas.size());
  if (curve_sse && n_lambda > kMaxLambdas) {
    return Status::BadInput("at most " + std::to_string(kMaxLambdas) + " ridge values per curve");
  }
  const MweProblem p = MakeMweProblem(rig, ex, training, validation, lambdas, truncation, curve_sse != nullptr);
  if (out) {
    out->assign(lambdas.size(), MweWeights());
    for (MweWeights& m : *out) {
      m.joints = rig.weights.joints;
      m.coefficients.assign(static_cast<size_t>(v_count) * p.k_max * 12, 0.0);
    }
  }
  std::vector<double> vertex_sse;  // V x lambdas x 2, summed in vertex order at the end
  if (curve_sse) vertex_sse.assign(static_cast<size_t>(v_count) * n_lambda * 2, 0.0);
  const int n_blocks = (v_count + kBlock - 1) / kBlock;
  const bool ok = ParallelFor(
      n_blocks, 1, threads,
      [&](int b0, int b1) {
        for (int blk = b0; blk < b1; ++blk) {
          const int v0 = blk * kBlock;
          FitMweBlock(p, ex, training, v0, std::min(kBlock, v_count - v0), out, &vertex_sse);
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
