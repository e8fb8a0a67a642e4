// Splits image rows over threads. Each row is written by exactly one thread and depends on
// nothing but its pixels, so results do not depend on the thread count.
#pragma once

#include "common/kernels/parallel_for.h"

namespace p2a::sim {

// Calls body(row) for every row in [0, rows), on `threads` threads (0: all hardware threads).
template <typename Body>
void ParallelRows(int rows, int threads, const Body& body) {
  // A row at a time: rows of a rendered view cost very different amounts.
  kernels::ParallelFor(rows, {.threads = threads, .chunk = 1},
                       [&](int, int64_t begin, int64_t end) {
                         for (int64_t row = begin; row < end; ++row) body(static_cast<int>(row));
                       });
}

}  // namespace p2a::sim
