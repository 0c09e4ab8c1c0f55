#include "pipeline/batch_job.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <map>
#include <sstream>

#include "io/atomic_file.h"
#include "io/file_kind.h"
#include "io/input_files.h"
#include "io/isolated_call.h"
#include "io/manifest.h"
#include "pipeline/fit_options.h"
#include "pipeline/html_report.h"
#include "pipeline/job_pages.h"
#include "pipeline/manifest_fit.h"
#include "pipeline/version.h"
#include "solver/stage_summary.h"

namespace skinfit {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// FNV-1a, 64 bits: a fingerprint of a job's inputs (not a security hash).
struct Fingerprint {
  uint64_t h = 1469598103934665603ull;
  void Add(const std::string& bytes) {
    for (unsigned char c : bytes) h = (h ^ c) * 1099511628211ull;
    Add64(bytes.size());
  }
  void Add64(uint64_t v) {
    for (int i = 0; i < 8; ++i) h = (h ^ ((v >> (8 * i)) & 0xff)) * 1099511628211ull;
  }
  std::string Hex() const {
    std::ostringstream ss;
    ss << std::hex << std::setw(16) << std::setfill('0') << h;
    return ss.str();
  }
};

// A job's fingerprint: the version, its options, the manifest and every file
// it reads (a glTF's external buffers and images too); *inputs: those files.
Status JobFingerprint(const BatchJob& job, bool allow_external_uris, std::vector<std::string>* inputs,
                      std::string* hash) {
  std::string text;
  Status s = ReadFileToString(job.manifest, &text);
  Manifest m;
  if (s.ok()) s = ParseManifest(text, job.manifest, &m);
  if (!s.ok()) return s;
  Fingerprint fp;
  fp.Add(Version());
  fp.Add(job.options.dump());
  // A job fitted with the uri rule lifted is not a finished job for a run
  // that keeps it.
  fp.Add(allow_external_uris ? "external uris allowed" : "uris inside the asset's folder");
  fp.Add(text);
  *inputs = ManifestInputFiles(m);
  for (const std::string& f : *inputs) {
    std::string bytes;
    if (!ReadFileToString(f, &bytes).ok()) continue;
    fp.Add(f + "\n" + bytes);
    if (!IsGltfFile(f)) continue;
    for (const std::string& r : GltfReferencedFiles(GltfJsonText(bytes), fs::path(f).parent_path().string())) {
      std::string referenced;
      fp.Add(r + "\n" + (ReadFileToString(r, &referenced).ok() ? referenced : std::string("(unreadable)")));
    }
  }
  *hash = fp.Hex();
  return Status::Ok();
}

}  // namespace

BatchJobOutcome RunBatchJob(const BatchJob& job, const BatchSettings& args) {
  const auto t0 = std::chrono::steady_clock::now();
  BatchJobOutcome out;
  const fs::path dir(args.out_dir);
  const std::string status_path = (dir / (job.name + ".status.json")).string();
  json st = {{"name", job.name}, {"manifest", job.manifest}, {"skinfit_version", Version()}};
  auto finish = [&](const std::string& status, const std::string& message, const std::string& hash) {
    out.status = status;
    out.message = message;
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    st["status"] = status;
    st["exit_class"] = ExitClass(status);
    st["message"] = message;
    st["input_hash"] = hash;
    st["seconds"] = out.seconds;
    (void)WriteFileAtomically(status_path, st.dump(2));
    return out;
  };
  if (!job.error.empty()) return finish("bad_input", job.error, "");
  // The job's lock, held to its end: a second task given the job moves on.
  JobLock lock;
  bool busy = false;
  const std::string lock_path = (dir / (job.name + ".lock")).string();
  Status locked = lock.TryAcquire(lock_path, &busy);
  if (!locked.ok()) return finish("write_failed", locked.message(), "");
  if (busy) {
    out.status = "busy";
    out.message = "another task holds " + lock_path + " and fits this job";
    return out;
  }
  // The job line's options: the fit table's names, or the command line's
  // long names without "--" (pipeline/fit_options.h).
  ManifestFitRequest request;
  OptionValues values;
  std::string error;
  if (!job.options.is_object()) {
    error = "'options' must be an object";
  } else {
    for (const auto& item : job.options.items()) values.emplace_back(item.key(), OptionValue::FromJson(item.value()));
    error = FitOptionTable().Apply(values, [](const std::string& key) { return "option '" + key + "'"; },
                                   &request.options);
  }
  if (!error.empty()) return finish("bad_input", job.manifest + ": options: " + error, "");
  FitJobOptions& o = request.options;
  o.threads = args.threads;
  std::vector<std::string> inputs;
  std::string hash;
  Status s = JobFingerprint(job, args.allow_external_uris, &inputs, &hash);
  if (!s.ok()) return finish("bad_input", s.message(), "");
  const std::string glb = (dir / (job.name + ".glb")).string(), report = (dir / (job.name + ".report.json")).string();
  const std::string page = (dir / (job.name + ".html")).string();
  {
    std::string previous;
    if (ReadFileToString(status_path, &previous).ok()) {
      if (FinishedWith(previous, hash) && fs::exists(glb) && fs::exists(report) && (!args.html || fs::exists(page))) {
        out.status = "skipped";
        out.message = "inputs and options unchanged since its fit";
        json again = json::parse(previous);
        again["status"] = "skipped";
        again["last_run"] = "skipped";
        (void)WriteFileAtomically(status_path, again.dump(2));
        return out;
      }
    }
  }
  // The job, cancelled by SIGTERM or the time limit: the fit through its
  // progress callback, a parser's child process (an FBX or Collada file's
  // reader, io/isolated_call.h) through the stop request.
  bool timed_out = false;
  auto stop = [&]() {
    if (args.terminated && args.terminated()) return true;
    if (args.max_seconds > 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > args.max_seconds) {
      timed_out = true;
      return true;
    }
    return false;
  };
  o.progress = [&](const std::string&, double) { return !stop(); };
  const ScopedIsolatedCallStop parser_stop(stop);
  auto cancelled = [&]() {
    return finish(timed_out ? "timed_out" : "interrupted",
                  timed_out ? "exceeded --max-seconds " + NumberText(args.max_seconds) : "stopped by SIGTERM", hash);
  };
  request.manifest = job.manifest;
  request.outputs.out = glb;
  request.outputs.report = report;
  if (args.html) request.outputs.html = page;
  request.uris = args.allow_external_uris ? ExternalUris::kAllow : ExternalUris::kInsideAssetFolder;
  request.helpers_mode = FitOptionTable().GivenText(values, "helpers", "none");
  ManifestFitResult result;
  s = RunManifestFit(request, &result);
  if (s.code() == StatusCode::kCancelled) return cancelled();
  if (!s.ok()) {
    // Bad input (the manifest, the examples, an output over an input), an
    // output that cannot be written, or the fit's own failure.
    const char* status = s.code() == StatusCode::kBadInput      ? "bad_input"
                         : s.code() == StatusCode::kWriteFailed ? "write_failed"
                                                                : "fit_failed";
    return finish(status, s.message(), hash);
  }
  const json& rep = result.report;
  if (rep.contains("fitted") && rep["fitted"].contains("holdout"))
    st["holdout_erms"] = rep["fitted"]["holdout"]["erms"];
  st["timings_seconds"] = rep.value("timings_seconds", json::object());
  st["last_run"] = "fitted";
  return finish("fitted", "wrote " + glb, hash);
}


void WriteBatchStatus(const BatchJob& job, const BatchSettings& settings, const BatchJobOutcome& o) {
  const json st = {{"name", job.name},        {"manifest", job.manifest},          {"skinfit_version", Version()},
                   {"status", o.status},      {"exit_class", ExitClass(o.status)}, {"message", o.message},
                   {"input_hash", ""}};
  (void)WriteFileAtomically((fs::path(settings.out_dir) / (job.name + ".status.json")).string(), st.dump(2));
}

Status BatchSummary(const std::string& out_dir, json* summary) {
  if (!fs::is_directory(out_dir)) return Status::BadInput(out_dir + ": not a folder");
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(out_dir)) {
    const std::string n = e.path().filename().string();
    if (n.size() > 12 && n.compare(n.size() - 12, 12, ".status.json") == 0) files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  std::map<std::string, int> counts;
  std::vector<std::pair<double, std::string>> erms;
  json assets = json::array();
  double seconds = 0;
  for (const fs::path& f : files) {
    std::string text;  // an unreadable file summarizes as "unreadable"
    if (!ReadFileToString(f.string(), &text).ok()) text.clear();
    const json a = StatusSummaryEntry(text, f.string());
    ++counts[a["status"].get<std::string>()];
    seconds += a["seconds"].get<double>();
    if (a.contains("holdout_erms")) erms.emplace_back(a["holdout_erms"].get<double>(), a["name"]);
    assets.push_back(a);
  }
  std::sort(erms.begin(), erms.end());
  json dist = json::object();
  if (!erms.empty()) {
    auto q = [&](double p) {
      return erms[std::min(erms.size() - 1, static_cast<size_t>(p * (erms.size() - 1) + 0.5))].first;
    };
    dist = {{"min", erms.front().first}, {"median", q(0.5)}, {"p90", q(0.9)}, {"max", erms.back().first}};
  }
  json worst = json::array();
  for (size_t i = 0; i < erms.size() && i < 5; ++i)
    worst.push_back({{"name", erms[erms.size() - 1 - i].second}, {"holdout_erms", erms[erms.size() - 1 - i].first}});
  *summary = {{"skinfit_batch_summary", 1},
              {"jobs", files.size()},
              {"counts", counts},
              {"holdout_erms", dist},
              {"worst", worst},
              {"job_seconds", seconds},
              {"assets", assets}};
  return Status::Ok();
}

std::string BatchIndexPage(const json& summary, const std::string& out_dir, const std::string& page_path) {
  auto link = [&](const std::string& file, const std::string& text) {
    const fs::path target = fs::path(out_dir) / file;
    if (!fs::exists(target)) return std::string();
    return "<a href=\"" + EscapeHtml(EscapeUriPath(PathFromPage(page_path, target.string()))) + "\">" + text + "</a> ";
  };
  std::vector<json> jobs(summary["assets"].begin(), summary["assets"].end());
  std::stable_sort(jobs.begin(), jobs.end(), [](const json& a, const json& b) {
    const bool ha = a.contains("holdout_erms"), hb = b.contains("holdout_erms");
    if (ha != hb) return ha;
    return ha && a["holdout_erms"].get<double>() > b["holdout_erms"].get<double>();
  });
  std::ostringstream o;
  o << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>skinfit batch: "
    << EscapeHtml(out_dir) << "</title>\n<style>body{font:14px/1.4 system-ui,sans-serif;margin:16px}"
    << "table{border-collapse:collapse}td,th{padding:2px 10px 2px 0;border-bottom:1px solid #ddd;text-align:left}"
    << ".retry{color:#b35c00}.do_not_retry{color:#b00020}</style>\n</head>\n<body>\n<h1>skinfit batch: "
    << EscapeHtml(out_dir) << "</h1>\n<p>" << summary["jobs"].get<size_t>() << " jobs:";
  for (const auto& [k, n] : summary["counts"].items()) o << " " << n.get<int>() << " " << EscapeHtml(k) << ";";
  o << " " << summary["job_seconds"].get<double>() << " s of jobs.";
  if (!summary["holdout_erms"].empty()) {
    const json& d = summary["holdout_erms"];
    o << " Held-out erms: min " << d["min"].get<double>() << ", median " << d["median"].get<double>() << ", p90 "
      << d["p90"].get<double>() << ", max " << d["max"].get<double>() << ".";
  }
  o << "</p>\n<table>\n<tr><th>job</th><th>status</th><th>held-out erms</th><th>outputs</th><th>message</th></tr>\n";
  for (const json& a : jobs) {
    const std::string name = a["name"].get<std::string>();
    o << "<tr><td>" << EscapeHtml(name) << "</td><td class=\"" << a["exit_class"].get<std::string>() << "\">"
      << EscapeHtml(a["status"].get<std::string>()) << "</td><td>";
    if (a.contains("holdout_erms")) o << a["holdout_erms"].get<double>();
    o << "</td><td>" << link(name + ".html", "page") << link(name + ".glb", "glTF")
      << link(name + ".report.json", "report") << link(name + ".status.json", "status") << "</td><td>"
      << EscapeHtml(a["message"].get<std::string>()) << "</td></tr>\n";
  }
  o << "</table>\n</body>\n</html>\n";
  return o.str();
}

}  // namespace skinfit
