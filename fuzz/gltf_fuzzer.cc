// libFuzzer harness: glTF / GLB bytes through skinfit's reader (tinygltf and
// everything skinfit derives from it), then posing and writing what was read.
#include <cstdint>
#include <string>

#include "fuzz/exercise.h"
#include "io/gltf_reader.h"
#include "io/gltf_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  skinfit::GltfAsset asset;
  skinfit::Warnings warnings;
  // No base folder: external buffers and images cannot be read.
  if (!skinfit::ParseGltf(std::string(reinterpret_cast<const char*>(data), size), "fuzz.glb", "/nonexistent", &asset,
                          &warnings)
           .ok()) {
    return 0;
  }
  skinfit::PoseEveryClip(asset);
  // Read as a target too (every mesh node, world transforms, positions), and
  // each skinned mesh's first morph target.
  skinfit::GltfTarget target;
  (void)skinfit::GltfTargetFromAsset(asset, "fuzz.glb", skinfit::GltfTargetQuery(), &target);
  for (const skinfit::GltfSkinnedMesh& sm : asset.skinned_meshes) {
    skinfit::GltfTargetQuery query;
    query.wanted = sm.rig.name;
    (void)skinfit::GltfTargetFromAsset(asset, "fuzz.glb", query, &target);
    query.morph = "0";
    (void)skinfit::GltfTargetFromAsset(asset, "fuzz.glb", query, &target);
  }
  skinfit::WriteAsGlb(asset, &warnings);
  return 0;
}
