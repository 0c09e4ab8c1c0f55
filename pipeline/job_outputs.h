// The one output layer of every job (`fit`, `eval`, `decompose`, `bind`,
// `rom`, `helpers-bake`, each job of a batch): the files a job is asked for,
// their names checked in one place, staged together and written all or
// none (never over one of the job's inputs), the report last with the time
// writing the others took, the process's start-up and the job's wall time.
#ifndef SKINFIT_PIPELINE_JOB_OUTPUTS_H_
#define SKINFIT_PIPELINE_JOB_OUTPUTS_H_

#include <chrono>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "io/atomic_file.h"
#include "model/status.h"

namespace skinfit {

// The process's start-up: main notes the CPU time the process has spent
// when it starts (loading the program and its libraries and the static
// initializers run on one thread, so this is their wall time);
// StartUpSeconds() returns it, 0 when main did not note it (the jobs run in
// process, as the tests, benchmarks and the Python module do) or the clock
// failed.
void NoteStartUp();
double StartUpSeconds();

// Why `out` cannot name a written rig ("" when it can: .glb, .gltf or .fbx;
// Collada is read only).
std::string RigOutputProblem(const std::string& out);

// The bytes of the rig file `out`: the written glTF as it is, or as FBX
// (io/fbx_writer.h) for a .fbx.
Status RigFileBytes(const std::string& out, const std::string& gltf, int skinned_mesh, std::string* bytes);

// What a job is asked to write ("" = not asked). A job's front end fills
// the fields its command has.
struct OutputRequest {
  std::string out;           // the rig written (.glb, .gltf, .fbx); eval writes none
  std::string report;        // REPORT.json
  std::string heatmap;       // HEAT.glb / .gltf: the per-vertex held-out error as COLOR_0
  std::string coverage_map;  // COVERAGE.glb / .gltf: where the examples determined the weights
  std::string html;          // PAGE.html: the job's page
  bool html_embed_rig = false;  // the page embeds the rig (else links to it)

  // "" or the first name that cannot be used, named by its flag
  // ("--report must end in .json").
  std::string Problem() const;
};

// One job's outputs, staged, then written together.
class JobOutputs {
 public:
  using Clock = std::chrono::steady_clock;
  // `start`: when the job began reading its inputs (the wall time's start).
  JobOutputs(OutputRequest request, Clock::time_point start) : request_(std::move(request)), start_(start) {}

  const OutputRequest& request() const { return request_; }

  // Files the job reads: nothing is written over them.
  void AddInput(const std::string& path) { set_.AddInput(path); }
  void AddInputs(const std::vector<std::string>& paths) { set_.AddInputs(paths); }

  // Stages `bytes` for `path`.
  Status Add(const std::string& path, const std::string& bytes);
  // When `path` is asked for (not ""): stages what `make` makes, its error
  // prefixed with the path.
  Status AddIfAsked(const std::string& path, const std::function<Status(std::string*)>& make);

  // The report when asked, with timings_seconds.write_outputs (the time
  // since the first file was staged), timings_seconds.start_up and
  // wall_seconds set; then every staged file renamed into place.
  Status Commit(nlohmann::json* report);

 private:
  void NoteWriting();  // the write_outputs clock starts at the first file made

  OutputRequest request_;
  Clock::time_point start_;
  Clock::time_point first_add_{};
  bool added_ = false;
  OutputSet set_;
};

}  // namespace skinfit

#endif  // SKINFIT_PIPELINE_JOB_OUTPUTS_H_
