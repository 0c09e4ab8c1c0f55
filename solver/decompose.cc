#include "solver/decompose.h"

#include "solver/decompose_internal.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "solver/parallel.h"
#include "solver/procrustes.h"
#include "solver/weight_fit.h"
#include "solver/weight_fit_internal.h"

namespace skinfit {


bool DecomposeOptions::IsValid(std::string* error) const {
  std::ostringstream o;
  if (bones < 1 || bones > kMaxDecomposeBones) {
    o << "bones is " << bones << "; it must be 1 to " << kMaxDecomposeBones;
  } else if (max_influences < 1 || max_influences > 8) {
    o << "max_influences (K) is " << max_influences << "; it must be 1 to 8";
  } else if (max_iterations < 1 || max_iterations > 1000) {
    o << "max_iterations is " << max_iterations << "; it must be 1 to 1000";
  } else if (transform_sweeps < 1 || transform_sweeps > 100) {
    o << "transform_sweeps is " << transform_sweeps << "; it must be 1 to 100";
  } else if (!(tolerance >= 0) || !std::isfinite(tolerance)) {
    o << "tolerance is " << NumberText(tolerance) << "; it must be >= 0";
  } else if (patience < 1) {
    o << "patience is " << patience << "; it must be >= 1";
  } else if (!(anchor >= 0) || !std::isfinite(anchor) || !(anchor_decay >= 0 && anchor_decay <= 1)) {
    o << "anchor is " << NumberText(anchor) << " and anchor_decay " << NumberText(anchor_decay)
      << "; they must be >= 0 and in [0, 1]";
  } else if (!(smoothness >= 0) || !std::isfinite(smoothness)) {
    o << "smoothness is " << NumberText(smoothness) << "; it must be >= 0";
  } else if (!(weld_tolerance >= 0 && weld_tolerance <= 0.01)) {
    o << "weld_tolerance is " << NumberText(weld_tolerance) << "; it must be 0 to 0.01";
  } else if (threads < 0) {
    o << "threads is " << threads << "; it must be >= 0";
  } else if (sample_vertices < 0 || sample_vertices > 100000000) {
    o << "sample_vertices is " << sample_vertices << "; it must be 0 to 100000000";
  } else if (restarts < 0 || restarts > 1000) {
    o << "restarts is " << restarts << "; it must be 0 to 1000";
  }
  if (error) *error = o.str();
  return o.str().empty();
}

std::string DecomposeSummary::BriefReport() const {
  std::ostringstream o;
  o << BriefCommon("decomposition");
  o << "  " << vertices << " vertices, " << training_frames << " training + " << holdout_frames
    << " held-out frames, " << bones << " bones; " << iterations << " iterations (kept " << best_iteration << "), "
    << reseeded << " re-seeded\n";
  if (!history.empty() && best_iteration > 0) {
    const DecomposeIteration& b = history[best_iteration - 1];
    o << "  rmse: start " << start_rmse << ", training " << b.training_rmse;
    if (holdout_frames > 0) o << ", held out " << b.holdout_rmse;
    o << "\n";
  }
  return o.str();
}

namespace {

// Per bone, whether no vertex has weight on it.
std::vector<bool> EmptyBones(const SkinWeights& w, int bones) {
  std::vector<bool> empty(bones, true);
  for (int v = 0; v < w.vertex_count(); ++v)
    for (int k = 0; k < w.max_influences(); ++k)
      if (w.weights(k, v) > 0) empty[w.joints(k, v) - 1] = false;
  return empty;
}

// The decomposition's skeleton: "root", then the bones bound at `centres`.
Skeleton BoneSkeleton(const std::vector<Eigen::Vector3d>& centres) {
  Skeleton sk;
  sk.AddJoint("root", -1, Trs(), Eigen::Affine3d::Identity(), false);
  const int n = static_cast<int>(centres.size());
  const int width = n > 100 ? 3 : 2;
  for (int j = 0; j < n; ++j) {
    std::string id = std::to_string(j);
    id = std::string(std::max(0, width - static_cast<int>(id.size())), '0') + id;
    Trs rest;
    rest.translation = centres[j];
    Eigen::Affine3d inverse_bind = Eigen::Affine3d::Identity();
    inverse_bind.translation() = -centres[j];
    sk.AddJoint("bone_" + id, 0, rest, inverse_bind, true);
  }
  return sk;
}

// The pose whose skinning matrices are `motion` (bone j's local transform
// S_j T(c_j): its bind is the translation to c_j).
Pose MotionPose(const std::vector<Eigen::Affine3d>& motion, const std::vector<Eigen::Vector3d>& centres) {
  Pose p;
  p.local.resize(motion.size() + 1);
  for (size_t j = 0; j < motion.size(); ++j) {
    p.local[j + 1] = Trs::FromAffine(motion[j] * Eigen::Translation3d(centres[j]));
    p.local[j + 1].scale = Eigen::Vector3d::Ones();  // rigid: rounding only
  }
  return p;
}

// What the solve keeps between its stages.
struct Solve {
  const Eigen::Matrix3Xd* rest = nullptr;
  const std::vector<Eigen::Matrix3Xd>* targets = nullptr;  // every frame, the input's order
  int training = 0;
  int bones = 0;
  std::vector<Eigen::Vector3d> centres;
  BoneMotion motion;  // every frame
  SkinWeights weights;
};

// The skin's positions for frame f.
Eigen::Matrix3Xd Predict(const Solve& s, int f) {
  const Eigen::Matrix3Xd& u = *s.rest;
  Eigen::Matrix3Xd p = Eigen::Matrix3Xd::Zero(3, u.cols());
  for (int v = 0; v < u.cols(); ++v) {
    for (int k = 0; k < s.weights.max_influences(); ++k) {
      const double x = s.weights.weights(k, v);
      if (x > 0) p.col(v) += x * (s.motion[f][s.weights.joints(k, v) - 1] * u.col(v));
    }
  }
  return p;
}

// The transform step's shared sums, after Le & Deng: with u' = u - c0 (the
// rest centroid) and y' = y - y0 (the frame's centroid), bone j's share of
// the frame, sum_i w_ij q_i [u'_i; 1]^T, is VU_j - sum_{k != j} S'_k UU_jk,
// where UU_jk = sum_i w_ij w_ik [u'_i; 1][u'_i; 1]^T does not depend on the
// frame and VU_j = sum_i w_ij y'_i [u'_i; 1]^T is one pass over the frame:
// a bone's update then costs nothing per vertex.
struct BonePairs {
  Eigen::Vector3d c0 = Eigen::Vector3d::Zero();
  Eigen::Matrix4Xd uh;                  // 4 x V: [u'_i; 1]
  std::vector<std::vector<int>> other;  // per bone, the bones it shares a vertex with (itself first)
  std::vector<std::vector<Eigen::Matrix4d>> uu;  // UU_jk in the same order
  std::vector<Eigen::Vector4d> wu;               // per bone, sum_i w_ij [u'_i; 1]
  std::vector<Eigen::Vector4d> wu4;              // per bone, sum_i w_ij^4 [u'_i; 1]
  // The anchor's strength (DecomposeOptions::anchor, faded): bone j also
  // pays anchor * (sum w^2 / sum w^4) * sum_i w_ij^4 |S_j u_i - y_i|^2.
  double anchor = 0;
};

using Mat34 = Eigen::Matrix<double, 3, 4>;

// An anchor this weak no longer moves a bone (10 halved 23 times): its sums
// are not gathered.
constexpr double kNegligibleAnchor = 1e-6;

BonePairs MakeBonePairs(const Solve& s) {
  BonePairs bp;
  const Eigen::Matrix3Xd& u = *s.rest;
  const int v_count = static_cast<int>(u.cols());
  bp.c0 = u.rowwise().mean();
  bp.uh.resize(4, v_count);
  bp.uh.topRows(3) = u.colwise() - bp.c0;
  bp.uh.row(3).setOnes();
  std::vector<int> slot(static_cast<size_t>(s.bones) * s.bones, -1);
  bp.other.resize(s.bones);
  bp.uu.resize(s.bones);
  bp.wu.assign(s.bones, Eigen::Vector4d::Zero());
  bp.wu4.assign(s.bones, Eigen::Vector4d::Zero());
  for (int j = 0; j < s.bones; ++j) {
    slot[static_cast<size_t>(j) * s.bones + j] = 0;
    bp.other[j].push_back(j);
    bp.uu[j].push_back(Eigen::Matrix4d::Zero());
  }
  const SkinWeights& w = s.weights;
  for (int v = 0; v < v_count; ++v) {
    const Eigen::Matrix4d outer = bp.uh.col(v) * bp.uh.col(v).transpose();
    for (int a = 0; a < w.max_influences(); ++a) {
      if (!(w.weights(a, v) > 0)) continue;
      const int ja = w.joints(a, v) - 1;
      bp.wu[ja] += w.weights(a, v) * bp.uh.col(v);
      bp.wu4[ja] += std::pow(w.weights(a, v), 4.0) * bp.uh.col(v);
      for (int b = 0; b < w.max_influences(); ++b) {
        if (!(w.weights(b, v) > 0)) continue;
        const int jb = w.joints(b, v) - 1;
        int& k = slot[static_cast<size_t>(ja) * s.bones + jb];
        if (k < 0) {
          k = static_cast<int>(bp.other[ja].size());
          bp.other[ja].push_back(jb);
          bp.uu[ja].push_back(Eigen::Matrix4d::Zero());
        }
        bp.uu[ja][k] += (w.weights(a, v) * w.weights(b, v)) * outer;
      }
    }
  }
  return bp;
}

// A motion in the centred coordinates (y' = S' [u'; 1]) and back.
Mat34 Centred(const Eigen::Affine3d& m, const Eigen::Vector3d& c0, const Eigen::Vector3d& y0) {
  Mat34 c;
  c.leftCols<3>() = m.linear();
  c.col(3) = m.linear() * c0 + m.translation() - y0;
  return c;
}

Eigen::Affine3d Uncentred(const Eigen::Matrix3d& r, const Eigen::Vector3d& t, const Eigen::Vector3d& c0,
                          const Eigen::Vector3d& y0) {
  Eigen::Affine3d m = Eigen::Affine3d::Identity();
  m.linear() = r;
  m.translation() = t - r * c0 + y0;
  return m;
}

// The frame's VU_j (3 x 4 each) and, with an anchor, the same with weights
// w_ij^4; its centroid and sum |y'|^2.
void FrameSums(const Solve& s, const BonePairs& bp, int f, std::vector<Mat34>* vu, std::vector<Mat34>* vu4,
               Eigen::Vector3d* y0, double* yy) {
  const Eigen::Matrix3Xd& y = (*s.targets)[f];
  *y0 = y.rowwise().mean();
  vu->assign(s.bones, Mat34::Zero());
  vu4->assign(s.bones, Mat34::Zero());
  *yy = 0;
  const SkinWeights& w = s.weights;
  const bool anchored = bp.anchor > kNegligibleAnchor;
  for (int v = 0; v < y.cols(); ++v) {
    const Eigen::Vector3d yc = y.col(v) - *y0;
    *yy += yc.squaredNorm();
    const Mat34 outer = yc * bp.uh.col(v).transpose();
    for (int a = 0; a < w.max_influences(); ++a) {
      const double x = w.weights(a, v);
      if (!(x > 0)) continue;
      (*vu)[w.joints(a, v) - 1].noalias() += x * outer;
      if (anchored) (*vu4)[w.joints(a, v) - 1].noalias() += (x * x * x * x) * outer;
    }
  }
}

// The transform step on frames [first, last): per frame, `sweeps` passes
// over the bones, each bone's motion the weighted Procrustes fit (weights
// w_ij^2) of its share of what the other bones leave (q_i / w_ij), with the
// anchor's pull toward the vertices it carries most (bp.anchor). A
// frame that has no motion yet (`start`) first gets, per bone, the rigid fit
// of its vertices weighted by w_ij. Returns each frame's squared error.
std::vector<double> TransformStep(Solve* s, const BonePairs& bp, int first, int last, int sweeps, bool start,
                                  int threads) {
  std::vector<double> sse(last - first, 0);
  ParallelFor(last - first, 1, threads, [&](int b, int e) {
    std::vector<Mat34> vu, vu4, c(s->bones);
    for (int i = b; i < e; ++i) {
      const int f = first + i;
      Eigen::Vector3d y0;
      double yy;
      FrameSums(*s, bp, f, &vu, &vu4, &y0, &yy);
      for (int j = 0; j < s->bones; ++j) c[j] = Centred(s->motion[f][j], bp.c0, y0);
      auto solve = [&](int j, const Mat34& a, const Eigen::Vector4d& bottom) {
        const double wsum = bottom[3];
        if (!(wsum > 0)) return;
        const Eigen::Matrix3d r = NearestRotation(a.leftCols<3>() - a.col(3) * bottom.head<3>().transpose() / wsum);
        c[j].leftCols<3>() = r;
        c[j].col(3) = (a.col(3) - r * bottom.head<3>()) / wsum;
      };
      if (start) {
        for (int j = 0; j < s->bones; ++j) solve(j, vu[j], bp.wu[j]);
      }
      for (int sweep = 0; sweep < sweeps; ++sweep) {
        for (int j = 0; j < s->bones; ++j) {
          Mat34 a = vu[j];
          for (size_t k = 1; k < bp.other[j].size(); ++k) a.noalias() -= c[bp.other[j][k]] * bp.uu[j][k];
          Eigen::Vector4d bottom = bp.uu[j][0].row(3).transpose();
          if (bp.anchor > kNegligibleAnchor && bp.wu4[j][3] > 0) {
            const double l = bp.anchor * bottom[3] / bp.wu4[j][3];
            a += l * vu4[j];
            bottom += l * bp.wu4[j];
          }
          solve(j, a, bottom);
        }
      }
      // |y' - sum_j w S'_j u'|^2 expanded in the sums.
      double err = yy;
      for (int j = 0; j < s->bones; ++j) {
        err -= 2 * (c[j].cwiseProduct(vu[j])).sum();
        for (size_t k = 0; k < bp.other[j].size(); ++k)
          err += (c[j] * bp.uu[j][k]).cwiseProduct(c[bp.other[j][k]]).sum();
      }
      sse[i] = std::max(0.0, err);
      for (int j = 0; j < s->bones; ++j) {
        s->motion[f][j] = Uncentred(c[j].leftCols<3>(), c[j].col(3), bp.c0, y0);
      }
    }
  });
  return sse;
}

// Per vertex, its squared error summed over the training frames.
Eigen::VectorXd VertexErrors(const Solve& s, int threads) {
  Eigen::VectorXd err = Eigen::VectorXd::Zero(s.rest->cols());
  std::vector<Eigen::VectorXd> per(s.training);
  ParallelFor(s.training, 1, threads, [&](int b, int e) {
    for (int f = b; f < e; ++f) per[f] = ((*s.targets)[f] - Predict(s, f)).colwise().squaredNorm().transpose();
  });
  for (int f = 0; f < s.training; ++f) err += per[f];
  return err;
}

// Bones in `which` (true) start again at the worst-fitted vertex and its
// rest neighbours (their rigid motion over the training frames).
int Reseed(Solve* s, const std::vector<bool>& which, int threads) {
  int count = 0;
  Eigen::VectorXd err;
  const int v_count = static_cast<int>(s->rest->cols());
  for (int j = 0; j < s->bones; ++j) {
    if (!which[j]) continue;
    if (err.size() == 0) err = VertexErrors(*s, threads);
    Eigen::Index worst;
    err.maxCoeff(&worst);
    const int n = std::min(v_count, std::max(3, v_count / (4 * s->bones)));
    std::vector<std::vector<int>> members(s->bones);
    members[j] = decompose_internal::NearestVertices(*s->rest, static_cast<int>(worst), n);
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int v : members[j]) c += s->rest->col(v), err[v] = 0;
    s->centres[j] = c / n;
    BoneMotion training(s->motion.begin(), s->motion.begin() + s->training);
    decompose_internal::ClusterMotion(*s->rest, *s->targets, members, threads, &training);
    std::copy(training.begin(), training.end(), s->motion.begin());
    ++count;
  }
  return count;
}

// Per bone, how much the training frames' squared error would grow if its
// share of each vertex went to the vertex's other bones in proportion (or,
// for a vertex it holds alone, to the bone whose centre is nearest).
std::vector<double> RemovalCosts(const Solve& s, int threads) {
  const Eigen::Matrix3Xd& u = *s.rest;
  const int v_count = static_cast<int>(u.cols());
  const int kk = s.weights.max_influences();
  std::vector<std::vector<double>> per(s.training, std::vector<double>(s.bones, 0));
  ParallelFor(s.training, 1, threads, [&](int b, int e) {
    for (int f = b; f < e; ++f) {
      const Eigen::Matrix3Xd& y = (*s.targets)[f];
      for (int v = 0; v < v_count; ++v) {
        Eigen::Vector3d p = Eigen::Vector3d::Zero();
        for (int k = 0; k < kk; ++k)
          if (s.weights.weights(k, v) > 0) p += s.weights.weights(k, v) * (s.motion[f][s.weights.joints(k, v) - 1] * u.col(v));
        const double now = (y.col(v) - p).squaredNorm();
        for (int k = 0; k < kk; ++k) {
          const double w = s.weights.weights(k, v);
          if (!(w > 0)) continue;
          const int j = s.weights.joints(k, v) - 1;
          Eigen::Vector3d q;
          if (w < 1 - 1e-6) {
            q = (p - w * (s.motion[f][j] * u.col(v))) / (1 - w);
          } else {
            int near = -1;
            double d = std::numeric_limits<double>::infinity();
            for (int o = 0; o < s.bones; ++o) {
              const double x = (s.centres[o] - u.col(v)).squaredNorm();
              if (o != j && x < d) d = x, near = o;
            }
            q = s.motion[f][near] * u.col(v);
          }
          per[f][j] += (y.col(v) - q).squaredNorm() - now;
        }
      }
    }
  });
  std::vector<double> cost(s.bones, 0);
  for (int f = 0; f < s.training; ++f)
    for (int j = 0; j < s.bones; ++j) cost[j] += per[f][j];
  return cost;
}

double Rms(const std::vector<double>& sse, long long points) {
  double t = 0;
  for (double x : sse) t += x;
  return points > 0 ? std::sqrt(t / points) : std::numeric_limits<double>::quiet_NaN();
}

// The weight step's options: the decomposition's K, smoothness and weld;
// backward elimination for the K joints (the exact search costs more than
// an iteration gains); no prior rule (the current weights break ties and
// join the candidates, nothing more).
FitOptions WeightOptions(const DecomposeOptions& options) {
  FitOptions fit;
  fit.max_influences = options.max_influences;
  fit.smoothness = options.smoothness;
  fit.smoothing_passes = options.smoothness > 0 ? 2 : 0;
  fit.weld_tolerance = options.weld_tolerance;
  fit.prior_strength = 0;
  fit.exact_support = false;
  fit.threads = options.threads;
  return fit;
}

// The weight step's problem, built once: the bone rig (its skeleton and the
// frames' poses set per iteration), the training frames, the fit's options
// and what every weight fit of the decomposition shares (the welding: the
// rest mesh and the frames' targets never change).
struct WeightStep {
  Rig rig;
  ExampleSet set;
  std::vector<int> train;
  FitOptions fit;
  weight_fit_internal::WeightFitCache cache;
};

// The weights for the current motions (the current weights are the fit's
// input: tie-break and guard).
Status FitStepWeights(Solve* s, WeightStep* ws) {
  ws->rig.skeleton = BoneSkeleton(s->centres);
  for (int f = 0; f < s->training; ++f) ws->set.examples[f].pose = MotionPose(s->motion[f], s->centres);
  ws->rig.weights = s->weights;
  SkinWeights w;
  FitSummary fs;
  Status st = weight_fit_internal::FitWeightsCached(ws->rig, ws->set, ws->train, ws->fit, &ws->cache, &w, &fs);
  if (st.ok()) s->weights = std::move(w);
  return st;
}

// The timings of the stages, summed over the iterations.
struct StageClock {
  double start = 0, weights = 0, transforms = 0, validation = 0;
};

// One alternation, iteration `it` (1-based): the weights, bones left empty
// re-seeded (their count in *reseeded), the training frames' transforms,
// then the held-out frames' (started on the first call: *held_started).
Status Iterate(Solve* s, WeightStep* ws, const DecomposeOptions& options, int it, bool* held_started,
               DecomposeIteration* rec, int* reseeded, StageClock* clock) {
  auto t = std::chrono::steady_clock::now();
  Status st = FitStepWeights(s, ws);
  if (!st.ok()) return st;
  *reseeded = Reseed(s, EmptyBones(s->weights, s->bones), options.threads);
  clock->weights += SecondsSince(t);
  t = std::chrono::steady_clock::now();
  const int f_count = static_cast<int>(s->targets->size());
  const long long v_count = s->rest->cols();
  BonePairs pairs = MakeBonePairs(*s);
  pairs.anchor = options.anchor * std::pow(options.anchor_decay, it - 1);
  rec->training_rmse = Rms(TransformStep(s, pairs, 0, s->training, options.transform_sweeps, false, options.threads),
                           s->training * v_count);
  clock->transforms += SecondsSince(t);
  t = std::chrono::steady_clock::now();
  rec->holdout_rmse = std::numeric_limits<double>::quiet_NaN();
  if (f_count > s->training) {
    rec->holdout_rmse = Rms(TransformStep(s, pairs, s->training, f_count, options.transform_sweeps + 2,
                                          !*held_started, options.threads),
                            (f_count - s->training) * v_count);
    *held_started = true;
  }
  clock->validation += SecondsSince(t);
  return Status::Ok();
}

// A way out of a minimum: the bone whose loss costs least (not tried since
// the best iteration) starts again where the residual is largest.
int RestartWeakestBone(Solve* s, std::vector<int>* tried, int threads) {
  std::vector<double> cost = RemovalCosts(*s, threads);
  for (int j : *tried) cost[j] = std::numeric_limits<double>::infinity();
  const int drop = static_cast<int>(std::min_element(cost.begin(), cost.end()) - cost.begin());
  tried->push_back(drop);
  std::vector<bool> which(s->bones, false);
  which[drop] = true;
  return Reseed(s, which, threads);
}

// The kept solve as a rig and a pose per frame.
Decomposition Result(const Solve& kept, const Mesh& rest) {
  Decomposition d;
  d.rig.skeleton = BoneSkeleton(kept.centres);
  d.rig.mesh = rest;
  d.rig.weights = kept.weights;
  for (const auto& motion : kept.motion) d.poses.push_back(MotionPose(motion, kept.centres));
  return d;
}

Status CheckInputs(const Mesh& rest, const ExampleSet& frames, const DecomposeOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) return Status::BadInput("decomposition options: " + error);
  const int v_count = rest.vertex_count();
  if (v_count < 3) return Status::BadInput("decomposition: the rest mesh has " + std::to_string(v_count) +
                                           " vertices; it needs at least 3");
  if (options.bones > v_count) {
    return Status::BadInput("decomposition: " + std::to_string(options.bones) + " bones for " +
                            std::to_string(v_count) + " vertices; at most one bone per vertex");
  }
  if (frames.size() < 1 || frames.training < 1 || frames.training > frames.size()) {
    return Status::BadInput("decomposition: no training frame");
  }
  if (frames.vertex_count() != v_count || frames.targets.rows() != 3 * frames.size()) {
    return Status::BadInput("decomposition: the frames' targets are " + std::to_string(frames.targets.rows()) +
                            " x " + std::to_string(frames.targets.cols()) + " for " + std::to_string(frames.size()) +
                            " frames of " + std::to_string(v_count) + " vertices");
  }
  if (!frames.targets.allFinite() || !rest.positions.allFinite()) {
    return Status::BadInput("decomposition: a position is not finite");
  }
  return Status::Ok();
}

}  // namespace

BoneMotion FreeMotions(const Eigen::Matrix3Xd& rest, const SkinWeights& weights, int bones,
                       const std::vector<Eigen::Matrix3Xd>& targets, int sweeps, int threads) {
  Solve s;
  s.rest = &rest;
  s.targets = &targets;
  s.bones = bones;
  s.weights = weights;
  s.weights.joints.array() += 1;  // the solve's bone j is weights' joint j - 1
  s.motion.assign(targets.size(), std::vector<Eigen::Affine3d>(bones, Eigen::Affine3d::Identity()));
  const BonePairs pairs = MakeBonePairs(s);
  TransformStep(&s, pairs, 0, static_cast<int>(targets.size()), sweeps, true, threads);
  return s.motion;
}

namespace {

// The alternation from *s's start (centres and motions; weights, if any,
// the first weight fit's input) until it converges or reaches the cap:
// iterations first_it + 1 to first_it + cap, their records appended to
// sum->history. *kept
// receives the best iteration's solve; *converged says whether the stop
// rule (not the cap) ended it.
Status Alternate(Solve* s, WeightStep* ws, const DecomposeOptions& options, int restarts_allowed, int first_it,
                 int cap, DecomposeSummary* sum, StageClock* clock, bool* held_started, Solve* kept, bool* converged) {
  const bool held = static_cast<int>(s->targets->size()) > s->training;
  double best = std::numeric_limits<double>::infinity();
  int stall = 0, restarts = 0, trial = 0;
  std::vector<int> tried;  // bones restarted since the best iteration
  *converged = false;
  Status st = Status::Ok();
  for (int it = first_it + 1; st.ok() && it <= first_it + cap; ++it) {
    DecomposeIteration rec;
    int reseeded = 0;
    st = Iterate(s, ws, options, it, held_started, &rec, &reseeded, clock);
    if (!st.ok()) break;
    sum->reseeded += reseeded;
    if (it == 1) sum->start_rmse = rec.training_rmse;
    sum->history.push_back(rec);
    sum->iterations = it;
    const double watched = held ? rec.holdout_rmse : rec.training_rmse;
    // A re-seeded bone has not been fitted yet: that iteration never stops the solve.
    stall = watched < best * (1 - options.tolerance) || reseeded > 0 ? 0 : stall + 1;
    if (trial > 0) --trial, stall = 0;
    if (watched < best * (1 - options.tolerance)) tried.clear();
    if (watched < best) {
      best = watched;
      *kept = *s;
      sum->best_iteration = it;
    }
    st = ReportProgress(options.progress, "decompose",
                        static_cast<double>(it) / options.max_iterations);
    if (stall >= options.patience) {
      *converged = restarts == restarts_allowed;
      if (*converged) break;
      *s = *kept;
      sum->reseeded += RestartWeakestBone(s, &tried, options.threads);
      ++restarts;  // (it was never counted: --restarts N restarted until the iteration cap)
      stall = 0;
      trial = 4;
    }
  }
  return st;
}

// Every stride-th vertex of the rest mesh and of every frame: the sample
// the alternation runs on first.
struct VertexSample {
  Mesh rest;
  ExampleSet frames;
  std::vector<Eigen::Matrix3Xd> targets;
};

VertexSample SampleVertices(const Mesh& rest, const ExampleSet& frames, int stride) {
  VertexSample out;
  const int v_count = rest.vertex_count(), n = (v_count + stride - 1) / stride;
  out.rest.positions.resize(3, n);
  for (int i = 0; i < n; ++i) out.rest.positions.col(i) = rest.positions.col(i * stride);
  out.frames.examples = frames.examples;
  out.frames.training = frames.training;
  out.frames.targets.resize(frames.targets.rows(), n);
  for (int i = 0; i < n; ++i) out.frames.targets.col(i) = frames.targets.col(i * stride);
  for (int f = 0; f < frames.size(); ++f) out.targets.push_back(out.frames.Target(f));
  return out;
}

// The weight step's problem on `rest` and `frames`.
void PrepareWeightStep(const Mesh& rest, const ExampleSet& frames, const DecomposeOptions& options, WeightStep* ws) {
  ws->rig.mesh = rest;
  ws->set = frames;
  ws->train.clear();
  for (int f = 0; f < frames.training; ++f) ws->train.push_back(f);
  ws->fit = WeightOptions(options);
  ws->cache.warm_start = true;
}

// The start: the bones' centres and every frame's motions (identity for the
// held-out frames until the first iteration solves them).
Status StartSolve(const Mesh& rest, const std::vector<Eigen::Matrix3Xd>& targets, const DecomposeOptions& options,
                  Solve* s) {
  BoneMotion motion;
  Status st = decompose_internal::StartBones(rest, targets, s->training, options, &s->centres, &motion);
  s->motion = motion;
  s->motion.resize(targets.size(), std::vector<Eigen::Affine3d>(s->bones, Eigen::Affine3d::Identity()));
  return st;
}

}  // namespace

int DecomposeSampleStride(int vertices, int sample_vertices) {
  if (sample_vertices <= 0 || vertices < 2 * sample_vertices) return 1;
  return vertices / sample_vertices;
}

Status Decompose(const Mesh& rest, const ExampleSet& frames, const DecomposeOptions& options, Decomposition* out,
                 DecomposeSummary* summary) {
  DecomposeSummary local;
  DecomposeSummary& sum = summary ? *summary : local;
  sum = DecomposeSummary();
  Status st = CheckInputs(rest, frames, options);
  if (!st.ok()) {
    sum.Close(st);
    return st;
  }
  const int f_count = frames.size();
  const int v_count = rest.vertex_count();
  sum.vertices = v_count;
  sum.bones = options.bones;
  sum.training_frames = frames.training;
  sum.holdout_frames = f_count - frames.training;
  Solve s;
  s.rest = &rest.positions;
  s.training = frames.training;
  s.bones = options.bones;
  std::vector<Eigen::Matrix3Xd> targets;  // per frame one contiguous 3 x V block
  for (int f = 0; f < f_count; ++f) targets.push_back(frames.Target(f));
  s.targets = &targets;
  StageClock clock;
  bool held_started = false, converged = false;
  Solve kept;
  // The sample's iterations leave at least a quarter of the cap to the whole mesh's.
  const int stride = options.max_iterations > 1 ? DecomposeSampleStride(v_count, options.sample_vertices) : 1;
  const int sample_cap = options.max_iterations - std::max(1, options.max_iterations / 4);
  const auto t_start = std::chrono::steady_clock::now();
  if (stride > 1 && options.start_labels.empty()) {
    // The sample's alternation (no restarts: they are the whole mesh's),
    // whose bones and motions start the whole mesh's.
    const VertexSample sample = SampleVertices(rest, frames, stride);
    Solve ss = s;
    ss.rest = &sample.rest.positions;
    ss.targets = &sample.targets;
    st = StartSolve(sample.rest, sample.targets, options, &ss);
    clock.start = SecondsSince(t_start);
    WeightStep wss;
    PrepareWeightStep(sample.rest, sample.frames, options, &wss);
    Solve kept_sample;
    if (st.ok()) {
      st = Alternate(&ss, &wss, options, 0, 0, sample_cap, &sum, &clock, &held_started, &kept_sample, &converged);
    }
    if (st.ok() && kept_sample.weights.empty()) st = Status::FitFailed("decomposition: no iteration finished");
    s.centres = kept_sample.centres;
    s.motion = kept_sample.motion;
    sum.sample_vertices = sample.rest.vertex_count();
    sum.sample_iterations = sum.iterations;
    sum.best_iteration = 0;
  } else {
    st = StartSolve(rest, targets, options, &s);
    clock.start = SecondsSince(t_start);
  }
  WeightStep ws;
  PrepareWeightStep(rest, frames, options, &ws);
  if (st.ok()) {
    st = Alternate(&s, &ws, options, options.restarts, sum.iterations, options.max_iterations - sum.iterations, &sum,
                   &clock, &held_started, &kept, &converged);
  }
  sum.timings = {{"start", clock.start}, {"weights", clock.weights}, {"transforms", clock.transforms},
                 {"validation", clock.validation}};
  if (st.ok() && kept.weights.empty()) st = Status::FitFailed("decomposition: no iteration finished");
  if (!st.ok()) {
    sum.Close(st);
    return st;
  }
  // The kept weights' own transforms, the anchor gone: every frame's motion
  // the exact optimum of the transform step for them.
  {
    const auto clock_polish = std::chrono::steady_clock::now();
    const BonePairs pairs = MakeBonePairs(kept);
    TransformStep(&kept, pairs, 0, f_count, options.transform_sweeps + 2, false, options.threads);
    sum.timings.emplace_back("polish", SecondsSince(clock_polish));
  }
  *out = Result(kept, rest);
  sum.Close(st);
  if (st.ok() && !converged) sum.termination = FitTermination::kIterationLimit;
  return st;
}

}  // namespace skinfit
