#include "solver/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <new>
#include <stdexcept>

namespace skinfit {
namespace {

// An exception in a worker thread (an allocation that fails) reaches the
// caller once every worker has stopped, instead of ending the process.
TEST(ParallelForTest, AWorkersExceptionIsRethrownInTheCaller) {
  for (int threads : {1, 2, 4}) {
    std::atomic<int> ran{0};
    EXPECT_THROW(ParallelFor(100, 1, threads,
                             [&](int i0, int) {
                               ++ran;
                               if (i0 == 37) throw std::bad_alloc();
                             }),
                 std::bad_alloc)
        << threads;
    EXPECT_GE(ran.load(), 1);
    EXPECT_LE(ran.load(), 100);
  }
  EXPECT_THROW(ParallelFor(8, 1, 2, [](int, int) { throw std::runtime_error("x"); }), std::runtime_error);
  // And the usual run still covers every index once.
  std::atomic<int> sum{0};
  EXPECT_TRUE(ParallelFor(1000, 7, 3, [&](int i0, int i1) {
    for (int i = i0; i < i1; ++i) sum += i;
  }));
  EXPECT_EQ(sum.load(), 999 * 1000 / 2);
}

}  // namespace
}  // namespace skinfit
