// skinfit bind: initial weights from the skeleton and the rest mesh alone.
#include <ostream>

#include "cli/commands.h"
#include "io/atomic_file.h"
#include "io/bvh_reader.h"
#include "io/file_kind.h"
#include "io/gltf_reader.h"
#include "io/gltf_writer.h"
#include "io/rig_reader.h"
#include "solver/bind.h"

namespace skinfit {

namespace {

// The rig to bind and the asset that will hold it: the glTF's skinned mesh,
// or a new asset for a BVH skeleton with an OBJ rest mesh.
int LoadBindRig(const BindArgs& args, GltfAsset* asset, int* skinned_mesh, Rig* rig, std::ostream& err) {
  Warnings warnings;
  Status s;
  if (!args.rig.empty()) {
    s = ReadGltf(args.rig, asset, &warnings, args.common.Uris());
    PrintWarnings(warnings, args.common, err);
    if (!s.ok()) return Fail(s, err);
    int code = kExitOk;
    *skinned_mesh = ChooseSkinnedMesh(args.rig, args.mesh, *asset, &code, err);
    if (*skinned_mesh < 0) return code;
    *rig = asset->skinned_meshes[*skinned_mesh].rig;
    return kExitOk;
  }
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
  if (!IsGltfFile(args.out)) return Usage("--out must end in .glb or .gltf", err);
  if (!args.report.empty() && KindOfFile(args.report) != FileKind::kJson)
    return Usage("--report must end in .json", err);
  GltfWriteOptions write;
  if (!ParseWeightsFormat(args.weights_format, &write.weights_format)) {
    return Usage("--weights-format must be float, u16 or u8", err);
  }
  BindOptions options;
  options.max_influences = args.max_influences;
  options.heat = args.heat;
  std::string error;
  if (!options.IsValid(&error)) return Usage(error, err);
  GltfAsset asset;
  int smi = -1;
  Rig rig;
  if (const int code = LoadBindRig(args, &asset, &smi, &rig, err); code != kExitOk) return code;
  BindSummary summary;
  Status s = BindWeights(rig, options, &rig.weights, &summary);
  if (args.common.verbose && !args.common.quiet) err << summary.BriefReport();
  if (!s.ok()) return Fail(s.WithPrefix(args.rig.empty() ? args.rest : args.rig), err);
  if (args.rig.empty()) {
    s = MakeGltfAsset(rig, &asset);
    if (!s.ok()) return Fail(s, err);
  } else {
    asset.skinned_meshes[smi].rig.weights = rig.weights;
  }
  std::string bytes;
  Warnings write_warnings;
  s = WriteGltfToString(asset, KindOfFile(args.out) == FileKind::kGltfBinary, write, &bytes, &write_warnings);
  if (!s.ok()) return Fail(s.WithPrefix(args.out), err);
  PrintWarnings(write_warnings, args.common, err);
  OutputSet outputs;
  outputs.AddInputs({args.rig, args.skeleton, args.rest});
  s = outputs.Add(args.out, bytes);
  if (s.ok() && !args.report.empty()) {
    const nlohmann::json report = {{"skinfit_report", 1},
                                   {"command", "bind"},
                                   {"rig", args.rig.empty() ? args.skeleton + " + " + args.rest : args.rig},
                                   {"output", args.out},
                                   {"method", "heat diffusion (bone heat) over the welded mesh"},
                                   {"options", {{"max_influences", options.max_influences}, {"heat", options.heat}}},
                                   {"summary",
                                    {{"termination", TerminationName(summary.termination)},
                                     {"vertices", summary.vertices},
                                     {"welded_vertices", summary.welded_vertices},
                                     {"pieces", summary.pieces},
                                     {"unreferenced_vertices", summary.unreferenced_vertices},
                                     {"bones", summary.bones}}},
                                   {"timings_seconds", {{"bind", summary.TotalSeconds()}}},
                                   {"warnings", write_warnings}};
    s = outputs.Add(args.report, report.dump(2));
  }
  if (s.ok()) s = outputs.Commit();
  if (!s.ok()) return Fail(s, err);
  out << "skinfit bind: " << summary.vertices << " vertices (" << summary.welded_vertices << " after welding, "
      << summary.pieces << " pieces, " << summary.unreferenced_vertices << " without triangles), " << summary.bones
      << " bones, K = " << options.max_influences << "; " << summary.TotalSeconds() << " s; wrote " << args.out << "\n";
  return kExitOk;
}

}  // namespace skinfit
