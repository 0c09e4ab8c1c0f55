// The skinfit subcommands: parsed flags in, exit code out. main.cc only maps
// the command line onto these.
#ifndef SKINFIT_CLI_COMMANDS_H_
#define SKINFIT_CLI_COMMANDS_H_

#include <iosfwd>
#include <string>
#include <vector>

#include "model/status.h"

namespace skinfit {

// Exit codes of the CLI contract (DESIGN.md).
enum ExitCode { kExitOk = 0, kExitUsage = 1, kExitBadInput = 2, kExitFitFailed = 3, kExitWriteFailed = 4 };

// The exit code for a failed status.
int ExitCodeFor(const Status& status);

struct CommonFlags {
  bool quiet = false;    // no warnings or progress on stderr
  bool verbose = false;  // more detail on stderr
};

struct InspectArgs {
  std::string file;
  bool json = false;  // machine-readable summary on stdout
  CommonFlags common;
};

struct PoseArgs {
  std::string rig;         // .gltf/.glb, or .bvh (joint positions only)
  std::string clip;        // name or index; empty: the first clip (glTF)
  std::string times;       // "t1,t2,..."; empty: the clip's key times
  std::string frames;      // "a:b" (half-open), "a:" or "a" (BVH); empty: all
  std::string mesh;        // skinned mesh node name or index; empty: all
  std::string deform = "lbs";  // lbs | dqs
  std::string out;         // .json or .obj
  CommonFlags common;
};

int RunInspect(const InspectArgs& args, std::ostream& out, std::ostream& err);
int RunPose(const PoseArgs& args, std::ostream& out, std::ostream& err);

}  // namespace skinfit

#endif  // SKINFIT_CLI_COMMANDS_H_
