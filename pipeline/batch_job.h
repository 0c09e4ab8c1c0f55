// The jobs of `skinfit batch` as library calls (docs/batch.md): one job of
// a job list run to its status file, and the summary and index page of a
// batch's out-dir (`skinfit batch-report`). The CLI keeps the job list's
// reading, this task's share of it, the signals and the exit codes.
#ifndef SKINFIT_PIPELINE_BATCH_JOB_H_
#define SKINFIT_PIPELINE_BATCH_JOB_H_

#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "io/batch_files.h"
#include "io/uri_rule.h"
#include "model/status.h"

namespace skinfit {

struct BatchSettings {
  std::string out_dir;  // NAME.glb, NAME.report.json, NAME.status.json (and NAME.html) per job
  bool html = false;    // also NAME.html, the fit's page
  int threads = 0;      // worker threads per fit (0: all cores)
  double max_seconds = 0;  // per job; 0 = no limit (then status timed_out)
  bool allow_external_uris = false;  // the farm's own --allow-external-uris, for every job
  // True once the task is asked to stop (SIGTERM): the job ends as
  // "interrupted".
  std::function<bool()> terminated;
};

struct BatchJobOutcome {
  std::string status;   // fitted, skipped, busy, bad_input, fit_failed, write_failed, timed_out, interrupted
  std::string message;
  double seconds = 0;
};

// One job: skipped when its inputs and options hash to a finished status
// and its outputs are there; else fitted (pipeline/manifest_fit.h: the same
// call and the same outputs as `skinfit fit --out NAME.glb --report
// NAME.report.json [--html NAME.html]`), then NAME.status.json written.
// Under the job's lock (NAME.lock): a job another task holds is "busy".
BatchJobOutcome RunBatchJob(const BatchJob& job, const BatchSettings& settings);

// The status file of a job that ended outside RunBatchJob (out of memory).
void WriteBatchStatus(const BatchJob& job, const BatchSettings& settings, const BatchJobOutcome& outcome);

// The summary of an out-dir's status files (batch_summary.json: counts,
// the held-out erms spread, the five worst, every job); BadInput when
// `out_dir` is not a folder.
Status BatchSummary(const std::string& out_dir, nlohmann::json* summary);

// The batch's index page at `page_path`: counts, the held-out erms spread,
// and every job (worst held-out erms first, then those without one) with
// links to what it wrote. Plain HTML: no script.
std::string BatchIndexPage(const nlohmann::json& summary, const std::string& out_dir, const std::string& page_path);

}  // namespace skinfit

#endif  // SKINFIT_PIPELINE_BATCH_JOB_H_
