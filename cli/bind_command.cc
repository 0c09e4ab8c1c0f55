// skinfit bind: initial weights from the skeleton and the rest mesh alone.
#include <ostream>

#include "cli/commands.h"
#include "io/atomic_file.h"
#include "io/bvh_reader.h"
#include "io/file_kind.h"
#include "io/fbx_reader.h"
#include "io/gltf_reader.h"
#include "io/gltf_writer.h"
#include "io/rig_reader.h"
#include "pipeline/bind_job.h"

namespace skinfit {

namespace {

// The rig to bind and the asset that will hold it: the glTF's skinned mesh,
// or a new asset for a BVH skeleton with an OBJ rest mesh.
int LoadBindRig(const BindArgs& args, GltfAsset* asset, int* skinned_mesh, Rig* rig, std::ostream& err) {
  if (!args.rig.empty()) {
    const int code = ReadRigMesh(args.rig, args.mesh, args.common, asset, skinned_mesh, err);
    if (code == kExitOk) *rig = asset->skinned_meshes[*skinned_mesh].rig;
    return code;
  }
  Warnings warnings;
  Status s;
  Bvh bvh;
  s = ReadBvhObjRig(args.skeleton, args.rest, rig, &bvh, &warnings);
  PrintWarnings(warnings, args.common, err);
  if (!s.ok()) return Fail(s, err);
  *skinned_mesh = 0;
  return kExitOk;
}

}  // namespace

int RunBind(const BindArgs& args, std::ostream& out, std::ostream& err) {
  if (args.rig.empty() == (args.skeleton.empty() || args.rest.empty())) {
    return Usage("give --rig RIG.glb, or --skeleton X.bvh with --rest REST.obj", err);
  }
  if (!args.rig.empty() && (!args.skeleton.empty() || !args.rest.empty())) {
    return Usage("--rig goes without --skeleton and --rest", err);
  }
  if (!RigOutputProblem(args.out).empty()) return Usage(RigOutputProblem(args.out), err);
  if (!args.report.empty() && KindOfFile(args.report) != FileKind::kJson)
    return Usage("--report must end in .json", err);
  BindJobOptions options;
  if (!ParseWeightsFormat(args.weights_format, &options.write.weights_format)) {
    return Usage("--weights-format must be float, u16 or u8", err);
  }
  options.bind.max_influences = args.max_influences;
  options.bind.heat = args.heat;
  options.binary = KindOfFile(args.out) != FileKind::kGltfText;  // .glb, or a .fbx made from one
  std::string error;
  if (!options.IsValid(&error)) return Usage(error, err);
  GltfAsset asset;
  int smi = -1;
  Rig rig;
  if (const int code = LoadBindRig(args, &asset, &smi, &rig, err); code != kExitOk) return code;
  BindJobResult result;
  Status s = RunBindJob(rig, args.rig.empty() ? nullptr : &asset, smi, options, &result);
  const BindSummary& summary = result.summary;
  if (args.common.verbose && !args.common.quiet) err << summary.BriefReport();
  if (!s.ok()) return Fail(s.WithPrefix(result.bound ? args.out : args.rig.empty() ? args.rest : args.rig), err);
  PrintWarnings(result.warnings, args.common, err);
  OutputSet outputs;
  outputs.AddInputs({args.rig, args.skeleton, args.rest});
  std::string rig_bytes;
  s = RigFileBytes(args.out, result.gltf, args.rig.empty() ? 0 : smi, &rig_bytes);
  if (s.ok()) s = outputs.Add(args.out, rig_bytes);
  if (s.ok() && !args.report.empty()) {
    const std::string rig_label = args.rig.empty() ? args.skeleton + " + " + args.rest : args.rig;
    s = outputs.Add(args.report, BindReportJson(result, options, rig_label, args.out).dump(2));
  }
  if (s.ok()) s = outputs.Commit();
  if (!s.ok()) return Fail(s, err);
  out << "skinfit bind: " << summary.vertices << " vertices (" << summary.welded_vertices << " after welding, "
      << summary.pieces << " pieces, " << summary.unreferenced_vertices << " without triangles), " << summary.bones
      << " bones, K = " << options.bind.max_influences << "; " << summary.TotalSeconds() << " s; wrote " << args.out
      << "\n";
  return kExitOk;
}

}  // namespace skinfit
