#include "pipeline/job_outputs.h"

#include <ctime>

#include "io/fbx_writer.h"
#include "io/file_kind.h"
#include "solver/stage_summary.h"

namespace skinfit {

namespace {
double start_up_seconds = 0;
}  // namespace

void NoteStartUp() {
  timespec t{};
  start_up_seconds = clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t) == 0 ? t.tv_sec + 1e-9 * t.tv_nsec : 0.0;
}

double StartUpSeconds() { return start_up_seconds; }

std::string RigOutputProblem(const std::string& out) {
  if (IsGltfFile(out) || KindOfFile(out) == FileKind::kFbx) return "";
  if (KindOfFile(out) == FileKind::kCollada) {
    return "--out " + out + ": skinfit reads Collada rigs but writes glTF (.glb, .gltf) or FBX (.fbx)";
  }
  return "--out must end in .glb, .gltf or .fbx";
}

Status RigFileBytes(const std::string& out, const std::string& gltf, int skinned_mesh, std::string* bytes) {
  if (KindOfFile(out) != FileKind::kFbx) {
    *bytes = gltf;
    return Status::Ok();
  }
  Status s = GltfBytesToFbx(gltf, skinned_mesh, bytes, nullptr);
  return s.ok() ? s : s.WithPrefix(out);
}

std::string OutputRequest::Problem() const {
  if (!out.empty()) {
    if (const std::string p = RigOutputProblem(out); !p.empty()) return p;
  }
  if (!report.empty() && KindOfFile(report) != FileKind::kJson) return "--report must end in .json";
  if (!heatmap.empty() && !IsGltfFile(heatmap)) return "--heatmap must end in .glb or .gltf";
  if (!coverage_map.empty() && !IsGltfFile(coverage_map)) return "--coverage-map must end in .glb or .gltf";
  if (!html.empty() && !IsHtmlFile(html)) return "--html must end in .html";
  if (html_embed_rig && html.empty()) return "--html-embed-rig needs --html";
  return "";
}

void JobOutputs::NoteWriting() {
  if (added_) return;
  first_add_ = Clock::now();
  added_ = true;
}

Status JobOutputs::Add(const std::string& path, const std::string& bytes) {
  NoteWriting();
  return set_.Add(path, bytes);
}

Status JobOutputs::AddIfAsked(const std::string& path, const std::function<Status(std::string*)>& make) {
  if (path.empty()) return Status::Ok();
  NoteWriting();
  std::string bytes;
  Status s = make(&bytes);
  return s.ok() ? set_.Add(path, bytes) : s.WithPrefix(path);
}

Status JobOutputs::Commit(nlohmann::json* report) {
  if (report != nullptr) {
    nlohmann::json& timings = (*report)["timings_seconds"];
    timings["write_outputs"] = added_ ? SecondsSince(first_add_) : 0.0;
    if (StartUpSeconds() > 0) timings["start_up"] = StartUpSeconds();
    (*report)["wall_seconds"] = StartUpSeconds() + SecondsSince(start_);
  }
  if (report != nullptr && !request_.report.empty()) {
    Status s = set_.Add(request_.report, report->dump(2));
    if (!s.ok()) return s;
  }
  return set_.Commit();
}

}  // namespace skinfit
