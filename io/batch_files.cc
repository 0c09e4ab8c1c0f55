#include "io/batch_files.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <set>

#include "io/messages.h"
#include "io/text_util.h"

namespace skinfit {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// One line of the job list onto *job ("" or job->error set).
void ParseJobLine(const std::string& line, const std::string& where, std::set<std::string>* names, BatchJob* job) {
  const std::string fallback = "#line" + std::to_string(job->line);
  json j = json::parse(line, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    job->name = fallback;
    job->error = where + ": not a JSON object";
    return;
  }
  if (!j.contains("name") || !j["name"].is_string()) {
    job->name = fallback;
    job->error = where + ": 'name' must be a string (the job's file name in --out-dir)";
    return;
  }
  job->name = j["name"].get<std::string>();
  const std::string& name = job->name;
  const bool control = std::any_of(name.begin(), name.end(),
                                   [](char ch) { return static_cast<unsigned char>(ch) < 0x20 || ch == 0x7f; });
  if (name.empty() || name.find_first_of("/\\#") != std::string::npos || name[0] == '.' || control) {
    job->name = fallback;
    job->error = where +
                 ": 'name' must be a file name (no '/', '\\' or '#', not starting with '.', no control "
                 "characters): a job writes inside --out-dir only";
    return;
  }
  if (name.size() > kMaxJobNameBytes) {
    const size_t bytes = name.size();
    job->name = fallback;
    job->error = where + ": 'name' is " + std::to_string(bytes) + " bytes long; at most " +
                 std::to_string(kMaxJobNameBytes) + " (its outputs' file names must fit the file system)";
    return;
  }
  if (!names->insert(name).second) {
    job->error = where + ": job name '" + name + "' is used twice";
    job->name += "#" + std::to_string(job->line);
    return;
  }
  for (const auto& item : j.items()) {
    if (item.key() != "name" && item.key() != "manifest" && item.key() != "options") {
      job->error = where + ": job '" + name + "': unknown key '" + item.key() + "'" +
                   NearestKnown(item.key(), {"name", "manifest", "options"}) + " (name, manifest, options)";
      return;
    }
  }
  if (!j.contains("manifest") || !j["manifest"].is_string() || j["manifest"].get<std::string>().empty()) {
    job->error = where + ": job '" + name + "': 'manifest' must be a non-empty string (the manifest's path)";
    return;
  }
  job->manifest = j["manifest"].get<std::string>();
  if (job->manifest.find('\0') != std::string::npos) {
    job->error = where + ": job '" + name + "': 'manifest' holds a NUL character";
    job->manifest.clear();
    return;
  }
  if (j.contains("options")) job->options = j["options"];
}

}  // namespace

Status ParseJobList(const std::string& text, const std::string& path, std::vector<BatchJob>* jobs) {
  std::set<std::string> names;
  const fs::path dir = fs::path(path).parent_path();
  for (const TextLine& tl : SplitLines(text)) {
    const std::string line(tl.text);
    const size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    BatchJob job;
    job.line = tl.number;
    ParseJobLine(line, path + ":" + std::to_string(tl.number), &names, &job);
    if (!job.manifest.empty() && fs::path(job.manifest).is_relative()) job.manifest = (dir / job.manifest).string();
    jobs->push_back(std::move(job));
  }
  if (jobs->empty()) return Status::BadInput(path + ": no jobs");
  return Status::Ok();
}


std::string StatusString(const json& j, const char* key) {
  return j.is_object() && j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : std::string();
}

bool StatusNumber(const json& j, const char* key, double* out) {
  if (!j.is_object() || !j.contains(key) || !j[key].is_number()) return false;
  *out = j[key].get<double>();
  return std::isfinite(*out);
}

bool FinishedWith(const std::string& status_text, const std::string& input_hash) {
  const json p = json::parse(status_text, nullptr, false);
  const std::string status = StatusString(p, "status");
  return !input_hash.empty() && StatusString(p, "input_hash") == input_hash &&
         (status == "fitted" || status == "skipped");
}

const char* ExitClass(const std::string& status) {
  if (status == "fitted" || status == "skipped" || status == "busy") return "done";
  if (status == "bad_input" || status == "fit_failed") return "do_not_retry";
  return "retry";  // write_failed, interrupted, timed_out, unreadable
}

json StatusSummaryEntry(const std::string& text, const std::string& file) {
  const json s = json::parse(text, nullptr, false);
  const bool readable = s.is_object() && !StatusString(s, "status").empty();
  const std::string base = fs::path(file).filename().string();
  const std::string stem = base.size() > 12 ? base.substr(0, base.size() - 12) : base;  // less ".status.json"
  const std::string status = readable ? StatusString(s, "status") : "unreadable";
  double seconds = 0;
  if (!StatusNumber(s, "seconds", &seconds) || seconds < 0) seconds = 0;
  json a = {{"name", readable && !StatusString(s, "name").empty() ? StatusString(s, "name") : stem},
            {"status", status},
            {"exit_class", ExitClass(status)},
            {"message", readable ? StatusString(s, "message") : file + ": not a skinfit status file"},
            {"seconds", seconds}};
  double holdout = 0;
  if (readable && StatusNumber(s, "holdout_erms", &holdout)) a["holdout_erms"] = holdout;
  return a;
}

JobLock::~JobLock() {
  if (fd_ >= 0) close(fd_);  // releases the lock
}

Status JobLock::TryAcquire(const std::string& path, bool* busy) {
  *busy = false;
  const int fd = open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return Status::WriteFailed(path + ": cannot open the job's lock: " + std::strerror(errno));
  if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int e = errno;
    close(fd);
    if (e == EWOULDBLOCK) {
      *busy = true;
      return Status::Ok();
    }
    return Status::WriteFailed(path + ": cannot lock the job: " + std::strerror(e));
  }
  if (fd_ >= 0) close(fd_);
  fd_ = fd;
  return Status::Ok();
}

}  // namespace skinfit
