// skinfit batch / batch-report: many fits from one job list, in process, as a
// farm task runs them (docs/batch.md).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <map>
#include <new>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "cli/commands.h"
#include "pipeline/version.h"
#include "io/atomic_file.h"
#include "io/batch_files.h"
#include "io/file_kind.h"
#include "io/isolated_call.h"
#include "io/manifest.h"
#include "io/text_util.h"
#include "io/uri_rule.h"
#include "pipeline/html_report.h"
#include "pipeline/report.h"

namespace skinfit {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

volatile std::sig_atomic_t g_terminated = 0;
void OnTerminate(int) { g_terminated = 1; }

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

int EnvInt(const char* name, int fallback) {
  const char* v = std::getenv(name);
  int out = 0;
  return v && ParseInt(v, &out) ? out : fallback;
}

// A JSON value as an option's value (pipeline/fit_options.h).
OptionValue ValueFromJson(const json& v) {
  if (v.is_string()) return OptionValue::Text(v.get<std::string>());
  if (v.is_boolean()) return OptionValue::Bool(v.get<bool>());
  if (v.is_number_integer() && !(v.is_number_unsigned() && v.get<uint64_t>() > uint64_t{1} << 62)) {
    return OptionValue::Integer(v.get<long long>());
  }
  if (v.is_number()) return OptionValue::Number(v.get<double>());
  if (v.is_array()) {
    std::vector<OptionValue> items;
    for (const json& item : v) items.push_back(ValueFromJson(item));
    return OptionValue::List(std::move(items));
  }
  return OptionValue::Other(v.dump());
}

// A job line's options (the table's names, or the command line's long names
// without "--") onto FitArgs; "" or the error (not an object).
std::string FitArgsFromJson(const json& o, FitArgs* a) {
  if (!o.is_object()) return "'options' must be an object";
  for (const auto& item : o.items()) a->options.emplace_back(item.key(), ValueFromJson(item.value()));
  a->shown = [](const std::string& key) { return "option '" + key + "'"; };
  return "";
}

struct JobOutcome {
  std::string status, message;
  double seconds = 0;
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

// One job: skip if its inputs and options hash to a finished status, else
// fit and write NAME.glb, NAME.report.json (and NAME.html with --html), then
// NAME.status.json.
JobOutcome RunJob(const BatchJob& job, const BatchArgs& args, int threads) {
  const auto t0 = std::chrono::steady_clock::now();
  JobOutcome out;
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
  FitArgs fa;
  std::string error = FitArgsFromJson(job.options, &fa);
  fa.out = (dir / (job.name + ".glb")).string();
  fa.manifest = job.manifest;
  FitJobOptions o;
  if (error.empty()) error = FitJobOptionsFromArgs(fa, &o);
  if (!error.empty()) return finish("bad_input", job.manifest + ": options: " + error, "");
  o.threads = threads;
  std::vector<std::string> inputs;
  std::string hash;
  Status s = JobFingerprint(job, args.common.allow_external_uris, &inputs, &hash);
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
    if (g_terminated) return true;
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
  LoadedExamples le;
  Warnings warnings;
  s = LoadExamples(job.manifest, "", &le, &warnings, args.common.Uris());
  if (s.code() == StatusCode::kCancelled) return cancelled();
  if (!s.ok()) return finish("bad_input", s.message(), hash);
  FitJobResult r;
  s = RunFitJob(le, o, &r);
  if (!s.ok()) {
    if (s.code() == StatusCode::kCancelled) return cancelled();
    return finish(s.code() == StatusCode::kBadInput ? "bad_input" : "fit_failed", s.message(), hash);
  }
  ReportContext context;
  context.manifest = job.manifest;
  context.output = glb;
  context.helpers_mode = FitOptionTable().GivenText(fa.options, "helpers", "none");
  context.load_warnings = warnings;
  context.allow_external_uris = args.common.allow_external_uris;
  const json rep = FitReportJson(r, o, le, context);
  std::string html;
  if (args.html) {
    s = MakeFitPage(r, le, rep, page, glb, false, &html);
    if (!s.ok()) return finish("write_failed", page + ": " + s.message(), hash);
  }
  // All of the job's outputs or none, and never over one of its inputs (an
  // --out-dir that holds the assets).
  OutputSet outputs;
  outputs.AddInput(job.manifest);
  outputs.AddInputs(inputs);
  s = outputs.Add(glb, r.gltf);
  if (s.ok()) s = outputs.Add(report, rep.dump(2));
  if (s.ok() && args.html) s = outputs.Add(page, html);
  if (s.ok()) s = outputs.Commit();
  if (!s.ok()) return finish(s.code() == StatusCode::kBadInput ? "bad_input" : "write_failed", s.message(), hash);
  if (rep.contains("fitted") && rep["fitted"].contains("holdout"))
    st["holdout_erms"] = rep["fitted"]["holdout"]["erms"];
  st["timings_seconds"] = rep.value("timings_seconds", json::object());
  st["last_run"] = "fitted";
  return finish("fitted", "wrote " + glb, hash);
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
  int worst = kExitOk;
  std::map<std::string, int> counts;
  for (int i : mine) {
    if (g_terminated) break;
    JobOutcome o;
    try {
      o = RunJob(jobs[i], args, threads);
    } catch (const std::bad_alloc&) {
      // This job alone: its status says so and the task goes on.
      o.status = "fit_failed";
      o.message = "out of memory (reading or fitting the job's inputs)";
      json st = {{"name", jobs[i].name}, {"manifest", jobs[i].manifest}, {"skinfit_version", Version()},
                 {"status", o.status}, {"exit_class", ExitClass(o.status)}, {"message", o.message},
                 {"input_hash", ""}};
      (void)WriteFileAtomically((fs::path(args.out_dir) / (jobs[i].name + ".status.json")).string(), st.dump(2));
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

namespace {

// The batch's index page: counts, the held-out erms spread, and every job
// (worst held-out erms first, then those without one) with links to what it
// wrote. Plain HTML: no script.
std::string BatchIndexPage(const json& summary, const BatchReportArgs& args) {
  auto link = [&](const std::string& file, const std::string& text) {
    const fs::path target = fs::path(args.out_dir) / file;
    if (!fs::exists(target)) return std::string();
    return "<a href=\"" + EscapeHtml(EscapeUriPath(PathFromPage(args.html, target.string()))) + "\">" + text + "</a> ";
  };
  std::vector<json> jobs(summary["assets"].begin(), summary["assets"].end());
  std::stable_sort(jobs.begin(), jobs.end(), [](const json& a, const json& b) {
    const bool ha = a.contains("holdout_erms"), hb = b.contains("holdout_erms");
    if (ha != hb) return ha;
    return ha && a["holdout_erms"].get<double>() > b["holdout_erms"].get<double>();
  });
  std::ostringstream o;
  o << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>skinfit batch: "
    << EscapeHtml(args.out_dir) << "</title>\n<style>body{font:14px/1.4 system-ui,sans-serif;margin:16px}"
    << "table{border-collapse:collapse}td,th{padding:2px 10px 2px 0;border-bottom:1px solid #ddd;text-align:left}"
    << ".retry{color:#b35c00}.do_not_retry{color:#b00020}</style>\n</head>\n<body>\n<h1>skinfit batch: "
    << EscapeHtml(args.out_dir) << "</h1>\n<p>" << summary["jobs"].get<size_t>() << " jobs:";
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

}  // namespace

int RunBatchReport(const BatchReportArgs& args, std::ostream& out, std::ostream& err) {
  if (!fs::is_directory(args.out_dir)) return Fail(Status::BadInput(args.out_dir + ": not a folder"), err);
  if (!args.html.empty() && !IsHtmlFile(args.html)) return Usage("--html must end in .html", err);
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(args.out_dir)) {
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
  const json summary = {{"skinfit_batch_summary", 1},
                        {"jobs", files.size()},
                        {"counts", counts},
                        {"holdout_erms", dist},
                        {"worst", worst},
                        {"job_seconds", seconds},
                        {"assets", assets}};
  const std::string path = args.json.empty() ? (fs::path(args.out_dir) / "batch_summary.json").string() : args.json;
  Status s = WriteFileAtomically(path, summary.dump(2));
  if (s.ok() && !args.html.empty()) s = WriteFileAtomically(args.html, BatchIndexPage(summary, args));
  if (!s.ok()) return Fail(s, err);
  out << "skinfit batch-report: " << files.size() << " jobs";
  for (const auto& [k, n] : counts) out << ", " << n << " " << k;
  out << "; " << seconds << " s of jobs\n";
  for (const json& a : assets) {
    out << "  " << std::left << std::setw(24) << a["name"].get<std::string>() << " " << std::setw(12)
        << a["status"].get<std::string>();
    if (a.contains("holdout_erms")) out << " held-out erms " << a["holdout_erms"].get<double>();
    out << "\n";
  }
  out << "wrote " << path << (args.html.empty() ? "" : ", " + args.html) << "\n";
  return kExitOk;
}

}  // namespace skinfit
