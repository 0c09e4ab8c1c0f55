// skinfit's version: CMakeLists.txt's project(VERSION) is the one place it is
// written; this returns it (python/setup.py reads the same line).
#ifndef SKINFIT_PIPELINE_VERSION_H_
#define SKINFIT_PIPELINE_VERSION_H_

namespace skinfit {

// "0.1.0".
const char* Version();

}  // namespace skinfit

#endif  // SKINFIT_PIPELINE_VERSION_H_
