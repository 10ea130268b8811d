// Deterministic parallel loops: each index is computed by exactly one thread
// with no cross-thread reduction, so results are bit-identical for any
// thread count.
#pragma once

#include <cstddef>
#include <exception>
#include <functional>

namespace rsolc {

// Threads used when a call passes threads <= 0: RSOLC_NUM_THREADS if set,
// otherwise std::thread::hardware_concurrency().
int default_threads();

// Calls body(begin, end) on contiguous chunks of [0, n). Chunks are split
// among `threads` workers; exceptions are rethrown in the caller.
void parallel_for(std::size_t n, int threads,
                  const std::function<void(std::size_t, std::size_t)>& body,
                  std::size_t min_chunk = 1);

}  // namespace rsolc
