// Splits image rows over threads. Each row is written by exactly one thread and depends on
// nothing but its pixels, so results do not depend on the thread count.
#pragma once

#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

namespace p2a::sim {

// Calls body(row) for every row in [0, rows), on `threads` threads (0: all hardware threads).
template <typename Body>
void ParallelRows(int rows, int threads, const Body& body) {
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  threads = std::min(threads, rows);
  if (threads <= 1) {
    for (int r = 0; r < rows; ++r) body(r);
    return;
  }
  std::atomic<int> next{0};
  auto worker = [&] {
    for (int r; (r = next.fetch_add(1, std::memory_order_relaxed)) < rows;) body(r);
  };
  std::vector<std::thread> pool;
  pool.reserve(threads - 1);
  for (int i = 1; i < threads; ++i) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
}

}  // namespace p2a::sim
