// What every fitting stage (weights, helpers, MWE, the whole fit) reports,
// whether it succeeded, failed or was cancelled: a termination reason, a
// message, warnings and timings. Each stage's Summary extends this.
#ifndef SKINFIT_SOLVER_STAGE_SUMMARY_H_
#define SKINFIT_SOLVER_STAGE_SUMMARY_H_

#include <chrono>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "model/status.h"

namespace skinfit {

// Called between units of work with a stage name and the fraction of it done
// (0 to 1); returning false cancels the fit, which then returns kCancelled.
// Always called on the thread that called the fit.
using ProgressCallback = std::function<bool(const std::string& stage, double fraction)>;

// kIterationLimit: an iterative solve stopped by its iteration cap while its
// error still fell by more than its tolerance (Ceres's NO_CONVERGENCE): the
// result is usable, as after kSuccess, but not converged.
enum class FitTermination { kSuccess, kCancelled, kFailed, kIterationLimit };

// "success", "cancelled", "failed", "iteration limit".
const char* TerminationName(FitTermination termination);

struct StageSummary {
  FitTermination termination = FitTermination::kFailed;
  std::string message;  // empty on success; the error otherwise
  std::vector<std::string> warnings;
  std::vector<std::pair<std::string, double>> timings;  // stage, seconds

  // Sets termination and message from the stage's status.
  void Close(const Status& status);
  double TotalSeconds() const;
  // "WHAT succeeded|failed: MESSAGE|was cancelled", the timings and the
  // warnings, a line each: the part of BriefReport() every stage shares.
  std::string BriefCommon(const std::string& what) const;
};

// Seconds of wall time since `start` (steady clock): every stage's timings.
double SecondsSince(std::chrono::steady_clock::time_point start);

// A number as option messages quote it ("0.5", "1e-07", "nan").
std::string NumberText(double value);

// Calls `progress` (when set) and turns a request to stop into kCancelled.
Status ReportProgress(const ProgressCallback& progress, const std::string& stage, double fraction);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_STAGE_SUMMARY_H_
