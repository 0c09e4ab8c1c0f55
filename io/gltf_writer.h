// glTF 2.0 writing: an asset read by ReadGltf, with its rigs as they are now.
#ifndef SKINFIT_IO_GLTF_WRITER_H_
#define SKINFIT_IO_GLTF_WRITER_H_

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "io/gltf_reader.h"
#include "model/animation.h"
#include "model/status.h"

namespace skinfit {

// How WEIGHTS_n are stored. The quantized forms are normalized unsigned
// integers whose per-vertex sum is exactly the maximum value (weights sum
// exactly to one, as glTF asks).
enum class WeightsFormat { kFloat, kUnsignedShort, kUnsignedByte };

// "float", "u16", "u8" and back; ParseWeightsFormat is false for anything else.
const char* WeightsFormatName(WeightsFormat format);
bool ParseWeightsFormat(const std::string& name, WeightsFormat* format);

struct GltfWriteOptions {
  WeightsFormat weights_format = WeightsFormat::kFloat;
  // Written as asset.generator.
  std::string generator = "skinfit";
  // Written as asset.extras.skinfit when not null (a JSON object).
  nlohmann::json extras;
};

// Writes `asset` to `path` (.glb: binary; anything else: .gltf with the buffer
// embedded), atomically. For every skinned mesh, the rig's skeleton (rest
// transforms, inverse bind matrices, joints added after reading as new nodes),
// mesh positions and normals (when changed) and skin weights (JOINTS_0 and
// WEIGHTS_0, plus _1 for K > 4) replace the source's; everything else
// (materials, textures, images, animations, other nodes, extras) is carried
// over. All binary data is repacked into one buffer, unused accessors dropped.
Status WriteGltf(const GltfAsset& asset, const std::string& path, const GltfWriteOptions& options, Warnings* warnings);

// The same, into memory.
Status WriteGltfToString(const GltfAsset& asset, bool binary, const GltfWriteOptions& options, std::string* out,
                         Warnings* warnings);

// A glTF asset made from a rig that did not come from glTF (a BVH skeleton
// with an OBJ mesh): one node per joint (names, rest TRS, hierarchy), one mesh
// with a primitive per mesh part, one skin of the deforming joints, and an
// animation per clip (linear channels on the rig's joints). Write it with
// WriteGltf. Fails if a triangle spans two parts or a clip is invalid.
Status MakeGltfAsset(const Rig& rig, GltfAsset* asset, const std::vector<Clip>& clips = {});

// Appends `clip` (linear channels on the joints of skinned mesh
// `skinned_mesh`) to the asset as a new animation, written by WriteGltf like
// the file's own (helpers baked into it).
Status AddClip(const Clip& clip, int skinned_mesh, GltfAsset* asset);

// Quantizes k weights that sum to 1 into integers in [0, max_value] that sum
// exactly to max_value (largest remainder; ties go to the earlier slot).
void QuantizeWeights(const double* weights, int k, uint32_t max_value, uint32_t* out);

}  // namespace skinfit

#endif  // SKINFIT_IO_GLTF_WRITER_H_
