// The skinfit subcommands: parsed flags in, exit code out. main.cc only maps
// the command line onto these.
#ifndef SKINFIT_CLI_COMMANDS_H_
#define SKINFIT_CLI_COMMANDS_H_

#include <cstdint>
#include <functional>
#include <iosfwd>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "io/rig_reader.h"
#include "io/uri_rule.h"
#include "model/status.h"
#include "model/work_limits.h"
#include "pipeline/fit_job.h"
#include "pipeline/fit_options.h"
#include "pipeline/job_outputs.h"
#include "pipeline/job_pages.h"
#include "pipeline/rom_job.h"
#include "pipeline/synth_job.h"

namespace skinfit {

// Exit codes of the CLI contract (docs/user_guide.md, docs/bad_inputs.md).
enum ExitCode { kExitOk = 0, kExitUsage = 1, kExitBadInput = 2, kExitFitFailed = 3, kExitWriteFailed = 4 };

// The exit code for a failed status.
int ExitCodeFor(const Status& status);

// Prints "error: MESSAGE" and returns the status's exit code.
int Fail(const Status& status, std::ostream& err);
// Prints "error: MESSAGE" and returns kExitUsage.
int Usage(const std::string& message, std::ostream& err);

struct CommonFlags {
  bool quiet = false;    // no warnings or progress on stderr
  bool verbose = false;  // more detail on stderr
  // Let glTF files reference buffers and images outside their own folder
  // (io/uri_rule.h): for trusted pipelines only.
  bool allow_external_uris = false;
  // The limit on a text input's size in MiB (0: the default, 512; io/text_util.h).
  double max_input_mb = 0;
  ExternalUris Uris() const { return allow_external_uris ? ExternalUris::kAllow : ExternalUris::kInsideAssetFolder; }
};

// Applies what the flags set for the whole process (the input size limit);
// "" or the usage error.
std::string ApplyCommonFlags(const CommonFlags& common);

// Prints each warning as "warning: ..." unless quiet.
void PrintWarnings(const Warnings& warnings, const CommonFlags& common, std::ostream& err);

// Reads the rig file `rig` and chooses its skinned mesh `mesh` (a node
// name or an index; "" = the only one) into *source (RigSource::Read, its
// warnings printed): kExitOk, or the exit code after printing the error
// (exit 1 when several meshes leave the choice to --mesh).
int ReadRigSource(const std::string& rig, const std::string& mesh, const CommonFlags& common, RigSource* source,
                  std::ostream& err);

struct InspectArgs {
  std::string file;
  bool json = false;  // machine-readable summary on stdout
  CommonFlags common;
};

struct PoseArgs {
  std::string rig;             // .gltf/.glb, or .bvh (joint positions only)
  std::string clip;            // name or index; empty: the first clip (glTF)
  std::string times;           // "t1,t2,..."; empty: the clip's key times
  std::string frames;          // FIRST:LAST[:STEP], inclusive (BVH, io/bvh_reader.h BvhFrameRange); empty: all
  std::string mesh;            // skinned mesh node name or index; empty: all
  std::string deform = "lbs";  // lbs | dqs
  std::string out;             // .json or .obj
  CommonFlags common;
};

struct SynthArgs {
  std::string rig;   // a skinned glTF (its weights are the known answer)
  std::string mesh;  // skinned mesh node name or index ("" = the only one)
  OptionValues options;  // the poses, the deformer, noise and holdout, by key (SynthOptionTable, pipeline/synth_job.h)
  std::string out;   // a new (or empty) folder
  CommonFlags common;
};

struct FitArgs {
  std::string manifest;
  // FITTED.glb / .gltf / .fbx; the report, heatmap, coverage map and page
  // when asked (pipeline/job_outputs.h).
  OutputRequest outputs;
  // The fit's options (pipeline/fit_options.h) by key, as given: from the
  // command line (text), a batch job line or Python.
  std::vector<std::pair<std::string, OptionValue>> options;
  CommonFlags common;
};


// skinfit batch: the fits of a job list (JSON lines: {"name", "manifest",
// "options"}), this task's share of them, in process (cli/batch_command.cc).
struct BatchArgs {
  std::string jobs;        // JOBS.jsonl
  std::string out_dir;     // NAME.glb, NAME.report.json, NAME.status.json per job
  bool html = false;       // and NAME.html (the HTML report)
  int task_index = -1;     // -1: $SLURM_ARRAY_TASK_ID, else 0
  int tasks = 0;           // 0: $SLURM_ARRAY_TASK_COUNT, else 1
  int chunk = 0;           // > 0: task N runs jobs [N C, (N + 1) C); else every tasks-th job
  int threads = -1;        // -1: $SLURM_CPUS_PER_TASK, else all cores
  double max_seconds = 0;  // per job; 0 = no limit
  CommonFlags common;
};
int RunBatch(const BatchArgs& args, std::ostream& out, std::ostream& err);

// skinfit batch-report: one summary over a batch's out-dir.
struct BatchReportArgs {
  std::string out_dir;
  std::string json;  // the summary's path ("" = DIR/batch_summary.json)
  std::string html;  // an index page of the jobs ("" = none)
  CommonFlags common;
};
int RunBatchReport(const BatchReportArgs& args, std::ostream& out, std::ostream& err);

struct EvalArgs {
  std::string manifest;
  std::string rig;        // the fitted rig (glTF)
  OutputRequest outputs;  // the report, heatmap and page when asked (no out: eval writes no rig)
  OptionValues options;   // by key, as given (EvalOptionTable, pipeline/fit_options.h)
  CommonFlags common;
};

// skinfit decompose: bones and weights from a mesh sequence
// (cli/decompose_command.cc; pipeline/decompose_job.h).
struct DecomposeArgs {
  std::string sequence;  // SEQUENCE.json
  OutputRequest outputs;  // OUT.glb / .gltf / .fbx; the report and the page when asked
  std::string rig;  // --rig R.glb: the skeleton's hierarchy and bone lengths given (cli/decompose_command.cc)
  std::string mesh;  // with rig: its skinned mesh node name or index ("" = the only one)
  bool skeleton = false;  // --skeleton: a skeleton from the sequence (pipeline/decompose_skeleton_job.h)
  // The options (pipeline/decompose_options.h) by key, as given: the flat
  // form's table, or with `rig` the skeleton form's.
  OptionValues options;
  CommonFlags common;
};

int RunDecompose(const DecomposeArgs& args, std::ostream& out, std::ostream& err);

struct BindArgs {
  std::string rig;       // a glTF rig (its skeleton and mesh; its weights are replaced) ...
  std::string mesh;      // ... its skinned mesh node name or index ("" = the only one)
  std::string skeleton;  // or a BVH skeleton ...
  std::string rest;      // ... with an OBJ rest mesh
  OutputRequest outputs;  // BOUND.glb / .gltf / .fbx; the report when asked
  OptionValues options;   // by key, as given (BindOptionTable, pipeline/bind_job.h)
  CommonFlags common;
};

struct RigArgs {
  std::string mesh_file;      // MESH: an OBJ, or a glTF / FBX / Collada's skinned mesh at rest
  std::string mesh;           // the latter's skinned mesh node name or index ("" = the only one)
  std::string template_spec;  // biped, quadruped or TEMPLATE.glb
  OutputRequest outputs;      // RIG.glb / .gltf / .fbx; the report when asked
  OptionValues options;       // by key, as given (RigOptionTable, pipeline/rig_job.h)
  CommonFlags common;
};

struct RomArgs {
  std::string rig;   // a glTF, FBX or Collada rig
  std::string mesh;  // its skinned mesh node name or index ("" = the only one)
  std::string out;   // ROM.glb / .gltf / .fbx; the frames' listing beside it (ROM.json)
  OptionValues options;  // by key, as given (RomOptionTable, pipeline/rom_job.h)
  CommonFlags common;
};

struct HelpersBakeArgs {
  std::string rig;             // a fitted glTF or FBX rig with helper bones
  std::string mesh;            // its skinned mesh ("" = the only one)
  std::string anim;            // a glTF / FBX rig with the animation, or a BVH
  std::string anim_mesh;       // the animation file's skinned mesh ("" = the only one)
  std::vector<std::string> clips;  // the animation's clips to take (empty = all)
  std::string out;             // OUT.glb / .gltf / .fbx
  CommonFlags common;
};

int RunRom(const RomArgs& args, std::ostream& out, std::ostream& err);
int RunHelpersBake(const HelpersBakeArgs& args, std::ostream& out, std::ostream& err);
int RunInspect(const InspectArgs& args, std::ostream& out, std::ostream& err);
int RunBind(const BindArgs& args, std::ostream& out, std::ostream& err);
int RunRig(const RigArgs& args, std::ostream& out, std::ostream& err);
int RunSynth(const SynthArgs& args, std::ostream& out, std::ostream& err);
int RunFit(const FitArgs& args, std::ostream& out, std::ostream& err);
int RunEval(const EvalArgs& args, std::ostream& out, std::ostream& err);
int RunPose(const PoseArgs& args, std::ostream& out, std::ostream& err);

}  // namespace skinfit

#endif  // SKINFIT_CLI_COMMANDS_H_
