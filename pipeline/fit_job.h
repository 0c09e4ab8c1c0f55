// The whole fit as one library call: a rig and its examples in; the fitted
// rig, the glTF that holds it, every stage's summary and the metrics of what
// was written out. The CLI (`skinfit fit`, `skinfit eval`) is a thin layer
// over RunFitJob / RunEvalJob; so is anything else that fits in process.
//
// The stages, in order (each optional stage as its options say):
//   1. choose the smoothness by validation inside the training set;
//   2. choose the prior strength by validation (a rig with weights);
//   3. helper bones: the manifest's own, plus automatic placement;
//   4. the final LBS weights (with the helpers fixed), the prior strength
//      vouched for by the range-of-motion check and the flagged joints held
//      (vouch_prior_strength below);
//   5. multi-weight enveloping on the LBS fit's influences;
//   6. write the glTF (or FBX) in memory;
//   7. read it back;
//   8. evaluate the rig as read back (quantized weights and float32 data
//      included), so `skinfit eval` on the file reports the same numbers,
//      next to the input weights when the rig has them.
// Nothing here touches the file system except reading the manifest's rig
// again for the eval baseline.
#ifndef SKINFIT_PIPELINE_FIT_JOB_H_
#define SKINFIT_PIPELINE_FIT_JOB_H_

#include <string>
#include <vector>

#include "io/gltf_reader.h"
#include "io/gltf_writer.h"
#include "io/load_examples.h"
#include "model/rig.h"
#include "model/status.h"
#include "model/work_limits.h"
#include "solver/bind.h"
#include "solver/evaluation.h"
#include "solver/helper_fit.h"
#include "solver/mwe_fit.h"
#include "solver/option_choice.h"
#include "solver/range_of_motion.h"
#include "solver/stage_summary.h"
#include "solver/weight_fit.h"

namespace skinfit {

struct FitJobOptions {
  // The weight fit. Its smoothness is used as given when choose_smoothness is
  // false. Its threads and progress are the job's (below): leave them unset
  // here (IsValid refuses them, as every stage field the job sets).
  FitOptions weights;
  // Choose lambda_s by validation (solver/option_choice.h) from smoothness_grid.
  bool choose_smoothness = true;
  std::vector<double> smoothness_grid = DefaultSmoothnessGrid();
  // The prior rule (weights.prior_*): when the rig has no weights, bind some
  // (solver/bind.h; its max_influences is the fit's K: leave it unset) to
  // serve as the prior;
  // choose weights.prior_strength by blocked validation from the grid (with
  // 0 added in front for a bound prior: the examples may overrule a guess).
  bool bind_prior = true;
  BindOptions bind;
  bool choose_prior_strength = true;
  std::vector<double> prior_strength_grid = DefaultPriorStrengthGrid();
  // The vertices the two choices' trial fits solve (ChoiceSampleVertices:
  // 0 automatic, > 0 about that many, < 0 every vertex).
  int choice_sample = 0;
  // A chosen prior strength of input weights (not of a bound prior, which
  // is a guess from the geometry) must be one the range of motion vouches for:
  // from the weakest strength the validation allows (its one-standard-error
  // rule) upward through the grid, the first whose final fit leaves no
  // joint flagged by the range-of-motion check (range_of_motion below: a
  // joint the training examples turn less than its angle, whose turn makes
  // the fit depart from the prior by more than its warn_relative); if none,
  // the one that flags the fewest joints (the validation's choice when it
  // is one of those: then the strength is not what departs; else the
  // strongest of them), whose flagged joints are then held at the prior
  // (FitOptions::held_joints) for up to kHoldRounds rounds while each
  // round flags fewer and costs at most kHoldCost of the fit's training
  // gain (pipeline/fit_job.cc), with a warning naming the joints still
  // flagged. False: the validation's choice.
  bool vouch_prior_strength = true;
  // Automatic helper placement: at most this many helpers, 0 to kMaxHelpers
  // (0: none; the `helpers` option's "auto" is kAutoHelperCount,
  // pipeline/fit_options.h).
  // Helpers listed in the manifest are fitted whatever this says.
  int auto_helpers = 0;
  // The helper fit's other settings. Its weights are the job's `weights`
  // (whatever this copy holds); its max_helpers (auto_helpers) and progress
  // are the job's: leave them unset here.
  HelperFitOptions helpers;
  // Multi-weight enveloping on top of the LBS fit.
  bool mwe = false;
  MweFitOptions mwe_options;  // its threads and progress are the job's: leave them unset
  // The output: binary (.glb) or text (.gltf), and how weights are stored.
  bool binary = true;
  GltfWriteOptions write;
  // The output is also FBX (made from the glTF, io/fbx_writer.h): the job's
  // metrics are then those of the FBX as read back (as `skinfit eval` of
  // that file gives them), not the glTF's.
  bool fbx = false;
  // Compare the fitted rig with the input weights in a range of motion
  // (solver/range_of_motion.h; needs input weights). Its threads are the
  // job's: leave them unset.
  bool check_range_of_motion = false;
  RangeOfMotionOptions range_of_motion;
  // Worker threads for every stage; 0 = all cores. Results do not depend on it.
  int threads = 0;
  // The most joints (helpers included) a fit takes (model/work_limits.h):
  // the weight fit's memory grows with their square. Beyond it the job is
  // refused (kBadInput naming the count and this limit) before any work.
  int max_joints = kDefaultMaxJoints;
  // Progress of every stage, by stage name; returning false cancels the job.
  ProgressCallback progress;

  // True if every field (and every stage's options) is in range; otherwise
  // false with *error naming the field and its value.
  bool IsValid(std::string* error) const;
};

// Where the prior rule's weights came from.
enum class PriorSource {
  kNone,          // no prior (the rule was off and the rig had no weights)
  kInputWeights,  // the rig's own weights (an artist's, or a previous fit's)
  kBound,         // bound from the geometry (solver/bind.h): the rig had none
};

// As the report writes it: "", "input weights", "bind".
const char* PriorSourceName(PriorSource source);

// The whole fit's summary (termination, message, warnings, timings per
// stage) and its results. Filled as far as the job got, whatever the outcome.
struct FitJobResult : StageSummary {
  OptionChoice smoothness;         // when options.choose_smoothness
  double smoothness_used = 0;      // the lambda_s of the final fit
  PriorSource prior = PriorSource::kNone;
  SkinWeights prior_weights;       // the prior's weights (when there is one)
  BindSummary bind;                // when prior is kBound
  OptionChoice prior_strength;     // when chosen
  double prior_strength_used = 0;  // of the final fit (0: no prior rule)
  // Which rule decided prior_strength_used: "given", "validation" (the
  // one-standard-error rule), "range of motion" (the weakest strength the
  // validation allows whose fit the check vouches for), "range of motion,
  // beyond the validation" (a stronger one), "range of motion, flagged joints
  // held" (no strength cleared the check; holding the joints it flagged did),
  // "fewest joints flagged (nothing vouched)" and "fewest joints flagged,
  // flagged joints held (nothing vouched)".
  std::string prior_strength_rule;
  // The strengths the range of motion was asked about, in order (then the
  // tries with flagged joints held), and the joints it flagged in each fit.
  struct StrengthCheck {
    double strength = 0;
    std::vector<std::string> held;  // FitOptions::held_joints of the try
    std::vector<std::string> flagged;
    double training_erms = 0;  // the try's LBS erms on the training examples
  };
  std::vector<StrengthCheck> prior_strength_checks;
  // The joints the final fit held (FitOptions::held_joints): those the
  // range-of-motion check flagged when no strength cleared it.
  std::vector<std::string> prior_held_joints;
  bool with_helpers = false;
  HelperFitSummary helpers;  // when with_helpers
  FitSummary weights;        // the final weight fit
  MweFitSummary mwe;         // when options.mwe

  Rig fitted;                           // as fitted, in double precision
  GltfAsset asset;                      // the fitted asset as written
  int skinned_mesh = -1;                // the fitted rig's index in asset.skinned_meshes
  std::string gltf;                     // the file's bytes (.glb or .gltf)
  std::string fbx;                      // with FitJobOptions::fbx, the FBX file's bytes
  Rig stored;                           // the rig as the file holds it, on fitted's joints
  RigMetrics metrics;                   // of `stored`
  bool has_baseline = false;            // there is a prior (input or bound weights) ...
  SetMetrics baseline;                  // ... and this is how it does
  bool has_range_of_motion = false;     // checked (options and input weights) ...
  RangeOfMotionReport range_of_motion;  // ... the stored rig against the prior

  // A few lines for humans (every stage that ran).
  std::string BriefReport() const;
};

// Runs the whole fit on `input` (LoadExamples' result, or one built in
// memory: rig, examples with training first, and optionally the glTF asset
// the rig came from, which the output then extends). Errors: kBadInput for
// bad options or inputs, kFitFailed, kCancelled; *result is filled either way.
Status RunFitJob(const LoadedExamples& input, const FitJobOptions& options, FitJobResult* result);

struct EvalJobOptions {
  int threads = 0;  // 0 = all cores
  // Compare input.rig with the baseline in a range of motion (needs the
  // baseline).
  bool check_range_of_motion = false;
  RangeOfMotionOptions range_of_motion;  // its threads are the job's: leave them unset

  // True if every field is in range; otherwise false with *error naming it.
  bool IsValid(std::string* error) const;
};

struct EvalJobResult {
  RigMetrics metrics;         // of input.rig
  bool has_baseline = false;  // the manifest's own rig, with the same skeleton, has weights ...
  SetMetrics baseline;        // ... and this is how they do
  SkinWeights baseline_weights;  // ... and these are they (on input.rig's skeleton)
  bool has_range_of_motion = false;
  RangeOfMotionReport range_of_motion;  // input.rig against the baseline
  Warnings warnings;                    // the range of motion's, when it ran

  // A few lines for humans: the metrics, the baseline's, the flagged joints.
  std::string BriefReport() const;
};

// Evaluates input.rig (LoadExamples with a rig override: a fitted rig) on the
// training and held-out examples, with the manifest's own glTF rig as the
// baseline when it has weights on the same skeleton and mesh.
Status RunEvalJob(const LoadedExamples& input, const EvalJobOptions& options, EvalJobResult* result);

}  // namespace skinfit

#endif  // SKINFIT_PIPELINE_FIT_JOB_H_
