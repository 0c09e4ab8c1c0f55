// skinfit bind: initial weights from the skeleton and the rest mesh alone.
#include <ostream>

#include "cli/commands.h"
#include "io/bvh_reader.h"
#include "io/file_kind.h"
#include "io/rig_reader.h"
#include "io/gltf_reader.h"
#include "io/gltf_writer.h"
#include "io/rig_reader.h"
#include "pipeline/bind_job.h"

namespace skinfit {

namespace {

// The rig to bind: the rig file's skinned mesh, or a BVH skeleton with an
// OBJ rest mesh (in an asset made for it).
int LoadBindRig(const BindArgs& args, RigSource* source, std::ostream& err) {
  if (!args.rig.empty()) return ReadRigSource(args.rig, args.mesh, args.common, source, err);
  Warnings warnings;
  Rig rig;
  Bvh bvh;
  Status s = ReadBvhObjRig(args.skeleton, args.rest, &rig, &bvh, &warnings);
  PrintWarnings(warnings, args.common, err);
  if (s.ok()) s = RigSource::FromRig(rig, args.skeleton + " + " + args.rest, source).WithPrefix(args.rest);
  return s.ok() ? kExitOk : Fail(s, err);
}

}  // namespace

int RunBind(const BindArgs& args, std::ostream& out, std::ostream& err) {
  if (args.rig.empty() == (args.skeleton.empty() || args.rest.empty())) {
    return Usage("give --rig RIG.glb, or --skeleton X.bvh with --rest REST.obj", err);
  }
  if (!args.rig.empty() && (!args.skeleton.empty() || !args.rest.empty())) {
    return Usage("--rig goes without --skeleton and --rest", err);
  }
  if (const std::string p = args.outputs.Problem(); !p.empty()) return Usage(p, err);
  const std::string& out_path = args.outputs.out;
  BindJobOptions options;
  options.binary = KindOfFile(out_path) != FileKind::kGltfText;  // .glb, or a .fbx made from one
  const std::string usage = BindOptionTable().Apply(
      args.options, [](const std::string& key) { return BindOptionTable().Spelling(key); }, &options);
  if (!usage.empty()) return Usage(usage, err);
  const auto t_load = JobOutputs::Clock::now();
  RigSource rig;
  if (const int code = LoadBindRig(args, &rig, err); code != kExitOk) return code;
  BindJobResult result;
  Status s = RunBindJob(rig, options, &result);
  const BindSummary& summary = result.summary;
  if (args.common.verbose && !args.common.quiet) err << summary.BriefReport();
  if (!s.ok()) return Fail(s.WithPrefix(result.bound ? out_path : args.rig.empty() ? args.rest : args.rig), err);
  PrintWarnings(result.warnings, args.common, err);
  JobOutputs outputs(args.outputs, t_load);
  outputs.AddInputs({args.rig, args.skeleton, args.rest});
  std::string rig_bytes;
  s = RigFileBytes(out_path, result.gltf, rig.skinned_mesh, &rig_bytes);
  if (s.ok()) s = outputs.Add(out_path, rig_bytes);
  ReportContext context;
  context.manifest = rig.path;
  context.output = out_path;
  nlohmann::json report = BindReportJson(result, options, context);
  if (s.ok()) s = outputs.Commit(&report);
  if (!s.ok()) return Fail(s, err);
  out << "skinfit bind: " << summary.vertices << " vertices (" << summary.welded_vertices << " after welding, "
      << summary.pieces << " pieces, " << summary.unreferenced_vertices << " without triangles), " << summary.bones
      << " bones, K = " << options.bind.max_influences << "; " << summary.TotalSeconds() << " s; wrote " << out_path
      << "\n";
  return kExitOk;
}

}  // namespace skinfit
