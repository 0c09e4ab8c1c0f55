// skinfit: fits skins from examples. See README.md and `skinfit --help`.
#include <iostream>

#include <CLI/CLI.hpp>

#include "cli/commands.h"

namespace {

void AddCommon(CLI::App* cmd, skinfit::CommonFlags* common) {
  cmd->add_flag("-q,--quiet", common->quiet, "No warnings or progress on stderr");
  cmd->add_flag("-v,--verbose", common->verbose, "More detail on stderr");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"skinfit: example-based skin fitting (LBS weights, helper bones, multi-weight enveloping)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "skinfit 0.1.0");

  skinfit::InspectArgs inspect;
  CLI::App* inspect_cmd = app.add_subcommand("inspect", "Summarize a glTF, BVH or OBJ file");
  inspect_cmd->add_option("file", inspect.file, "The file (.gltf, .glb, .bvh, .obj)")->required();
  inspect_cmd->add_flag("--json", inspect.json, "Print the summary as JSON");
  AddCommon(inspect_cmd, &inspect.common);

  skinfit::PoseArgs pose;
  CLI::App* pose_cmd = app.add_subcommand(
      "pose", "Evaluate a rig at given times (glTF: skinned world positions; BVH: joint world positions)");
  pose_cmd->add_option("--rig", pose.rig, "The rig (.gltf, .glb or .bvh)")->required();
  pose_cmd->add_option("--clip", pose.clip, "Animation name or index (glTF; default the first, 'none' for rest)");
  pose_cmd->add_option("--times", pose.times, "Comma-separated times in seconds (glTF; default the clip's key times)");
  pose_cmd->add_option("--frames", pose.frames, "Frames a:b, half-open, 0-based (BVH; default all)");
  pose_cmd->add_option("--mesh", pose.mesh, "Skinned mesh node name or index (default all)");
  pose_cmd->add_option("--deform", pose.deform, "lbs or dqs (default lbs)");
  pose_cmd->add_option("--out", pose.out, "OUT.json (reference layout) or OUT.obj (one time)")->required();
  AddCommon(pose_cmd, &pose.common);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? skinfit::kExitOk : skinfit::kExitUsage;
  }
  if (inspect_cmd->parsed()) return skinfit::RunInspect(inspect, std::cout, std::cerr);
  if (pose_cmd->parsed()) return skinfit::RunPose(pose, std::cout, std::cerr);
  return skinfit::kExitUsage;
}
