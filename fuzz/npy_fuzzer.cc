// libFuzzer harness: .npy bytes through skinfit's reader (header, shape,
// size) and every target it then extracts.
#include <cstdint>
#include <string>

#include "io/npy.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  skinfit::NpyArray array;
  if (!skinfit::ParseNpy(std::string(reinterpret_cast<const char*>(data), size), "fuzz.npy", &array).ok()) return 0;
  Eigen::Matrix3Xd positions;
  for (long long i = 0; i < array.targets() && i < 64; ++i) (void)skinfit::NpyTarget(array, "fuzz.npy", i, &positions);
  (void)skinfit::NpyTarget(array, "fuzz.npy", array.targets(), &positions);  // out of range: refused
  return 0;
}
