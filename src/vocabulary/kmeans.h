// Clustering of one vocabulary-tree node's descriptors into at most k children: k-means++
// seeding, then capped Lloyd iterations (binary: bitwise-majority centres, i.e. k-medians under
// Hamming; float: means re-normalised to unit length). Empty clusters are re-seeded from the
// point farthest from its centre. Deterministic for a seed, whatever the thread count.
#ifndef DFSLAM_SRC_VOCABULARY_KMEANS_H_
#define DFSLAM_SRC_VOCABULARY_KMEANS_H_

#include <cstddef>
#include <cstdint>
#include <vector>

namespace dfslam::vocabulary_internal {

struct KMeansOptions {
  int k = 10;               // at most this many clusters
  int max_iterations = 25;  // assignment steps, at least 1
  uint64_t seed = 1;        // k-means++ seeding
  int num_threads = 1;      // threads for this one clustering
};

template <class Traits>
struct ClusterResult {
  using Element = typename Traits::Element;
  int num_clusters = 0;              // non-empty clusters; 1 when the points cannot be split
  std::vector<Element> centres;      // num_clusters * Traits::kLength
  std::vector<uint32_t> assignment;  // cluster of each input point, in input order
  int iterations = 0;                // assignment steps run
  bool converged = false;            // stopped because no assignment changed
  int reseeded = 0;                  // empty clusters re-seeded
};

// Clusters the points rows[indices[0]], ..., rows[indices[n-1]] (n >= 1). When n <= k, or the
// points have fewer than k distinct values, fewer clusters come back (identical points always
// share a cluster).
template <class Traits>
ClusterResult<Traits> ClusterPoints(const typename Traits::Element* const* rows,
                                    const uint32_t* indices, size_t n,
                                    const KMeansOptions& options);

// Mixes a parent seed with a child index into an independent child seed (SplitMix64).
uint64_t DeriveSeed(uint64_t seed, uint64_t salt);

}  // namespace dfslam::vocabulary_internal

#endif  // DFSLAM_SRC_VOCABULARY_KMEANS_H_
