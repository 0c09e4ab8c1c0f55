// The options of a fit, in one table (pipeline/option_table.h): the
// `skinfit fit` flags, a batch job's "options", the Python keywords of
// fit() and docs/user_guide.md's option list (tested equal) are made from it;
// and the evaluation's table (`skinfit eval`).
#ifndef SKINFIT_PIPELINE_FIT_OPTIONS_H_
#define SKINFIT_PIPELINE_FIT_OPTIONS_H_

#include "pipeline/fit_job.h"
#include "pipeline/option_table.h"

namespace skinfit {

// How many helpers `helpers: auto` places at most.
constexpr int kAutoHelperCount = 4;

using FitOption = JobOption<FitJobOptions>;

// Every fit option, in the order the help lists them.
const OptionTable<FitJobOptions>& FitOptionTable();

// The evaluation's (`skinfit eval`): threads and the range-of-motion check.
const OptionTable<EvalJobOptions>& EvalOptionTable();

}  // namespace skinfit

#endif  // SKINFIT_PIPELINE_FIT_OPTIONS_H_
