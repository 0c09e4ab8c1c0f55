// The limits on the counts that set a fit's work (docs/user_guide.md,
// "Limits"). Beyond one, the fit is refused before any work, with the
// count, the limit and how to raise it (where it can be raised).
#ifndef SKINFIT_MODEL_WORK_LIMITS_H_
#define SKINFIT_MODEL_WORK_LIMITS_H_

namespace skinfit {

// Joints of the skeleton a fit takes, helpers included (FitJobOptions::
// max_joints, `--max-joints`). The weight fit's data term holds 4J x 4J
// matrices and their coefficients: a fit of 1002 joints peaked at 552 MB and
// 10.5 s (4 vertices, 10 examples), one of 502 at 160 MB and 2.4 s.
constexpr int kDefaultMaxJoints = 1024;
constexpr int kMaxJointsCeiling = 16384;
// Helper bones in a manifest plus those placed automatically.
constexpr int kMaxHelpers = 256;
// Smoothing passes after the unsmoothed one.
constexpr int kMaxSmoothingPasses = 100;
// Rest-position refinement iterations.
constexpr int kMaxRestRefinementIterations = 100;
// Values of a smoothness, prior-strength or MWE-ridge grid.
constexpr int kMaxGridValues = 32;
// Examples `synth` makes (its --count per clip, --random).
constexpr int kMaxSynthExamples = 100000;
// Worker threads.
constexpr int kMaxThreads = 1024;
// Vertex-frames (frames x vertices) of a sequence `decompose` reads
// (`--max-vertex-frames`), checked after the rest mesh and before any frame
// is read. A decomposition holds about 100 bytes per vertex-frame at its
// peak (the frames four times, counted: docs/reference.md, decompose), so
// the default is about 5 GB; the ceiling, 400 GB.
constexpr long long kDefaultMaxVertexFrames = 50'000'000;
constexpr long long kMaxVertexFramesCeiling = 4'000'000'000;

}  // namespace skinfit

#endif  // SKINFIT_MODEL_WORK_LIMITS_H_
