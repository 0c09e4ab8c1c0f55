// libFuzzer harness: a batch's own files through the readers that must not
// trust them: the bytes as a job list (io/batch_files.h), as a previous
// status file (the skip check) and as a status file in batch-report's
// summary. (A job's options go on to the fit's option table (pipeline/batch_job.cc), which the CLI
// tests cover: the fuzz tree builds the readers only.)
#include <cstdint>
#include <string>
#include <vector>

#include "io/batch_files.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<skinfit::BatchJob> jobs;
  if (skinfit::ParseJobList(text, "/fuzz/jobs.jsonl", &jobs).ok()) {
    for (const skinfit::BatchJob& job : jobs) (void)job.options.dump();
  }
  (void)skinfit::FinishedWith(text, "0123456789abcdef");
  (void)skinfit::StatusSummaryEntry(text, "/fuzz/job.status.json").dump();
  return 0;
}
