// A manifest's fit from its file to its outputs, as one library call: what
// `skinfit fit` runs and what each job of `skinfit batch` runs
// (pipeline/batch_job.h), so the two write the same files and reports.
//
// The stages: read the manifest and its examples (LoadExamples), the fit
// (RunFitJob), the report (FitReportJson), then the outputs asked for
// (pipeline/job_outputs.h): the fitted rig (glTF, or FBX read back), the
// heatmap, the coverage map, the page and the report last, with timings.
#ifndef SKINFIT_PIPELINE_MANIFEST_FIT_H_
#define SKINFIT_PIPELINE_MANIFEST_FIT_H_

#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "io/load_examples.h"
#include "io/uri_rule.h"
#include "pipeline/fit_job.h"
#include "pipeline/job_outputs.h"

namespace skinfit {

struct ManifestFitRequest {
  std::string manifest;
  OutputRequest outputs;  // out is required
  FitJobOptions options;  // its progress callback is the caller's
  ExternalUris uris = ExternalUris::kInsideAssetFolder;
  std::string helpers_mode = "none";  // the helpers option as given: the report's helpers.mode
  // Called once the examples are read, with the reading's warnings (before
  // the fit starts), and once the fit is done (before anything is written).
  std::function<void(const Warnings& load_warnings)> on_loaded;
  std::function<void(const FitJobResult& fit)> on_fitted;
};

struct ManifestFitResult {
  LoadedExamples input;
  FitJobResult fit;
  nlohmann::json report;  // as written (with its timings)
  double seconds = 0;     // from the start of reading to the outputs written
};

// Errors: reading (kBadInput, kCancelled), the fit's (RunFitJob), the
// outputs' (kBadInput for a name over an input, kWriteFailed); nothing is
// written unless everything is.
Status RunManifestFit(const ManifestFitRequest& request, ManifestFitResult* result);

}  // namespace skinfit

#endif  // SKINFIT_PIPELINE_MANIFEST_FIT_H_
