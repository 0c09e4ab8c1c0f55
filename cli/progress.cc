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

}  // namespace skinfit
