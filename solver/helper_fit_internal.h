// The pieces of the helper fit that its parameter fit (solver/helper_fit.cc)
// and its placement (solver/helper_placement.cc) share. Internal to the
// solver: not an API.
#ifndef SKINFIT_SOLVER_HELPER_FIT_INTERNAL_H_
#define SKINFIT_SOLVER_HELPER_FIT_INTERNAL_H_

#include <chrono>
#include <vector>

#include "model/example_set.h"
#include "model/rig.h"
#include "solver/helper_fit.h"
#include "solver/stage_summary.h"
#include "solver/validation.h"
#include "solver/vertex_part.h"

namespace skinfit {
namespace helper_fit_internal {

// The current fit on the fit examples, for screening candidates: skinning
// matrices and the residual (target minus LBS), weighted by sqrt(example
// weight).
struct ScreenData {
  std::vector<std::vector<Eigen::Affine3d>> skin;
  Eigen::MatrixXd residual;  // 3 x fit examples rows, V columns
  std::vector<double> scale;
  // Per joint: its largest turn from rest over the fit examples (degrees).
  std::vector<double> max_turn_degrees;
};
ScreenData MakeScreenData(const Rig& current, const ExampleSet& ex, const std::vector<int>& fit);

// Checks the options and makes the validation split of `training`.
Status HelperSplit(const HelperFitOptions& o, const std::vector<int>& training, ValidationFold* fold,
                   HelperFitSummary* sum);

// The LBS erms of `rig` on the examples `val` (infinity if it cannot be evaluated).
double ValidationErms(const Rig& rig, const ExampleSet& ex, const std::vector<int>& val, int threads);

// The part of the mesh a candidate helper's trial fits solve (placement's
// trial fits, solver/helper_placement.cc; MakeTrialPart says which
// vertices): `part` holds the vertices the helper can change with the rings
// of neighbours the smoothing passes reach (`kept`, indices into
// part.vertices), and as many rings again, so that every kept vertex's
// smoothing neighbourhood is what the whole mesh's fit gives it. The part's
// rig holds the prior weights. Every other vertex keeps the current fit's
// weights. Empty: the trial solves the whole mesh.
struct TrialPart {
  RigPart part;
  std::vector<int> kept;
  bool empty() const { return part.vertices.empty(); }
};

// &part, or null when it is empty (the argument FitTowardPrior takes).
inline const TrialPart* PartOrWhole(const TrialPart& part) { return part.empty() ? nullptr : &part; }

// The mesh's triangle neighbours and weld cells, for the trial parts, and
// how far a vertex's change reaches through the smoothing passes (`rings`).
// `local` false: every trial solves the whole mesh (rest refinement moves
// every vertex's rest position with the weights).
struct PlacementMesh {
  VertexNeighbours nb;
  std::vector<int> cell;
  int rings = 0;
  bool local = false;
  PlacementMesh(const Rig& rig, const FitOptions& o);
};

// The part of the mesh the trials of helper h (not yet in `current`) solve
// (TrialPart): the vertices whose current weights on the joints next to h
// (its joint, the joint's parent and children, its drivers, the helpers
// already at those joints) add up to more than 2%, with m.rings rings kept
// and m.rings more as their neighbourhood; the part's rig holds `prior`.
// False when the trials should solve the whole mesh instead (the part would
// hold most of it, or nothing), *out then empty.
bool MakeTrialPart(const PlacementMesh& m, const Rig& current, const SkinWeights& prior, const ExampleSet& ex,
                   const FitOptions& o, const HelperBone& h, TrialPart* out);

// The weight fit of `rig` (its skeleton and helpers) with the stage's input
// weights as the prior: the weights the fit starts from stay the prior in
// every round (the fitted ones would drift it), and helper joints have none.
// With a `part`, only its vertices are solved: the kept ones take that
// solve's weights, every other vertex those of `outside`.
Status FitTowardPrior(const Rig& rig, const SkinWeights& prior, const ExampleSet& ex, const std::vector<int>& which,
                      const FitOptions& options, SkinWeights* out, const TrialPart* part = nullptr,
                      const SkinWeights* outside = nullptr);
// Alternation on an already split set: weights, then every helper's
// parameters, while the validation erms improves. Leaves the best state.
// With a `part`, the weight fits solve only it (FitTowardPrior), the rest of
// the mesh keeping the weights *rig has on entry. The validation erms is
// always the whole mesh's.
Status Alternate(Rig* rig, const SkinWeights& prior, const ExampleSet& ex, const ValidationFold& fold,
                 const HelperFitOptions& o, int* rounds, double* best_erms, std::vector<double>* trace = nullptr,
                 const TrialPart* part = nullptr);
// The weights of `fitted` (helpers fixed) refitted on all training examples.
Status FinishOnAllTraining(const Rig& fitted, const SkinWeights& prior, const ExampleSet& ex,
                           const std::vector<int>& training, const HelperFitOptions& o, Rig* rig);

// A helper fit: the validation split of `training`, then `body(fold, prior, sum,
// &fitted)` (which alternates and places helpers on the split), then the
// weights of `fitted` refitted on all training examples into *rig (or, with
// o.final_weights false, `fitted` as it is), and the
// summary closed with the outcome and the time. *rig changes only on success.
template <typename Fn>
Status RunHelperStage(const ExampleSet& ex, const std::vector<int>& training, const HelperFitOptions& o, Rig* rig,
                      HelperFitSummary* summary, Fn body) {
  const auto t0 = std::chrono::steady_clock::now();
  HelperFitSummary sum;
  ValidationFold fold;
  Rig fitted = *rig;
  const SkinWeights prior = rig->weights;  // the stage's input weights: every weight fit's prior
  Status s = HelperSplit(o, training, &fold, &sum);
  if (s.ok()) s = ReportProgress(o.progress, "helpers", 0.0);
  if (s.ok()) s = body(fold, prior, &sum, &fitted);
  if (s.ok()) s = ReportProgress(o.progress, "helpers", 0.95);
  if (s.ok()) {
    if (o.final_weights) {
      s = FinishOnAllTraining(fitted, prior, ex, training, o, rig);
    } else {
      *rig = std::move(fitted);
    }
  }
  if (s.ok()) s = ReportProgress(o.progress, "helpers", 1.0);
  sum.timings.emplace_back("helpers", SecondsSince(t0));
  sum.Close(s);
  if (summary) *summary = std::move(sum);
  return s;
}

}  // namespace helper_fit_internal
}  // namespace skinfit

#endif  // SKINFIT_SOLVER_HELPER_FIT_INTERNAL_H_
