// skinfit helpers-bake: a fitted rig's helpers keyed on an animation the fit
// never saw (pipeline/helpers_bake_job.h).
#include <filesystem>
#include <ostream>

#include "cli/commands.h"
#include "io/bvh_reader.h"
#include "io/file_kind.h"
#include "pipeline/helpers_bake_job.h"

namespace skinfit {

int RunHelpersBake(const HelpersBakeArgs& args, std::ostream& out, std::ostream& err) {
  if (!RigOutputProblem(args.out).empty()) return Usage(RigOutputProblem(args.out), err);
  RigSource rig;
  if (const int code = ReadRigSource(args.rig, args.mesh, args.common, &rig, err); code != kExitOk) return code;
  const bool bvh_anim = KindOfFile(args.anim) == FileKind::kBvh;
  RigSource anim;
  Bvh bvh;
  if (bvh_anim) {
    Warnings warnings;
    Status s = ReadBvh(args.anim, &bvh, &warnings);
    PrintWarnings(warnings, args.common, err);
    if (!s.ok()) return Fail(s, err);
  } else if (const int code = ReadRigSource(args.anim, args.anim_mesh, args.common, &anim, err); code != kExitOk) {
    return code;
  }
  HelpersBakeResult result;
  const std::string bvh_clip = std::filesystem::path(args.anim).stem().string();
  Status s = RunHelpersBakeJob(rig, bvh_anim ? nullptr : &anim, bvh_anim ? &bvh : nullptr, args.anim, bvh_clip, args.clips,
                               KindOfFile(args.out) != FileKind::kGltfText, &result);
  PrintWarnings(result.warnings, args.common, err);
  if (!s.ok()) return Fail(s, err);
  std::string bytes;
  s = RigFileBytes(args.out, result.gltf, 0, &bytes);
  OutputRequest request;
  request.out = args.out;
  JobOutputs outputs(request, JobOutputs::Clock::now());
  outputs.AddInput(args.rig);
  outputs.AddInput(args.anim);
  if (s.ok()) s = outputs.Add(args.out, bytes);
  if (s.ok()) s = outputs.Commit(nullptr);
  if (!s.ok()) return Fail(s, err);
  if (!args.common.quiet) {
    out << "skinfit helpers-bake: " << result.clips.size() << " animation(s) on " << result.matched_joints
        << " joints, " << rig.rig().helpers.size() << " helpers keyed; wrote " << args.out << "\n";
  }
  return kExitOk;
}

}  // namespace skinfit
