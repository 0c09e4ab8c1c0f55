// Atomic output: a file is written under a temporary name in the destination
// folder and renamed over the destination, so a failed or killed run leaves
// either the old file or the complete new one, never a half-written file.
#ifndef SKINFIT_IO_ATOMIC_FILE_H_
#define SKINFIT_IO_ATOMIC_FILE_H_

#include <string>
#include <string_view>

#include "model/status.h"

namespace skinfit {

// Writes `contents` to `path` atomically (temporary file, fsync, rename).
// Returns kWriteFailed naming the path on any failure, and removes the
// temporary file.
Status WriteFileAtomically(const std::string& path, std::string_view contents);

}  // namespace skinfit

#endif  // SKINFIT_IO_ATOMIC_FILE_H_
