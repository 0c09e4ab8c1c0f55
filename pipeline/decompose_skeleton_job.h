// `skinfit decompose --skeleton`: a skeleton from the mesh sequence alone.
// The stages:
//   1. the flat decomposition (pipeline/decompose_job.h: N bones under one
//      root, or N chosen on held-out frames with --bones auto);
//   2. its bones made a skeleton (solver/skeleton_extract.h): joints at the
//      pivots neighbouring bones share, a tree of least disagreement, the
//      root the bone that turns least;
//   3. on that skeleton, `decompose --rig`'s stages: every frame's joint
//      rotations (and the root's translation) solved with the bone lengths
//      kept, then fit's weights on the frames so posed (smoothness, K). The
//      file holds the skeleton, the weights and the clip "decomposed" as
//      joint-local rotations (translation keys for the root only).
#ifndef SKINFIT_PIPELINE_DECOMPOSE_SKELETON_JOB_H_
#define SKINFIT_PIPELINE_DECOMPOSE_SKELETON_JOB_H_

#include <nlohmann/json.hpp>
#include <string>

#include "io/sequence.h"
#include "pipeline/decompose_job.h"
#include "pipeline/report.h"
#include "solver/joint_positions.h"
#include "solver/skeleton_extract.h"

namespace skinfit {

// The name the extracted skeleton goes by in messages and the report.
constexpr const char* kExtractedSkeletonLabel = "the skeleton extracted from the sequence";

struct DecomposeSkeletonJobOptions {
  DecomposeJobOptions flat;         // stage 1 (its threads and progress are the job's)
  SkeletonExtractOptions extract;   // stage 2
  // Then, this many times, the poses solved on the skeleton and its joint
  // positions re-solved for them (solver/joint_positions.h; `joint_ridge`
  // its ridge), 0 to 100. Measured on LBS-made CesiumMan and Fox
  // sequences (docs/measured.md): held-out erms 0.463 and 0.606 with none,
  // 0.320 and 0.307 after 3, 0.298 and 0.291 after 6, 0.284 and 0.272
  // after 10 (each round about a pose solve's time).
  int joint_rounds = 6;
  double joint_ridge = 1e-3;
  // The pose solve's alternations and sweeps in a round after the first and
  // in the last stage, which go on from the round before (the first round
  // runs the pose solve's own counts from the free motions), 1 to 100.
  // Measured on CesiumMan's LBS-made walk: 4 and 5 play the held-out frames
  // as well as 6 and 20 (0.314 and 0.316 erms) in half the time.
  int warm_iterations = 4;
  int warm_sweeps = 5;
  DecomposeRigJobOptions skeleton;  // stage 3 (K and the weights' storage: the flat's; threads and progress the job's)
  int threads = 0;
  ProgressCallback progress;

  bool IsValid(std::string* error) const;
};

// One joint round: its position solve, and the time it and the pose solve
// before it took.
struct JointRound {
  JointPositionSummary positions;
  double pose_seconds = 0, position_seconds = 0;
};

struct DecomposeSkeletonJobResult : StageSummary {
  DecomposeJobResult flat;
  ExtractedSkeleton skeleton;            // as extracted (its joints' pivots)
  std::vector<JointRound> joint_rounds;
  Rig rig;                               // the skeleton after the rounds, with their weights
  DecomposeRigJobResult rigged;  // its fit holds the file written and its metrics
};

// Errors as RunDecomposeJob's and RunDecomposeRigJob's.
Status RunDecomposeSkeletonJob(const LoadedSequence& input, const DecomposeSkeletonJobOptions& options,
                               DecomposeSkeletonJobResult* result);

// Its report: the skeleton form's (DecomposeRigReportJson) with "skeleton"
// (per joint: name, parent, rest position, the pivot disagreement with its
// parent in scene units and of the diagonal, its share of the skin, its
// bone's mean turn; the root, the depth) and "flat" (the flat
// decomposition's bones, iterations and errors, to compare with).
nlohmann::json DecomposeSkeletonReportJson(const DecomposeSkeletonJobResult& result,
                                           const DecomposeSkeletonJobOptions& options, const LoadedSequence& input,
                                           const ReportContext& context);

}  // namespace skinfit

#endif  // SKINFIT_PIPELINE_DECOMPOSE_SKELETON_JOB_H_
