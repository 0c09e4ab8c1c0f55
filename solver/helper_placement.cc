// Automatic helper placement (solver/helper_fit.h FitHelpersAuto): candidates
// screened at every deforming joint, trial fits, the blocked check.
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
#include "model/weld.h"
#include "solver/evaluation.h"
#include "solver/free_helper.h"
#include "solver/parallel.h"
#include "solver/helper_fit_internal.h"
#include "solver/validation.h"

namespace skinfit {

using namespace helper_fit_internal;  // NOLINT: the helper fit's own pieces

namespace {

// skinfit_<type>_<joint>, then _2, _3, ... (a twist chain is several twist
// helpers at one joint).
std::string UniqueHelperName(const Skeleton& sk, HelperType type, int j) {
  const std::string base = std::string("skinfit_") + HelperTypeName(type) + "_" + sk.names[j];
  if (sk.Find(base) < 0) return base;
  for (int i = 2;; ++i) {
    const std::string name = base + "_" + std::to_string(i);
    if (sk.Find(name) < 0) return name;
  }
}

int FirstChildOf(const Skeleton& sk, int j) {
  for (int c = j + 1; c < sk.size(); ++c)
    if (sk.parents[c] == j && sk.rest[c].translation.norm() > 0) return c;
  return -1;
}

// The joints whose vertices helper h (at h.joint, driven by h.driver or
// h.drivers) may take weight from: its joint, the joint's parent and
// children, its drivers, and the helpers already at those joints (a twist
// chain). Per joint of current's skeleton.
std::vector<char> NearJoints(const Rig& current, const HelperBone& h) {
  const Skeleton& sk = current.skeleton;
  std::vector<char> near(sk.size(), 0);
  near[h.joint] = 1;
  if (sk.parents[h.joint] >= 0) near[sk.parents[h.joint]] = 1;
  for (int c = 0; c < sk.size(); ++c)
    if (sk.parents[c] == h.joint) near[c] = 1;
  if (h.driver >= 0 && h.driver < sk.size()) near[h.driver] = 1;
  for (int d : h.drivers)
    if (d >= 0 && d < sk.size()) near[d] = 1;
  for (const HelperBone& other : current.helpers)
    if (near[other.joint] || (sk.parents[other.joint] >= 0 && near[sk.parents[other.joint]]))
      near[other.helper_joint] = 1;
  return near;
}

}  // namespace

namespace helper_fit_internal {

// The current fit on the fit examples, for screening: skinning matrices and
// the residual (target minus LBS), weighted by sqrt(example weight).
ScreenData MakeScreenData(const Rig& current, const ExampleSet& ex, const std::vector<int>& fit) {
  ScreenData d;
  d.residual.resize(3 * fit.size(), current.mesh.vertex_count());
  d.max_turn_degrees.assign(current.skeleton.size(), 0.0);
  for (size_t i = 0; i < fit.size(); ++i) {
    const Pose pose = current.CompletePose(ex.examples[fit[i]].pose);
    for (int j = 0; j < current.skeleton.size(); ++j) {
      const double turn = Eigen::AngleAxisd(RelativeRotation(current.skeleton, pose, j)).angle() * 180 / M_PI;
      d.max_turn_degrees[j] = std::max(d.max_turn_degrees[j], turn);
    }
    d.skin.push_back(SkinningMatrices(current.skeleton, pose));
    Eigen::Matrix3Xd posed;
    SkinLbs(d.skin.back(), current.weights, current.mesh.positions, &posed);
    d.scale.push_back(std::sqrt(ex.examples[fit[i]].weight));
    d.residual.middleRows(3 * i, 3) = d.scale.back() * (ex.Target(fit[i]) - posed);
  }
  return d;
}

PlacementMesh::PlacementMesh(const Rig& rig, const FitOptions& o)
    : nb(rig.mesh), cell(WeldRepresentatives(rig.mesh.positions, o.weld_tolerance * rig.mesh.BoundingBoxDiagonal())) {
  rings = o.smoothness > 0 ? o.smoothing_passes : 0;
  // Rest refinement moves every vertex's rest position with the weights.
  local = o.rest_refinement_iterations == 0;
}

// A trial part larger than this share of the mesh is not worth it: the
// trial solves the whole mesh.
constexpr double kMaxTrialPartShare = 0.6;

// The region a candidate helper's trials solve: the vertices whose current
// weights on the joints near it (NearJoints) add up to more than this. The
// helper takes weight from those joints; where they hold less, what it can
// take moves the vertex by less than the share. Measured (2 cores, helpers
// auto): with any weight at all (0) the region of a hand's free helper on a
// 7140-vertex Blender character held 1892 vertices and, with the smoothing
// rings, 4248 solved of 7140; with 0.02, 1005 and 1268; the held-out erms of
// three sets at 0.01 / 0.02 / 0.05: 0.1255 / 0.1256 / 0.1253 (that
// character), 0.3928 / 0.3819 / 0.4038 (CesiumMan, DQS), and the same on a
// set where no helper was kept (docs/measured.md).
constexpr double kTrialRegionWeight = 0.02;

bool MakeTrialPart(const PlacementMesh& m, const Rig& current, const SkinWeights& prior, const ExampleSet& ex,
                   const FitOptions& o, const HelperBone& h, TrialPart* out) {
  *out = TrialPart();
  if (!m.local) return false;
  const std::vector<char> near = NearJoints(current, h);
  const int v_count = current.mesh.vertex_count();
  const SkinWeights& w = current.weights;
  if (w.vertex_count() != v_count) return false;
  std::vector<char> in(v_count, 0);
  bool any = false;
  for (int v = 0; v < v_count; ++v) {
    double share = 0;
    for (int k = 0; k < w.max_influences(); ++k) {
      const int j = w.joints(k, v);
      if (w.weights(k, v) > 0 && j >= 0 && j < static_cast<int>(near.size()) && near[j]) share += w.weights(k, v);
    }
    in[v] = share > kTrialRegionWeight;
    any = any || in[v];
  }
  if (!any) return false;
  const std::vector<int> kept = GrowRings(m.nb, m.cell, m.rings, &in);
  std::vector<int> vertices = GrowRings(m.nb, m.cell, m.rings, &in);
  if (static_cast<double>(vertices.size()) > kMaxTrialPartShare * v_count) return false;
  std::vector<int> kept_at;
  for (size_t i = 0, k = 0; i < vertices.size() && k < kept.size(); ++i)
    if (vertices[i] == kept[k]) kept_at.push_back(static_cast<int>(i)), ++k;
  Rig with_prior;
  with_prior.mesh = current.mesh;
  with_prior.skeleton = current.skeleton;
  with_prior.weights = prior;
  if (!MakeRigPart(with_prior, ex, o.locked_vertices, std::move(vertices), &out->part).ok()) {
    *out = TrialPart();
    return false;
  }
  out->kept = std::move(kept_at);
  return true;
}

}  // namespace helper_fit_internal

namespace {

// The residual's main direction on joint j's vertices, in j's frame (the
// scale axis a bulge there would need), and where it is largest along the
// bone (the scale's centre, on the bone). False when j's vertices have no
// residual.
bool ResidualBulgeFrame(const Rig& current, const ScreenData& d, int j, const Eigen::Vector3d& bone,
                        Eigen::Vector3d* axis, Eigen::Vector3d* centre) {
  const SkinWeights& w = current.weights;
  const Eigen::Affine3d to_joint = current.skeleton.inverse_bind[j];
  Eigen::Matrix3d spread = Eigen::Matrix3d::Zero();
  Eigen::Vector3d at = Eigen::Vector3d::Zero();
  double total = 0;
  for (int v = 0; v < w.vertex_count(); ++v) {
    double wj = 0;
    for (int k = 0; k < w.max_influences(); ++k)
      if (w.joints(k, v) == j) wj += w.weights(k, v);
    if (wj <= 0) continue;
    double energy = 0;
    for (size_t i = 0; i < d.skin.size(); ++i) {
      // World residual to j's frame: undo the skinning matrix's linear part
      // (to bind space), then j's inverse bind.
      const Eigen::Vector3d r =
          to_joint.linear() * d.skin[i][j].linear().inverse() * d.residual.block<3, 1>(3 * i, v);
      spread += wj * r * r.transpose();
      energy += wj * r.squaredNorm();
    }
    at += energy * (to_joint * current.mesh.positions.col(v));
    total += energy;
  }
  if (!(total > 0)) return false;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(spread);
  *axis = eig.eigenvectors().col(2);
  // Across the bone: a scale along it would stretch the segment.
  *axis -= axis->dot(bone) * bone;
  if (!(axis->norm() > 1e-6)) return false;
  axis->normalize();
  *centre = (at / total).dot(bone) * bone;
  return true;
}

// The helpers placement screens at joint j of `current`, each with a
// starting parameter: interpolated and twist at alpha 1/4, 1/2, 3/4, 1 (of
// the range); swing-twist with the whole swing and 1/4, 1/2, 3/4 of the
// twist, the joint's own and (when it has a child) the child's; a bulge on
// j's segment driven by the child's bend, across the bone on either of two
// axes at its middle and on the residual's main direction where the
// residual is (ResidualBulgeFrame), gain 1/4, 1/2, 1 of 1 - cos; pose-driven
// from j's rotation.
std::vector<HelperBone> ProposedHelpers(const Rig& current, const ScreenData& data, int j, const HelperFitOptions& o) {
  std::vector<HelperBone> out;
  const Skeleton& sk = current.skeleton;
  const int child = FirstChildOf(sk, j);
  for (HelperType type : o.types) {
    HelperBone h;
    h.type = type;
    h.joint = j;
    h.name = UniqueHelperName(sk, type, j);
    h.axis = BoneAxis(sk, j);
    // What drives the helper must turn in the examples, or nothing there
    // decides how it acts on a turn (the weight fit reports such joints).
    const int drive = type == HelperType::kBulge ? child : j;
    if (drive < 0 || data.max_turn_degrees[drive] < o.weights.still_joint_degrees) continue;
    switch (type) {
      case HelperType::kInterpolated:
      case HelperType::kTwist:
        for (double f : {0.25, 0.5, 0.75, 1.0}) {
          h.alpha = o.alpha_range[0] + f * (o.alpha_range[1] - o.alpha_range[0]);
          out.push_back(h);
        }
        break;
      case HelperType::kSwingTwist:
        if (child < 0) break;  // no bone to twist about
        for (int source : {-1, child}) {
          h.driver = source;
          h.swing_fraction = o.alpha_range[1];
          for (double f : {0.25, 0.5, 0.75}) {
            h.alpha = o.alpha_range[0] + f * (o.alpha_range[1] - o.alpha_range[0]);
            out.push_back(h);
          }
        }
        break;
      case HelperType::kBulge: {
        if (child < 0) break;
        h.driver = child;
        const Eigen::Vector3d bone = h.axis, across = bone.unitOrthogonal();
        std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> frames = {
            {across, 0.5 * sk.rest[child].translation}, {bone.cross(across), 0.5 * sk.rest[child].translation}};
        Eigen::Vector3d axis, centre;
        if (ResidualBulgeFrame(current, data, j, bone, &axis, &centre)) frames.emplace_back(axis, centre);
        for (const auto& [axis_i, offset] : frames) {
          for (double beta : {0.25, 0.5, 1.0}) {
            h.axis = axis_i;
            h.offset = offset;
            h.beta = beta;
            out.push_back(h);
          }
        }
        break;
      }
      case HelperType::kPoseDriven:
        h.drivers = {j};
        h.coefficients = Eigen::MatrixXd::Zero(6, 4);
        out.push_back(h);
        break;
    }
  }
  return out;
}

// How much of the fit part's squared residual helper h could take, to first
// order: each vertex near its joint may move weight from one of its joints k
// there (j, j's parent, children, the driver) to the helper, which moves it
// by delta (S_h - S_k) x; the best delta in [0, w_k] per vertex, summed.
double ScreenGain(const Rig& current, const ScreenData& d, const ExampleSet& ex, const std::vector<int>& fit,
                  HelperBone h) {
  Rig probe;
  probe.skeleton = current.skeleton;
  probe.helpers = current.helpers;
  if (!AddHelperJoint(&h, &probe.skeleton).ok()) return 0;
  probe.helpers.push_back(h);
  const int hj = h.helper_joint;
  std::vector<Eigen::Affine3d> helper_skin(fit.size());
  for (size_t i = 0; i < fit.size(); ++i) {
    helper_skin[i] = SkinningMatrices(probe.skeleton, probe.CompletePose(ex.examples[fit[i]].pose))[hj];
  }
  const std::vector<char> near = NearJoints(current, h);
  const SkinWeights& w = current.weights;
  double total = 0;
  for (int v = 0; v < w.vertex_count(); ++v) {
    const Eigen::Vector3d x = current.mesh.positions.col(v);
    double best = 0;
    for (int k = 0; k < w.max_influences(); ++k) {
      const int jk = w.joints(k, v);
      const double wk = w.weights(k, v);
      if (wk <= 0 || !near[jk]) continue;
      double a = 0, b = 0;
      for (size_t i = 0; i < fit.size(); ++i) {
        const Eigen::Vector3d u = d.scale[i] * (helper_skin[i] * x - d.skin[i][jk] * x);
        a += u.dot(d.residual.block<3, 1>(3 * i, v));
        b += u.squaredNorm();
      }
      if (!(b > 0)) continue;
      const double delta = std::clamp(a / b, 0.0, wk);
      best = std::max(best, 2 * delta * a - delta * delta * b);
    }
    total += best;
  }
  return total;
}

}  // namespace

double HelperMotion(const Rig& rig, const HelperBone& h, const ExampleSet& ex, const std::vector<int>& which) {
  const Trs rest = HelperLocal(h, rig.skeleton, RestPose(rig.skeleton));
  const double length = std::max(rig.skeleton.rest[h.joint].translation.norm(), 1e-3);
  double motion = 0;
  for (int e : which) {
    const Trs t = HelperLocal(h, rig.skeleton, rig.CompletePose(ex.examples[e].pose));
    motion = std::max(motion, t.rotation.angularDistance(rest.rotation));
    motion = std::max(motion, (t.scale - rest.scale).cwiseAbs().maxCoeff());
    motion = std::max(motion, (t.translation - rest.translation).norm() / length);
  }
  return motion;
}

namespace {

// The blocked check of a rig's helpers: per fold of a blocked plan (each
// validating a contiguous block of the training examples), the weights refit
// on the fold's fit part (helpers fixed) and the erms on its block. With a
// trial `part`, only it is solved, the rest of each fold's weights taken
// from `outside` (the current rig's, fold by fold); `fold_weights` (if not
// null) receives each fold's weights.
Status BlockedErrors(const Rig& rig, const SkinWeights& prior, const ExampleSet& ex, const ValidationPlan& plan,
                     const HelperFitOptions& o, std::vector<double>* errors, const TrialPart* part = nullptr,
                     const std::vector<SkinWeights>* outside = nullptr,
                     std::vector<SkinWeights>* fold_weights = nullptr) {
  errors->clear();
  if (fold_weights) fold_weights->clear();
  for (size_t f = 0; f < plan.folds.size(); ++f) {
    const ValidationFold& fold = plan.folds[f];
    Rig refit = rig;
    Status s = FitTowardPrior(rig, prior, ex, fold.fit, o.weights, &refit.weights, part,
                              part && outside ? &(*outside)[f] : nullptr);
    if (!s.ok()) return s;
    errors->push_back(ValidationErms(refit, ex, fold.validation, o.weights.threads));
    if (fold_weights) fold_weights->push_back(std::move(refit.weights));
  }
  return Status::Ok();
}

// Whether `trial` beats `current` on the blocked folds: by keep_threshold on
// the mean, and by more than the standard error of the paired differences
// (a helper that helps one block and hurts another is not kept).
bool BeatsOnBlocks(const std::vector<double>& current, const std::vector<double>& trial, double keep_threshold,
                   std::string* why) {
  const double n = static_cast<double>(current.size());
  double mean_current = 0, mean_diff = 0;
  for (size_t f = 0; f < current.size(); ++f) mean_current += current[f] / n, mean_diff += (current[f] - trial[f]) / n;
  double var = 0;
  for (size_t f = 0; f < current.size(); ++f)
    var += std::pow(current[f] - trial[f] - mean_diff, 2) / std::max(1.0, n - 1);
  const double se = std::sqrt(var / n);
  std::ostringstream ss;
  ss << "contiguous blocks " << mean_current << " -> " << mean_current - mean_diff << " (standard error " << se << ")";
  *why = ss.str();
  return mean_diff > keep_threshold * mean_current && mean_diff > se;
}

// The candidates of one placement step: screened at every deforming joint,
// the best start of each of the screen_keep best helpers.
std::vector<std::pair<double, HelperBone>> ScreenCandidates(const Rig& current, const ExampleSet& ex,
                                                            const std::vector<int>& fit, const HelperFitOptions& o) {
  const ScreenData data = MakeScreenData(current, ex, fit);
  std::vector<HelperBone> proposed;
  for (int j = 0; j < current.skeleton.size(); ++j) {
    bool is_helper = false;
    for (const HelperBone& h : current.helpers) is_helper = is_helper || h.helper_joint == j;
    if (is_helper || !current.skeleton.deforms[j]) continue;
    for (HelperBone& h : ProposedHelpers(current, data, j, o)) proposed.push_back(std::move(h));
  }
  // Free helpers from the residual's clusters compete with the vocabulary.
  for (HelperBone& h : FreeHelperCandidates(current, data, ex, fit, o.free_helpers)) proposed.push_back(std::move(h));
  // Each gain on its own (the order, and so the choice, does not depend on the threads).
  std::vector<double> gains(proposed.size(), 0);
  ParallelFor(static_cast<int>(proposed.size()), 1, o.weights.threads, [&](int begin, int end) {
    for (int i = begin; i < end; ++i) gains[i] = ScreenGain(current, data, ex, fit, proposed[i]);
  });
  std::vector<std::pair<double, HelperBone>> screened;
  for (size_t i = 0; i < proposed.size(); ++i)
    if (gains[i] > 0) screened.emplace_back(gains[i], std::move(proposed[i]));
  std::stable_sort(screened.begin(), screened.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<std::pair<double, HelperBone>> picked;
  for (const auto& c : screened) {
    bool seen = false;
    for (const auto& p : picked) seen = seen || p.second.name == c.second.name;
    if (!seen) picked.push_back(c);
    if (static_cast<int>(picked.size()) >= o.screen_keep) break;
  }
  return picked;
}

// A trial that won on the split: its validation erms, name and rig.
struct Winner {
  double erms = 0;
  std::string name;
  Rig rig;
  TrialPart part;  // what its trial solved (empty: the whole mesh)
};

// A trial's starting parameters, for the log.
std::string StartText(const HelperBone& h) {
  switch (h.type) {
    case HelperType::kBulge:
      return "beta " + std::to_string(h.beta);
    case HelperType::kSwingTwist:
      return "swing " + std::to_string(h.swing_fraction) + ", twist " + std::to_string(h.alpha) +
             (h.driver >= 0 ? " of the child" : " of its own");
    case HelperType::kPoseDriven:
      return IsFreeHelper(h) ? "a residual cluster's regressed motion" : "at rest";
    case HelperType::kInterpolated:
    case HelperType::kTwist:
      break;
  }
  return "alpha " + std::to_string(h.alpha);
}

// Rounds of the skinning decomposition a pose-driven trial starts with.
constexpr int kDecompositionRounds = 2;

// One placement step's full trials; the winners on the split (the helper
// moves and lowers the validation erms by keep_threshold), best first.
Status RunTrials(const Rig& current, const SkinWeights& prior, double current_erms, const ExampleSet& ex,
                 const ValidationFold& fold, const std::vector<std::pair<double, HelperBone>>& picked,
                 const HelperFitOptions& o, const PlacementMesh& mesh, int step, HelperFitSummary* sum,
                 std::vector<Winner>* winners) {
  Status s = ReportProgress(o.progress, "helpers", static_cast<double>(step) / (o.max_helpers + 1));
  if (!s.ok()) return s;
  // The trials are independent: one per thread (each weight fit on one
  // thread then; the results do not depend on it), logged in order.
  struct Outcome {
    bool added = false;
    Status status;
    Rig rig;
    int rounds = 0;
    double erms = 0, motion = 0;
    TrialPart part;
  };
  std::vector<Outcome> outcomes(picked.size());
  const int threads = ResolveThreads(o.weights.threads);
  HelperFitOptions inner = o;
  if (threads > 1 && picked.size() > 1) inner.weights.threads = 1;
  ParallelFor(static_cast<int>(picked.size()), 1, std::min<int>(threads, static_cast<int>(picked.size())),
              [&](int begin, int end) {
                for (int t = begin; t < end; ++t) {
                  Outcome& out = outcomes[t];
                  HelperBone h = picked[t].second;
                  out.rig = current;
                  if (!AddHelperJoint(&h, &out.rig.skeleton).ok()) continue;
                  out.rig.helpers.push_back(h);
                  out.added = true;
                  // The trial solves only the vertices the helper can change.
                  MakeTrialPart(mesh, current, prior, ex, o.weights, h, &out.part);
                  const TrialPart* part = PartOrWhole(out.part);
                  if (h.type == HelperType::kPoseDriven) {
                    // The skinning decomposition's rounds before the
                    // alternation: weights with the transforms fixed, the
                    // transforms (and their function of the pose) with the
                    // weights fixed.
                    for (int round = 0; round < kDecompositionRounds && out.status.ok(); ++round) {
                      out.status = FitTowardPrior(out.rig, prior, ex, fold.fit, inner.weights, &out.rig.weights, part,
                                                  &current.weights);
                      if (out.status.ok())
                        out.status = FreeHelperTransformStep(&out.rig, static_cast<int>(out.rig.helpers.size()) - 1,
                                                             ex, fold.fit);
                    }
                    if (!out.status.ok()) continue;
                  }
                  out.status = Alternate(&out.rig, prior, ex, fold, inner, &out.rounds, &out.erms, nullptr, part);
                  if (out.status.ok()) out.motion = HelperMotion(out.rig, out.rig.helpers.back(), ex, fold.fit);
                }
              });
  for (size_t t = 0; t < picked.size(); ++t) {
    Outcome& out = outcomes[t];
    if (!out.added) continue;
    const HelperBone& h = picked[t].second;
    sum->rounds += out.rounds;
    ++sum->trials;
    if (!out.part.empty()) {
      ++sum->trials_on_part;
      sum->trial_part_vertices += static_cast<long long>(out.part.part.vertices.size());
    }
    std::ostringstream start;
    start << h.name << " (screened gain " << picked[t].first << ", start " << StartText(h) << ")";
    if (!out.status.ok()) {
      sum->warnings.push_back("trial " + h.name + " failed: " + out.status.message());
      sum->log.push_back("try " + start.str() + ": failed (" + out.status.message() + ")");
      continue;
    }
    sum->log.push_back("try " + start.str() + ": validation erms " + std::to_string(out.erms) +
                       (out.motion < o.min_motion ? " (does not move: not kept)" : ""));
    // A gain must be relative and above rounding (erms 1e-6 is 1e-9 of the diagonal).
    if (out.motion >= o.min_motion && out.erms < current_erms * (1 - o.keep_threshold) &&
        current_erms - out.erms >= 1e-6) {
      winners->push_back(Winner{out.erms, h.name, std::move(out.rig), std::move(out.part)});
    }
  }
  std::stable_sort(winners->begin(), winners->end(), [](const Winner& a, const Winner& b) { return a.erms < b.erms; });
  return Status::Ok();
}

// Greedy placement on the split `fold` of `training`, from *current (its
// helpers fitted) to the kept helpers.
Status PlaceHelpers(const SkinWeights& prior, const ExampleSet& ex, const std::vector<int>& training,
                    const ValidationFold& fold, const HelperFitOptions& options, HelperFitSummary* sum, Rig* current) {
  // Placement's trial fits pick the K joints by backward elimination alone,
  // as the option choices' trial fits do (the weights the stage returns are
  // fitted with the exact support: FinishOnAllTraining).
  HelperFitOptions o = options;
  o.weights.exact_support = false;
  double current_erms = 0;
  Status s = Alternate(current, prior, ex, fold, o, &sum->rounds, &current_erms);
  if (!s.ok()) return s;
  sum->validation_erms_before = current_erms;
  sum->log.push_back("no new helper: validation erms " + std::to_string(current_erms));
  // Every-Nth validation poses sit between fit poses: a helper that wins
  // there is also checked on contiguous blocks (poses away from the fit
  // ones, as those of a new motion are).
  const ValidationPlan blocks = MakeBlockedValidationPlan(training);
  const bool blocked = blocks.scheme == ValidationPlan::Scheme::kBlocks;
  // The current rig's blocked errors and weights, made when a winner first needs them.
  std::vector<double> current_blocks;
  std::vector<SkinWeights> current_fold_weights;
  bool have_current_blocks = false;
  const PlacementMesh mesh(*current, o.weights);
  for (int step = 0; step < o.max_helpers; ++step) {
    std::vector<Winner> winners;
    auto t0 = std::chrono::steady_clock::now();
    const auto candidates = ScreenCandidates(*current, ex, fold.fit, o);
    sum->placement_seconds.screening += SecondsSince(t0);
    t0 = std::chrono::steady_clock::now();
    s = RunTrials(*current, prior, current_erms, ex, fold, candidates, o, mesh, step, sum, &winners);
    sum->placement_seconds.trials += SecondsSince(t0);
    if (!s.ok()) return s;
    bool kept = false;
    for (Winner& w : winners) {
      std::vector<double> trial_blocks;
      std::vector<SkinWeights> trial_fold_weights;
      std::string why;
      if (blocked) {
        const auto t0 = std::chrono::steady_clock::now();
        if (!have_current_blocks) {
          s = BlockedErrors(*current, prior, ex, blocks, o, &current_blocks, nullptr, nullptr, &current_fold_weights);
          if (!s.ok()) return s;
          have_current_blocks = true;
        }
        s = BlockedErrors(w.rig, prior, ex, blocks, o, &trial_blocks, PartOrWhole(w.part),
                          &current_fold_weights, &trial_fold_weights);
        sum->placement_seconds.blocked_checks += SecondsSince(t0);
        if (!s.ok()) return s;
        if (!BeatsOnBlocks(current_blocks, trial_blocks, o.keep_threshold, &why)) {
          sum->log.push_back("reject " + w.name + ": " + why);
          continue;
        }
      }
      std::ostringstream line;
      line << "keep " << w.name << ": validation erms " << current_erms << " -> " << w.erms << " ("
           << 100 * (w.erms - current_erms) / current_erms << "%)" << (why.empty() ? "" : "; " + why);
      sum->log.push_back(line.str());
      HelperFitSummary::Contribution c;
      c.name = w.name;
      c.type = w.rig.helpers.back().type;
      c.free = IsFreeHelper(w.rig.helpers.back());
      c.validation_before = current_erms;
      c.validation_after = w.erms;
      for (size_t f = 0; f < trial_blocks.size(); ++f) {
        c.blocks_before += current_blocks[f] / trial_blocks.size();
        c.blocks_after += trial_blocks[f] / trial_blocks.size();
      }
      *current = std::move(w.rig);
      if (!w.part.empty()) {
        // The kept helper's weights on every vertex: its trial solved part of the mesh.
        const auto t0 = std::chrono::steady_clock::now();
        s = FitTowardPrior(*current, prior, ex, fold.fit, o.weights, &current->weights);
        if (!s.ok()) return s;
        c.validation_after = ValidationErms(*current, ex, fold.validation, o.weights.threads);
        sum->placement_seconds.kept_refits += SecondsSince(t0);
        sum->log.push_back("refit on every vertex: validation erms " + std::to_string(c.validation_after));
      }
      sum->contributions.push_back(c);
      current_erms = c.validation_after;
      current_blocks = trial_blocks;
      current_fold_weights = std::move(trial_fold_weights);
      kept = true;
      break;
    }
    if (!kept) {
      sum->log.push_back("stop: no helper lowers the validation erms by " + std::to_string(o.keep_threshold * 100) +
                         "%" + (blocked ? " on the split and on contiguous blocks" : ""));
      break;
    }
  }
  sum->validation_erms_after = current_erms;
  return Status::Ok();
}

}  // namespace

Status FitHelpersAuto(Rig* rig, const ExampleSet& ex, const std::vector<int>& training, const HelperFitOptions& o,
                      HelperFitSummary* summary) {
  return RunHelperStage(ex, training, o, rig, summary,
                        [&](const ValidationFold& fold, const SkinWeights& prior, HelperFitSummary* sum, Rig* fitted) {
                          return PlaceHelpers(prior, ex, training, fold, o, sum, fitted);
                        });
}

}  // namespace skinfit
