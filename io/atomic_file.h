// Atomic output: a file is written under a temporary name in the destination
// folder and renamed over the destination, so a failed or killed run leaves
// either the old file or the complete new one, never a half-written file.
//
// Temporary names are ".BASE.tmp.HOST.PID.XXXXXX" next to the destination.
// A run killed by SIGINT, SIGTERM or SIGHUP removes the file it was writing
// (once RemoveTemporaryFileOnSignals has been called); one killed by SIGKILL
// or a power cut cannot, so every write first removes the temporaries of the
// same destination left by processes of this host that no longer exist.
#ifndef SKINFIT_IO_ATOMIC_FILE_H_
#define SKINFIT_IO_ATOMIC_FILE_H_

#include <string>
#include <string_view>
#include <vector>

#include "model/status.h"

namespace skinfit {

// The outputs of one run, committed together: each is staged under its
// temporary name (written and fsynced) and only when every one is staged are
// they renamed into place, so a run that fails to write any of them changes
// none of them. What is staged and not committed is removed on destruction.
// Signals (see RemoveTemporaryFileOnSignals) remove what is staged.
class OutputSet {
 public:
  OutputSet() = default;
  OutputSet(const OutputSet&) = delete;
  OutputSet& operator=(const OutputSet&) = delete;
  ~OutputSet();

  // Marks a file this run reads: Add refuses to write over it (kBadInput
  // naming both; compared by device and inode, so through symbolic and hard
  // links too). Missing inputs are ignored.
  void AddInput(const std::string& path);
  void AddInputs(const std::vector<std::string>& paths) {
    for (const std::string& p : paths) AddInput(p);
  }

  // Stages `contents` for `path`; kWriteFailed naming the path on failure,
  // kBadInput when `path` is an input of this run.
  Status Add(const std::string& path, std::string_view contents);
  // Renames everything staged into place, in the order added.
  Status Commit();

 private:
  struct Staged {
    std::string tmp, path;
    int slot;  // in the signal handler's table, or -1
  };
  std::vector<Staged> staged_;
  std::vector<std::pair<std::string, std::pair<unsigned long, unsigned long>>> inputs_;  // path, (device, inode)
};

// Writes `contents` to `path` atomically (temporary file, fsync, rename).
// Returns kWriteFailed naming the path on any failure, and removes the
// temporary file.
Status WriteFileAtomically(const std::string& path, std::string_view contents);

// The mkstemp / mkdtemp template of this process's temporary for `path` (a
// file or a folder): ".BASE.tmp.HOST.PID.XXXXXX" in path's folder.
std::string TemporaryTemplate(const std::string& path);

// Creates this process's temporary folder for `path` (a folder built under
// it and renamed into place when complete), with the usual permissions,
// after removing stale temporaries of `path`.
Status MakeTemporaryFolder(const std::string& path, std::string* folder);

// Removes the temporaries of `path` (files or folders) that processes of this
// host which have since died left behind. Returns how many were removed.
int RemoveStaleTemporaries(const std::string& path);

// Installs handlers for SIGINT, SIGTERM and SIGHUP that remove the temporary
// files being written or staged, then let the signal end the process as it
// would have.
void RemoveTemporaryFileOnSignals();

}  // namespace skinfit

#endif  // SKINFIT_IO_ATOMIC_FILE_H_
