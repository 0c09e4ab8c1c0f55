#include "cli/report.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <ostream>

namespace skinfit {

namespace {

nlohmann::json Number(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); }

}  // namespace

nlohmann::json MetricsJson(const ErrorMetrics& m, const ExampleSet& ex, const std::vector<int>& which) {
  nlohmann::json j;
  j["examples"] = m.examples;
  j["vertices"] = m.vertices;
  if (m.examples == 0) return j;
  j["rmse"] = Number(m.rmse);
  j["erms"] = Number(m.erms);
  j["max_error"] = Number(m.max_error);
  j["max_error_relative"] = Number(m.max_error_relative);
  j["max_error_example"] = m.max_example >= 0 ? nlohmann::json(ex.examples[m.max_example].name) : nlohmann::json(nullptr);
  j["max_error_vertex"] = m.max_vertex;
  j["distortion_percent"] = Number(m.distortion_percent);
  nlohmann::json per = nlohmann::json::array();
  for (size_t i = 0; i < which.size(); ++i) {
    per.push_back({{"name", ex.examples[which[i]].name}, {"rmse", Number(m.per_example_rmse[i])}});
  }
  j["per_example"] = per;
  return j;
}

Eigen::Vector3d HeatmapColor(double t) {
  if (!(t >= 0)) t = 0;  // NaN too
  t = std::min(t, 1.0);
  static const Eigen::Vector3d stops[5] = {{0, 0, 1}, {0, 1, 1}, {0, 1, 0}, {1, 1, 0}, {1, 0, 0}};
  const double x = t * 4;
  const int i = std::min(3, static_cast<int>(x));
  const double f = x - i;
  return (1 - f) * stops[i] + f * stops[i + 1];
}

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

}  // namespace skinfit
