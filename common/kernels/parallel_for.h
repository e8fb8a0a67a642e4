// The one CPU parallel-for of the project: kernels, fields and the simulator split their loops
// with it. Standard library only, so that it builds with -DP2A_KERNELS_ONLY=ON.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

namespace p2a::kernels {

// The machine's hardware threads, at least 1.
inline int HardwareThreads() {
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

// How ParallelFor splits [0, n) over threads.
struct ParallelSplit {
  // Threads at most, the calling one included; 0: HardwareThreads(). Never more than there are
  // ranges to run.
  int threads = 0;
  // 0: thread t of T runs the one range [n * t / T, n * (t + 1) / T), fixed by n and T alone, so
  // that per-thread partial sums do not depend on timing. Otherwise threads claim ranges of
  // `chunk` items from a shared counter as they finish, which balances uneven items.
  int64_t chunk = 0;
};

// Calls body(thread, begin, end) over ranges that cover [0, n) once, thread in [0, T).
template <class Body>
void ParallelFor(int64_t n, const ParallelSplit& split, const Body& body) {
  const int64_t ranges = split.chunk > 0 ? (n + split.chunk - 1) / split.chunk : n;
  const int threads = static_cast<int>(std::clamp<int64_t>(
      split.threads > 0 ? split.threads : HardwareThreads(), 1, std::max<int64_t>(1, ranges)));
  std::atomic<int64_t> next{0};
  auto worker = [&](int thread) {
    if (split.chunk <= 0) {
      body(thread, n * thread / threads, n * (thread + 1) / threads);
      return;
    }
    for (int64_t begin; (begin = next.fetch_add(split.chunk, std::memory_order_relaxed)) < n;) {
      body(thread, begin, std::min(n, begin + split.chunk));
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(threads - 1);
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker, t);
  worker(0);
  for (std::thread& t : pool) t.join();
}

}  // namespace p2a::kernels
