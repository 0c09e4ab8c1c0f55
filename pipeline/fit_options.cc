#include "pipeline/fit_options.h"

#include "io/gltf_writer.h"
#include "model/work_limits.h"
#include "solver/stage_summary.h"

namespace skinfit {
namespace {

std::vector<FitOption> MakeTable() {
  using T = OptionType;
  std::vector<FitOption> t;
  auto add = [&](FitOption o) { t.push_back(std::move(o)); };
  add(MaxInfluencesOption<FitJobOptions>([](auto& o) -> auto& { return o.weights.max_influences; }));
  add({"smooth", "", T::kNumberOrAuto, 0, 1e30, {},
       "lambda_s, the smoothness weight, or auto: chosen from the smoothness grid (0, 1e-6 ... 1e-2) by the error "
       "on every 4th training example",
       [](const FitJobOptions& o) { return o.choose_smoothness ? std::string("auto") : NumberText(o.weights.smoothness); },
       [](const OptionValue& v, FitJobOptions* o) {
         o->choose_smoothness = v.IsWord("auto");
         if (!o->choose_smoothness) o->weights.smoothness = OptionNumber(v);
       }});
  add({"smoothing_passes", "", T::kInteger, 0, kMaxSmoothingPasses, {}, "Smoothing passes after the unsmoothed one",
       [](const FitJobOptions& o) { return std::to_string(o.weights.smoothing_passes); },
       [](const OptionValue& v, FitJobOptions* o) { o->weights.smoothing_passes = static_cast<int>(OptionInteger(v)); }});
  add({"candidates", "", T::kInteger, 0, 64, {},
       "Candidate joints per vertex: 0 = max(8, 2K), else at least K",
       [](const FitJobOptions& o) { return std::to_string(o.weights.candidates); },
       [](const OptionValue& v, FitJobOptions* o) { o->weights.candidates = static_cast<int>(OptionInteger(v)); }});
  add({"refine_rest", "", T::kInteger, 0, kMaxRestRefinementIterations, {},
       "Rest-position refinement iterations (alternated with the weight fit)",
       [](const FitJobOptions& o) { return std::to_string(o.weights.rest_refinement_iterations); },
       [](const OptionValue& v, FitJobOptions* o) {
         o->weights.rest_refinement_iterations = static_cast<int>(OptionInteger(v));
       }});
  add({"prior_strength", "", T::kNumberOrAuto, 0, 1e30, {},
       "mu, how hard the prior (input or bound weights) pulls where the examples leave the weights undetermined, "
       "or auto: chosen by validation on contiguous blocks of the training examples; 0 = the examples decide "
       "everything",
       [](const FitJobOptions& o) {
         return o.choose_prior_strength ? std::string("auto") : NumberText(o.weights.prior_strength);
       },
       [](const OptionValue& v, FitJobOptions* o) {
         o->choose_prior_strength = v.IsWord("auto");
         if (!o->choose_prior_strength) o->weights.prior_strength = OptionNumber(v);
       }});
  add({"choice_sample", "", T::kInteger, -1, kMaxChoiceSampleOption, {},
       "Vertices the smoothness and prior-strength choices fit their trials on: 0 = automatic (V / 8, from 512 to "
       "4096), -1 = every vertex",
       [](const FitJobOptions& o) { return std::to_string(o.choice_sample); },
       [](const OptionValue& v, FitJobOptions* o) { o->choice_sample = static_cast<int>(OptionInteger(v)); }});
  add({"prior_strength_rule", "", T::kChoice, 0, 0, {"rom", "validation"},
       "How an automatic prior strength is decided: rom = the weakest the validation allows whose fit no joint "
       "flags in the range-of-motion check (stronger ones if needed), validation = the validation's own choice",
       [](const FitJobOptions& o) { return std::string(o.vouch_prior_strength ? "rom" : "validation"); },
       [](const OptionValue& v, FitJobOptions* o) { o->vouch_prior_strength = v.text == "rom"; }});
  add({"prior_threshold", "", T::kNumber, 0, 1e30, {},
       "Directions of a vertex's weights that the examples move at least this fraction as much as turning the "
       "joints +-45 degrees does are fitted free of the prior; 0 turns the prior rule off",
       [](const FitJobOptions& o) { return NumberText(o.weights.prior_threshold); },
       [](const OptionValue& v, FitJobOptions* o) { o->weights.prior_threshold = OptionNumber(v); }});
  add(NamesOption<FitJobOptions>("lock_joints", "Joints that may not receive weight (names)",
                                 [](auto& o) -> auto& { return o.weights.locked_joints; }));
  add({"lock_vertices", "", T::kIndices, 0, 2147483647.0, {}, "Vertices that keep their input weights (indices)",
       [](const FitJobOptions& o) {
         std::vector<std::string> s;
         for (int v : o.weights.locked_vertices) s.push_back(std::to_string(v));
         return JoinText(s, ",");
       },
       [](const OptionValue& v, FitJobOptions* o) {
         o->weights.locked_vertices.clear();
         for (const OptionValue& item : OptionItems(v, true)) o->weights.locked_vertices.push_back(static_cast<int>(OptionInteger(item)));
       }});
  add(ThreadsOption<FitJobOptions>([](auto& o) -> auto& { return o.threads; }));
  add(WeightsFormatOption<FitJobOptions>([](auto& o) -> auto& { return o.write.weights_format; }));
  add({"helpers", "", T::kHelperCount, 0, kMaxHelpers, {},
       "none, auto (up to " + std::to_string(kAutoHelperCount) +
           ") or N: place up to N helper bones where the residual is largest, each kept only if the validation "
           "error drops; the manifest's own helpers are always fitted",
       [](const FitJobOptions& o) {
         return o.auto_helpers == 0 ? std::string("none") : std::to_string(o.auto_helpers);
       },
       [](const OptionValue& v, FitJobOptions* o) {
         if (v.IsWord("none") || v.IsWord("auto")) {
           o->auto_helpers = v.text == "auto" ? kAutoHelperCount : 0;
         } else {
           o->auto_helpers = static_cast<int>(OptionInteger(v));
         }
       }});
  add({"mode", "", T::kChoice, 0, 0, {"lbs", "mwe"},
       "lbs, or mwe: also fit multi-weight enveloping, regularized toward the LBS fit by a ridge chosen on a "
       "validation split (JOINTS_0/WEIGHTS_0 keep the LBS skin)",
       [](const FitJobOptions& o) { return std::string(o.mwe ? "mwe" : "lbs"); },
       [](const OptionValue& v, FitJobOptions* o) { o->mwe = v.text == "mwe"; }});
  add({"rom", "", T::kFlag, 0, 0, {},
       "Range-of-motion check: compare with the input weights with each joint turned +-45 degrees alone and in "
       "random poses (a guard, no ground truth)",
       [](const FitJobOptions& o) { return std::string(o.check_range_of_motion ? "true" : "false"); },
       [](const OptionValue& v, FitJobOptions* o) { o->check_range_of_motion = v.flag; }});
  add({"max_joints", "", T::kInteger, 1, kMaxJointsCeiling, {},
       "The most joints (helpers included) the fit takes: its memory grows with the square of the joint count",
       [](const FitJobOptions& o) { return std::to_string(o.max_joints); },
       [](const OptionValue& v, FitJobOptions* o) { o->max_joints = static_cast<int>(OptionInteger(v)); }});
  return t;
}

}  // namespace

const OptionTable<FitJobOptions>& FitOptionTable() {
  static const OptionTable<FitJobOptions> table(MakeTable());
  return table;
}

const OptionTable<EvalJobOptions>& EvalOptionTable() {
  using O = EvalJobOptions;
  static const OptionTable<O> table([] {
    std::vector<JobOption<O>> t;
    t.push_back(ThreadsOption<O>([](auto& o) -> auto& { return o.threads; }));
    t.push_back({{"rom", "", OptionType::kFlag, 0, 0, {},
                  "Range-of-motion check: compare with the manifest's rig with each joint turned +-45 degrees alone "
                  "and in random poses (a guard, no ground truth)"},
                 [](const O& o) { return std::string(o.check_range_of_motion ? "true" : "false"); },
                 [](const OptionValue& v, O* o) { o->check_range_of_motion = v.flag; }});
    return t;
  }());
  return table;
}

}  // namespace skinfit
