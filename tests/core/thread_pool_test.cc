#include "suite/core/thread_pool.h"

#include <gtest/gtest.h>

#include <atomic>
#include <numeric>
#include <vector>

#include "suite/core/error.h"

namespace afb {
namespace {

TEST(ThreadPoolTest, ParallelForVisitsEveryIndexOnce) {
  ThreadPool pool(2);
  std::vector<int> hits(1000, 0);
  pool.ParallelFor(0, hits.size(), [&](size_t i) { hits[i] += 1; });
  for (int h : hits) EXPECT_EQ(h, 1);
}

TEST(ThreadPoolTest, SubmitReturnsValues) {
  ThreadPool pool(2);
  auto a = pool.Submit([] { return 20; });
  auto b = pool.Submit([] { return 22; });
  EXPECT_EQ(a.get() + b.get(), 42);
}

TEST(ThreadPoolTest, ExceptionsReachTheCaller) {
  ThreadPool pool(2);
  EXPECT_THROW(pool.ParallelFor(0, 10,
                                [](size_t i) {
                                  if (i == 7) Fail("bad index {}", i);
                                }),
               Error);
  // The pool still works afterwards.
  std::atomic<int> sum{0};
  pool.ParallelFor(0, 10, [&](size_t i) { sum += static_cast<int>(i); });
  EXPECT_EQ(sum.load(), 45);
}

TEST(ThreadPoolTest, EmptyRangeIsANoOp) {
  ThreadPool pool(1);
  bool called = false;
  pool.ParallelFor(5, 5, [&](size_t) { called = true; });
  EXPECT_FALSE(called);
}

}  // namespace
}  // namespace afb
