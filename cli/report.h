// What the fitting commands tell people: the report JSON, the human summary,
// the heatmap colours and the progress display.
#ifndef SKINFIT_CLI_REPORT_H_
#define SKINFIT_CLI_REPORT_H_

#include <iosfwd>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "model/example_set.h"
#include "solver/evaluation.h"
#include "solver/weight_fit.h"

namespace skinfit {

// Metrics as JSON: rmse, erms (with its normalization spelled out), max error
// with the example and vertex where it happens, distortion, per-example rmse.
nlohmann::json MetricsJson(const ErrorMetrics& m, const ExampleSet& examples, const std::vector<int>& which);

// The heatmap colour ramp: t = error / saturation clamped to [0, 1], mapped
// linearly through blue (0), cyan (0.25), green (0.5), yellow (0.75) and red
// (1). Linear RGB.
Eigen::Vector3d HeatmapColor(double t);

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

}  // namespace skinfit

#endif  // SKINFIT_CLI_REPORT_H_
