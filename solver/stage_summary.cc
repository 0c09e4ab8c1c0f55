#include "solver/stage_summary.h"

#include <sstream>

namespace skinfit {

const char* TerminationName(FitTermination termination) {
  switch (termination) {
    case FitTermination::kSuccess:
      return "success";
    case FitTermination::kCancelled:
      return "cancelled";
    case FitTermination::kFailed:
      return "failed";
    case FitTermination::kIterationLimit:
      return "iteration limit";
  }
  return "failed";
}

void StageSummary::Close(const Status& status) {
  termination = status.ok()                               ? FitTermination::kSuccess
                : status.code() == StatusCode::kCancelled ? FitTermination::kCancelled
                                                          : FitTermination::kFailed;
  message = status.ok() ? std::string() : status.message();
}

double StageSummary::TotalSeconds() const {
  double total = 0;
  for (const auto& t : timings) total += t.second;
  return total;
}

std::string StageSummary::BriefCommon(const std::string& what) const {
  std::ostringstream ss;
  ss << what << " "
     << (termination == FitTermination::kSuccess          ? "succeeded"
         : termination == FitTermination::kIterationLimit ? "stopped at its iteration limit"
         : termination == FitTermination::kCancelled      ? "was cancelled"
                                                          : "failed");
  if (!message.empty()) ss << ": " << message;
  ss << "\n  time " << TotalSeconds() << " s:";
  for (const auto& t : timings) ss << " " << t.first << " " << t.second;
  ss << "\n";
  for (const std::string& w : warnings) ss << "  warning: " << w << "\n";
  return ss.str();
}

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::string NumberText(double value) {
  std::ostringstream ss;
  ss << value;
  return ss.str();
}

Status ReportProgress(const ProgressCallback& progress, const std::string& stage, double fraction) {
  if (progress && !progress(stage, fraction)) return Status::Cancelled(stage + " cancelled");
  return Status::Ok();
}

}  // namespace skinfit
