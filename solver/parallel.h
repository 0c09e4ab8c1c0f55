// A deterministic parallel loop: items are independent, so the result does
// not depend on how they are split between threads.
#ifndef SKINFIT_SOLVER_PARALLEL_H_
#define SKINFIT_SOLVER_PARALLEL_H_

#include <functional>

namespace skinfit {

// Calls fn(begin, end) on consecutive chunks of [0, count) of `chunk` items,
// on `threads` threads (the calling thread is one of them; 0 = hardware
// concurrency). `progress` (if given) is called on the calling thread with 0
// before any work and with the fraction done after each chunk the calling
// thread finishes; returning false stops the loop (remaining chunks are
// skipped). Returns false if stopped.
bool ParallelFor(int count, int chunk, int threads, const std::function<void(int, int)>& fn,
                 const std::function<bool(double)>& progress = nullptr);

// The number of threads `threads` means (0 = hardware concurrency, >= 1).
int ResolveThreads(int threads);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_PARALLEL_H_
