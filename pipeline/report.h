// What a fit or an evaluation tells people and programs: the report JSON of
// a fit and of an evaluation (built here from RunFitJob / RunEvalJob
// results; the other jobs build their own: bind_job.h, decompose_job.h) and
// the per-vertex error heatmap glTF.
#ifndef SKINFIT_PIPELINE_REPORT_H_
#define SKINFIT_PIPELINE_REPORT_H_

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "io/gltf_reader.h"
#include "io/load_examples.h"
#include "pipeline/fit_job.h"
#include "solver/evaluation.h"

namespace skinfit {

// How erms and rmse are normalized, as the report states it.
extern const char* const kErmsNote;

// Metrics as JSON: rmse, erms, max error with the example and vertex where it
// happens, distortion (null when undefined), per-example rmse. `which` lists
// the examples the metrics cover, in order.
nlohmann::json MetricsJson(const ErrorMetrics& m, const ExampleSet& examples, const std::vector<int>& which);

// {"training": ..., "holdout": ...}.
nlohmann::json SetsJson(const SetMetrics& m, const ExampleSet& examples);

// What the report says of the run besides the results.
struct ReportContext {
  std::string manifest;      // the job's input as given: the manifest (decompose: the sequence; bind: the rig)
  // The report's command and its input's field ("" = the report's own:
  // "fit" and "manifest" for FitReportJson); decompose --rig reports
  // through fit's report as "decompose" with its "sequence".
  std::string command;
  std::string input_field;
  std::string output;        // fit: the fitted glTF; eval: the rig evaluated
  std::string helpers_mode;  // fit: none | auto | N
  double load_seconds = 0;
  bool allow_external_uris = false;  // --allow-external-uris: the uri rule was lifted
  // From the start of reading the inputs to the report (0: not measured);
  // timings_seconds then gets "other", the time between the stages.
  double wall_seconds = 0;
  Warnings load_warnings;  // from reading the inputs
};

// The parts every report shares: {"skinfit_report": 1, "command", and the
// input's field: "manifest" unless the context says otherwise};
// a stage's termination, message and seconds; the job's timings (load, each
// stage once, "other" up to the wall time) and a stage's own breakdown.
nlohmann::json ReportHeader(const char* command, const ReportContext& context);
nlohmann::json StageJson(const StageSummary& stage);
nlohmann::json TimingsJson(const StageSummary& job, const ReportContext& context);
nlohmann::json StageTimingsJson(const StageSummary& stage);

// The `skinfit fit` report (version 1): options, summary, normalization,
// fitted / baseline_input_weights / fitted_mwe metrics, the smoothness and
// MWE curves, helpers, timings_seconds, stages and warnings.
nlohmann::json FitReportJson(const FitJobResult& result, const FitJobOptions& options, const LoadedExamples& input,
                             const ReportContext& context);

// The `skinfit eval` report.
nlohmann::json EvalReportJson(const EvalJobResult& result, const EvalJobOptions& options, const LoadedExamples& input,
                              const ReportContext& context);

// The range-of-motion check as JSON (with its "no ground truth" note).
nlohmann::json RangeOfMotionJson(const RangeOfMotionReport& report, const RangeOfMotionOptions& options,
                                 const Skeleton& skeleton);

// The heatmap colour ramp: t = error / saturation clamped to [0, 1], mapped
// linearly through blue (0), cyan (0.25), green (0.5), yellow (0.75) and red
// (1). Linear RGB.
Eigen::Vector3d HeatmapColor(double t);

// The heatmap glTF: `asset` with skinned mesh `skinned_mesh` coloured
// (COLOR_0) by the per-vertex RMS error of `metrics` over the held-out
// examples (the training examples when none are held out), saturating at 1%
// of the diagonal; the scale is in asset.extras.skinfit.heatmap.
Status MakeHeatmap(const GltfAsset& asset, int skinned_mesh, const SetMetrics& metrics, bool binary,
                   std::string* bytes);

// The coverage map: the same with COLOR_0 = ramp(1 - determined[v]), the
// prior rule's per-vertex share of the weights the examples determine
// (FitSummary::determined): blue where the examples decided, red where the
// prior did.
Status MakeCoverageMap(const GltfAsset& asset, int skinned_mesh, const Eigen::VectorXf& determined, bool binary,
                       std::string* bytes);

}  // namespace skinfit

#endif  // SKINFIT_PIPELINE_REPORT_H_
