// skinfit batch / batch-report: the job list read, this task's share of it,
// SIGTERM and the exit codes; each job and the summary are the library's
// (pipeline/batch_job.h, docs/batch.md).
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <new>
#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "io/batch_files.h"
#include "io/file_kind.h"
#include "io/input_files.h"
#include "io/text_util.h"
#include "pipeline/batch_job.h"

namespace skinfit {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

volatile std::sig_atomic_t g_terminated = 0;
void OnTerminate(int) { g_terminated = 1; }

int EnvInt(const char* name, int fallback) {
  const char* v = std::getenv(name);
  int out = 0;
  return v && ParseInt(v, &out) ? out : fallback;
}

}  // namespace

int RunBatch(const BatchArgs& args, std::ostream& out, std::ostream& err) {
  std::vector<BatchJob> jobs;
  std::string text;
  Status s = ReadFileToString(args.jobs, &text);
  if (s.ok()) s = ParseJobList(text, args.jobs, &jobs);
  if (!s.ok()) return Fail(s, err);
  const int tasks = args.tasks > 0 ? args.tasks : EnvInt("SLURM_ARRAY_TASK_COUNT", 1);
  const int task = args.task_index >= 0 ? args.task_index : EnvInt("SLURM_ARRAY_TASK_ID", 0);
  const int threads = args.threads >= 0 ? args.threads : EnvInt("SLURM_CPUS_PER_TASK", 0);
  if (tasks < 1 || task < 0 || (args.chunk <= 0 && task >= tasks)) {
    return Usage("task " + std::to_string(task) + " of " + std::to_string(tasks) + " does not exist", err);
  }
  if (args.out_dir.empty()) return Usage("--out-dir DIR is required", err);
  std::error_code ec;
  fs::create_directories(args.out_dir, ec);
  if (!fs::is_directory(args.out_dir))
    return Fail(Status::WriteFailed(args.out_dir + ": cannot create the folder"), err);
  // This task's jobs: a chunk of consecutive jobs, or every tasks-th job.
  std::vector<int> mine;
  for (int i = 0; i < static_cast<int>(jobs.size()); ++i) {
    if (args.chunk > 0 ? i / args.chunk == task : i % tasks == task) mine.push_back(i);
  }
  std::signal(SIGTERM, OnTerminate);
  BatchSettings settings;
  settings.out_dir = args.out_dir;
  settings.html = args.html;
  settings.threads = threads;
  settings.max_seconds = args.max_seconds;
  settings.allow_external_uris = args.common.allow_external_uris;
  settings.terminated = [] { return g_terminated != 0; };
  int worst = kExitOk;
  std::map<std::string, int> counts;
  for (int i : mine) {
    if (g_terminated) break;
    BatchJobOutcome o;
    try {
      o = RunBatchJob(jobs[i], settings);
    } catch (const std::bad_alloc&) {
      // This job alone: its status says so and the task goes on.
      o.status = "fit_failed";
      o.message = "out of memory (reading or fitting the job's inputs)";
      WriteBatchStatus(jobs[i], settings, o);
    }
    ++counts[o.status];
    if (!args.common.quiet) err << "skinfit batch: " << jobs[i].name << ": " << o.status << " (" << o.message << ")\n";
    const std::string cls = ExitClass(o.status);
    const int code = cls == "done"              ? kExitOk
                     : cls == "retry"           ? kExitWriteFailed
                     : o.status == "fit_failed" ? kExitFitFailed
                                                : kExitBadInput;
    // Retry outranks the others: a scheduler retries the task for it.
    if (code == kExitWriteFailed || (worst != kExitWriteFailed && code > worst)) worst = code;
  }
  out << "skinfit batch: task " << task << ": " << mine.size() << " jobs";
  for (const auto& [k, n] : counts) out << ", " << n << " " << k;
  out << (g_terminated ? " (stopped by SIGTERM)" : "") << "\n";
  return g_terminated ? kExitWriteFailed : worst;
}

int RunBatchReport(const BatchReportArgs& args, std::ostream& out, std::ostream& err) {
  if (!args.html.empty() && !IsHtmlFile(args.html)) return Usage("--html must end in .html", err);
  json summary;
  Status s = BatchSummary(args.out_dir, &summary);
  if (!s.ok()) return Fail(s, err);
  const std::string path = args.json.empty() ? (fs::path(args.out_dir) / "batch_summary.json").string() : args.json;
  s = WriteFileAtomically(path, summary.dump(2));
  if (s.ok() && !args.html.empty()) s = WriteFileAtomically(args.html, BatchIndexPage(summary, args.out_dir, args.html));
  if (!s.ok()) return Fail(s, err);
  out << "skinfit batch-report: " << summary["jobs"].get<size_t>() << " jobs";
  for (const auto& [k, n] : summary["counts"].items()) out << ", " << n.get<int>() << " " << k;
  out << "; " << summary["job_seconds"].get<double>() << " s of jobs\n";
  for (const json& a : summary["assets"]) {
    out << "  " << std::left << std::setw(24) << a["name"].get<std::string>() << " " << std::setw(12)
        << a["status"].get<std::string>();
    if (a.contains("holdout_erms")) out << " held-out erms " << a["holdout_erms"].get<double>();
    out << "\n";
  }
  out << "wrote " << path << (args.html.empty() ? "" : ", " + args.html) << "\n";
  return kExitOk;
}

}  // namespace skinfit
