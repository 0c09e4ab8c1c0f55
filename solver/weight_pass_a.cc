// Pass A of the weight fit (solver/weight_fit_internal.h): one read of the
// targets, the candidates, the unsmoothed solve of every vertex.
#include <algorithm>
#include <cmath>

#include "solver/parallel.h"
#include "solver/product_kernel.h"
#include "solver/weight_fit_internal.h"

namespace skinfit {
namespace weight_fit_internal {

Eigen::Ref<const Eigen::MatrixXd, 0, Eigen::OuterStride<>> TrainingTargets(const Problem& p, const ExampleSet& ex,
                                                                           int v0, int nb, Eigen::MatrixXd* buffer) {
  if (p.first_train >= 0) return ex.targets.block(3 * p.first_train, v0, 3 * p.e_count, nb);
  buffer->resize(3 * p.e_count, nb);
  for (int e = 0; e < p.e_count; ++e) buffer->middleRows(3 * e, 3) = ex.targets.block(3 * p.train[e], v0, 3, nb);
  return *buffer;
}

namespace {

// Pass A's states before the pass: shapes, zeros, and what the prior rule
// and later passes keep.
void PrepareStates(const Rig& rig, const Problem& p, const std::vector<FitState*>& states) {
  FitState* st = states[0];
  const int v_count = p.v_count;
  VertexData& d = st->d;
  d.cand.assign(static_cast<size_t>(v_count) * p.cmax, -1);
  // The candidates' r and tie-break targets are kept only for passes after
  // the first (smoothing, rest refinement); otherwise they live in scratch.
  const bool later_passes = st->later_passes;
  if (later_passes) d.r.setZero(4 * p.cmax, v_count);
  d.bnorm.setZero(v_count);
  d.undetermined.assign(v_count, 0);
  st->tie.assign(later_passes ? static_cast<size_t>(v_count) * p.cmax : 0, 0.0);
  for (FitState* sti : states) {
    sti->w.joints.setZero(p.k, v_count);
    sti->w.weights.setZero(p.k, v_count);
    sti->cost.assign(v_count, 0.0);
    sti->search_cut.assign(v_count, 0);
    sti->exact_copy = st->exact_copy;
    if (sti->exact_copy) sti->w_exact = sti->w;
    sti->cost_exact.assign(v_count, 0.0);
    sti->coverage.assign(!p.qsym_turn.empty() && sti->mu > 0 ? v_count : 0, Coverage());
  }
  const bool prior_rule = !p.qsym_turn.empty();
  st->prior.assign(prior_rule && later_passes ? static_cast<size_t>(v_count) * p.cmax : 0, 0.0);
  st->rest = rig.mesh.positions;
}

// The c joints that alone explain vertex v best (its data term on one joint,
// from column i of rblock = r of every eligible joint), ascending, into ranked[0, c).
void RankCandidates(const Problem& p, const Eigen::MatrixXd& rblock, int i, const Eigen::Vector4d& uh, double bnorm,
                    int c, std::vector<std::pair<double, int>>* ranked_io) {
  std::vector<std::pair<double, int>>& ranked = *ranked_io;
  const int je = static_cast<int>(p.eligible.size());
  const Outer z = MakeOuter(uh);
  for (int a = 0; a < je; ++a) {
    const double res = QuadForm(p, a, a, z) - 2 * uh.dot(rblock.block<4, 1>(4 * a, i)) + bnorm;
    ranked[a] = {res, a};
  }
  // The c best (ascending): an insertion into a short sorted list.
  for (int a = 1; a < je; ++a) {
    const std::pair<double, int> x = ranked[a];
    if (a >= c && !(x < ranked[c - 1])) continue;
    int at = std::min(a, c - 1);
    while (at > 0 && x < ranked[at - 1]) {
      ranked[at] = ranked[at - 1];
      --at;
    }
    ranked[at] = x;
  }
}

// Vertex v's tie-break target over the eligible joints (tie_joint): its
// input weights, whose joints join the candidates; without them, the nearest
// joint (which then takes a candidate's place if the set is full). Returns
// the input weights' sum (0: none).
double TieBreakTarget(const Rig& rig, const Problem& p, int v, int* cand, int* n_io, std::vector<double>* tie_joint) {
  int& n = *n_io;
  const int je = static_cast<int>(p.eligible.size());
  const Eigen::Matrix3Xd& rest0 = rig.mesh.positions;
  std::fill(tie_joint->begin(), tie_joint->end(), 0.0);
  double tie_sum = 0;
  if (rig.has_weights()) {
    for (int s2i = 0; s2i < rig.weights.max_influences(); ++s2i) {
      if (rig.weights.weights(s2i, v) <= 0) continue;
      const int slot = p.slot_of_joint[rig.weights.joints(s2i, v)];
      if (slot < 0) continue;
      (*tie_joint)[slot] += rig.weights.weights(s2i, v);
      tie_sum += rig.weights.weights(s2i, v);
      if (n < p.cmax && std::find(cand, cand + n, slot) == cand + n) cand[n++] = slot;
    }
  }
  if (tie_sum <= 0) {
    int nearest = 0;
    for (int a = 1; a < je; ++a) {
      if ((p.joint_position[a] - rest0.col(v)).squaredNorm() <
          (p.joint_position[nearest] - rest0.col(v)).squaredNorm()) {
        nearest = a;
      }
    }
    (*tie_joint)[nearest] = 1;
    if (std::find(cand, cand + n, nearest) == cand + n) {
      if (n < p.cmax) {
        cand[n++] = nearest;
      } else {
        cand[n - 1] = nearest;
      }
    }
  }
  return tie_sum;
}

// Pass A's scratch of one worker.
struct PassAScratch {
  std::vector<std::pair<double, int>> ranked;
  std::vector<double> tie_joint;
  std::vector<double> scratch_r;
};

// Pass A for representative vertex v (column i of the block's targets tb
// and of rblock, r of every eligible joint).
void PassAVertex(const Rig& rig, const Problem& p, int c, int v, int i, const Eigen::MatrixXd& rblock,
                 const Eigen::Ref<const Eigen::MatrixXd, 0, Eigen::OuterStride<>>& tb,
                 const std::vector<FitState*>& states, PassAScratch* scratch, std::vector<double>* start_cost) {
  FitState* st = states[0];
  VertexData& d = st->d;
  const bool later_passes = st->later_passes;
  const int je = static_cast<int>(p.eligible.size());
  const Eigen::Matrix3Xd& rest0 = rig.mesh.positions;
  d.bnorm[v] = (p.row_weight.array() * tb.col(i).array().square()).sum();
  const Eigen::Vector4d uh(rest0(0, v), rest0(1, v), rest0(2, v), 1.0);
  std::vector<std::pair<double, int>>& ranked = scratch->ranked;
  RankCandidates(p, rblock, i, uh, d.bnorm[v], c, &ranked);
  (*start_cost)[v] = std::max(0.0, ranked[0].first / p.norm);
  int* cand = &d.cand[static_cast<size_t>(v) * p.cmax];
  int n = 0;
  for (int a = 0; a < c; ++a) cand[n++] = ranked[a].second;
  // Every candidate alike: nothing in the examples decides the vertex.
  const double spread = ranked[std::min(c, je) - 1].first - ranked[0].first;
  d.undetermined[v] = spread <= 1e-12 * (d.bnorm[v] + 1e-300);
  std::vector<double>& tie_joint = scratch->tie_joint;
  const double tie_sum = TieBreakTarget(rig, p, v, cand, &n, &tie_joint);
  double* r = later_passes ? d.r.col(v).data() : scratch->scratch_r.data();
  for (int a = 0; a < n; ++a) Eigen::Map<Eigen::Vector4d>(r + 4 * a) = rblock.block<4, 1>(4 * cand[a], i);
  double* prior = st->prior.empty() ? nullptr : &st->prior[static_cast<size_t>(v) * p.cmax];
  VertexOutputs outs;
  outs.count = static_cast<int>(states.size());
  for (int s = 0; s < outs.count; ++s) {
    outs.mu[s] = states[s]->mu;
    outs.out[s] = &states[s]->w;
    outs.exact_out[s] = states[s]->exact_copy ? &states[s]->w_exact : nullptr;
  }
  SolveAndCompleteCandidates(p, rblock.col(i), uh, d.bnorm[v], tie_joint.data(), tie_sum > 0, cand, &n, r, v, prior,
                             !later_passes, outs);
  for (int s = 0; s < outs.count; ++s) {
    FitState* sti = states[s];
    sti->cost[v] = outs.cost[s];
    sti->cost_exact[v] = outs.exact_cost[s];
    if (!sti->coverage.empty()) sti->coverage[v] = outs.coverage[s];
    sti->search_cut[v] = outs.coverage[s].search_cut;
  }
  if (later_passes) {
    for (int a = 0; a < n; ++a) st->tie[static_cast<size_t>(v) * p.cmax + a] = tie_joint[cand[a]];
  }
}

// After pass A: targets that were not finite named, the summary's counts,
// and the other states completed from states[0].
Status FinishPassA(const ExampleSet& ex, const Problem& p, const std::vector<double>& start_cost,
                   const std::vector<FitState*>& states, FitSummary* summary) {
  FitState* st = states[0];
  const VertexData& d = st->d;
  // ||b||^2 is finite exactly when every training target of the vertex is.
  for (int v : st->reps) {
    if (std::isfinite(d.bnorm[v])) continue;
    for (int e : p.train) {
      if (!ex.targets.block<3, 1>(3 * e, v).allFinite()) {
        return Status::BadInput("example '" + ex.examples[e].name + "': the target of vertex " + std::to_string(v) +
                                " is not finite");
      }
    }
    return Status::BadInput("the targets of vertex " + std::to_string(v) + " are too large to square");
  }
  for (int v : st->reps) summary->undetermined_vertices += d.undetermined[v];
  double total = 0;
  for (int v : st->reps) total += start_cost[v];
  summary->initial_cost = total / st->reps.size();
  for (size_t s = 1; s < states.size(); ++s) {
    FitState* sti = states[s];
    sti->d = st->d;
    sti->reps = st->reps;
    sti->tie = st->tie;
    sti->prior = sti->mu > 0 ? st->prior : std::vector<double>();
    sti->rest = st->rest;
    sti->later_passes = st->later_passes;
  }
  return Status::Ok();
}

}  // namespace

Status PassA(const Rig& rig, const ExampleSet& ex, const Problem& p, int c, const Welding& weld,
             const FitOptions& options, const ProgressCallback& report, const std::vector<FitState*>& states,
             FitSummary* summary) {
  PrepareStates(rig, p, states);
  const int v_count = p.v_count;
  const int je = static_cast<int>(p.eligible.size());
  const bool later_passes = states[0]->later_passes;
  const int n_blocks = (v_count + kBlock - 1) / kBlock;
  std::vector<double> start_cost(v_count, 0.0);
  const bool ok = ParallelFor(
      n_blocks, 1, options.threads,
      [&](int b0, int b1) {
        Eigen::MatrixXd rblock, gathered;
        PassAScratch scratch;
        scratch.ranked.resize(je);
        scratch.tie_joint.resize(je);
        scratch.scratch_r.resize(later_passes ? 0 : 4 * p.cmax);
        for (int blk = b0; blk < b1; ++blk) {
          const int v0 = blk * kBlock, nb = std::min(kBlock, v_count - v0);
          const auto tb = TrainingTargets(p, ex, v0, nb, &gathered);
          rblock.resize(4 * je, nb);
          MultiplyBlocks(p.mt.data(), static_cast<int>(p.mt.rows()), 4 * je, 3 * p.e_count, tb.data(),
                         static_cast<int>(tb.outerStride()), nb, rblock.data(), 4 * je);
          for (int i = 0; i < nb; ++i) {
            const int v = v0 + i;
            if (weld.rep[v] == v) PassAVertex(rig, p, c, v, i, rblock, tb, states, &scratch, &start_cost);
          }
        }
      },
      [&](double f) { return report("weights", f); });
  if (!ok) return Status::Cancelled("fit cancelled");
  return FinishPassA(ex, p, start_cost, states, summary);
}


}  // namespace weight_fit_internal
}  // namespace skinfit
