// skinfit rom: a range-of-motion clip a DCC plays on the character
// (pipeline/rom_job.h), and the listing of its frames beside it.
#include <filesystem>
#include <map>
#include <ostream>

#include "cli/commands.h"
#include "io/bvh_writer.h"
#include "io/file_kind.h"
#include "io/rig_reader.h"

namespace skinfit {

int RunRom(const RomArgs& args, std::ostream& out, std::ostream& err) {
  const bool bvh = KindOfFile(args.out) == FileKind::kBvh;
  if (!bvh && !RigOutputProblem(args.out).empty()) {
    return Usage("--out " + args.out + ": rom writes glTF (.glb, .gltf), FBX (.fbx) or BVH (.bvh)", err);
  }
  RomJobOptions job;
  const std::string usage = RomOptionTable().Apply(
      args.options, [](const std::string& key) { return RomOptionTable().Spelling(key); }, &job);
  if (!usage.empty()) return Usage(usage, err);
  RigSource rig;
  if (const int code = ReadRigSource(args.rig, args.mesh, args.common, &rig, err); code != kExitOk) return code;
  RomJobResult result;
  job.binary = KindOfFile(args.out) != FileKind::kGltfText;
  Status s = RunRomJob(rig, job, &result);
  PrintWarnings(result.warnings, args.common, err);
  if (!s.ok()) return Fail(s, err);
  const std::string listing = std::filesystem::path(args.out).replace_extension(".json").string();
  const Skeleton& sk = rig.rig().skeleton;
  std::string bytes;
  s = bvh ? WriteBvhText(sk, result.poses, 1 / job.fps, &bytes) : RigFileBytes(args.out, result.gltf, 0, &bytes);
  if (!s.ok()) s = s.WithPrefix(args.out);
  OutputRequest request;
  request.out = args.out;
  JobOutputs outputs(request, JobOutputs::Clock::now());
  outputs.AddInput(args.rig);
  if (s.ok()) s = outputs.Add(args.out, bytes);
  if (s.ok()) s = outputs.Add(listing, result.FramesJson(sk, job, args.rig).dump(1));
  if (s.ok()) s = outputs.Commit(nullptr);
  if (!s.ok()) return Fail(s, err);
  if (!args.common.quiet) {
    std::map<std::string, int> kinds;
    for (const RomFrame& f : result.frames) ++kinds[f.kind];
    out << "skinfit rom: " << result.frames.size() << " frames (rest, " << kinds["joint"] << " single-joint, "
        << kinds["chain"] << " chain, " << kinds["around"] << " around clips) of " << result.bending.size() << " joints that bend the skin, "
        << "animation \"" << kRomClip << "\"; wrote " << args.out << ", " << listing << "\n";
  }
  return kExitOk;
}

}  // namespace skinfit
