// A range-of-motion clip for a rig (`skinfit rom`): poses a DCC plays on the
// character so that a deformer it cannot ship (a delta mush, a muscle
// system) can be sampled where a fit's examples say nothing, as Maya's
// bakeDeformer turns each influence itself. Three kinds of frame, after the
// rest (frame 0):
//   - "joint": each joint that bends the skin alone, about each of its local
//     axes, both ways, at 1/steps, 2/steps, ... 1 of its extent: +-angle, or
//     with `from` clips the furthest those clips turn it that way (a
//     direction they turn it less than min_degrees is left out);
//   - "chain": every joint of a chain (a run of bending joints, each the only
//     bending child of the one above: a spine, a limb below its root, a
//     finger) turned together by half its extent about each axis, both ways;
//   - "around": with `from` clips, `around` of each clip's poses at evenly
//     spaced times, every bending joint turned further by a random turn of up
//     to around_degrees (seeded): the motion to cover, and near it.
// A joint bends the skin when some vertex has part of its weight on the
// joint's subtree and part elsewhere (turning a joint whose subtree holds all
// of every vertex it moves moves them rigidly: a root, nothing to sample).
// A rig without weights: every deforming joint.
#ifndef SKINFIT_PIPELINE_ROM_JOB_H_
#define SKINFIT_PIPELINE_ROM_JOB_H_

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "io/gltf_reader.h"
#include "io/rig_reader.h"
#include "model/animation.h"
#include "model/rig.h"
#include "model/status.h"
#include "pipeline/option_table.h"

namespace skinfit {

constexpr const char* kRomClip = "rom";

struct RomJobOptions {
  double angle_degrees = 45;      // a joint's extent each way without `from` clips, (0, 180]
  std::vector<std::string> from;  // clips of the rig's file (names or indices) that give the extents
  int steps = 2;                  // frames per direction of a single-joint turn, 1 to 8
  double min_degrees = 5;         // with `from`: a direction turned less is left out, >= 0
  bool chains = true;             // the "chain" frames
  int around = 8;                 // with `from`: "around" frames per clip, 0 to 1000
  double around_degrees = 15;     // their extra turn at most, (0, 180]
  uint64_t seed = 1;              // of the "around" turns
  double fps = 24;                // frame i is keyed at i / fps, 0.001 to 1e6
  bool binary = true;             // RomJobResult::gltf as .glb (else .gltf text)

  bool IsValid(std::string* error) const;
};

// rom's options (pipeline/option_table.h): `skinfit rom`'s flags and help.
const OptionTable<RomJobOptions>& RomOptionTable();

struct RomTurn {
  int joint = -1;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  // local, unit
  double degrees = 0;
};

struct RomFrame {
  std::string kind;            // rest, joint, chain or around
  std::vector<RomTurn> turns;  // from the rest (joint, chain) or from the clip's pose (around)
  std::string clip;            // around: the clip and its time
  double clip_time = 0;
};

struct RomJobResult {
  std::vector<int> bending;      // the joints that bend the skin, in skeleton order
  std::vector<Pose> poses;       // per frame
  std::vector<RomFrame> frames;  // per frame
  Clip clip;                     // "rom": the poses keyed at i / fps
  GltfAsset asset;               // the rig with the clip, as written
  std::string gltf;              // its bytes (.glb)
  Warnings warnings;

  // The frames' listing (the JSON beside the clip): per frame its number,
  // time, kind and turns (joint names, axes, degrees).
  nlohmann::json FramesJson(const Skeleton& skeleton, const RomJobOptions& options, const std::string& rig_label) const;
};

// The range-of-motion clip of skinned mesh `skinned_mesh` of `asset`.
// The same frames of a rig without its file (no `from` clips): poses,
// frames and clip; no asset or bytes. The HTML report plays them.
Status RomPoses(const Rig& rig, const RomJobOptions& options, RomJobResult* result);

// Errors name `rig_label` (the rig's file) and the clip or option at fault.
Status RunRomJob(const RigSource& rig, const RomJobOptions& options, RomJobResult* result);

}  // namespace skinfit

#endif  // SKINFIT_PIPELINE_ROM_JOB_H_
