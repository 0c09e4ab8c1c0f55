// libFuzzer harness: manifest JSON through skinfit's parser.
#include <cstdint>
#include <string>

#include "io/manifest.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  skinfit::Manifest manifest;
  if (skinfit::ParseManifest(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json", &manifest).ok()) {
    (void)skinfit::ManifestToJson(manifest).dump();
  }
  return 0;
}
