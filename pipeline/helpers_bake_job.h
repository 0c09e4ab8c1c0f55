// `skinfit helpers-bake`: a fitted rig's helper bones keyed on an animation
// the fit never saw, for engines and DCCs that play keys but not skinfit's
// helper functions.
//
// The animation's clips (a glTF or FBX rig's, joints matched by name) or a
// BVH's frames become clips of the fitted rig; the written file keys every
// helper at each key time of the joints that drive it, the value skinfit's
// evaluator gives (Rig::CompletePose), as the fit's own output does for the
// clips its input carried.
#ifndef SKINFIT_PIPELINE_HELPERS_BAKE_JOB_H_
#define SKINFIT_PIPELINE_HELPERS_BAKE_JOB_H_

#include <string>
#include <vector>

#include "io/bvh_reader.h"
#include "io/rig_reader.h"
#include "io/gltf_reader.h"
#include "model/animation.h"
#include "model/rig.h"
#include "model/status.h"

namespace skinfit {

struct HelpersBakeResult {
  std::vector<Clip> clips;                // on the fitted rig's joints, without the helpers' channels
  std::vector<std::string> unmatched;     // the animation's animated joints the rig does not have
  int matched_joints = 0;                 // the fitted rig's joints the animation moves
  GltfAsset asset;                        // the rig with the clips, as written
  std::string gltf;                       // its bytes (.glb, or .gltf text when not binary)
  Warnings warnings;
};

// The clips of `anim` (its skinned mesh's) or, when `bvh` is given (read
// from `bvh_path`), its frames as one clip named `bvh_clip` (frame i at
// i * frame_time), on
// `fitted`'s joints by name, written with `fitted` (its skeleton, mesh,
// weights and helpers; a new glTF: the fitted file's materials and clips are
// not carried). Channels of joints the rig does not have are dropped (listed
// in unmatched), those of its helper joints too (the helpers are baked);
// `clip_names`, when not empty, picks clips by name. BadInput, naming the
// file: a rig without helpers, no clip, a clip name it does not have, no
// animated joint in common.
Status RunHelpersBakeJob(const RigSource& fitted, const RigSource* anim, const Bvh* bvh, const std::string& bvh_path,
                         const std::string& bvh_clip, const std::vector<std::string>& clip_names, bool binary,
                         HelpersBakeResult* result);

}  // namespace skinfit

#endif  // SKINFIT_PIPELINE_HELPERS_BAKE_JOB_H_
