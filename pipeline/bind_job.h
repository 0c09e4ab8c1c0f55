// Initial skin weights from the skeleton and the rest mesh alone (heat
// diffusion, solver/bind.h), as one library call: a rig in; the bound
// weights, the glTF that holds them and the summary out. `skinfit bind`
// writes the file and the report; Python's skinfit.bind() returns them.
#ifndef SKINFIT_PIPELINE_BIND_JOB_H_
#define SKINFIT_PIPELINE_BIND_JOB_H_

#include <nlohmann/json.hpp>
#include <string>

#include "io/gltf_reader.h"
#include "io/gltf_writer.h"
#include "io/rig_reader.h"
#include "model/rig.h"
#include "model/status.h"
#include "pipeline/option_table.h"
#include "pipeline/report.h"
#include "solver/bind.h"

namespace skinfit {

struct BindJobOptions {
  BindOptions bind;       // K and the heat constant
  GltfWriteOptions write;  // how the weights are stored
  bool binary = true;     // .glb (else .gltf)

  bool IsValid(std::string* error) const { return bind.IsValid(error); }
};

// bind's options (pipeline/option_table.h): K, the heat constant, the
// weights' storage. `skinfit bind`'s flags, Python's bind() keywords, the
// report's options block and the reference's list come from it.
const OptionTable<BindJobOptions>& BindOptionTable();

struct BindJobResult {
  SkinWeights weights;  // on the rig's skeleton
  BindSummary summary;
  GltfAsset asset;       // the asset as written (the source's, or a new one for a BVH + OBJ rig)
  std::string gltf;      // the file's bytes
  Warnings warnings;     // the writer's
  bool bound = false;    // the weights are bound (a later error is the writer's)
};

// Binds `rig`: the output is its asset with the rig's weights replaced (a
// BVH skeleton with an OBJ mesh comes as RigSource::FromRig's asset).
Status RunBindJob(const RigSource& rig, const BindJobOptions& options, BindJobResult* result);

// The report `skinfit bind --report` writes: the context's manifest is the
// rig's file (or "SKELETON + REST"), its output the bound file.
nlohmann::json BindReportJson(const BindJobResult& result, const BindJobOptions& options, const ReportContext& context);

}  // namespace skinfit

#endif  // SKINFIT_PIPELINE_BIND_JOB_H_
