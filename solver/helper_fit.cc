#include "solver/helper_fit.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <sstream>

#include "solver/evaluation.h"
#include "solver/validation.h"

namespace skinfit {

namespace {

using Clock = std::chrono::steady_clock;

// What one example contributes to one helper's fit: the helper's skinning
// matrix is A * X(params) * B, and c holds, per vertex, the other joints'
// blended positions minus the target.
struct ExampleTerm {
  Eigen::Matrix4d a, b;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  // kInterpolated, kTwist: turn axis
  double angle = 0;                                 // ... and full angle
  double bend = 0;                                  // kBulge: 1 - cos(theta)
  Eigen::VectorXd features;                         // kPoseDriven
  Eigen::Matrix3Xd c;
  double scale = 1;  // sqrt(example weight)
};

struct HelperData {
  HelperType type;
  std::vector<int> vertices;
  Eigen::VectorXd wh;     // the helper's weight at each vertex
  Eigen::Matrix4Xd rest;  // homogeneous rest positions
  std::vector<ExampleTerm> terms;
};

template <typename T>
using Mat4 = Eigen::Matrix<T, 4, 4>;

// X(params) for each helper type (4 x 4, in the frame between A and B).
template <typename T>
Mat4<T> HelperX(const HelperData& d, const ExampleTerm& t, const T* p) {
  Mat4<T> x = Mat4<T>::Identity();
  switch (d.type) {
    case HelperType::kInterpolated:
    case HelperType::kTwist: {
      T aa[3] = {p[0] * t.angle * t.axis.x(), p[0] * t.angle * t.axis.y(), p[0] * t.angle * t.axis.z()};
      T r[9];
      ceres::AngleAxisToRotationMatrix(aa, r);  // column major
      for (int c = 0; c < 3; ++c)
        for (int row = 0; row < 3; ++row) x(row, c) = r[3 * c + row];
      break;
    }
    case HelperType::kBulge: {
      // p: beta, axis (3, normalized here), offset (3).
      const T n = ceres::sqrt(p[1] * p[1] + p[2] * p[2] + p[3] * p[3]);
      const T ax[3] = {p[1] / n, p[2] / n, p[3] / n};
      const T k = p[0] * t.bend;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) x(r, c) = (r == c ? T(1) : T(0)) + k * ax[r] * ax[c];
      for (int r = 0; r < 3; ++r) {
        T lo = T(0);
        for (int c = 0; c < 3; ++c) lo += x(r, c) * p[4 + c];
        x(r, 3) = p[4 + r] - lo;
      }
      break;
    }
    case HelperType::kPoseDriven: {
      // p: coefficients (6 x F, row major), then bias (6).
      const int f = static_cast<int>(t.features.size());
      T y[6];
      for (int r = 0; r < 6; ++r) {
        y[r] = p[6 * f + r];
        for (int c = 0; c < f; ++c) y[r] += p[r * f + c] * t.features[c];
      }
      T rm[9];
      ceres::AngleAxisToRotationMatrix(y + 3, rm);
      for (int c = 0; c < 3; ++c)
        for (int row = 0; row < 3; ++row) x(row, c) = rm[3 * c + row];
      for (int r = 0; r < 3; ++r) x(r, 3) = y[r];
      break;
    }
  }
  return x;
}

struct ExampleResidual {
  const HelperData* d;
  int e;
  template <typename T>
  bool operator()(T const* const* params, T* residuals) const {
    const ExampleTerm& t = d->terms[e];
    const Mat4<T> m = t.a.cast<T>() * HelperX<T>(*d, t, params[0]) * t.b.cast<T>();
    for (size_t i = 0; i < d->vertices.size(); ++i) {
      const Eigen::Matrix<T, 4, 1> p = m * d->rest.col(i).cast<T>();
      for (int r = 0; r < 3; ++r) residuals[3 * i + r] = T(t.scale) * (T(d->wh[i]) * p[r] + T(t.c(r, i)));
    }
    return true;
  }
};

// Ridge on the first n parameters.
struct Ridge {
  double w;
  int n;
  template <typename T>
  bool operator()(T const* const* p, T* r) const {
    for (int i = 0; i < n; ++i) r[i] = T(w) * p[0][i];
    return true;
  }
};

int ParameterCount(const HelperBone& h) {
  switch (h.type) {
    case HelperType::kInterpolated:
    case HelperType::kTwist:
      return 1;
    case HelperType::kBulge:
      return 7;
    case HelperType::kPoseDriven:
      return 6 * 4 * static_cast<int>(h.drivers.size()) + 6;
  }
  return 0;
}

void ToParameters(const HelperBone& h, std::vector<double>* p) {
  p->assign(ParameterCount(h), 0.0);
  switch (h.type) {
    case HelperType::kInterpolated:
    case HelperType::kTwist:
      (*p)[0] = h.alpha;
      break;
    case HelperType::kBulge:
      (*p)[0] = h.beta;
      for (int i = 0; i < 3; ++i) (*p)[1 + i] = h.axis[i], (*p)[4 + i] = h.offset[i];
      break;
    case HelperType::kPoseDriven: {
      const int f = static_cast<int>(h.coefficients.cols());
      for (int r = 0; r < 6; ++r) {
        for (int c = 0; c < f; ++c) (*p)[r * f + c] = h.coefficients(r, c);
        (*p)[6 * f + r] = h.bias[r];
      }
      break;
    }
  }
}

void FromParameters(const std::vector<double>& p, HelperBone* h) {
  switch (h->type) {
    case HelperType::kInterpolated:
    case HelperType::kTwist:
      h->alpha = p[0];
      break;
    case HelperType::kBulge:
      h->beta = p[0];
      h->axis = Eigen::Vector3d(p[1], p[2], p[3]).normalized();
      h->offset = Eigen::Vector3d(p[4], p[5], p[6]);
      break;
    case HelperType::kPoseDriven: {
      const int f = static_cast<int>(h->coefficients.cols());
      for (int r = 0; r < 6; ++r) {
        for (int c = 0; c < f; ++c) h->coefficients(r, c) = p[r * f + c];
        h->bias[r] = p[6 * f + r];
      }
      break;
    }
  }
}

// Where joint j is bound, inverted (as AddHelperJoint binds helpers).
Eigen::Affine3d BindInverse(const Skeleton& sk, int j) {
  if (sk.deforms[j]) return sk.inverse_bind[j];
  std::vector<Eigen::Affine3d> g;
  ComputeGlobalTransforms(sk, RestPose(sk), &g);
  return g[j].inverse();
}

// Checks the options and makes the validation split of `training`.
Status HelperSplit(const HelperFitOptions& o, const std::vector<int>& training, ValidationFold* fold,
                   HelperFitSummary* sum) {
  std::string error;
  if (!o.IsValid(&error)) return Status::BadInput("helper fit options: " + error);
  const ValidationPlan plan = MakeValidationPlan(training);
  sum->validation = plan.Description();
  if (plan.scheme != ValidationPlan::Scheme::kEveryNth) {
    return Status::BadInput("helpers need at least " + std::to_string(kMinTrainingForSplit) +
                            " training examples (every " + std::to_string(kValidationEvery) + "th validates), got " +
                            std::to_string(training.size()));
  }
  *fold = plan.folds[0];
  return Status::Ok();
}

double ValidationErms(const Rig& rig, const ExampleSet& ex, const std::vector<int>& val, int threads) {
  ErrorMetrics m;
  if (!Evaluate(rig, ex, val, Deformer::kLbs, threads, &m).ok()) return std::numeric_limits<double>::infinity();
  return m.erms;
}

// Alternation on an already split set: weights, then every helper's
// parameters, while the validation erms improves. Leaves the best state.
Status Alternate(Rig* rig, const ExampleSet& ex, const ValidationFold& fold, const HelperFitOptions& o, int* rounds,
                 double* best_erms) {
  const std::vector<int>& val = fold.validation;
  Rig best = *rig;
  *best_erms = std::numeric_limits<double>::infinity();
  int stale = 0;
  for (int round = 0; round < o.max_rounds; ++round) {
    Rig trial = *rig;
    Status s = FitWeights(*rig, ex, fold.fit, o.weights, &trial.weights, nullptr, nullptr);
    if (!s.ok()) return s;
    *rig = trial;
    const double erms = ValidationErms(*rig, ex, val, o.weights.threads);
    ++*rounds;
    if (erms < *best_erms * (1 - o.tolerance)) {
      *best_erms = erms;
      best = *rig;
      stale = 0;
    } else if (++stale >= o.patience) {
      break;
    }
    for (size_t h = 0; h < rig->helpers.size(); ++h) {
      s = FitHelperParameters(rig, static_cast<int>(h), ex, fold.fit, o);
      if (!s.ok()) return s;
    }
  }
  *rig = best;
  return Status::Ok();
}

// The weights of `fitted` (helpers fixed) refitted on all training examples.
Status FinishOnAllTraining(const Rig& fitted, const ExampleSet& ex, const std::vector<int>& training,
                           const HelperFitOptions& o, Rig* rig) {
  Rig final_rig = fitted;
  Status s = FitWeights(fitted, ex, training, o.weights, &final_rig.weights, nullptr, nullptr);
  if (!s.ok()) return s;
  *rig = final_rig;
  return Status::Ok();
}

// A helper fit: the validation split of `training`, then `body(fold, sum,
// &fitted)` (which alternates and places helpers on the split), then the
// weights of `fitted` refitted on all training examples into *rig, and the
// summary closed with the outcome and the time. *rig changes only on success.
template <typename Fn>
Status RunHelperStage(const ExampleSet& ex, const std::vector<int>& training, const HelperFitOptions& o, Rig* rig,
                      HelperFitSummary* summary, Fn body) {
  const auto t0 = Clock::now();
  HelperFitSummary sum;
  ValidationFold fold;
  Rig fitted = *rig;
  Status s = HelperSplit(o, training, &fold, &sum);
  if (s.ok()) s = ReportProgress(o.progress, "helpers", 0.0);
  if (s.ok()) s = body(fold, &sum, &fitted);
  if (s.ok()) s = ReportProgress(o.progress, "helpers", 0.95);
  if (s.ok()) s = FinishOnAllTraining(fitted, ex, training, o, rig);
  if (s.ok()) s = ReportProgress(o.progress, "helpers", 1.0);
  sum.timings.emplace_back("helpers", SecondsSince(t0));
  sum.Close(s);
  if (summary) *summary = std::move(sum);
  return s;
}

}  // namespace

bool HelperFitOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (!weights.IsValid(error)) return false;
  if (max_rounds < 1) return fail("max_rounds must be >= 1, got " + std::to_string(max_rounds));
  if (!(tolerance > 0) || !std::isfinite(tolerance)) return fail("tolerance must be > 0, got " + NumberText(tolerance));
  if (patience < 1) return fail("patience must be >= 1, got " + std::to_string(patience));
  if (ceres_iterations < 1) return fail("ceres_iterations must be >= 1, got " + std::to_string(ceres_iterations));
  if (!(ridge >= 0) || !std::isfinite(ridge)) return fail("ridge must be >= 0, got " + NumberText(ridge));
  if (max_helpers < 0) return fail("max_helpers must be >= 0, got " + std::to_string(max_helpers));
  if (!(keep_threshold > 0) || !std::isfinite(keep_threshold)) {
    return fail("keep_threshold must be > 0, got " + NumberText(keep_threshold));
  }
  if (joints_per_step < 1) return fail("joints_per_step must be >= 1, got " + std::to_string(joints_per_step));
  if (types.empty()) return fail("types must not be empty");
  return true;
}

std::string HelperFitSummary::BriefReport() const {
  std::ostringstream ss;
  ss << BriefCommon("helper fit");
  ss << "  " << rounds << " alternations, validation (" << validation << ") erms " << validation_erms_before << " -> "
     << validation_erms_after << "\n";
  for (const std::string& line : log) ss << "  " << line << "\n";
  return ss.str();
}

Status FitHelperParameters(Rig* rig, int index, const ExampleSet& ex, const std::vector<int>& training,
                           const HelperFitOptions& options) {
  HelperBone& h = rig->helpers[index];
  const Skeleton& sk = rig->skeleton;
  const int hj = h.helper_joint;
  HelperData d;
  d.type = h.type;
  for (int v = 0; v < rig->weights.vertex_count(); ++v) {
    for (int k = 0; k < rig->weights.max_influences(); ++k) {
      if (rig->weights.joints(k, v) == hj && rig->weights.weights(k, v) > 0) {
        d.vertices.push_back(v);
        break;
      }
    }
  }
  if (d.vertices.empty()) return Status::Ok();  // no vertex uses it: nothing decides its parameters
  const int nv = static_cast<int>(d.vertices.size());
  d.wh.resize(nv);
  d.rest.resize(4, nv);
  for (int i = 0; i < nv; ++i) {
    const int v = d.vertices[i];
    d.rest.col(i) << rig->mesh.positions.col(v), 1.0;
    d.wh[i] = 0;
    for (int k = 0; k < rig->weights.max_influences(); ++k)
      if (rig->weights.joints(k, v) == hj) d.wh[i] += rig->weights.weights(k, v);
  }
  const int j = h.joint;
  const Eigen::Affine3d bind_inv = BindInverse(sk, j);
  for (int e : training) {
    const Pose pose = rig->CompletePose(ex.examples[e].pose);
    std::vector<Eigen::Affine3d> g, s;
    ComputeGlobalTransforms(sk, pose, &g);
    ComputeSkinningMatrices(sk, g, &s);
    ExampleTerm t;
    t.scale = std::sqrt(ex.examples[e].weight);
    t.c.resize(3, nv);
    for (int i = 0; i < nv; ++i) {
      const int v = d.vertices[i];
      Eigen::Vector3d sum = -ex.targets.block<3, 1>(3 * e, v);
      for (int k = 0; k < rig->weights.max_influences(); ++k) {
        const int jk = rig->weights.joints(k, v);
        if (jk == hj || rig->weights.weights(k, v) == 0) continue;
        sum += rig->weights.weights(k, v) * (s[jk] * rig->mesh.positions.col(v));
      }
      t.c.col(i) = sum;
    }
    const int parent = sk.parents[j];
    const Eigen::Affine3d gp = parent >= 0 ? g[parent] : Eigen::Affine3d::Identity();
    switch (h.type) {
      case HelperType::kInterpolated:
      case HelperType::kTwist: {
        const Trs& lj = pose.local[j];
        t.a = (gp * Eigen::Translation3d(lj.translation) * sk.rest[j].rotation).matrix();
        t.b = (Eigen::Affine3d(lj.scale.asDiagonal()) * sk.inverse_bind[hj]).matrix();
        const Eigen::Quaterniond rel = RelativeRotation(sk, pose, j);
        if (h.type == HelperType::kInterpolated) {
          const Eigen::AngleAxisd aa(rel);
          t.angle = aa.angle();
          t.axis = aa.axis();
        } else {
          t.angle = TwistAngle(rel, h.axis);
          t.axis = h.axis.normalized();
        }
        break;
      }
      case HelperType::kBulge:
        t.a = g[j].matrix();
        t.b = bind_inv.matrix();
        t.bend = 1 - std::cos(Eigen::AngleAxisd(RelativeRotation(sk, pose, h.driver)).angle());
        break;
      case HelperType::kPoseDriven: {
        t.a = g[j].matrix();
        t.b = sk.inverse_bind[hj].matrix();
        t.features.resize(4 * h.drivers.size());
        for (size_t i = 0; i < h.drivers.size(); ++i) {
          const Eigen::Quaterniond q = RelativeRotation(sk, pose, h.drivers[i]);
          const double sign = q.w() < 0 ? -1.0 : 1.0;
          t.features.segment<4>(4 * i) << sign * q.x(), sign * q.y(), sign * q.z(), sign * q.w() - 1;
        }
        break;
      }
    }
    d.terms.push_back(std::move(t));
  }
  std::vector<double> params;
  ToParameters(h, &params);
  ceres::Problem problem;
  for (int e = 0; e < static_cast<int>(d.terms.size()); ++e) {
    auto* cost = new ceres::DynamicAutoDiffCostFunction<ExampleResidual, 8>(new ExampleResidual{&d, e});
    cost->AddParameterBlock(static_cast<int>(params.size()));
    cost->SetNumResiduals(3 * nv);
    problem.AddResidualBlock(cost, nullptr, params.data());
  }
  if (h.type == HelperType::kPoseDriven && options.ridge > 0) {
    // Ridge on the coefficients, in the units of the data (the rest scale).
    const Eigen::Vector3d centroid = rig->mesh.positions.rowwise().mean();
    const double s = std::sqrt((rig->mesh.positions.colwise() - centroid).squaredNorm() / rig->mesh.vertex_count());
    const double w = std::sqrt(options.ridge * nv * d.terms.size()) * s;
    const int nc = static_cast<int>(params.size()) - 6;
    auto* cost = new ceres::DynamicAutoDiffCostFunction<Ridge, 8>(new Ridge{w, nc});
    cost->AddParameterBlock(static_cast<int>(params.size()));
    cost->SetNumResiduals(nc);
    problem.AddResidualBlock(cost, nullptr, params.data());
  }
  ceres::Solver::Options so;
  so.max_num_iterations = options.ceres_iterations;
  so.linear_solver_type = ceres::DENSE_QR;
  so.num_threads = 1;  // results independent of the thread count
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  if (!summary.IsSolutionUsable()) return Status::FitFailed("helper '" + h.name + "': " + summary.message);
  for (double x : params)
    if (!std::isfinite(x)) return Status::FitFailed("helper '" + h.name + "': parameters went non-finite");
  FromParameters(params, &h);
  UpdateHelperRest(h, &rig->skeleton);
  return Status::Ok();
}

Status FitWeightsAndHelpers(Rig* rig, const ExampleSet& ex, const std::vector<int>& training, const HelperFitOptions& o,
                            HelperFitSummary* summary) {
  return RunHelperStage(ex, training, o, rig, summary,
                        [&](const ValidationFold& fold, HelperFitSummary* sum, Rig* fitted) {
                          double best = 0;
                          const Status s = Alternate(fitted, ex, fold, o, &sum->rounds, &best);
                          sum->validation_erms_after = best;
                          return s;
                        });
}

namespace {

// The helpers placement may try at joint j of `current` (named, bound and
// started so that the weight fit sees them move).
std::vector<HelperBone> ProposedHelpers(const Rig& current, int j, const HelperFitOptions& o) {
  std::vector<HelperBone> out;
  for (HelperType type : o.types) {
    HelperBone h;
    h.type = type;
    h.joint = j;
    h.name = std::string("skinfit_") + HelperTypeName(type) + "_" + current.skeleton.names[j];
    if (current.skeleton.Find(h.name) >= 0) continue;
    h.axis = BoneAxis(current.skeleton, j);
    if (type == HelperType::kBulge) {
      int child = -1;
      for (int c = j + 1; c < current.skeleton.size() && child < 0; ++c)
        if (current.skeleton.parents[c] == j) child = c;
      if (child < 0) continue;
      h.driver = child;
      h.offset = 0.5 * current.skeleton.rest[child].translation;
      h.axis = h.axis.unitOrthogonal();
      h.beta = 0.1;
    }
    if (type == HelperType::kPoseDriven) {
      h.drivers = {j};
      h.coefficients = Eigen::MatrixXd::Zero(6, 4);
    }
    out.push_back(h);
  }
  return out;
}

// The deforming, non-helper joints of `current`, by the squared residual
// their vertices carry on the fit examples (weighted by the weights), largest
// first.
Status JointsByResidual(const Rig& current, const ExampleSet& ex, const std::vector<int>& fit, int threads,
                        std::vector<std::pair<double, int>>* load) {
  ErrorMetrics m;
  Status s = Evaluate(current, ex, fit, Deformer::kLbs, threads, &m);
  if (!s.ok()) return s;
  load->clear();
  for (int j = 0; j < current.skeleton.size(); ++j) load->emplace_back(0.0, j);
  for (int v = 0; v < current.weights.vertex_count(); ++v)
    for (int k = 0; k < current.weights.max_influences(); ++k)
      (*load)[current.weights.joints(k, v)].first +=
          current.weights.weights(k, v) * m.per_vertex_rmse[v] * m.per_vertex_rmse[v];
  std::sort(load->begin(), load->end(),
            [](const auto& a, const auto& b) { return a.first != b.first ? a.first > b.first : a.second < b.second; });
  return Status::Ok();
}

}  // namespace

Status FitHelpersAuto(Rig* rig, const ExampleSet& ex, const std::vector<int>& training, const HelperFitOptions& o,
                      HelperFitSummary* summary) {
  return RunHelperStage(
      ex, training, o, rig, summary, [&](const ValidationFold& fold, HelperFitSummary* sum, Rig* fitted) {
        // The fit without (new) helpers.
        Rig& current = *fitted;
        double current_erms = 0;
        Status s = Alternate(&current, ex, fold, o, &sum->rounds, &current_erms);
        if (!s.ok()) return s;
        sum->validation_erms_before = current_erms;
        sum->log.push_back("no new helper: validation erms " + std::to_string(current_erms));
        for (int step = 0; step < o.max_helpers; ++step) {
          std::vector<std::pair<double, int>> load;
          if (!JointsByResidual(current, ex, fold.fit, o.weights.threads, &load).ok()) break;
          Rig best_trial;
          double best_erms = current_erms;
          std::string best_name;
          int tried_joints = 0;
          for (const auto& [res, j] : load) {
            if (tried_joints >= o.joints_per_step || res <= 0) break;
            bool is_helper = false;
            for (const HelperBone& h : current.helpers) is_helper = is_helper || h.helper_joint == j;
            if (is_helper || !current.skeleton.deforms[j]) continue;
            ++tried_joints;
            s = ReportProgress(
                o.progress, "helpers",
                (step + static_cast<double>(tried_joints - 1) / o.joints_per_step) / (o.max_helpers + 1));
            if (!s.ok()) return s;
            for (HelperBone h : ProposedHelpers(current, j, o)) {
              Rig trial = current;
              // Not the identity with no weight: the helper starts moving (alpha
              // 0.5, beta 0.1) and joins the candidates of the weight fit.
              if (!AddHelperJoint(&h, &trial.skeleton).ok()) continue;
              trial.helpers.push_back(h);
              int rounds = 0;
              double erms = 0;
              const Status ts = Alternate(&trial, ex, fold, o, &rounds, &erms);
              sum->rounds += rounds;
              if (!ts.ok()) {
                sum->warnings.push_back("trial " + h.name + " failed: " + ts.message());
                sum->log.push_back("try " + h.name + ": failed (" + ts.message() + ")");
                continue;
              }
              sum->log.push_back("try " + h.name + ": validation erms " + std::to_string(erms));
              if (erms < best_erms) {
                best_erms = erms;
                best_trial = trial;
                best_name = h.name;
              }
            }
          }
          // A gain must be relative and above rounding (erms 1e-6 is 1e-9 of the diagonal).
          if (best_name.empty() || !(best_erms < current_erms * (1 - o.keep_threshold)) ||
              current_erms - best_erms < 1e-6) {
            sum->log.push_back("stop: no helper lowers the validation erms by " +
                               std::to_string(o.keep_threshold * 100) + "%");
            break;
          }
          sum->log.push_back("keep " + best_name);
          current = best_trial;
          current_erms = best_erms;
        }
        sum->validation_erms_after = current_erms;
        return Status::Ok();
      });
}

}  // namespace skinfit
