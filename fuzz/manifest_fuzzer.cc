// libFuzzer harness: manifest and sequence JSON through skinfit's parsers
// (the same bytes as both: they share their example, holdout and target
// rules).
#include <cstdint>
#include <string>

#include "io/manifest.h"
#include "io/sequence.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  skinfit::Manifest manifest;
  if (skinfit::ParseManifest(text, "fuzz.json", &manifest).ok()) {
    (void)skinfit::ManifestToJson(manifest).dump();
  }
  skinfit::SequenceFile sequence;
  if (skinfit::ParseSequence(text, "fuzz.json", &sequence).ok()) {
    (void)skinfit::ManifestInputFiles(sequence.frames);
  }
  return 0;
}
