#include "pipeline/manifest_fit.h"

#include <chrono>

#include "io/file_kind.h"
#include "pipeline/job_pages.h"
#include "pipeline/report.h"

namespace skinfit {

Status RunManifestFit(const ManifestFitRequest& q, ManifestFitResult* result) {
  ManifestFitResult& r = *result;
  const auto t_load = std::chrono::steady_clock::now();
  const OutputRequest& out = q.outputs;
  ReportContext context;
  Status s = LoadExamples(q.manifest, "", &r.input, &context.load_warnings, q.uris);
  context.allow_external_uris = q.uris == ExternalUris::kAllow;
  if (q.on_loaded) q.on_loaded(context.load_warnings);
  if (!s.ok()) return s;
  context.load_seconds = SecondsSince(t_load);
  s = RunFitJob(r.input, q.options, &r.fit);
  if (q.on_fitted) q.on_fitted(r.fit);
  if (!s.ok() && q.options.fbx && s.message().rfind("FBX output", 0) == 0) s = s.WithPrefix(out.out);
  if (!s.ok()) return s;
  context.manifest = q.manifest;
  context.output = out.out;
  context.helpers_mode = q.helpers_mode;
  context.wall_seconds = SecondsSince(t_load);
  r.report = FitReportJson(r.fit, q.options, r.input, context);
  const FitJobResult& f = r.fit;
  JobOutputs outputs(out, t_load);
  outputs.AddInput(q.manifest);
  outputs.AddInputs(ManifestInputFiles(r.input.manifest));
  s = outputs.Add(out.out, KindOfFile(out.out) == FileKind::kFbx ? f.fbx : f.gltf);
  if (s.ok()) {
    s = outputs.AddIfAsked(out.heatmap, [&](std::string* bytes) {
      return MakeHeatmap(f.asset, f.skinned_mesh, f.metrics.lbs, KindOfFile(out.heatmap) == FileKind::kGltfBinary,
                         bytes);
    });
  }
  if (s.ok()) {
    s = outputs.AddIfAsked(out.coverage_map, [&](std::string* bytes) {
      if (!f.weights.prior_rule) {
        return Status::BadInput("no coverage map: the prior rule did not run (no prior, or strength 0)");
      }
      return MakeCoverageMap(f.asset, f.skinned_mesh, f.weights.determined,
                             KindOfFile(out.coverage_map) == FileKind::kGltfBinary, bytes);
    });
  }
  if (s.ok()) {
    s = outputs.AddIfAsked(out.html, [&](std::string* html) {
      return MakeFitPage(f, r.input, r.report, out.html, out.out, out.html_embed_rig, html);
    });
  }
  if (s.ok()) s = outputs.Commit(&r.report);
  r.seconds = SecondsSince(t_load);
  return s;
}

}  // namespace skinfit
