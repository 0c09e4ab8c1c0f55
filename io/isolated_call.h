// Running a third-party parser on untrusted bytes in a child process, so that
// whatever it does (crash, abort, allocate without bound, loop) becomes a
// clear error instead of taking skinfit down. Used for assimp
// (io/assimp_reader.h), which is not ours to fix.
#ifndef SKINFIT_IO_ISOLATED_CALL_H_
#define SKINFIT_IO_ISOLATED_CALL_H_

#include <functional>
#include <string>
#include <vector>

#include "model/status.h"

namespace skinfit {

struct IsolationLimits {
  // Largest resident memory of the child, bytes; it is stopped beyond it.
  long long memory_bytes = 0;
  // Largest CPU time of the child, seconds.
  double cpu_seconds = 0;
};

// Runs work(&bytes) in a forked child (only the calling thread is copied;
// work must not rely on other threads or on locks they hold, and no other
// thread of this process may be running when it is called: a lock it holds
// at the fork, the allocator's under AddressSanitizer, stays held in the
// child, which then waits for ever) and returns its
// Status and bytes. A child that crashes, exceeds a limit or exits without
// answering gives BadInput naming `what` and the cause; one stopped by the
// stop request (ScopedIsolatedCallStop) or by SIGTERM, SIGINT or SIGHUP (a
// scheduler stopping the task's process group) gives Cancelled. The child
// dies with this process. Where fork is not available the work runs in this
// process.
Status RunIsolated(const std::function<Status(std::string* bytes)>& work, const IsolationLimits& limits,
                   const std::string& what, std::string* bytes);

// A stop request RunIsolated checks while its child runs (every 20 ms):
// when it returns true the child is killed and RunIsolated returns
// Cancelled. `skinfit batch` sets one for each job (its --max-seconds and
// SIGTERM) for as long as the object lives; none by default. Set it while no
// isolated call runs (it is one per process).
class ScopedIsolatedCallStop {
 public:
  explicit ScopedIsolatedCallStop(std::function<bool()> stop);
  ~ScopedIsolatedCallStop();
  ScopedIsolatedCallStop(const ScopedIsolatedCallStop&) = delete;
  ScopedIsolatedCallStop& operator=(const ScopedIsolatedCallStop&) = delete;

 private:
  std::function<bool()> previous_;
};

// Several strings as one (length-prefixed), for a child's answer, and back.
std::string PackStrings(const std::vector<std::string>& parts);
bool UnpackStrings(const std::string& packed, std::vector<std::string>* parts);

}  // namespace skinfit

#endif  // SKINFIT_IO_ISOLATED_CALL_H_
