// The files of `skinfit batch` read without trusting them: the job list
// (JSON lines) and the status files a batch leaves in its out-dir. A bad
// line or a corrupt status costs that job alone (fuzz/batch_fuzzer.cc).
#ifndef SKINFIT_IO_BATCH_FILES_H_
#define SKINFIT_IO_BATCH_FILES_H_

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "model/status.h"

namespace skinfit {

struct BatchJob {
  int line = 0;
  // The job's file name in --out-dir. A line without a usable name is
  // "#lineN" and a second use of a name "NAME#N": job names cannot hold '#',
  // so neither can overwrite a good job's status.
  std::string name;
  std::string manifest;  // resolved against the job list's folder
  nlohmann::json options = nlohmann::json::object();
  std::string error;  // a malformed line: "JOBS:LINE: ..."
};

// The longest job name: NAME.report.json and its temporary name
// (".NAME.report.json.tmp.HOST.PID.XXXXXX") must fit in a file name (255 bytes).
constexpr size_t kMaxJobNameBytes = 128;

// The job list's text (read from `path`) as jobs, one per non-blank line
// that does not start with '#'. Malformed lines become jobs with `error`
// set. BadInput only when there is no job at all.
Status ParseJobList(const std::string& text, const std::string& path, std::vector<BatchJob>* jobs);

// A field of a status file, read without trusting the file: "" / false when
// absent, of another type, or (numbers) not finite.
std::string StatusString(const nlohmann::json& status, const char* key);
bool StatusNumber(const nlohmann::json& status, const char* key, double* value);

// Whether a previous status file's text says the job finished (fitted or
// skipped) with this input fingerprint.
bool FinishedWith(const std::string& status_text, const std::string& input_hash);

// One status file's line in batch-report's summary: {"name", "status",
// "exit_class", "message", "seconds", and "holdout_erms" when it has one}.
// A file that is not a status file (corrupt, hand-edited) is status
// "unreadable" (exit class retry: the rerun writes it anew), named after the
// file.
nlohmann::json StatusSummaryEntry(const std::string& status_text, const std::string& file);

// The outcome class of a job's status: done, do_not_retry or retry.
// "busy" (another task holds the job's lock and fits it) is done for this
// task: the holder's status says how the job ended.
const char* ExitClass(const std::string& status);

// A job's lock, NAME.lock in the out-dir: held (flock, exclusive) while a
// task checks, fits and writes the job, so that two tasks given the same job
// (a resubmission while the first still runs, two arrays on one out-dir)
// fit it once. The kernel releases it when its holder ends, however it
// ends: a killed task leaves no stale lock. The file stays (removing it
// would race with a task opening it).
class JobLock {
 public:
  JobLock() = default;
  JobLock(const JobLock&) = delete;
  JobLock& operator=(const JobLock&) = delete;
  ~JobLock();
  // Takes the lock at `path` without waiting: Ok and held, or Ok and not
  // held (*busy: another task holds it), or WriteFailed (cannot open it).
  Status TryAcquire(const std::string& path, bool* busy);

 private:
  int fd_ = -1;
};

}  // namespace skinfit

#endif  // SKINFIT_IO_BATCH_FILES_H_
