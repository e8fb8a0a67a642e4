// The parallel-for: every item once, even ranges fixed by the thread count, never more threads
// than ranges.
#include "common/kernels/parallel_for.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <mutex>
#include <set>
#include <tuple>
#include <utility>
#include <vector>

namespace p2a::kernels {
namespace {

// The (thread, begin, end) calls of one run, sorted.
std::set<std::tuple<int, int64_t, int64_t>> Calls(int64_t n, const ParallelSplit& split) {
  std::mutex mutex;
  std::set<std::tuple<int, int64_t, int64_t>> calls;
  ParallelFor(n, split, [&](int thread, int64_t begin, int64_t end) {
    const std::lock_guard<std::mutex> lock(mutex);
    calls.emplace(thread, begin, end);
  });
  return calls;
}

TEST(ParallelForTest, CoversEveryItemOnce) {
  for (const ParallelSplit split : {ParallelSplit{3, 0}, ParallelSplit{3, 7}, ParallelSplit{}}) {
    std::vector<int> seen(1000, 0);
    ParallelFor(1000, split, [&](int, int64_t begin, int64_t end) {
      for (int64_t i = begin; i < end; ++i) ++seen[i];
    });
    EXPECT_EQ(seen, std::vector<int>(1000, 1))
        << split.threads << " threads, chunk " << split.chunk;
  }
}

TEST(ParallelForTest, EvenRangesAreFixedByTheThreadCount) {
  using Call = std::tuple<int, int64_t, int64_t>;
  EXPECT_EQ(Calls(10, {3, 0}), (std::set<Call>{{0, 0, 3}, {1, 3, 6}, {2, 6, 10}}));
  // More threads than items: one item each.
  EXPECT_EQ(Calls(2, {8, 0}), (std::set<Call>{{0, 0, 1}, {1, 1, 2}}));
  // Nothing to do still makes one empty call, as a loop over no items would.
  EXPECT_EQ(Calls(0, {4, 0}), (std::set<Call>{{0, 0, 0}}));
}

TEST(ParallelForTest, ChunksCoverTheRangeWithAShorterLastOne) {
  std::set<std::pair<int64_t, int64_t>> ranges;
  int max_thread = 0;
  for (const auto& [thread, begin, end] : Calls(10, {8, 4})) {
    ranges.emplace(begin, end);
    max_thread = std::max(max_thread, thread);
  }
  EXPECT_EQ(ranges, (std::set<std::pair<int64_t, int64_t>>{{0, 4}, {4, 8}, {8, 10}}));
  EXPECT_LT(max_thread, 3);  // three chunks, three threads at most
  EXPECT_TRUE(Calls(0, {4, 16}).empty());
}

}  // namespace
}  // namespace p2a::kernels
