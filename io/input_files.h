// Reading input files: whole files and headers, regular files only, each
// within its kind's size limit (process-wide, set by `--max-input-mb`), and
// the folder a file's references are looked up in.
#ifndef SKINFIT_IO_INPUT_FILES_H_
#define SKINFIT_IO_INPUT_FILES_H_

#include <cstdint>
#include <string>

#include "model/status.h"

namespace skinfit {

// The largest input file read (process-wide; `--max-input-mb` sets it):
// text inputs (OBJ, BVH, manifests, job lists, .gltf) and binary ones
// (.glb, .npy). A file over its limit is refused before it is read, with
// its size, the limit and the flag that raises it.
struct InputLimits {
  uint64_t text_bytes = uint64_t(512) << 20;    // 512 MiB
  uint64_t binary_bytes = uint64_t(4096) << 20;  // 4 GiB (no glTF is larger)
};
void SetInputLimits(const InputLimits& limits);
InputLimits GetInputLimits();

enum class InputKind { kText, kBinary };

// Reads a whole file (a regular file within its kind's limit). The error
// names the file.
Status ReadFileToString(const std::string& path, std::string* contents, InputKind kind = InputKind::kText);

// The folder of `path` ("." for a bare file name, "/" for a file in the
// root): where the files it references are looked up.
std::string FolderOf(const std::string& path);

// Reads at most `count` bytes from the start of a regular file within the
// binary limit (a header to check before reading the rest), and its size.
Status ReadFilePrefix(const std::string& path, size_t count, std::string* prefix, uint64_t* file_size);

// Ok unless `path` exists and is not a regular file: inputs are read from
// regular files only, since a folder reads as nothing and a FIFO or a device
// (/dev/zero) could block or never end. A missing path is left to the opener.
Status RequireRegularFile(const std::string& path);

}  // namespace skinfit

#endif  // SKINFIT_IO_INPUT_FILES_H_
