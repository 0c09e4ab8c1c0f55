// What the fitting commands show on the terminal: the progress display and
// the metrics table of the stdout summary.
#ifndef SKINFIT_CLI_PROGRESS_H_
#define SKINFIT_CLI_PROGRESS_H_

#include <iosfwd>
#include <string>

#include "model/skeleton.h"
#include "solver/evaluation.h"
#include "solver/range_of_motion.h"

namespace skinfit {

// Progress on stderr: a bar redrawn in place when stderr is a terminal, one
// line per stage otherwise; nothing when quiet.
class ProgressPrinter {
 public:
  ProgressPrinter(std::ostream& err, bool quiet);
  ~ProgressPrinter();
  bool operator()(const std::string& stage, double fraction);
  void Finish();

 private:
  std::ostream& err_;
  bool quiet_, tty_;
  std::string stage_;
  int last_percent_ = -1;
};

// The header and one row of the stdout metrics table (train erms, held-out
// erms, held-out max / diagonal, held-out distortion; "-" for an empty set).
void PrintMetricsHeader(std::ostream& out);
void PrintMetricsRow(const std::string& label, const SetMetrics& m, std::ostream& out);

// One line on a range-of-motion check (fit, eval): how far from the input
// weights, where most, how many joints flagged.
void PrintRangeOfMotion(const RangeOfMotionReport& r, const Skeleton& skeleton, std::ostream& out);

}  // namespace skinfit

#endif  // SKINFIT_CLI_PROGRESS_H_
