#include "solver/parallel.h"

#include <algorithm>
#include <atomic>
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
  auto work = [&](bool main) {
    while (!stop.load(std::memory_order_relaxed)) {
      const int c = next.fetch_add(1);
      if (c >= chunks) break;
      fn(c * chunk, std::min(count, (c + 1) * chunk));
      const int finished = done.fetch_add(1) + 1;
      if (main && progress && !progress(static_cast<double>(finished) / chunks)) stop = true;
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < workers; ++t) pool.emplace_back(work, false);
  work(true);
  for (std::thread& t : pool) t.join();
  return !stop.load();
}

}  // namespace skinfit
