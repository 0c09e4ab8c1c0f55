#include "pipeline/version.h"

namespace skinfit {

const char* Version() { return SKINFIT_VERSION; }

}  // namespace skinfit
