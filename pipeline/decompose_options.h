// The options of `skinfit decompose`, one table per form
// (pipeline/option_table.h): the flat decomposition (DecomposeJobOptions)
// and the decomposition on a rig's skeleton (DecomposeRigJobOptions). The
// command's flags, the Python keywords of decompose(), the help and the
// user guide's lists (tested equal) are made from them; a flag of the other
// form is refused, naming it.
#ifndef SKINFIT_PIPELINE_DECOMPOSE_OPTIONS_H_
#define SKINFIT_PIPELINE_DECOMPOSE_OPTIONS_H_

#include "pipeline/decompose_job.h"
#include "pipeline/option_table.h"

namespace skinfit {

const OptionTable<DecomposeJobOptions>& DecomposeOptionTable();
const OptionTable<DecomposeRigJobOptions>& DecomposeRigOptionTable();

}  // namespace skinfit

#endif  // SKINFIT_PIPELINE_DECOMPOSE_OPTIONS_H_
