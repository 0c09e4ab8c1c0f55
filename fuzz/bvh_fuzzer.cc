// libFuzzer harness: BVH text through skinfit's reader, then every frame posed.
#include <cstdint>
#include <string>

#include "io/bvh_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  skinfit::Bvh bvh;
  skinfit::Warnings warnings;
  if (!skinfit::ParseBvh(std::string(reinterpret_cast<const char*>(data), size), "fuzz.bvh", &bvh, &warnings).ok()) {
    return 0;
  }
  std::vector<Eigen::Affine3d> global;
  for (int f = 0; f < bvh.frame_count && f < 8; ++f) {
    skinfit::ComputeGlobalTransforms(bvh.skeleton, bvh.FramePose(f), &global);
  }
  return 0;
}
