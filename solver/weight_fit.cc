#include "solver/weight_fit.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>
#include <sstream>
#include <tuple>

#include "model/weld.h"
#include "solver/parallel.h"
#include "solver/product_kernel.h"
#include "solver/simplex_qp.h"
#include "solver/turn_gram.h"
#include "solver/weight_fit_internal.h"
#include "model/work_limits.h"

namespace skinfit {

namespace {

using namespace weight_fit_internal;  // NOLINT: the fit's own pieces

using Clock = std::chrono::steady_clock;

Status CheckInputs(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training, const FitOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) return Status::BadInput("fit options: " + error);
  Status s = rig.Validate();
  if (!s.ok()) return s.WithPrefix("rig");
  const int v_count = rig.mesh.vertex_count();
  if (v_count == 0) return Status::BadInput("the rig's mesh has no vertices");
  if (ex.vertex_count() != v_count) {
    return Status::BadInput("examples have " + std::to_string(ex.vertex_count()) + " vertices, the rig has " +
                            std::to_string(v_count));
  }
  if (training.empty()) return Status::BadInput("no training examples");
  if (ex.targets.rows() != 3 * ex.size()) return Status::BadInput("example targets have the wrong shape");
  std::vector<char> seen(ex.size(), 0);
  for (int e : training) {
    if (e < 0 || e >= ex.size()) {
      return Status::BadInput("training example index " + std::to_string(e) + " is not in the example set (" +
                              std::to_string(ex.size()) + " examples)");
    }
    if (seen[e]++) return Status::BadInput("example '" + ex.examples[e].name + "' is listed twice for training");
    if (!(ex.examples[e].weight > 0) || !std::isfinite(ex.examples[e].weight)) {
      return Status::BadInput("example '" + ex.examples[e].name + "' has a weight that is not positive");
    }
    if (static_cast<int>(ex.examples[e].pose.local.size()) > rig.skeleton.size()) {
      return Status::BadInput("example '" + ex.examples[e].name + "' has a pose for another skeleton");
    }
  }
  if (!options.locked_vertices.empty() && !rig.has_weights()) {
    return Status::BadInput("locked vertices need input weights");
  }
  for (int v : options.locked_vertices) {
    if (v >= v_count) return Status::BadInput("locked vertex " + std::to_string(v) + " is not a vertex of the rig");
  }
  return Status::Ok();
}

// Everything the per-vertex solves share: eligible joints, the
// normalization, Q (and its symmetric form) and Mt. *c receives the number
// of ranked candidates per vertex.
Status BuildProblem(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training, const FitOptions& options,
                    Problem* out, int* c, FitSummary* summary) {
  const Skeleton& sk = rig.skeleton;
  Problem& p = *out;
  p.v_count = rig.mesh.vertex_count();
  p.train = training;
  p.e_count = static_cast<int>(training.size());
  p.first_train = training[0];
  for (int e = 1; e < p.e_count && p.first_train >= 0; ++e)
    if (training[e] != training[0] + e) p.first_train = -1;
  p.k = options.max_influences;
  p.exact_support = options.exact_support;
  p.slot_of_joint.assign(sk.size(), -1);
  std::vector<char> locked(sk.size(), 0);
  for (const std::string& name : options.locked_joints) {
    const int j = sk.Find(name);
    if (j < 0) return Status::BadInput("locked joint '" + name + "' is not a joint of the rig");
    locked[j] = 1;
  }
  for (int j = 0; j < sk.size(); ++j) {
    if (sk.deforms[j] && !locked[j]) {
      p.slot_of_joint[j] = static_cast<int>(p.eligible.size());
      p.eligible.push_back(j);
    }
  }
  const int je = static_cast<int>(p.eligible.size());
  if (je == 0) return Status::BadInput("no joint may take weight (all are locked or structural)");
  const int c_auto = std::max(8, 2 * p.k);
  *c = std::min(je, options.candidates > 0 ? options.candidates : c_auto);
  // Room for the input weights' joints and for joints the optimality check adds.
  p.cmax = std::min(je, *c + (rig.has_weights() ? rig.weights.max_influences() : 0) + 4);
  summary->eligible_joints = je;
  summary->candidates = *c;

  // Rest scale s and the normalization s^2 E_W.
  const Eigen::Matrix3Xd& rest0 = rig.mesh.positions;
  const double s2 =
      std::max(options.rest_mean_squared_radius > 0 ? options.rest_mean_squared_radius : MeanSquaredRadius(rest0),
               1e-300);
  double ew = 0;
  p.row_weight.resize(3 * p.e_count);
  for (int e = 0; e < p.e_count; ++e) {
    ew += ex.examples[p.train[e]].weight;
    p.row_weight.segment<3>(3 * e).setConstant(ex.examples[p.train[e]].weight);
  }
  p.norm = s2 * ew;
  // Skinning matrices of the training examples -> M (3E x 4Je), Q and Mt.
  Eigen::MatrixXd m(3 * p.e_count, 4 * je);
  for (int e = 0; e < p.e_count; ++e) {
    const std::vector<Eigen::Affine3d> sm = SkinningMatrices(sk, rig.CompletePose(ex.examples[p.train[e]].pose));
    for (int a = 0; a < je; ++a) m.block<3, 4>(3 * e, 4 * a) = sm[p.eligible[a]].matrix().topRows<3>();
  }
  if (!m.allFinite()) return Status::BadInput("an example pose gives non-finite joint transforms");
  p.mt = (p.row_weight.asDiagonal() * m).transpose();
  p.q = p.mt * m;
  p.qsym = SymmetricCoefficients(p.q, je);
  if (rig.has_weights() && options.prior_threshold > 0 && options.prior_strength > 0) {
    // The prior rule's reference: every joint but the helpers turned alone
    // (solver/turn_gram.h); per joint the mean over its six poses, on the
    // data term's scale.
    p.qsym_turn = SymmetricCoefficients(JointTurnGram(rig, p.eligible, options.prior_turn_degrees) / (6 * s2), je);
    p.prior_threshold = options.prior_threshold;
    p.prior_strength = options.prior_strength;
  }
  p.held_slot.assign(je, 0);
  for (const std::string& name : options.held_joints) {
    const int j = sk.Find(name);
    if (j < 0) return Status::BadInput("held joint '" + name + "' is not a joint of the rig");
    if (p.slot_of_joint[j] >= 0) p.held_slot[p.slot_of_joint[j]] = 1;
  }
  p.parent_slot.assign(je, -1);
  for (int a = 0; a < je; ++a) {
    int j = sk.parents[p.eligible[a]];
    while (j >= 0 && p.slot_of_joint[j] < 0) j = sk.parents[j];
    if (j >= 0) p.parent_slot[a] = p.slot_of_joint[j];
  }
  p.joint_position.resize(je);
  for (int a = 0; a < je; ++a) p.joint_position[a] = sk.inverse_bind[p.eligible[a]].inverse().translation();
  return Status::Ok();
}

// Warnings about what the examples cannot determine: joints that barely
// rotate, joints that move identically, fewer equations than unknowns.
void WarnUndetermined(const Rig& rig, const ExampleSet& ex, const Problem& p, int c, const FitOptions& options,
                      FitSummary* summary) {
  const Skeleton& sk = rig.skeleton;
  const int je = static_cast<int>(p.eligible.size());
  // Helper joints move as the pose makes them: the user asked for them, and
  // twin helpers (a twist chain at rest) are not the examples' fault.
  std::vector<char> helper(sk.size(), 0);
  for (const HelperBone& h : rig.helpers)
    if (h.helper_joint >= 0 && h.helper_joint < sk.size()) helper[h.helper_joint] = 1;
  std::vector<std::string> still;
  for (int a = 0; a < je; ++a) {
    const int j = p.eligible[a];
    if (helper[j]) continue;
    double max_deg = 0;
    for (int e : p.train) {
      if (j >= static_cast<int>(ex.examples[e].pose.local.size())) continue;  // a helper
      const Eigen::Quaterniond d = sk.rest[j].rotation.conjugate() * ex.examples[e].pose.local[j].rotation;
      max_deg = std::max(max_deg, 2 * std::acos(std::min(1.0, std::abs(d.w()))) * 180 / M_PI);
    }
    if (max_deg < options.still_joint_degrees) still.push_back(sk.names[j]);
  }
  if (!still.empty()) {
    std::string list;
    for (size_t i = 0; i < still.size() && i < 12; ++i) list += (i ? ", " : "") + still[i];
    if (still.size() > 12) list += ", ...";
    summary->warnings.push_back(std::to_string(still.size()) + " joints rotate less than " +
                                std::to_string(static_cast<int>(options.still_joint_degrees)) +
                                " degrees from rest in every training example (" + list +
                                "): their weights are poorly determined");
  }
  int identical = 0;
  std::string first_pair;
  for (int a = 0; a < je; ++a) {
    if (helper[p.eligible[a]]) continue;
    for (int b = a + 1; b < je; ++b) {
      if (helper[p.eligible[b]]) continue;
      // ||S_a - S_b||^2 summed over examples, from Q, relative to the motion.
      const double diff = (p.q.block<4, 4>(4 * a, 4 * a) + p.q.block<4, 4>(4 * b, 4 * b) -
                           p.q.block<4, 4>(4 * a, 4 * b) - p.q.block<4, 4>(4 * b, 4 * a))
                              .trace();
      const double scale = p.q.block<4, 4>(4 * a, 4 * a).trace() + p.q.block<4, 4>(4 * b, 4 * b).trace();
      if (diff <= 1e-12 * scale) {
        if (identical++ == 0) first_pair = sk.names[p.eligible[a]] + " and " + sk.names[p.eligible[b]];
      }
    }
  }
  if (identical > 0) {
    summary->warnings.push_back(
        std::to_string(identical) + " pairs of joints move identically in every training example (" + first_pair +
        (identical > 1 ? ", ..." : "") +
        "): the split of weight between them follows smoothness, then the input weights, then the nearer joint");
  }
  if (3 * p.e_count < c) {
    summary->warnings.push_back("only " + std::to_string(p.e_count) + " training examples (" +
                                std::to_string(3 * p.e_count) + " equations per vertex) for " + std::to_string(c) +
                                " candidate weights: the tie-break and smoothness decide the rest");
  }
}


// Solves every representative again with its stored candidates, with the
// smoothing pull `lambda` when w~ exists.
bool SolvePass(const Problem& p, const std::string& stage, double lambda, bool exact, const FitOptions& options,
               const ProgressCallback& report, FitState* st) {
  const bool use_smooth = lambda > 0 && !st->smooth.empty();
  return ParallelFor(
      static_cast<int>(st->reps.size()), 256, options.threads,
      [&](int i0, int i1) {
        for (int i = i0; i < i1; ++i) {
          const int v = st->reps[i];
          const size_t off = static_cast<size_t>(v) * p.cmax;
          const double* prior = st->prior.empty() || !(st->mu > 0) ? nullptr : &st->prior[off];
          Coverage coverage;
          st->cost[v] =
              SolveVertex(p, st->d, v, st->rest.col(v), &st->tie[off], use_smooth ? &st->smooth[off] : nullptr,
                          use_smooth ? lambda : 0.0, prior, st->mu, exact, &coverage, &st->w);
          if (prior) st->coverage[v] = coverage;
          st->search_cut[v] = coverage.search_cut;
        }
      },
      [&](double f) { return report(stage, f); });
}

// Smoothing passes: w~ = rigidity-weighted mean of the neighbours' weights,
// then a solve pulled toward it; w~ is the tie-break from the first pass on.
Status SmoothingPasses(const Problem& p, const Adjacency& adj, const FitOptions& options,
                       const ProgressCallback& report, FitState* st) {
  const int je = static_cast<int>(p.eligible.size());
  st->smooth.assign(static_cast<size_t>(p.v_count) * p.cmax, 0.0);
  for (int pass = 0; pass < options.smoothing_passes; ++pass) {
    ParallelFor(static_cast<int>(st->reps.size()), 256, options.threads, [&](int i0, int i1) {
      std::vector<double> dense(je, 0.0);
      for (int i = i0; i < i1; ++i) {
        const int v = st->reps[i];
        std::fill(dense.begin(), dense.end(), 0.0);
        double wsum = 0;
        for (int k = adj.start[v]; k < adj.start[v + 1]; ++k) {
          Scatter(st->w, adj.nbr[k], p, adj.weight[k], &dense);
          wsum += adj.weight[k];
        }
        if (wsum <= 0) {
          Scatter(st->w, v, p, 1.0, &dense);
          wsum = 1;
        }
        const int* cand = &st->d.cand[static_cast<size_t>(v) * p.cmax];
        double* out = &st->smooth[static_cast<size_t>(v) * p.cmax];
        for (int a = 0; a < p.cmax; ++a) out[a] = cand[a] >= 0 ? dense[cand[a]] / wsum : 0.0;
      }
    });
    st->tie = st->smooth;
    const bool last = pass + 1 == options.smoothing_passes && options.rest_refinement_iterations == 0;
    if (!SolvePass(p, "smoothing", options.smoothness, last, options, report, st)) {
      return Status::Cancelled("fit cancelled");
    }
  }
  return Status::Ok();
}

// Rest-position refinement: with the weights fixed, each rest position is
// the minimizer of a 3 x 3 least-squares problem built from Q and r; then the
// weights are solved again.
Status RefineRest(const Problem& p, const FitOptions& options, const ProgressCallback& report, FitState* st) {
  for (int it = 0; it < options.rest_refinement_iterations; ++it) {
    ParallelFor(static_cast<int>(st->reps.size()), 256, options.threads, [&](int i0, int i1) {
      for (int i = i0; i < i1; ++i) {
        const int v = st->reps[i];
        const int* cand = &st->d.cand[static_cast<size_t>(v) * p.cmax];
        Eigen::Matrix4d pm = Eigen::Matrix4d::Zero();
        Eigen::Vector4d qv = Eigen::Vector4d::Zero();
        std::vector<std::pair<int, double>> sup;  // candidate position, weight
        for (int s2i = 0; s2i < p.k; ++s2i) {
          if (st->w.weights(s2i, v) <= 0) continue;
          const int slot = p.slot_of_joint[st->w.joints(s2i, v)];
          const int a = static_cast<int>(std::find(cand, cand + p.cmax, slot) - cand);
          sup.emplace_back(a, st->w.weights(s2i, v));
        }
        for (const auto& [a, wa] : sup) {
          qv += wa * st->d.r.block<4, 1>(4 * a, v);
          for (const auto& [b, wb] : sup) pm += wa * wb * p.q.block<4, 4>(4 * cand[a], 4 * cand[b]);
        }
        const Eigen::Matrix3d a3 = pm.topLeftCorner<3, 3>();
        const Eigen::Vector3d rhs = qv.head<3>() - pm.topRightCorner<3, 1>();
        const Eigen::Vector3d u = a3.ldlt().solve(rhs);
        if (u.allFinite()) st->rest.col(v) = u;
      }
    });
    const double lambda = options.smoothness > 0 && !st->smooth.empty() ? options.smoothness : 0.0;
    const bool last = it + 1 == options.rest_refinement_iterations;
    if (!SolvePass(p, "rest refinement", lambda, last, options, report, st)) return Status::Cancelled("fit cancelled");
  }
  return Status::Ok();
}

// Welded vertices take their representative's result; locked vertices keep
// their input weights.
void FinishVertices(const Rig& rig, const Problem& p, const Welding& weld, const FitOptions& options, FitState* st,
                    FitSummary* summary) {
  double total = 0;
  for (int v : st->reps) total += st->cost[v];
  summary->final_cost = total / st->reps.size();
  for (int v : st->reps) summary->support_search_cut += st->search_cut[v];
  SkinWeights& w = st->w;
  for (int v = 0; v < p.v_count; ++v) {
    const int r = weld.rep[v];
    if (r == v) continue;
    w.joints.col(v) = w.joints.col(r);
    w.weights.col(v) = w.weights.col(r);
    st->rest.col(v) = st->rest.col(r);
  }
  if (!st->coverage.empty()) {
    summary->prior_rule = true;
    summary->determined.resize(p.v_count);
    for (int v = 0; v < p.v_count; ++v) {
      const Coverage& cv = st->coverage[weld.rep[v]];
      summary->determined[v] = cv.determined;
      summary->pulled_vertices += cv.pulled ? 1 : 0;
    }
  }
  if (!options.locked_vertices.empty()) {
    int truncated = 0;
    for (int v : options.locked_vertices) {
      const SkinWeights& in = rig.weights;
      std::vector<std::pair<double, int>> inf;
      for (int s2i = 0; s2i < in.max_influences(); ++s2i)
        if (in.weights(s2i, v) > 0) inf.emplace_back(in.weights(s2i, v), in.joints(s2i, v));
      if (static_cast<int>(inf.size()) > p.k) ++truncated;
      double sum = 0;
      for (int s2i = 0; s2i < p.k && s2i < static_cast<int>(inf.size()); ++s2i) sum += inf[s2i].first;
      for (int s2i = 0; s2i < p.k; ++s2i) {
        const bool have = s2i < static_cast<int>(inf.size());
        w.joints(s2i, v) = have ? inf[s2i].second : 0;
        w.weights(s2i, v) = have ? inf[s2i].first / sum : 0;
      }
      st->rest.col(v) = rig.mesh.positions.col(v);
      if (summary->prior_rule) summary->determined[v] = 0;
    }
    summary->locked_vertices = static_cast<int>(options.locked_vertices.size());
    if (truncated > 0) {
      summary->warnings.push_back(std::to_string(truncated) +
                                  " locked vertices had more than K influences; their K largest were kept");
    }
  }
  if (summary->undetermined_vertices > 0) {
    summary->warnings.push_back(std::to_string(summary->undetermined_vertices) +
                                " vertices move the same way under every candidate joint in the training examples "
                                "(for instance, no example moves them): their weights come from the tie-break");
  }
}

// One fit of a set that shares its first pass: smoothness and prior strength.
struct Variant {
  double smoothness = 0;
  double prior_strength = 0;
};

// The fit for each variant (options.smoothness and prior_strength are not
// read): the pass over the targets, the candidates and the unsmoothed solve
// depend on neither and are done once; the prior rule and the cut to K once
// per distinct prior strength, the smoothing passes per variant.
// (*weights_out)[i] etc. receive the fit with variants[i].
Status FitWeightsStages(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training,
                        const FitOptions& options, const std::vector<Variant>& variants,
                        std::vector<SkinWeights>* weights_out, std::vector<Eigen::Matrix3Xd>* rest_out,
                        std::vector<FitSummary>* summaries, WeightFitCache* cache = nullptr) {
  WeightFitCache own;
  if (!cache) cache = &own;
  FitSummary& summary0 = summaries->front();
  summary0.vertices = rig.mesh.vertex_count();
  summary0.training_examples = static_cast<int>(training.size());
  summary0.exact_support = options.exact_support;
  std::vector<double> mus;  // distinct prior strengths, in order of first use
  std::vector<int> state_of(variants.size());
  for (size_t i = 0; i < variants.size(); ++i) {
    const auto at = std::find(mus.begin(), mus.end(), variants[i].prior_strength);
    state_of[i] = static_cast<int>(at - mus.begin());
    if (at == mus.end()) mus.push_back(variants[i].prior_strength);
  }
  if (mus.size() > static_cast<size_t>(kMaxStrengths)) {
    return Status::BadInput("at most " + std::to_string(kMaxStrengths) + " prior strengths share a pass");
  }
  FitOptions checked = options;
  checked.prior_strength = *std::max_element(mus.begin(), mus.end());
  checked.smoothness = 0;
  Status s = CheckInputs(rig, ex, training, checked);
  if (!s.ok()) return s;
  auto t_setup = Clock::now();
  const ProgressCallback report = [&](const std::string& stage, double f) {
    return !options.progress || options.progress(stage, f);
  };
  Problem p;
  int c = 0;
  s = BuildProblem(rig, ex, training, checked, &p, &c, &summary0);
  if (!s.ok()) return s;
  p.warm_from_input = cache->warm_start && rig.has_weights();
  WarnUndetermined(rig, ex, p, c, options, &summary0);
  const double diagonal = options.rest_diagonal > 0 ? options.rest_diagonal : rig.mesh.BoundingBoxDiagonal();
  if (!cache->have_weld) cache->weld = Weld(rig.mesh.positions, ex, p.train, options.weld_tolerance * diagonal);
  cache->have_weld = true;
  const Welding& weld = cache->weld;
  std::vector<FitState> states(mus.size());
  for (size_t m = 0; m < mus.size(); ++m) states[m].mu = p.qsym_turn.empty() ? 0.0 : mus[m];
  FitState& st = states[0];
  for (int v = 0; v < p.v_count; ++v)
    if (weld.rep[v] == v) st.reps.push_back(v);
  summary0.solved_vertices = static_cast<int>(st.reps.size());
  summary0.timings.emplace_back("setup", SecondsSince(t_setup));

  auto t_cand = Clock::now();
  auto later = [&](const Variant& x) {
    return (x.smoothness > 0 && options.smoothing_passes > 0) || options.rest_refinement_iterations > 0;
  };
  bool any_smoothing = false, any_plain = false;  // plain: the result is pass A's
  for (const Variant& x : variants) {
    any_smoothing = any_smoothing || (x.smoothness > 0 && options.smoothing_passes > 0);
    any_plain = any_plain || !later(x);
  }
  st.later_passes = any_smoothing || options.rest_refinement_iterations > 0;
  st.exact_copy = st.later_passes && any_plain;
  std::vector<FitState*> pointers;
  for (FitState& x : states) pointers.push_back(&x);
  s = PassA(rig, ex, p, c, weld, options, report, pointers, &summary0);
  if (!s.ok()) return s;
  summary0.timings.emplace_back("weights", SecondsSince(t_cand));
  if (any_smoothing && !cache->have_adjacency) {
    cache->adjacency = BuildAdjacency(rig, st.rest, ex, p, weld, options.rigidity_strain, options.threads);
    cache->have_adjacency = true;
  }
  const Adjacency& adj = cache->adjacency;
  const FitSummary after_pass_a = summary0;
  for (size_t i = 0; i < variants.size(); ++i) {
    FitSummary& summary = (*summaries)[i];
    if (i > 0) summary = after_pass_a;
    FitState& shared = states[state_of[i]];
    // The state is moved into the variant that uses it last.
    bool last = true;
    for (size_t j = i + 1; j < variants.size(); ++j) last = last && state_of[j] != state_of[i];
    FitState copy;
    if (!last) copy = shared;
    FitState& sti = last ? shared : copy;
    FitOptions o = options;
    o.smoothness = variants[i].smoothness;
    o.prior_strength = variants[i].prior_strength;
    if (!later(variants[i]) && sti.exact_copy) {
      sti.w = sti.w_exact;
      sti.cost = sti.cost_exact;
    }
    if (o.smoothness > 0 && o.smoothing_passes > 0) {
      auto t_smooth = Clock::now();
      s = SmoothingPasses(p, adj, o, report, &sti);
      if (!s.ok()) return s;
      summary.timings.emplace_back("smoothing", SecondsSince(t_smooth));
    }
    if (o.rest_refinement_iterations > 0) {
      auto t_rest = Clock::now();
      s = RefineRest(p, o, report, &sti);
      if (!s.ok()) return s;
      summary.timings.emplace_back("rest refinement", SecondsSince(t_rest));
    }
    FinishVertices(rig, p, weld, o, &sti, &summary);
    (*weights_out)[i] = std::move(sti.w);
    if (rest_out) (*rest_out)[i] = std::move(sti.rest);
  }
  return Status::Ok();
}

}  // namespace

bool FitOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (max_influences < 1 || max_influences > 8) {
    return fail("max_influences must be 1 to 8, got " + std::to_string(max_influences));
  }
  if (candidates != 0 && (candidates < max_influences || candidates > 64)) {
    return fail("candidates must be 0 (automatic) or from max_influences (" + std::to_string(max_influences) +
                ") to 64, got " + std::to_string(candidates));
  }
  if (!(smoothness >= 0) || !std::isfinite(smoothness)) {
    return fail("smoothness must be >= 0, got " + NumberText(smoothness));
  }
  if (smoothing_passes < 0 || smoothing_passes > kMaxSmoothingPasses) {
    return fail("smoothing_passes must be from 0 to " + std::to_string(kMaxSmoothingPasses) + ", got " +
                std::to_string(smoothing_passes));
  }
  if (!(rigidity_strain > 0) || !std::isfinite(rigidity_strain)) {
    return fail("rigidity_strain must be > 0, got " + NumberText(rigidity_strain));
  }
  if (rest_refinement_iterations < 0 || rest_refinement_iterations > kMaxRestRefinementIterations) {
    return fail("rest_refinement_iterations must be from 0 to " + std::to_string(kMaxRestRefinementIterations) +
                ", got " + std::to_string(rest_refinement_iterations));
  }
  if (!(weld_tolerance >= 0 && weld_tolerance <= 0.01)) {
    return fail("weld_tolerance must be from 0 (identical positions only) to 0.01 of the diagonal, got " +
                NumberText(weld_tolerance));
  }
  if (!(prior_threshold >= 0) || !std::isfinite(prior_threshold)) {
    return fail("prior_threshold must be >= 0, got " + NumberText(prior_threshold));
  }
  if (!(prior_strength >= 0) || !std::isfinite(prior_strength)) {
    return fail("prior_strength must be >= 0, got " + NumberText(prior_strength));
  }
  if (!(prior_turn_degrees > 0 && prior_turn_degrees <= 180)) {
    return fail("prior_turn_degrees must be in (0, 180], got " + NumberText(prior_turn_degrees));
  }
  if (!(still_joint_degrees >= 0))
    return fail("still_joint_degrees must be >= 0, got " + NumberText(still_joint_degrees));
  if (!(rest_mean_squared_radius >= 0) || !std::isfinite(rest_mean_squared_radius) || !(rest_diagonal >= 0) ||
      !std::isfinite(rest_diagonal)) {
    return fail("rest_mean_squared_radius and rest_diagonal must be >= 0 (0: the rig's own mesh), got " +
                NumberText(rest_mean_squared_radius) + " and " + NumberText(rest_diagonal));
  }
  if (threads < 0 || threads > kMaxThreads) {
    return fail("threads must be from 0 (all cores) to " + std::to_string(kMaxThreads) + ", got " +
                std::to_string(threads));
  }
  for (int v : locked_vertices) {
    if (v < 0) return fail("locked_vertices must be vertex indices >= 0, got " + std::to_string(v));
  }
  return true;
}

std::string FitSummary::BriefReport() const {
  std::ostringstream ss;
  ss << BriefCommon("weight fit");
  ss << "  " << vertices << " vertices (" << solved_vertices << " solved after welding), " << training_examples
     << " training examples, " << eligible_joints << " eligible joints, " << candidates << " candidates per vertex\n";
  ss << "  normalized cost " << initial_cost << " -> " << final_cost << "\n";
  if (prior_rule) {
    ss << "  prior rule: the input weights pull on " << pulled_vertices
       << " vertices where the examples leave directions undetermined\n";
  }
  return ss.str();
}

namespace {

// One fit with options' smoothness and prior strength; `cache` (may be
// null) as FitWeightsCached reads it.
Status FitOnce(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training, const FitOptions& options,
               WeightFitCache* cache, SkinWeights* weights_out, Eigen::Matrix3Xd* rest_out, FitSummary* summary_out) {
  std::vector<SkinWeights> w(1);
  std::vector<Eigen::Matrix3Xd> rest(1);
  std::vector<FitSummary> summary(1);
  std::string error;
  Status s = options.IsValid(&error) ? Status::Ok() : Status::BadInput("fit options: " + error);
  if (s.ok() && cache && options.rest_refinement_iterations > 0) {
    s = Status::BadInput("a cached fit keeps the rest positions");
  }
  if (s.ok()) {
    s = FitWeightsStages(rig, ex, training, options, {Variant{options.smoothness, options.prior_strength}}, &w, &rest,
                         &summary, cache);
  }
  summary[0].Close(s);
  if (s.ok()) {
    *weights_out = std::move(w[0]);
    if (rest_out) *rest_out = std::move(rest[0]);
  }
  if (summary_out) *summary_out = std::move(summary[0]);
  return s;
}

}  // namespace

Status FitWeights(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training, const FitOptions& options,
                  SkinWeights* weights_out, Eigen::Matrix3Xd* rest_out, FitSummary* summary_out) {
  return FitOnce(rig, ex, training, options, nullptr, weights_out, rest_out, summary_out);
}

namespace {

// FitWeights for several values of one option, sharing the first pass.
Status FitWeightsForValues(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training,
                           const FitOptions& options, const std::vector<double>& values, bool smoothness,
                           std::vector<SkinWeights>* weights_out, std::vector<Eigen::Matrix3Xd>* rest_out,
                           std::vector<FitSummary>* summaries_out) {
  std::vector<FitSummary> summaries(std::max<size_t>(values.size(), 1));
  std::string error;
  Status s = options.IsValid(&error) ? Status::Ok() : Status::BadInput("fit options: " + error);
  std::vector<Variant> variants;
  for (double x : values) {
    if (!(x >= 0) || !std::isfinite(x)) {
      s = Status::BadInput(std::string(smoothness ? "smoothness" : "prior strength") + " must be >= 0, got " +
                           NumberText(x));
    }
    variants.push_back(smoothness ? Variant{x, options.prior_strength} : Variant{options.smoothness, x});
  }
  std::vector<SkinWeights> w(values.size());
  std::vector<Eigen::Matrix3Xd> rest(values.size());
  if (s.ok() && !values.empty()) s = FitWeightsStages(rig, ex, training, options, variants, &w, &rest, &summaries);
  for (FitSummary& summary : summaries) summary.Close(s);
  if (s.ok()) {
    *weights_out = std::move(w);
    if (rest_out) *rest_out = std::move(rest);
  }
  if (summaries_out) *summaries_out = std::move(summaries);
  return s;
}

}  // namespace

Status FitWeightsForSmoothness(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training,
                               const FitOptions& options, const std::vector<double>& lambdas,
                               std::vector<SkinWeights>* weights_out, std::vector<Eigen::Matrix3Xd>* rest_out,
                               std::vector<FitSummary>* summaries_out) {
  return FitWeightsForValues(rig, ex, training, options, lambdas, true, weights_out, rest_out, summaries_out);
}

Status FitWeightsForPriorStrengths(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training,
                                   const FitOptions& options, const std::vector<double>& strengths,
                                   std::vector<SkinWeights>* weights_out, std::vector<Eigen::Matrix3Xd>* rest_out,
                                   std::vector<FitSummary>* summaries_out) {
  return FitWeightsForValues(rig, ex, training, options, strengths, false, weights_out, rest_out, summaries_out);
}

namespace weight_fit_internal {

Status FitWeightsCached(const Rig& rig, const ExampleSet& ex, const std::vector<int>& training,
                        const FitOptions& options, WeightFitCache* cache, SkinWeights* weights_out,
                        FitSummary* summary_out) {
  return FitOnce(rig, ex, training, options, cache, weights_out, nullptr, summary_out);
}

}  // namespace weight_fit_internal

Status FitWeights(const Rig& rig, const ExampleSet& ex, const FitOptions& options, SkinWeights* weights_out,
                  Eigen::Matrix3Xd* rest_out, FitSummary* summary_out) {
  return FitWeights(rig, ex, ex.TrainingIndices(), options, weights_out, rest_out, summary_out);
}

}  // namespace skinfit
