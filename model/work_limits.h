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
// Worker threads.
constexpr int kMaxThreads = 1024;

}  // namespace skinfit

#endif  // SKINFIT_MODEL_WORK_LIMITS_H_
