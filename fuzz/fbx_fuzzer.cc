// libFuzzer harness: FBX and Collada bytes through assimp and skinfit's
// conversion (io/assimp_reader.h), then the glTF reader the converted scene goes
// through, posing and writing what was read. Bytes that start with '<' are
// read as Collada, the rest as FBX (binary or ASCII). assimp is Debian's build,
// not instrumented; what it does wrong in the child (crash, unbounded memory)
// must come back as an error, and what succeeds there is read again in this
// process, where the sanitizers watch skinfit's own conversion.
#include <cstdint>
#include <string>

#include "fuzz/exercise.h"
#include "io/assimp_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  const bool collada = size > 0 && data[0] == '<';
  const std::string path = collada ? "/nonexistent/fuzz.dae" : "/nonexistent/fuzz.fbx";
  skinfit::GltfAsset asset;
  skinfit::Warnings warnings;
  // As skinfit reads it: assimp in a child process, within its limits.
  std::string bytes = input;
  if (!skinfit::ParseAssimp(&bytes, path, !collada, &asset, &warnings, true).ok()) return 0;
  // The child managed it: again in this process, where the sanitizers see
  // the conversion, then the reader, posing and writing of what it made.
  bytes = input;
  asset = skinfit::GltfAsset();
  if (!skinfit::ParseAssimp(&bytes, path, !collada, &asset, &warnings, false).ok()) __builtin_trap();
  skinfit::PoseEveryClip(asset);
  skinfit::WriteAsGlb(asset, &warnings);
  return 0;
}
