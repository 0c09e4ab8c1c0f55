// Choosing an option of the weight fit by validation inside the training set
// (solver/validation.h): a fit per candidate value on each fold's fit
// examples, its error on the fold's validation examples. Two options are
// chosen this way: the smoothness lambda_s (every 4th training example
// validates) and the prior rule's strength (contiguous blocks of the training
// examples validate, so that the choice sees poses beyond the ones it fitted).
#ifndef SKINFIT_SOLVER_OPTION_CHOICE_H_
#define SKINFIT_SOLVER_OPTION_CHOICE_H_

#include <string>
#include <vector>

#include "model/example_set.h"
#include "model/rig.h"
#include "model/status.h"
#include "solver/weight_fit.h"

namespace skinfit {

struct OptionPoint {
  double value = 0;
  double fit_erms = 0;         // on the examples the trial fits used
  double validation_erms = 0;  // on the validation examples
};

// Filled whatever the outcome.
struct OptionChoice : StageSummary {
  double value = 0;        // chosen (see each function for the value kept when nothing validates)
  std::string validation;  // the validation plan
  std::vector<OptionPoint> curve;
  // The values the validation's rule allows, weakest first (value is the
  // last); empty when nothing validated.
  std::vector<double> allowed;
  int sample_vertices = 0;  // the vertices the trial fits solved ...
  int scored_vertices = 0;  // ... and those of them whose errors the curve holds
};

// The trial fits solve a sample of the mesh: patches of about 128 vertices
// (grown over the triangles from seeds spread through the vertex order, seam
// duplicates together), normalized as the whole mesh (FitOptions::
// rest_mean_squared_radius). The curve scores the sampled vertices whose
// neighbours, as many rings deep as there are smoothing passes, are sampled
// too: the trial gives those exactly what a fit of the whole mesh gives
// them, so the sample only chooses which vertices' errors are summed. The
// trials' cost scales with the sample; the final fit solves every vertex. `requested` > 0: about that many vertices; 0:
// automatic, V / 8 within [kMinChoiceSample, kMaxChoiceSample]; < 0: every
// vertex. Returns the size asked of the sampler (<= vertices).
constexpr int kMinChoiceSample = 512;
constexpr int kMaxChoiceSample = 4096;
constexpr int kMaxChoiceSampleOption = 100000000;  // the most `requested` may be
int ChoiceSampleVertices(int vertices, int requested);

// The candidate values, from the weakest to the strongest regularization.
const std::vector<double>& DefaultSmoothnessGrid();
const std::vector<double>& DefaultPriorStrengthGrid();

// Fits the weights with options.smoothness set to each value of `grid`
// (increasing, each >= 0) on every fold of MakeValidationPlan(training), and
// keeps the value with the least pooled validation erms (ties: the larger).
// With fewer than two training examples it keeps 0. Progress is reported as
// "choosing smoothness" through options.progress.
Status ChooseSmoothness(const Rig& rig, const ExampleSet& examples, const std::vector<int>& training,
                        const FitOptions& options, const std::vector<double>& grid, OptionChoice* choice,
                        int sample_vertices = 0);

// The same for options.prior_strength on the folds of
// MakeBlockedValidationPlan(training) (needs input weights: the prior), by
// the paired one-standard-error rule (the blocks differ more from each other
// than the strengths do; a strength the blocks cannot tell from the best
// loses to the stronger one). With
// fewer than two training examples it keeps the grid's largest value.
// Progress: "choosing prior strength".
Status ChoosePriorStrength(const Rig& rig, const ExampleSet& examples, const std::vector<int>& training,
                           const FitOptions& options, const std::vector<double>& grid, OptionChoice* choice,
                           int sample_vertices = 0);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_OPTION_CHOICE_H_
