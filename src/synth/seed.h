// Private helpers of the synth module: derived seeds and a tiny parallel-for.
#ifndef DFSLAM_SRC_SYNTH_SEED_H_
#define DFSLAM_SRC_SYNTH_SEED_H_

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace dfslam::synth::internal {

// SplitMix64 finaliser: independent, reproducible seeds for sub-streams of one user seed
// (scene, textures, shake, noise of frame i, ...).
inline uint64_t MixSeed(uint64_t seed, uint64_t stream) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// Stream ids, so that adding a use of randomness elsewhere does not shift the others.
enum SeedStream : uint64_t {
  kStreamScene = 1,
  kStreamTextures = 2,
  kStreamMotion = 3,
  kStreamNoise = 4,
  kStreamIllumination = 5,
};

// Runs body(i) for i in [0, count) on up to num_threads threads (inline when 1). The work split
// is dynamic, so the body must not depend on which thread runs it. The first exception thrown by
// a body is rethrown in the caller after all threads have stopped.
inline void ParallelFor(int count, int num_threads, const std::function<void(int)>& body) {
  num_threads = std::max(1, std::min(num_threads, count));
  if (num_threads == 1) {
    for (int i = 0; i < count; ++i) body(i);
    return;
  }
  std::atomic<int> next{0};
  std::mutex mutex;
  std::exception_ptr error;
  auto worker = [&]() {
    try {
      for (int i = next++; i < count; i = next++) body(i);
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex);
      if (!error) error = std::current_exception();
      next = count;  // stop handing out work
    }
  };
  std::vector<std::thread> threads;
  for (int t = 1; t < num_threads; ++t) threads.emplace_back(worker);
  worker();
  for (auto& t : threads) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace dfslam::synth::internal

#endif  // DFSLAM_SRC_SYNTH_SEED_H_
