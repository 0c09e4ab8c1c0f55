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
#include "model/rig.h"
#include "model/status.h"
#include "solver/bind.h"

namespace skinfit {

struct BindJobOptions {
  BindOptions bind;       // K and the heat constant
  GltfWriteOptions write;  // how the weights are stored
  bool binary = true;     // .glb (else .gltf)

  bool IsValid(std::string* error) const { return bind.IsValid(error); }
};

struct BindJobResult {
  SkinWeights weights;  // on the rig's skeleton
  BindSummary summary;
  GltfAsset asset;       // the asset as written (the source's, or a new one for a BVH + OBJ rig)
  std::string gltf;      // the file's bytes
  Warnings warnings;     // the writer's
  bool bound = false;    // the weights are bound (a later error is the writer's)
};

// Binds `rig`. With `asset` (the glTF the rig is skinned mesh `skinned_mesh`
// of), the output is that asset with the rig's weights replaced; without it
// (a BVH skeleton with an OBJ mesh), a new asset holding the rig.
Status RunBindJob(const Rig& rig, const GltfAsset* asset, int skinned_mesh, const BindJobOptions& options,
                  BindJobResult* result);

// The report `skinfit bind --report` writes: `rig` and `output` name the
// files.
nlohmann::json BindReportJson(const BindJobResult& result, const BindJobOptions& options, const std::string& rig,
                              const std::string& output);

}  // namespace skinfit

#endif  // SKINFIT_PIPELINE_BIND_JOB_H_
