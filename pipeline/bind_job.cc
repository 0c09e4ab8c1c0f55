#include "pipeline/bind_job.h"

namespace skinfit {

Status RunBindJob(const Rig& rig, const GltfAsset* asset, int skinned_mesh, const BindJobOptions& options,
                  BindJobResult* result) {
  *result = BindJobResult();
  std::string error;
  if (!options.IsValid(&error)) return Status::BadInput("bind options: " + error);
  if (asset && (skinned_mesh < 0 || skinned_mesh >= static_cast<int>(asset->skinned_meshes.size()))) {
    return Status::BadInput("bind: no skinned mesh " + std::to_string(skinned_mesh) + " in the asset");
  }
  BindJobResult& r = *result;
  Status s = BindWeights(rig, options.bind, &r.weights, &r.summary);
  if (!s.ok()) return s;
  r.bound = true;
  if (asset) {
    r.asset = *asset;
    r.asset.skinned_meshes[skinned_mesh].rig.weights = r.weights;
  } else {
    Rig bound = rig;
    bound.weights = r.weights;
    s = MakeGltfAsset(bound, &r.asset);
    if (!s.ok()) return s;
  }
  return WriteGltfToString(r.asset, options.binary, options.write, &r.gltf, &r.warnings);
}

nlohmann::json BindReportJson(const BindJobResult& r, const BindJobOptions& options, const std::string& rig,
                              const std::string& output) {
  const BindSummary& summary = r.summary;
  return {{"skinfit_report", 1},
          {"command", "bind"},
          {"rig", rig},
          {"output", output},
          {"method", "heat diffusion (bone heat) over the welded mesh"},
          {"options", {{"max_influences", options.bind.max_influences}, {"heat", options.bind.heat}}},
          {"summary",
           {{"termination", TerminationName(summary.termination)},
            {"vertices", summary.vertices},
            {"welded_vertices", summary.welded_vertices},
            {"pieces", summary.pieces},
            {"unreferenced_vertices", summary.unreferenced_vertices},
            {"bones", summary.bones}}},
          {"timings_seconds", {{"bind", summary.TotalSeconds()}}},
          {"warnings", r.warnings}};
}

}  // namespace skinfit
