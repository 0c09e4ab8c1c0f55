// libFuzzer harness: a batch's own files through the readers that must not
// trust them: the bytes as a job list (each job's options as far as
// FitJobOptionsFromArgs), as a previous status file (the skip check) and as
// a status file in batch-report's summary.
#include <cstdint>
#include <string>
#include <vector>

#include "cli/batch_jobs.h"
#include "cli/commands.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<skinfit::BatchJob> jobs;
  if (skinfit::ParseJobList(text, "/fuzz/jobs.jsonl", &jobs).ok()) {
    for (const skinfit::BatchJob& job : jobs) {
      if (!job.error.empty()) continue;
      skinfit::FitArgs args;
      args.out = "/fuzz/out.glb";
      skinfit::FitJobOptions options;
      if (skinfit::FitArgsFromJson(job.options, &args).empty()) (void)skinfit::FitJobOptionsFromArgs(args, &options);
    }
  }
  (void)skinfit::FinishedWith(text, "0123456789abcdef");
  (void)skinfit::StatusSummaryEntry(text, "/fuzz/job.status.json").dump();
  return 0;
}
