#include "model/work_limits.h"
#include "solver/helper_fit.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <sstream>

#include "model/lbs.h"
#include "solver/evaluation.h"
#include "solver/free_helper.h"
#include "solver/parallel.h"
#include "solver/helper_fit_internal.h"
#include "solver/validation.h"

namespace skinfit {

using namespace helper_fit_internal;  // NOLINT: the helper fit's own pieces

namespace {

using Clock = std::chrono::steady_clock;

// What one example contributes to one helper's fit: the helper's skinning
// matrix is A * X(params) * B, and c holds, per vertex, the other joints'
// blended positions minus the target.
struct ExampleTerm {
  Eigen::Matrix4d a, b;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  // kInterpolated, kTwist: turn axis
  double angle = 0;                                 // ... and full angle
  Eigen::Vector3d axis2 = Eigen::Vector3d::UnitX();  // kSwingTwist: the second turn (the first above)
  double angle2 = 0;
  Eigen::Vector3d bend = Eigen::Vector3d::Zero();  // kBulge: the gain's basis at theta
  Eigen::VectorXd features;                         // kPoseDriven
  Eigen::Matrix3Xd c;                               // per vertex: the other joints' blend minus the target
  Eigen::Matrix<double, 3, 4> q = Eigen::Matrix<double, 3, 4>::Zero();  // ExampleResidual's Q
  double scale = 1;                                                     // sqrt(example weight)
};

struct HelperData {
  HelperType type;
  std::vector<int> vertices;
  Eigen::VectorXd wh;                           // the helper's weight at each vertex
  Eigen::Matrix4Xd rest;                        // homogeneous rest positions
  Eigen::Matrix4d l = Eigen::Matrix4d::Zero();  // ExampleResidual's L
  Eigen::Affine3d to_joint = Eigen::Affine3d::Identity();  // bind space to the joint's frame
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();        // kPoseDriven: its rest in the joint's frame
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
    case HelperType::kSwingTwist: {
      // p: the swing's fraction, the twist's.
      T a1[3] = {p[0] * t.angle * t.axis.x(), p[0] * t.angle * t.axis.y(), p[0] * t.angle * t.axis.z()};
      T a2[3] = {p[1] * t.angle2 * t.axis2.x(), p[1] * t.angle2 * t.axis2.y(), p[1] * t.angle2 * t.axis2.z()};
      T r1[9], r2[9];
      ceres::AngleAxisToRotationMatrix(a1, r1);
      ceres::AngleAxisToRotationMatrix(a2, r2);
      for (int row = 0; row < 3; ++row)
        for (int c = 0; c < 3; ++c) {
          T sum = T(0);
          for (int k = 0; k < 3; ++k) sum += r1[3 * k + row] * r2[3 * c + k];
          x(row, c) = sum;
        }
      break;
    }
    case HelperType::kBulge: {
      // p: the gains (3), axis (3, normalized here), offset (3).
      const T n = ceres::sqrt(p[3] * p[3] + p[4] * p[4] + p[5] * p[5]);
      const T ax[3] = {p[3] / n, p[4] / n, p[5] / n};
      const T k = p[0] * t.bend[0] + p[1] * t.bend[1] + p[2] * t.bend[2];
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) x(r, c) = (r == c ? T(1) : T(0)) + k * ax[r] * ax[c];
      for (int r = 0; r < 3; ++r) {
        T lo = T(0);
        for (int c = 0; c < 3; ++c) lo += x(r, c) * p[6 + c];
        x(r, 3) = p[6 + r] - lo;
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
      for (int r = 0; r < 3; ++r) x(r, 3) = y[r] + d.offset[r];
      break;
    }
  }
  return x;
}

// One example's data term, sum_i |w_i M x_i + c_i|^2 with M the top rows
// of A X(params) B, reduced to 12 residuals whatever the vertex count: with
// G = sum_i w_i^2 x_i x_i^T = L L^T and Q = (sum_i w_i c_i x_i^T) L^-T, the
// sum is |M L + Q|_F^2 plus a constant (solver time no longer grows with
// the helper's vertices).
struct ExampleResidual {
  const HelperData* d;
  int e;
  template <typename T>
  bool operator()(T const* const* params, T* residuals) const {
    const ExampleTerm& t = d->terms[e];
    const Mat4<T> m = t.a.cast<T>() * HelperX<T>(*d, t, params[0]) * t.b.cast<T>();
    const Eigen::Matrix<T, 3, 4> r = m.template topRows<3>() * d->l.cast<T>() + t.q.cast<T>();
    for (int c = 0; c < 4; ++c)
      for (int row = 0; row < 3; ++row) residuals[3 * c + row] = T(t.scale) * r(row, c);
    return true;
  }
};
constexpr int kReducedResiduals = 12;

// ExampleResidual on one parameter block, for ceres::AutoDiffCostFunction.
struct FixedSizeResidual {
  ExampleResidual inner;
  template <typename T>
  bool operator()(const T* p, T* residuals) const {
    const T* blocks[1] = {p};
    return inner(blocks, residuals);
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

constexpr int kBulgeParameters = 9;

int ParameterCount(const HelperBone& h) {
  switch (h.type) {
    case HelperType::kInterpolated:
    case HelperType::kTwist:
      return 1;
    case HelperType::kSwingTwist:
      return 2;
    case HelperType::kBulge:
      return kBulgeParameters;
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
    case HelperType::kSwingTwist:
      (*p)[0] = h.swing_fraction;
      (*p)[1] = h.alpha;
      break;
    case HelperType::kBulge:
      (*p)[0] = h.beta;
      (*p)[1] = h.beta_linear;
      (*p)[2] = h.beta_cubic;
      for (int i = 0; i < 3; ++i) (*p)[3 + i] = h.axis[i], (*p)[6 + i] = h.offset[i];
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
    case HelperType::kSwingTwist:
      h->swing_fraction = p[0];
      h->alpha = p[1];
      break;
    case HelperType::kBulge:
      h->beta = p[0];
      h->beta_linear = p[1];
      h->beta_cubic = p[2];
      h->axis = Eigen::Vector3d(p[3], p[4], p[5]).normalized();
      h->offset = Eigen::Vector3d(p[6], p[7], p[8]);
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

}  // namespace

namespace helper_fit_internal {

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

Status FitTowardPrior(const Rig& rig, const SkinWeights& prior, const ExampleSet& ex, const std::vector<int>& which,
                      const FitOptions& options, SkinWeights* out, const TrialPart* part, const SkinWeights* outside) {
  if (part == nullptr) {
    Rig input = rig;
    input.weights = prior;
    return FitWeights(input, ex, which, options, out, nullptr, nullptr);
  }
  Rig input = part->part.rig;  // the part's mesh and prior weights
  input.skeleton = rig.skeleton;
  input.helpers = rig.helpers;
  SkinWeights w;
  Status s = FitWeights(input, part->part.examples, which, PartFitOptions(options, rig.mesh, part->part), &w, nullptr,
                        nullptr);
  if (!s.ok()) return s;
  if (outside == nullptr || outside->max_influences() != w.max_influences() ||
      outside->vertex_count() != rig.mesh.vertex_count()) {
    return Status::FitFailed("a trial fit on part of the mesh has no weights for the rest of it");
  }
  *out = *outside;
  for (int i : part->kept) {
    out->joints.col(part->part.vertices[i]) = w.joints.col(i);
    out->weights.col(part->part.vertices[i]) = w.weights.col(i);
  }
  return Status::Ok();
}

Status Alternate(Rig* rig, const SkinWeights& prior, const ExampleSet& ex, const ValidationFold& fold,
                 const HelperFitOptions& o, int* rounds, double* best_erms, std::vector<double>* trace,
                 const TrialPart* part) {
  const std::vector<int>& val = fold.validation;
  auto record = [&] {
    if (trace) trace->push_back(ValidationErms(*rig, ex, fold.fit, o.weights.threads));
  };
  const SkinWeights outside = part ? rig->weights : SkinWeights();
  Rig best = *rig;
  *best_erms = std::numeric_limits<double>::infinity();
  int stale = 0;
  for (int round = 0; round < o.max_rounds; ++round) {
    Rig trial = *rig;
    Status s = FitTowardPrior(*rig, prior, ex, fold.fit, o.weights, &trial.weights, part, &outside);
    if (!s.ok()) return s;
    *rig = trial;
    record();
    const double erms = ValidationErms(*rig, ex, val, o.weights.threads);
    ++*rounds;
    if (erms < *best_erms * (1 - o.tolerance)) {
      *best_erms = erms;
      best = *rig;
      stale = 0;
    } else if (++stale >= o.patience) {
      break;
    }
    // Without helpers the next round's weight fit is this one's: nothing to alternate.
    if (rig->helpers.empty()) break;
    for (size_t h = 0; h < rig->helpers.size(); ++h) {
      s = FitHelperParameters(rig, static_cast<int>(h), ex, fold.fit, o);
      if (!s.ok()) return s;
    }
    record();
  }
  *rig = best;
  return Status::Ok();
}

// The weights of `fitted` (helpers fixed) refitted on all training examples.
Status FinishOnAllTraining(const Rig& fitted, const SkinWeights& prior, const ExampleSet& ex,
                           const std::vector<int>& training, const HelperFitOptions& o, Rig* rig) {
  Rig final_rig = fitted;
  Status s = FitTowardPrior(fitted, prior, ex, training, o.weights, &final_rig.weights);
  if (!s.ok()) return s;
  *rig = final_rig;
  return Status::Ok();
}

}  // namespace helper_fit_internal

bool HelperFitOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (!weights.IsValid(error)) return false;
  if (max_rounds < 1 || max_rounds > 1000) return fail("max_rounds must be from 1 to 1000, got " + std::to_string(max_rounds));
  if (!(tolerance > 0) || !std::isfinite(tolerance)) return fail("tolerance must be > 0, got " + NumberText(tolerance));
  if (patience < 1) return fail("patience must be >= 1, got " + std::to_string(patience));
  if (ceres_iterations < 1 || ceres_iterations > 10000) {
    return fail("ceres_iterations must be from 1 to 10000, got " + std::to_string(ceres_iterations));
  }
  if (!(ridge >= 0) || !std::isfinite(ridge)) return fail("ridge must be >= 0, got " + NumberText(ridge));
  if (max_helpers < 0 || max_helpers > kMaxHelpers) {
    return fail("max_helpers must be from 0 to " + std::to_string(kMaxHelpers) + ", got " + std::to_string(max_helpers));
  }
  if (!(keep_threshold > 0) || !std::isfinite(keep_threshold)) {
    return fail("keep_threshold must be > 0, got " + NumberText(keep_threshold));
  }
  if (types.empty() && free_helpers == 0) return fail("types must not be empty when free_helpers is 0");
  if (free_helpers < 0 || free_helpers > 16)
    return fail("free_helpers must be from 0 to 16, got " + std::to_string(free_helpers));
  if (!(alpha_range[0] <= alpha_range[1]) || !std::isfinite(alpha_range[0]) || !std::isfinite(alpha_range[1])) {
    return fail("alpha_range must be [low, high] with low <= high, got [" + NumberText(alpha_range[0]) + ", " +
                NumberText(alpha_range[1]) + "]");
  }
  if (screen_keep < 1 || screen_keep > 64) return fail("screen_keep must be from 1 to 64, got " + std::to_string(screen_keep));
  if (!(min_motion > 0) || !std::isfinite(min_motion))
    return fail("min_motion must be > 0, got " + NumberText(min_motion));
  return true;
}

double HelperFitSummary::ShareOfErrorRemoved(const Contribution& c) const {
  if (contributions.empty()) return 0;
  const double removed = contributions.front().validation_before - contributions.back().validation_after;
  return removed > 0 ? (c.validation_before - c.validation_after) / removed : 0.0;
}

std::string HelperFitSummary::BriefReport() const {
  std::ostringstream ss;
  ss << BriefCommon("helper fit");
  ss << "  " << rounds << " alternations, validation (" << validation << ") erms " << validation_erms_before << " -> "
     << validation_erms_after << "\n";
  for (const std::string& line : log) ss << "  " << line << "\n";
  return ss.str();
}

namespace {

// The vertices helper `h` moves (its joint's weight > 0) with that weight
// and their rest positions.
HelperData HelperVertices(const Rig& rig, const HelperBone& h) {
  const int hj = h.helper_joint;
  HelperData d;
  d.type = h.type;
  for (int v = 0; v < rig.weights.vertex_count(); ++v) {
    for (int k = 0; k < rig.weights.max_influences(); ++k) {
      if (rig.weights.joints(k, v) == hj && rig.weights.weights(k, v) > 0) {
        d.vertices.push_back(v);
        break;
      }
    }
  }
  const int nv = static_cast<int>(d.vertices.size());
  d.wh.resize(nv);
  d.rest.resize(4, nv);
  for (int i = 0; i < nv; ++i) {
    const int v = d.vertices[i];
    d.rest.col(i) << rig.mesh.positions.col(v), 1.0;
    d.wh[i] = 0;
    for (int k = 0; k < rig.weights.max_influences(); ++k)
      if (rig.weights.joints(k, v) == hj) d.wh[i] += rig.weights.weights(k, v);
  }
  return d;
}

// Example e's term of helper h's fit: what the other joints do to its
// vertices, and the frames and drive the helper's transform is made from.
ExampleTerm HelperExampleTerm(const Rig& rig_in, const HelperBone& h, const HelperData& d, const ExampleSet& ex,
                              int e, const Eigen::Affine3d& bind_inv) {
  const Rig* rig = &rig_in;
  const Skeleton& sk = rig->skeleton;
  const int hj = h.helper_joint;
  const int j = h.joint;
  const int nv = static_cast<int>(d.vertices.size());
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
    case HelperType::kTwist:
    case HelperType::kSwingTwist: {
      const Trs& lj = pose.local[j];
      t.a = (gp * Eigen::Translation3d(lj.translation) * sk.rest[j].rotation).matrix();
      t.b = (Eigen::Affine3d(lj.scale.asDiagonal()) * sk.inverse_bind[hj]).matrix();
      const Eigen::Quaterniond rel = RelativeRotation(sk, pose, j);
      if (h.type == HelperType::kSwingTwist) {
        Eigen::AngleAxisd first, second;
        SwingTwistTurns(h, sk, pose, &first, &second);
        t.angle = first.angle();
        t.axis = first.axis();
        t.angle2 = second.angle();
        t.axis2 = second.axis();
      } else if (h.type == HelperType::kInterpolated) {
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
      for (int k = 0; k < 3; ++k) {
        HelperBone unit;  // the gain's k-th basis function
        (k == 0 ? unit.beta : k == 1 ? unit.beta_linear : unit.beta_cubic) = 1;
        unit.bend_limit = h.bend_limit;
        t.bend[k] = BulgeGain(unit, Eigen::AngleAxisd(RelativeRotation(sk, pose, h.driver)).angle());
      }
      break;
    case HelperType::kPoseDriven: {
      t.a = g[j].matrix();
      t.b = sk.inverse_bind[hj].matrix();
      t.features = PoseDrivenFeatures(sk, pose, h.drivers);
      break;
    }
  }
  return t;
}

// The reduced form of every example's term (ExampleResidual): L with
// G = L L^T over the helper's vertices, and each term's Q.
void ReduceTerms(HelperData* dp) {
  HelperData& d = *dp;
  const int nv = static_cast<int>(d.vertices.size());
  Eigen::Matrix4d gram = Eigen::Matrix4d::Zero();
  for (int i = 0; i < nv; ++i) gram += d.wh[i] * d.wh[i] * d.rest.col(i) * d.rest.col(i).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(gram);
  Eigen::Matrix4d l_inv_t = Eigen::Matrix4d::Zero();
  const double floor = 1e-12 * std::max(eig.eigenvalues().maxCoeff(), 1e-300);
  for (int k = 0; k < 4; ++k) {
    const double lambda = eig.eigenvalues()[k];
    if (!(lambda > floor)) continue;
    d.l.col(k) = std::sqrt(lambda) * eig.eigenvectors().col(k);
    l_inv_t.col(k) = eig.eigenvectors().col(k) / std::sqrt(lambda);
  }
  for (ExampleTerm& t : d.terms) {
    Eigen::Matrix<double, 3, 4> cx = Eigen::Matrix<double, 3, 4>::Zero();
    for (int i = 0; i < nv; ++i) cx += d.wh[i] * t.c.col(i) * d.rest.col(i).transpose();
    t.q = cx * l_inv_t;
    t.c.resize(3, 0);
  }
}

// Solves for the helper's parameters (started from `params`) with Ceres:
// every example's reduced residual, the pose-driven ridge, the bounds.
Status SolveHelperParameters(const Rig& rig_in, const HelperBone& h, const HelperData& d,
                             const HelperFitOptions& options, std::vector<double>* params_io) {
  const Rig* rig = &rig_in;
  std::vector<double>& params = *params_io;
  const int nv = static_cast<int>(d.vertices.size());
  ceres::Problem problem;
  for (int e = 0; e < static_cast<int>(d.terms.size()); ++e) {
    // Fixed-size derivatives where the parameter count is fixed (1, 2 or 9):
    // the dynamic form carries 8 derivative slots for one parameter.
    ceres::CostFunction* cost = nullptr;
    if (params.size() == 1) {
      cost = new ceres::AutoDiffCostFunction<FixedSizeResidual, kReducedResiduals, 1>(
          new FixedSizeResidual{ExampleResidual{&d, e}});
    } else if (params.size() == 2) {
      cost = new ceres::AutoDiffCostFunction<FixedSizeResidual, kReducedResiduals, 2>(
          new FixedSizeResidual{ExampleResidual{&d, e}});
    } else if (params.size() == kBulgeParameters) {
      cost = new ceres::AutoDiffCostFunction<FixedSizeResidual, kReducedResiduals, kBulgeParameters>(
          new FixedSizeResidual{ExampleResidual{&d, e}});
    } else {
      auto* dynamic = new ceres::DynamicAutoDiffCostFunction<ExampleResidual, 8>(new ExampleResidual{&d, e});
      dynamic->AddParameterBlock(static_cast<int>(params.size()));
      dynamic->SetNumResiduals(kReducedResiduals);
      cost = dynamic;
    }
    problem.AddResidualBlock(cost, nullptr, params.data());
  }
  if (h.type == HelperType::kPoseDriven && options.ridge > 0) {
    // Ridge on the coefficients and the bias, in the units of the data (the
    // rest scale): the helper's motion pulled to none. On the bias too: a
    // helper its vertices barely weigh (weights of 1e-7) leaves the bias all
    // but free, and without the pull it drifted to hundreds of units, which
    // those weights then carried into the mesh (2e-4 of the diagonal).
    const double s = std::sqrt(MeanSquaredRadius(rig->mesh.positions));
    const double w = std::sqrt(options.ridge * nv * d.terms.size()) * s;
    const int n = static_cast<int>(params.size());
    auto* cost = new ceres::DynamicAutoDiffCostFunction<Ridge, 8>(new Ridge{w, n});
    cost->AddParameterBlock(n);
    cost->SetNumResiduals(n);
    problem.AddResidualBlock(cost, nullptr, params.data());
  }
  // Meaningful ranges: a fraction of the joint's turn in [0, 1] (unless the
  // options allow more), a bulge that does not fold the mesh over.
  if (h.type == HelperType::kInterpolated || h.type == HelperType::kTwist) {
    params[0] = std::clamp(params[0], options.alpha_range[0], options.alpha_range[1]);
    problem.SetParameterLowerBound(params.data(), 0, options.alpha_range[0]);
    problem.SetParameterUpperBound(params.data(), 0, options.alpha_range[1]);
  } else if (h.type == HelperType::kSwingTwist) {
    for (int i = 0; i < 2; ++i) {
      params[i] = std::clamp(params[i], options.alpha_range[0], options.alpha_range[1]);
      problem.SetParameterLowerBound(params.data(), i, options.alpha_range[0]);
      problem.SetParameterUpperBound(params.data(), i, options.alpha_range[1]);
    }
  } else if (h.type == HelperType::kBulge) {
    // The gains share the sign of the (1 - cos) gain the fit starts from, so
    // the gain stays monotone in the bend: a swelling in [0, 4] each, a
    // shrinking in [-0.5, 0].
    const double low = params[0] < 0 ? -0.5 : 0.0, high = params[0] < 0 ? 0.0 : 4.0;
    for (int i = 0; i < 3; ++i) {
      params[i] = std::clamp(params[i], low, high);
      problem.SetParameterLowerBound(params.data(), i, low);
      problem.SetParameterUpperBound(params.data(), i, high);
    }
    // The centre stays among the vertices it swells (their box in j's frame,
    // grown by a quarter of its size each way): a centre far away would turn
    // the scale into a translation, which the bend does not explain and which
    // grows without bound on larger bends.
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    for (int i = 0; i < nv; ++i) {
      const Eigen::Vector3d x = d.to_joint * d.rest.col(i).head<3>();
      lo = lo.cwiseMin(x), hi = hi.cwiseMax(x);
    }
    const Eigen::Vector3d margin = 0.25 * (hi - lo).cwiseMax(1e-9 * (1 + hi.cwiseAbs().maxCoeff()));
    for (int i = 0; i < 3; ++i) {
      params[6 + i] = std::clamp(params[6 + i], lo[i] - margin[i], hi[i] + margin[i]);
      problem.SetParameterLowerBound(params.data(), 6 + i, lo[i] - margin[i]);
      problem.SetParameterUpperBound(params.data(), 6 + i, hi[i] + margin[i]);
    }
  }
  if (IsFreeHelper(h)) {
    // A free helper is at its bind at the rest pose: its bias stays 0.
    const int nc = static_cast<int>(params.size()) - 6;
    std::vector<int> bias;
    for (int i = 0; i < 6; ++i) bias.push_back(nc + i), params[nc + i] = 0;
    problem.SetManifold(params.data(), new ceres::SubsetManifold(static_cast<int>(params.size()), bias));
  }
  ceres::Solver::Options so;
  so.max_num_iterations = options.ceres_iterations;
  // Thousands of residuals, at most a few dozen parameters: the normal
  // equations are small (QR of the tall Jacobian was most of the time).
  so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  so.num_threads = 1;  // results independent of the thread count
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  if (!summary.IsSolutionUsable()) return Status::FitFailed("helper '" + h.name + "': " + summary.message);
  for (double x : params)
    if (!std::isfinite(x)) return Status::FitFailed("helper '" + h.name + "': parameters went non-finite");
  return Status::Ok();
}

}  // namespace

Status FitHelperParameters(Rig* rig, int index, const ExampleSet& ex, const std::vector<int>& training,
                           const HelperFitOptions& options) {
  HelperBone& h = rig->helpers[index];
  HelperData d = HelperVertices(*rig, h);
  if (d.vertices.empty()) return Status::Ok();  // no vertex uses it: nothing decides its parameters
  const Eigen::Affine3d bind_inv = BindInverse(rig->skeleton, h.joint);
  d.to_joint = bind_inv;
  d.offset = h.type == HelperType::kPoseDriven ? h.offset : Eigen::Vector3d::Zero();
  if (h.type == HelperType::kBulge) {
    // The gain is fitted on the bends the examples show and held beyond the
    // largest (BulgeGain).
    h.bend_limit = 0;
    for (int e : training) {
      const Pose pose = rig->CompletePose(ex.examples[e].pose);
      h.bend_limit = std::max(h.bend_limit, Eigen::AngleAxisd(RelativeRotation(rig->skeleton, pose, h.driver)).angle());
    }
  }
  for (int e : training) d.terms.push_back(HelperExampleTerm(*rig, h, d, ex, e, bind_inv));
  ReduceTerms(&d);
  std::vector<double> params;
  ToParameters(h, &params);
  Status s = SolveHelperParameters(*rig, h, d, options, &params);
  if (!s.ok()) return s;
  FromParameters(params, &h);
  UpdateHelperRest(h, &rig->skeleton);
  return Status::Ok();
}

Status FitWeightsAndHelpers(Rig* rig, const ExampleSet& ex, const std::vector<int>& training, const HelperFitOptions& o,
                            HelperFitSummary* summary) {
  return RunHelperStage(ex, training, o, rig, summary,
                        [&](const ValidationFold& fold, const SkinWeights& prior, HelperFitSummary* sum, Rig* fitted) {
                          double best = 0;
                          const Status s =
                              Alternate(fitted, prior, ex, fold, o, &sum->rounds, &best, &sum->fit_erms_trace);
                          sum->validation_erms_after = best;
                          return s;
                        });
}

}  // namespace skinfit
