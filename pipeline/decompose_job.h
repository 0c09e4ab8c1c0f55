// The skinning decomposition as one library call (`skinfit decompose`, the
// Python module's decompose): a mesh sequence in; bones, weights, the glTF
// that plays them, and the metrics of that file as read back.
//
// The stages:
//   1. with choose_bones, the bone count by validation: decompositions with
//      more and more bones (the grid) while the held-out frames' error
//      falls by at least bone_gain per step;
//   2. the decomposition (solver/decompose.h) with that count;
//   3. the glTF: the N bones under one root, the rest mesh skinned to them,
//      one animation ("decomposed") with a key per frame at i / fps;
//   4. the file read back and scored as any player would: its animation
//      sampled at each frame's time, FK + LBS, against the frames.
#ifndef SKINFIT_PIPELINE_DECOMPOSE_JOB_H_
#define SKINFIT_PIPELINE_DECOMPOSE_JOB_H_

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "io/gltf_reader.h"
#include "io/gltf_writer.h"
#include "io/rig_reader.h"
#include "io/sequence.h"
#include "model/animation.h"
#include "model/work_limits.h"
#include "pipeline/fit_job.h"
#include "solver/skeleton_poses.h"
#include "pipeline/report.h"
#include "solver/decompose.h"
#include "solver/evaluation.h"

namespace skinfit {

// The name of the written animation.
constexpr const char* kDecomposedClip = "decomposed";

struct DecomposeJobOptions {
  // The solve (its bones unless choose_bones; its threads and progress are
  // the job's: leave them unset).
  DecomposeOptions solve;
  // `--bones auto`: choose the count from `bone_grid` (ascending, each 1 to
  // kMaxDecomposeBones; counts above the vertex count are skipped), by the
  // held-out frames' RMS error (without held-out frames, every 5th training
  // frame is held out for the choice alone): the next count is tried while
  // the last one lowered the error by at least bone_gain (0 to 1); when one
  // bone already plays the held-out frames exactly, the training error
  // decides instead.
  bool choose_bones = false;
  std::vector<int> bone_grid = {1, 2, 4, 8, 16, 32, 64, 128, 256};
  double bone_gain = 0.1;
  bool binary = true;
  GltfWriteOptions write;
  // The sequence's frames x vertices read at most (LoadSequence; 1 to
  // kMaxVertexFramesCeiling).
  long long max_vertex_frames = kDefaultMaxVertexFrames;
  int threads = 0;
  ProgressCallback progress;

  bool IsValid(std::string* error) const;
};

// The default grid's counts up to max_bones, and max_bones itself (`--max-bones`).
std::vector<int> BoneGridUpTo(int max_bones);

// One count of the bone choice.
struct BoneCountTrial {
  int bones = 0;
  double training_rmse = 0;
  double holdout_rmse = 0;  // of the frames the choice held out
  double seconds = 0;
};

struct DecomposeJobResult : StageSummary {
  std::vector<BoneCountTrial> bone_curve;  // with choose_bones
  int validation_frames = 0;               // the choice's held-out frames
  int bones = 0;                           // of the result
  std::string bones_rule;                  // "given", "validation" or "training error (...)"
  DecomposeSummary solve;                  // of the kept decomposition
  Decomposition decomposition;             // in double precision
  Clip clip;                               // the animation written
  GltfAsset asset;                         // as written
  std::string gltf;                        // the file's bytes
  Rig stored;                              // the rig as the file holds it
  ExampleSet frames;                       // the sequence's frames posed from the file's animation
  RigMetrics metrics;                      // of `stored` on `frames`
  std::string BriefReport() const;
};

// Runs the job on a loaded sequence. Errors: kBadInput (options, input),
// kFitFailed, kCancelled; *result is filled as far as the job got.
Status RunDecomposeJob(const LoadedSequence& input, const DecomposeJobOptions& options, DecomposeJobResult* result);

// The `skinfit decompose` report: fit's shape (options, summary,
// normalization, "fitted" training / holdout metrics with per-frame rmse,
// timings, stages, warnings) plus the bone curve and the iterations.
nlohmann::json DecomposeReportJson(const DecomposeJobResult& result, const DecomposeJobOptions& options,
                                   const LoadedSequence& input, const ReportContext& context);

// With a skeleton (`decompose --rig R.glb`): the rig's hierarchy and bone
// lengths given, every frame's joint rotations (and the skin roots'
// translations) solved with the weights (solver/skeleton_poses.h), then
// `fit` on the frames so posed: its weights (the rig's own as the prior),
// smoothness and helpers (free helpers when free_helpers > 0: `--rig R
// --bones N`). The fitted file is the rig's, with the solved poses as the
// animation "decomposed" (helpers baked in).
struct DecomposeRigJobOptions {
  SkeletonPoseOptions poses;  // its weights' K is the fit's; threads and progress are the job's
  FitJobOptions fit;          // threads and progress are the job's
  int free_helpers = 0;       // at most this many free helpers (0 to kMaxHelpers)
  long long max_vertex_frames = kDefaultMaxVertexFrames;  // as DecomposeJobOptions's
  int threads = 0;
  ProgressCallback progress;

  bool IsValid(std::string* error) const;
};

struct DecomposeRigJobResult : StageSummary {
  SkeletonPoseSummary poses;
  Clip clip;              // the solved poses as written
  LoadedExamples input;   // what the fit ran on: the rig, its asset with the clip, the posed frames
  FitJobResult fit;
};

// The pose solve's options as the decomposition jobs run it: `base` with K
// for its weight fits, no pull to a prior (the frames decide), the job's
// threads and progress.
SkeletonPoseOptions JobPoseOptions(const SkeletonPoseOptions& base, int max_influences, int threads,
                                   const ProgressCallback& progress);

// `rig` is a rig file's (the sequence's frames are of its vertices).
// Errors as RunFitJob's.
Status RunDecomposeRigJob(const LoadedSequence& sequence, const RigSource& rig, const DecomposeRigJobOptions& options,
                          DecomposeRigJobResult* result);

// Its report: fit's (FitReportJson) as the command "decompose", with the
// sequence and the pose solve's errors per alternation.
nlohmann::json DecomposeRigReportJson(const DecomposeRigJobResult& result, const DecomposeRigJobOptions& options,
                                      const LoadedSequence& sequence, const ReportContext& context);

}  // namespace skinfit

#endif  // SKINFIT_PIPELINE_DECOMPOSE_JOB_H_
