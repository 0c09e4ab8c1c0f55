#include "solver/parallel.h"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <system_error>
#include <thread>
#include <vector>

namespace skinfit {

int ResolveThreads(int threads) {
  if (threads > 0) return threads;
  const unsigned hw = std::thread::hardware_concurrency();
  return hw > 0 ? static_cast<int>(hw) : 1;
}

bool ParallelFor(int count, int chunk, int threads, const std::function<void(int, int)>& fn,
                 const std::function<bool(double)>& progress) {
  if (count <= 0) return true;
  if (progress && !progress(0.0)) return false;
  chunk = std::max(1, chunk);
  const int chunks = (count + chunk - 1) / chunk;
  const int workers = std::min(ResolveThreads(threads), chunks);
  std::atomic<int> next{0}, done{0};
  std::atomic<bool> stop{false};
  // An exception in any worker (std::bad_alloc above all) stops the others
  // and is rethrown here, in the caller's thread, once all have joined: it
  // must not end the process from a worker thread.
  std::exception_ptr failure;
  std::mutex failure_mutex;
  auto work = [&](bool main) {
    try {
      while (!stop.load(std::memory_order_relaxed)) {
        const int c = next.fetch_add(1);
        if (c >= chunks) break;
        fn(c * chunk, std::min(count, (c + 1) * chunk));
        const int finished = done.fetch_add(1) + 1;
        if (main && progress && !progress(static_cast<double>(finished) / chunks)) stop = true;
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(failure_mutex);
      if (!failure) failure = std::current_exception();
      stop = true;
    }
  };
  std::vector<std::thread> pool;
  try {
    for (int t = 1; t < workers; ++t) pool.emplace_back(work, false);
  } catch (const std::system_error&) {
    // No more threads to be had: the ones started and this one do the work.
  }
  work(true);
  for (std::thread& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
  return !stop.load();
}

}  // namespace skinfit
