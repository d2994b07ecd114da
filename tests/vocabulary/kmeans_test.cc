#include "vocabulary/kmeans.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

#include "tests/vocabulary/synthetic_descriptors.h"
#include "vocabulary/descriptor_traits.h"

namespace dfslam::vocabulary_internal {
namespace {

using testing::SyntheticPlaces;
using testing::SyntheticPlacesOptions;

// Row pointers and identity indices over a descriptor matrix.
template <class Element>
struct PointSet {
  explicit PointSet(const cv::Mat& m) : data(m.clone()) {
    for (int r = 0; r < data.rows; ++r) {
      rows.push_back(data.ptr<Element>(r));
      indices.push_back(static_cast<uint32_t>(r));
    }
  }
  cv::Mat data;
  std::vector<const Element*> rows;
  std::vector<uint32_t> indices;
};

template <class Traits, class Element = typename Traits::Element>
ClusterResult<Traits> Cluster(const PointSet<Element>& set, int k, uint64_t seed, int threads = 1,
                              int max_iterations = 25) {
  KMeansOptions options;
  options.k = k;
  options.seed = seed;
  options.num_threads = threads;
  options.max_iterations = max_iterations;
  return ClusterPoints<Traits>(set.rows.data(), set.indices.data(), set.indices.size(), options);
}

template <class Traits>
void ExpectNoEmptyCluster(const ClusterResult<Traits>& r) {
  std::vector<int> sizes(r.num_clusters, 0);
  for (uint32_t a : r.assignment) {
    ASSERT_LT(a, static_cast<uint32_t>(r.num_clusters));
    ++sizes[a];
  }
  for (int s : sizes) EXPECT_GT(s, 0);
  EXPECT_EQ(r.centres.size(), static_cast<size_t>(r.num_clusters) * Traits::kLength);
}

// `n` noisy copies of each of `prototypes`, interleaved; label i % prototypes.rows.
cv::Mat NoisyCopies(SyntheticPlaces* places, const cv::Mat& prototypes, int n) {
  cv::Mat out;
  SyntheticPlacesOptions o = places->options();
  for (int i = 0; i < n * prototypes.rows; ++i) out.push_back(prototypes.row(i % prototypes.rows));
  // Reuse the place generator's noise model by drawing images of a one-place set would lose the
  // labels, so add the noise here: flip ~4% bits / add 0.03 Gaussian noise.
  Random random(o.seed + 1);
  for (int i = 0; i < out.rows; ++i) {
    if (out.type() == CV_8UC1) {
      for (int j = 0; j < out.cols; ++j) {
        unsigned v = out.at<uint8_t>(i, j);
        for (int b = 0; b < 8; ++b) {
          if (random.Uniform() < 0.04) v ^= 1u << b;
        }
        out.at<uint8_t>(i, j) = static_cast<uint8_t>(v);
      }
    } else {
      double norm2 = 0;
      for (int j = 0; j < out.cols; ++j) {
        out.at<float>(i, j) += static_cast<float>(random.Gaussian(0.0, 0.03));
        norm2 += double(out.at<float>(i, j)) * out.at<float>(i, j);
      }
      out.row(i) *= 1.0 / std::sqrt(norm2);
    }
  }
  return out;
}

TEST(KMeansTest, AllEqualDescriptorsGiveOneCluster) {
  cv::Mat binary(500, 32, CV_8UC1, cv::Scalar(0x5A));
  const PointSet<uint8_t> b(binary);
  const auto rb = Cluster<BinaryDescriptor256>(b, 10, 3);
  EXPECT_EQ(rb.num_clusters, 1);
  EXPECT_TRUE(rb.converged);
  EXPECT_LE(rb.iterations, 2);
  ExpectNoEmptyCluster(rb);
  EXPECT_EQ(std::vector<uint8_t>(rb.centres.begin(), rb.centres.end()),
            std::vector<uint8_t>(32, 0x5A));

  cv::Mat floats(500, 128, CV_32FC1, cv::Scalar(0.0f));
  floats.col(3).setTo(1.0f);
  const PointSet<float> f(floats);
  const auto rf = Cluster<FloatDescriptor128>(f, 10, 3);
  EXPECT_EQ(rf.num_clusters, 1);
  EXPECT_TRUE(rf.converged);
  EXPECT_FLOAT_EQ(rf.centres[3], 1.0f);
}

TEST(KMeansTest, FewerPointsThanKGiveOneClusterPerDistinctPoint) {
  SyntheticPlacesOptions o;
  SyntheticPlaces places(o);
  cv::Mat m = places.RandomDescriptors(3);
  m.push_back(m.row(1).clone());  // a duplicate
  m.push_back(m.row(0).clone());  // and another
  const PointSet<uint8_t> set(m);
  const auto r = Cluster<BinaryDescriptor256>(set, 10, 1);
  ASSERT_EQ(r.num_clusters, 3);
  EXPECT_EQ(r.assignment, (std::vector<uint32_t>{0, 1, 2, 1, 0}));
  ExpectNoEmptyCluster(r);
}

TEST(KMeansTest, FewerDistinctValuesThanKStopSeedingEarly) {
  SyntheticPlacesOptions o;
  SyntheticPlaces places(o);
  const cv::Mat distinct = places.RandomDescriptors(4);
  cv::Mat m;
  for (int i = 0; i < 400; ++i) m.push_back(distinct.row(i % 4));
  const PointSet<uint8_t> set(m);
  const auto r = Cluster<BinaryDescriptor256>(set, 10, 5);
  EXPECT_EQ(r.num_clusters, 4);
  ExpectNoEmptyCluster(r);
  // Identical points share a cluster.
  for (int i = 4; i < 400; ++i) EXPECT_EQ(r.assignment[i], r.assignment[i % 4]);
}

template <class Traits>
void ExpectRecoversSeparatedClusters(DescriptorType type) {
  SyntheticPlacesOptions o;
  o.type = type;
  SyntheticPlaces places(o);
  const cv::Mat prototypes = places.RandomDescriptors(6);
  const PointSet<typename Traits::Element> set(NoisyCopies(&places, prototypes, 150));
  for (uint64_t seed : {1u, 2u, 3u}) {
    const auto r = Cluster<Traits>(set, 6, seed);
    ASSERT_EQ(r.num_clusters, 6);
    EXPECT_TRUE(r.converged) << "seed " << seed;
    EXPECT_LT(r.iterations, 25);
    ExpectNoEmptyCluster(r);
    // Each prototype's copies land in one cluster, and different prototypes in different ones.
    std::map<int, std::set<uint32_t>> clusters_of_label;
    for (size_t i = 0; i < r.assignment.size(); ++i) {
      clusters_of_label[static_cast<int>(i % 6)].insert(r.assignment[i]);
    }
    std::set<uint32_t> used;
    for (const auto& [label, clusters] : clusters_of_label) {
      EXPECT_EQ(clusters.size(), 1u) << "label " << label << " seed " << seed;
      used.insert(*clusters.begin());
    }
    EXPECT_EQ(used.size(), 6u);
  }
}

TEST(KMeansTest, BinaryRecoversSeparatedClusters) {
  ExpectRecoversSeparatedClusters<BinaryDescriptor256>(DescriptorType::kOrb);
}

TEST(KMeansTest, FloatRecoversSeparatedClustersWithUnitCentres) {
  ExpectRecoversSeparatedClusters<FloatDescriptor128>(DescriptorType::kTFeat);
  SyntheticPlacesOptions o;
  o.type = DescriptorType::kTFeat;
  SyntheticPlaces places(o);
  const PointSet<float> set(places.RandomDescriptors(3000));
  const auto r = Cluster<FloatDescriptor128>(set, 10, 4);
  ASSERT_EQ(r.num_clusters, 10);
  for (int c = 0; c < r.num_clusters; ++c) {
    double norm2 = 0.0;
    for (int j = 0; j < 128; ++j) norm2 += double(r.centres[c * 128 + j]) * r.centres[c * 128 + j];
    EXPECT_NEAR(std::sqrt(norm2), 1.0, 1e-5);
  }
}

TEST(KMeansTest, IterationCapIsRespected) {
  SyntheticPlacesOptions o;
  SyntheticPlaces places(o);
  const PointSet<uint8_t> set(places.RandomDescriptors(2000));  // no structure: slow to settle
  const auto r = Cluster<BinaryDescriptor256>(set, 10, 9, 1, /*max_iterations=*/2);
  EXPECT_EQ(r.iterations, 2);
  EXPECT_FALSE(r.converged);
  ExpectNoEmptyCluster(r);
}

// Many duplicates around few values plus outliers make Lloyd's updates leave clusters empty;
// they must be re-seeded (or dropped when nothing is left to split), never returned empty.
TEST(KMeansTest, EmptyClustersAreReseededOrDropped) {
  SyntheticPlacesOptions o;
  SyntheticPlaces places(o);
  int reseeded = 0;
  for (uint64_t seed = 1; seed <= 40; ++seed) {
    const cv::Mat base = places.RandomDescriptors(3);
    cv::Mat m;
    for (int i = 0; i < 300; ++i) m.push_back(base.row(i % 3));
    m.push_back(places.RandomDescriptors(12));
    const PointSet<uint8_t> set(NoisyCopies(&places, m, 1));
    const auto r = Cluster<BinaryDescriptor256>(set, 10, seed);
    ExpectNoEmptyCluster(r);
    reseeded += r.reseeded;
  }
  EXPECT_GT(reseeded, 0) << "the data no longer exercises empty-cluster re-seeding";
}

TEST(KMeansTest, ThreadCountDoesNotChangeTheResult) {
  for (DescriptorType type : {DescriptorType::kOrb, DescriptorType::kTFeat}) {
    SyntheticPlacesOptions o;
    o.type = type;
    SyntheticPlaces places(o);
    const cv::Mat m = places.RandomDescriptors(9000);
    if (type == DescriptorType::kOrb) {
      const PointSet<uint8_t> set(m);
      const auto one = Cluster<BinaryDescriptor256>(set, 10, 11, 1);
      const auto two = Cluster<BinaryDescriptor256>(set, 10, 11, 2);
      const auto three = Cluster<BinaryDescriptor256>(set, 10, 11, 3);
      EXPECT_EQ(one.centres, two.centres);
      EXPECT_EQ(one.assignment, two.assignment);
      EXPECT_EQ(one.centres, three.centres);
    } else {
      const PointSet<float> set(m);
      const auto one = Cluster<FloatDescriptor128>(set, 10, 11, 1);
      const auto two = Cluster<FloatDescriptor128>(set, 10, 11, 2);
      EXPECT_EQ(one.centres, two.centres);
      EXPECT_EQ(one.assignment, two.assignment);
      EXPECT_EQ(one.iterations, two.iterations);
    }
  }
}

TEST(KMeansTest, SeedChangesTheResult) {
  SyntheticPlacesOptions o;
  SyntheticPlaces places(o);
  const PointSet<uint8_t> set(places.RandomDescriptors(3000));
  const auto a = Cluster<BinaryDescriptor256>(set, 10, 1);
  const auto b = Cluster<BinaryDescriptor256>(set, 10, 2);
  const auto a2 = Cluster<BinaryDescriptor256>(set, 10, 1);
  EXPECT_NE(a.centres, b.centres);
  EXPECT_EQ(a.centres, a2.centres);
}

}  // namespace
}  // namespace dfslam::vocabulary_internal
