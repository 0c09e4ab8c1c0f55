#include "pipeline/bind_job.h"

#include "solver/stage_summary.h"

namespace skinfit {

const OptionTable<BindJobOptions>& BindOptionTable() {
  using O = BindJobOptions;
  using T = OptionType;
  static const OptionTable<O> table([] {
    std::vector<JobOption<O>> t;
    t.push_back(MaxInfluencesOption<O>([](auto& o) -> auto& { return o.bind.max_influences; }));
    t.push_back({{"heat", "", T::kNumberAbove, 0, 1e30, {},
                  "The heat constant c of H = c / d^2 (larger binds each vertex more to its nearest bone)"},
                 [](const O& o) { return NumberText(o.bind.heat); },
                 [](const OptionValue& v, O* o) { o->bind.heat = OptionNumber(v); },
                 [](const O& o) { return nlohmann::json(o.bind.heat); }});
    t.push_back(WeightsFormatOption<O>([](auto& o) -> auto& { return o.write.weights_format; }));
    return t;
  }());
  return table;
}

Status RunBindJob(const RigSource& source, const BindJobOptions& options, BindJobResult* result) {
  *result = BindJobResult();
  std::string error;
  if (!options.IsValid(&error)) return Status::BadInput("bind options: " + error);
  if (Status v = source.Validate(); !v.ok()) return v;
  BindJobResult& r = *result;
  Status s = BindWeights(source.rig(), options.bind, &r.weights, &r.summary);
  if (!s.ok()) return s;
  r.bound = true;
  r.asset = *source.asset;
  r.asset.skinned_meshes[source.skinned_mesh].rig.weights = r.weights;
  return WriteGltfToString(r.asset, options.binary, options.write, &r.gltf, &r.warnings);
}

nlohmann::json BindReportJson(const BindJobResult& r, const BindJobOptions& options, const ReportContext& c) {
  const BindSummary& summary = r.summary;
  ReportContext header = c;
  header.input_field = "rig";
  nlohmann::json report = ReportHeader("bind", header);
  report["output"] = c.output;
  report["method"] = "heat diffusion (bone heat) over the welded mesh";
  report["options"] = BindOptionTable().ReportJson(options);
  report["summary"] = {{"termination", TerminationName(summary.termination)},
                       {"vertices", summary.vertices},
                       {"welded_vertices", summary.welded_vertices},
                       {"pieces", summary.pieces},
                       {"unreferenced_vertices", summary.unreferenced_vertices},
                       {"bones", summary.bones}};
  report["timings_seconds"] = {{"bind", summary.TotalSeconds()}};
  report["warnings"] = r.warnings;
  return report;
}

}  // namespace skinfit
