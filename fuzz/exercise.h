// What the harnesses do with an asset that read: pose every skinned mesh at
// the middle of each clip and write the asset as a GLB, so that what the
// readers let through is used as the commands use it.
#ifndef SKINFIT_FUZZ_EXERCISE_H_
#define SKINFIT_FUZZ_EXERCISE_H_

#include <string>

#include "io/gltf_reader.h"
#include "io/gltf_writer.h"
#include "model/animation.h"
#include "model/lbs.h"

namespace skinfit {

inline void PoseEveryClip(const GltfAsset& asset) {
  for (const GltfSkinnedMesh& sm : asset.skinned_meshes) {
    for (const Clip& clip : sm.clips) {
      const Pose pose = PoseAt(sm.rig.skeleton, clip, 0.5 * clip.EndTime());
      Eigen::Matrix3Xd out;
      SkinLbs(SkinningMatrices(sm.rig.skeleton, pose), sm.rig.weights, sm.rig.mesh.positions, &out);
    }
  }
}

inline void WriteAsGlb(const GltfAsset& asset, Warnings* warnings) {
  std::string bytes;
  (void)WriteGltfToString(asset, true, GltfWriteOptions(), &bytes, warnings);
}

}  // namespace skinfit

#endif  // SKINFIT_FUZZ_EXERCISE_H_
