// Minimal fork-join helpers over std::thread for vocabulary training. Results must never depend
// on the thread count: callers either write independent per-item results, or reduce over
// fixed-size chunks whose boundaries depend only on the problem size.
#ifndef DFSLAM_SRC_VOCABULARY_PARALLEL_H_
#define DFSLAM_SRC_VOCABULARY_PARALLEL_H_

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace dfslam::vocabulary_internal {

// 0 -> all hardware threads (at least 1).
inline int ResolveThreads(int requested) {
  if (requested > 0) return requested;
  return std::max(1u, std::thread::hardware_concurrency());
}

// Calls fn(begin, end) on contiguous blocks covering [0, n), on up to `threads` threads (the
// caller's thread included). Blocks of fewer than `min_block` items are not split further.
template <class Fn>
void ParallelForBlocks(size_t n, int threads, size_t min_block, const Fn& fn) {
  if (n == 0) return;
  const size_t max_workers = std::max<size_t>(1, n / std::max<size_t>(1, min_block));
  const size_t workers = std::min<size_t>(static_cast<size_t>(std::max(1, threads)), max_workers);
  if (workers <= 1) {
    fn(size_t{0}, n);
    return;
  }
  std::vector<std::thread> pool;
  std::exception_ptr error;
  std::mutex error_mutex;
  auto run = [&](size_t w) {
    try {
      fn(n * w / workers, n * (w + 1) / workers);
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
    }
  };
  pool.reserve(workers - 1);
  for (size_t w = 1; w < workers; ++w) pool.emplace_back(run, w);
  run(0);
  for (std::thread& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

// Calls fn(i) for each i in [0, n), items handed out dynamically (for uneven work such as tree
// nodes of different sizes). fn must only write state owned by item i.
template <class Fn>
void ParallelForDynamic(size_t n, int threads, const Fn& fn) {
  const size_t workers = std::min<size_t>(static_cast<size_t>(std::max(1, threads)), n);
  if (workers <= 1) {
    for (size_t i = 0; i < n; ++i) fn(i);
    return;
  }
  std::atomic<size_t> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto run = [&]() {
    try {
      for (size_t i = next.fetch_add(1); i < n; i = next.fetch_add(1)) fn(i);
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(workers - 1);
  for (size_t w = 1; w < workers; ++w) pool.emplace_back(run);
  run();
  for (std::thread& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace dfslam::vocabulary_internal

#endif  // DFSLAM_SRC_VOCABULARY_PARALLEL_H_
