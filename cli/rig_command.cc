// skinfit rig: a template skeleton embedded into a closed mesh, then bound.
#include <ostream>

#include "cli/commands.h"
#include "io/file_kind.h"
#include "pipeline/rig_job.h"

namespace skinfit {

int RunRig(const RigArgs& args, std::ostream& out, std::ostream& err) {
  if (args.mesh_file.empty()) return Usage("give the MESH to rig (OBJ, glTF, FBX or Collada)", err);
  if (args.template_spec.empty()) return Usage("give --template biped, quadruped or TEMPLATE.glb", err);
  if (const std::string p = args.outputs.Problem(); !p.empty()) return Usage(p, err);
  const std::string& out_path = args.outputs.out;
  RigJobOptions options;
  options.bind.binary = KindOfFile(out_path) != FileKind::kGltfText;
  const std::string usage = RigOptionTable().Apply(
      args.options, [](const std::string& key) { return RigOptionTable().Spelling(key); }, &options);
  if (!usage.empty()) return Usage(usage, err);
  const auto t_load = JobOutputs::Clock::now();
  Warnings warnings;
  RigTemplate tmpl;
  Status s = ResolveTemplate(args.template_spec, options, args.common.Uris(), &tmpl, &warnings);
  Mesh mesh;
  if (s.ok()) s = ReadRigMesh(args.mesh_file, args.mesh, args.common.Uris(), &mesh, &warnings);
  PrintWarnings(warnings, args.common, err);
  if (!s.ok()) return Fail(s, err);
  RigJobResult result;
  s = RunRigJob(mesh, tmpl, options, tmpl.name, &result);
  if (args.common.verbose && !args.common.quiet) err << result.embed.BriefReport() << result.bind.summary.BriefReport();
  if (!s.ok()) return Fail(s.WithPrefix(result.bind.bound ? out_path : args.mesh_file), err);
  PrintWarnings(result.bind.warnings, args.common, err);
  JobOutputs outputs(args.outputs, t_load);
  outputs.AddInputs({args.mesh_file});
  std::string bytes;
  s = RigFileBytes(out_path, result.bind.gltf, 0, &bytes);
  if (s.ok()) s = outputs.Add(out_path, bytes);
  ReportContext context;
  context.manifest = args.mesh_file;
  context.output = out_path;
  nlohmann::json report = RigReportJson(result, options, context, args.template_spec);
  if (s.ok()) s = outputs.Commit(&report);
  if (!s.ok()) return Fail(s, err);
  const EmbedSummary& e = result.embed;
  out << "skinfit rig: " << e.topology.welded_vertices << " welded vertices, closed, one piece; " << tmpl.name << " ("
      << e.joints << " joints, " << e.mirror_pairs << " mirror pairs) embedded in frame up " << e.up << " front "
      << e.front << "; K = " << options.bind.bind.max_influences << "; "
      << e.TotalSeconds() + result.bind.summary.TotalSeconds() << " s; wrote " << out_path << "\n";
  return kExitOk;
}

}  // namespace skinfit
