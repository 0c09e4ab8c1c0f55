#include "cli/progress.h"

#include <unistd.h>

#include <iomanip>
#include <ostream>
#include <sstream>

namespace skinfit {

ProgressPrinter::ProgressPrinter(std::ostream& err, bool quiet)
    : err_(err), quiet_(quiet), tty_(isatty(STDERR_FILENO) == 1) {}

ProgressPrinter::~ProgressPrinter() { Finish(); }

bool ProgressPrinter::operator()(const std::string& stage, double fraction) {
  if (quiet_) return true;
  const int percent = static_cast<int>(fraction * 100);
  if (stage != stage_) {
    if (tty_ && !stage_.empty()) err_ << "\n";
    stage_ = stage;
    last_percent_ = -1;
    if (!tty_) err_ << "skinfit: " << stage << "\n";
  }
  if (tty_ && percent != last_percent_) {
    const int filled = percent / 5;
    err_ << "\r  " << stage << " [" << std::string(filled, '#') << std::string(20 - filled, ' ') << "] " << percent
         << "%" << std::flush;
    last_percent_ = percent;
  }
  return true;
}

void ProgressPrinter::Finish() {
  if (!quiet_ && tty_ && !stage_.empty()) err_ << "\n";
  stage_.clear();
}

void PrintMetricsHeader(std::ostream& out) {
  out << "  " << std::left << std::setw(16) << "" << std::right << std::setw(14) << "train erms" << std::setw(14)
      << "held-out erms" << std::setw(16) << "held max/diag" << std::setw(14) << "held dist %"
      << "\n";
}

void PrintMetricsRow(const std::string& label, const SetMetrics& m, std::ostream& out) {
  auto cell = [](const ErrorMetrics& set, double x) {
    std::ostringstream ss;
    if (set.examples == 0) {
      ss << "-";
    } else {
      ss << std::setprecision(4) << x;
    }
    return ss.str();
  };
  const ErrorMetrics& train = m.training;
  const ErrorMetrics& held = m.holdout;
  out << "  " << std::left << std::setw(16) << label << std::right << std::setw(14) << cell(train, train.erms)
      << std::setw(14) << cell(held, held.erms) << std::setw(16) << cell(held, held.max_error_relative) << std::setw(14)
      << cell(held, held.distortion_percent) << "\n";
}

void PrintRangeOfMotion(const RangeOfMotionReport& r, const Skeleton& sk, std::ostream& out) {
  int flagged = 0, worst = -1;
  for (size_t i = 0; i < r.joints.size(); ++i) {
    flagged += r.joints[i].flagged ? 1 : 0;
    if (worst < 0 || r.joints[i].max_relative > r.joints[worst].max_relative) worst = static_cast<int>(i);
  }
  out << "  range of motion (no ground truth): up to " << std::setprecision(3) << 100 * r.max_relative
      << "% of the diagonal from the input weights";
  if (worst >= 0) out << ", most at " << sk.names[r.joints[worst].joint];
  out << "; " << flagged << " joints flagged\n";
}

}  // namespace skinfit
