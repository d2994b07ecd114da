#include "dfslam/feature/matcher.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "dfslam/feature/distance.h"
#include "dfslam/util/error.h"
#include "dfslam/util/random.h"
#include "feature/match_kernels.h"

namespace dfslam {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// ----- data -----

// `distinct_bits` < 256 leaves the other bits zero, which creates many exact distance ties.
Descriptors RandomBinary(int n, uint64_t seed, int distinct_bits = 256) {
  Random random(seed);
  Descriptors d;
  d.type = DescriptorType::kOrb;
  d.data = cv::Mat::zeros(n, kOrbDescriptorBytes, CV_8UC1);
  for (int i = 0; i < n; ++i) {
    for (int bit = 0; bit < distinct_bits; ++bit) {
      if (random.UniformInt(0, 1)) d.data.at<uint8_t>(i, bit / 8) |= 1 << (bit % 8);
    }
  }
  return d;
}

// Copies of `train` rows with `flips` random bit flips (true matches), then random rows.
Descriptors NoisyBinaryQueries(const Descriptors& train, int copies, int random_rows, int flips,
                               uint64_t seed) {
  Random random(seed);
  Descriptors q = RandomBinary(copies + random_rows, seed + 1);
  for (int i = 0; i < copies; ++i) {
    train.data.row(random.UniformInt(0, train.size() - 1)).copyTo(q.data.row(i));
    for (int f = 0; f < flips; ++f) {
      const int bit = random.UniformInt(0, 255);
      q.data.at<uint8_t>(i, bit / 8) ^= 1 << (bit % 8);
    }
  }
  return q;
}

void Normalize(cv::Mat row) { row /= cv::norm(row); }

Descriptors RandomUnit(int n, uint64_t seed) {
  Random random(seed);
  Descriptors d;
  d.type = DescriptorType::kTFeat;
  d.data.create(n, kTFeatDescriptorDims, CV_32FC1);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < kTFeatDescriptorDims; ++k) {
      d.data.at<float>(i, k) = static_cast<float>(random.Gaussian());
    }
    Normalize(d.data.row(i));
  }
  return d;
}

Descriptors NoisyUnitQueries(const Descriptors& train, int copies, int random_rows, double noise,
                             uint64_t seed) {
  Random random(seed);
  Descriptors q = RandomUnit(copies + random_rows, seed + 1);
  for (int i = 0; i < copies; ++i) {
    const cv::Mat src = train.data.row(random.UniformInt(0, train.size() - 1));
    for (int k = 0; k < kTFeatDescriptorDims; ++k) {
      q.data.at<float>(i, k) = src.at<float>(0, k) + static_cast<float>(noise * random.Gaussian());
    }
    Normalize(q.data.row(i));
  }
  return q;
}

// ----- the reference: plain loops in double precision -----

double NaiveDistance(const Descriptors& a, int i, const Descriptors& b, int j) {
  if (a.type == DescriptorType::kOrb) {
    int d = 0;
    for (int k = 0; k < kOrbDescriptorBytes; ++k) {
      d += __builtin_popcount(a.data.at<uint8_t>(i, k) ^ b.data.at<uint8_t>(j, k));
    }
    return d;
  }
  double s = 0.0;
  for (int k = 0; k < kTFeatDescriptorDims; ++k) {
    const double diff = static_cast<double>(a.data.at<float>(i, k)) - b.data.at<float>(j, k);
    s += diff * diff;
  }
  return std::sqrt(s);
}

struct Naive {
  std::vector<KnnMatch2> knn;
  std::vector<int> nearest_query;  // per train row
  cv::Mat distance;                // CV_64F, query x train
};

Naive NaiveKnn(const Descriptors& q, const Descriptors& t) {
  Naive n;
  n.distance.create(q.size(), t.size(), CV_64F);
  n.knn.resize(q.size());
  n.nearest_query.assign(t.size(), -1);
  for (int i = 0; i < q.size(); ++i) {
    double d1 = kInf, d2 = kInf;
    for (int j = 0; j < t.size(); ++j) {
      const double d = NaiveDistance(q, i, t, j);
      n.distance.at<double>(i, j) = d;
      KnnMatch2& m = n.knn[i];
      if (d < d1) {
        m.second = m.best;
        d2 = d1;
        m.best = j;
        d1 = d;
      } else if (d < d2) {
        m.second = j;
        d2 = d;
      }
    }
    n.knn[i].best_distance = static_cast<float>(d1);
    n.knn[i].second_distance = static_cast<float>(d2);
  }
  for (int j = 0; j < t.size(); ++j) {
    double best = kInf;
    for (int i = 0; i < q.size(); ++i) {
      if (n.distance.at<double>(i, j) < best) {
        best = n.distance.at<double>(i, j);
        n.nearest_query[j] = i;
      }
    }
  }
  return n;
}

// Accept/reject of query i by the filters, from the reference's neighbours.
int NaiveAccepted(const Naive& n, int i, const MatcherOptions& o) {
  const KnnMatch2& m = n.knn[i];
  if (m.best < 0) return -1;
  if (o.ratio < 1.f && m.second >= 0 && !(m.best_distance < o.ratio * m.second_distance)) return -1;
  if (!(m.best_distance <= o.max_distance)) return -1;
  if (o.mutual && n.nearest_query[m.best] != i) return -1;
  return m.best;
}

std::vector<SimdLevel> Levels() {
  std::vector<SimdLevel> levels = {SimdLevel::kScalar};
  if (static_cast<int>(SupportedSimdLevel()) >= static_cast<int>(SimdLevel::kAvx2)) {
    levels.push_back(SimdLevel::kAvx2);
  }
  if (SupportedSimdLevel() == SimdLevel::kAvx512) levels.push_back(SimdLevel::kAvx512);
  return levels;
}

std::vector<MatcherOptions> FilterVariants(SimdLevel level, int threads, float max_distance) {
  std::vector<MatcherOptions> variants(4);
  variants[1].ratio = 1.f;
  variants[1].mutual = false;
  variants[2].ratio = 0.7f;
  variants[2].mutual = false;
  variants[3].ratio = 0.9f;
  variants[3].max_distance = max_distance;
  for (MatcherOptions& o : variants) {
    o.simd = level;
    o.num_threads = threads;
  }
  return variants;
}

// ----- binary: exact agreement -----

void ExpectBinaryExact(const Descriptors& q, const Descriptors& t) {
  const Naive naive = NaiveKnn(q, t);
  for (SimdLevel level : Levels()) {
    for (int threads : {1, 2, 3}) {
      SCOPED_TRACE(std::string(SimdLevelName(level)) + " threads " + std::to_string(threads));
      MatcherOptions o;
      o.simd = level;
      o.num_threads = threads;
      const std::vector<KnnMatch2> knn = KnnMatch(q, t, o);
      ASSERT_EQ(knn.size(), naive.knn.size());
      for (size_t i = 0; i < knn.size(); ++i) {
        ASSERT_EQ(knn[i].best, naive.knn[i].best) << "query " << i;
        ASSERT_EQ(knn[i].second, naive.knn[i].second) << "query " << i;
        ASSERT_EQ(knn[i].best_distance, naive.knn[i].best_distance) << "query " << i;
        ASSERT_EQ(knn[i].second_distance, naive.knn[i].second_distance) << "query " << i;
      }
      for (const MatcherOptions& f : FilterVariants(level, threads, 40.f)) {
        const std::vector<cv::DMatch> matches = MatchDescriptors(q, t, f);
        std::vector<cv::DMatch> expected;
        for (int i = 0; i < q.size(); ++i) {
          const int j = NaiveAccepted(naive, i, f);
          if (j >= 0) expected.emplace_back(i, j, naive.knn[i].best_distance);
        }
        ASSERT_EQ(matches.size(), expected.size());
        for (size_t k = 0; k < matches.size(); ++k) {
          ASSERT_EQ(matches[k].queryIdx, expected[k].queryIdx);
          ASSERT_EQ(matches[k].trainIdx, expected[k].trainIdx);
          ASSERT_EQ(matches[k].distance, expected[k].distance);
        }
      }
    }
  }
}

TEST(MatcherBinary, AgreesExactlyWithNaive) {
  const Descriptors train = RandomBinary(1000, 1);
  const Descriptors query = NoisyBinaryQueries(train, 600, 400, 20, 2);
  ExpectBinaryExact(query, train);
}

TEST(MatcherBinary, OddSizes) {
  for (auto [nq, nt] : {std::pair{1, 1}, {1, 2}, {7, 3}, {37, 53}, {17, 1025}, {130, 16}}) {
    SCOPED_TRACE(std::to_string(nq) + "x" + std::to_string(nt));
    const Descriptors train = RandomBinary(nt, 10 + nt);
    const Descriptors query = NoisyBinaryQueries(train, nq / 2, nq - nq / 2, 10, 20 + nq);
    ExpectBinaryExact(query, train);
  }
}

// Only 6 random bits: distances 0..6, so nearly every comparison is a tie; ties must go to the
// lower index in every kernel and thread split.
TEST(MatcherBinary, TiesGoToTheLowerIndex) {
  const Descriptors train = RandomBinary(300, 3, 6);
  const Descriptors query = RandomBinary(200, 4, 6);
  ExpectBinaryExact(query, train);
}

// ----- float: agreement to 1e-5 -----

void ExpectFloatClose(const Descriptors& q, const Descriptors& t) {
  constexpr double kTol = 1e-5;
  const Naive naive = NaiveKnn(q, t);
  for (SimdLevel level : Levels()) {
    for (int threads : {1, 2}) {
      SCOPED_TRACE(std::string(SimdLevelName(level)) + " threads " + std::to_string(threads));
      MatcherOptions o;
      o.simd = level;
      o.num_threads = threads;
      const std::vector<KnnMatch2> knn = KnnMatch(q, t, o);
      ASSERT_EQ(knn.size(), naive.knn.size());
      for (size_t i = 0; i < knn.size(); ++i) {
        const KnnMatch2& n = naive.knn[i];
        ASSERT_NEAR(knn[i].best_distance, n.best_distance, kTol) << "query " << i;
        if (std::isinf(n.second_distance)) {
          ASSERT_TRUE(std::isinf(knn[i].second_distance)) << "query " << i;
          ASSERT_EQ(knn[i].second, -1);
        } else {
          ASSERT_NEAR(knn[i].second_distance, n.second_distance, kTol) << "query " << i;
        }
        // A different index only for a near tie.
        ASSERT_NEAR(naive.distance.at<double>(i, knn[i].best), n.best_distance, kTol);
        if (n.second >= 0) {
          ASSERT_NEAR(naive.distance.at<double>(i, knn[i].second), n.second_distance, kTol);
        }
      }
      for (const MatcherOptions& f : FilterVariants(level, threads, 0.5f)) {
        const std::vector<cv::DMatch> matches = MatchDescriptors(q, t, f);
        std::vector<int> got(q.size(), -1);
        for (const cv::DMatch& m : matches) {
          got[m.queryIdx] = m.trainIdx;
          ASSERT_NEAR(m.distance, naive.distance.at<double>(m.queryIdx, m.trainIdx), kTol);
        }
        int borderline = 0;
        for (int i = 0; i < q.size(); ++i) {
          const int want = NaiveAccepted(naive, i, f);
          if (got[i] == want) continue;
          // Disagreement is allowed only where a decision is within tolerance of flipping.
          const KnnMatch2& n = naive.knn[i];
          const bool ratio_edge = std::abs(n.best_distance - f.ratio * n.second_distance) < 1e-4;
          const bool cap_edge = std::abs(n.best_distance - f.max_distance) < 1e-4;
          const bool tie_edge = std::abs(n.second_distance - n.best_distance) < kTol;
          bool mutual_edge = false;
          if (n.best >= 0) {
            const int nq = naive.nearest_query[n.best];
            mutual_edge = std::abs(naive.distance.at<double>(nq, n.best) - n.best_distance) < kTol;
          }
          ASSERT_TRUE(ratio_edge || cap_edge || tie_edge || mutual_edge) << "query " << i;
          ++borderline;
        }
        EXPECT_LE(borderline, q.size() / 100 + 1);
      }
    }
  }
}

TEST(MatcherFloat, AgreesWithNaive) {
  const Descriptors train = RandomUnit(1000, 5);
  const Descriptors query = NoisyUnitQueries(train, 600, 400, 0.03, 6);
  ExpectFloatClose(query, train);
}

TEST(MatcherFloat, OddSizes) {
  for (auto [nq, nt] : {std::pair{1, 1}, {1, 2}, {9, 5}, {37, 53}, {17, 1025}, {130, 33}}) {
    SCOPED_TRACE(std::to_string(nq) + "x" + std::to_string(nt));
    const Descriptors train = RandomUnit(nt, 30 + nt);
    const Descriptors query = NoisyUnitQueries(train, nq / 2, nq - nq / 2, 0.05, 40 + nq);
    ExpectFloatClose(query, train);
  }
}

// Not unit vectors: the kernel uses |q|^2 + |t|^2 - 2 q.t, so any length works.
TEST(MatcherFloat, NonUnitVectors) {
  Descriptors train = RandomUnit(100, 7);
  Descriptors query = NoisyUnitQueries(train, 50, 30, 0.05, 8);
  train.data *= 3.0;
  query.data *= 3.0;
  ExpectFloatClose(query, train);
}

// ----- interface -----

TEST(Matcher, EmptyInputs) {
  const Descriptors some = RandomBinary(10, 9);
  Descriptors empty;
  EXPECT_TRUE(MatchDescriptors(empty, some).empty());
  EXPECT_TRUE(MatchDescriptors(some, empty).empty());
  EXPECT_TRUE(MatchDescriptors(empty, empty).empty());
  const std::vector<KnnMatch2> knn = KnnMatch(some, empty);
  ASSERT_EQ(knn.size(), 10u);
  EXPECT_EQ(knn[0].best, -1);
  EXPECT_EQ(knn[0].best_distance, kInf);
  Descriptors empty_float;
  empty_float.type = DescriptorType::kTFeat;
  EXPECT_TRUE(MatchDescriptors(empty_float, RandomUnit(5, 1)).empty());
}

TEST(Matcher, SingleTrainCandidatePassesTheRatioTest) {
  const Descriptors train = RandomBinary(1, 10);
  const std::vector<cv::DMatch> m = MatchDescriptors(train, train);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].distance, 0.f);
  const std::vector<KnnMatch2> knn = KnnMatch(train, train);
  EXPECT_EQ(knn[0].second, -1);
  EXPECT_EQ(knn[0].second_distance, kInf);
}

TEST(Matcher, RejectsMixedOrMalformedInputs) {
  const Descriptors binary = RandomBinary(4, 11);
  const Descriptors floats = RandomUnit(4, 12);
  EXPECT_THROW(MatchDescriptors(binary, floats), InvalidArgument);
  Descriptors wrong = floats;
  wrong.type = DescriptorType::kOrb;  // float data labelled ORB
  EXPECT_THROW(MatchDescriptors(wrong, binary), InvalidArgument);
  Descriptors narrow = binary;
  narrow.data = binary.data.colRange(0, 16).clone();
  EXPECT_THROW(KnnMatch(narrow, binary), InvalidArgument);
}

TEST(Matcher, BadOptionsNameTheField) {
  const Descriptors d = RandomBinary(4, 13);
  auto message = [&](const MatcherOptions& o) -> std::string {
    try {
      MatchDescriptors(d, d, o);
    } catch (const SettingsError& e) {
      return e.what();
    }
    return "";
  };
  MatcherOptions o;
  o.ratio = 0.f;
  EXPECT_NE(message(o).find("matcher.ratio"), std::string::npos);
  o = {};
  o.max_distance = -1.f;
  EXPECT_NE(message(o).find("matcher.max_distance"), std::string::npos);
  o = {};
  o.num_threads = -2;
  EXPECT_NE(message(o).find("matcher.num_threads"), std::string::npos);
}

TEST(Matcher, SimdLevels) {
  EXPECT_NE(SupportedSimdLevel(), SimdLevel::kAuto);
  EXPECT_EQ(ResolveSimdLevel(SimdLevel::kAuto), SupportedSimdLevel());
  EXPECT_EQ(ResolveSimdLevel(SimdLevel::kScalar), SimdLevel::kScalar);
  EXPECT_LE(static_cast<int>(ResolveSimdLevel(SimdLevel::kAvx512)),
            static_cast<int>(SupportedSimdLevel()));
  EXPECT_STREQ(SimdLevelName(SimdLevel::kAvx2), "avx2");
}

// ----- single-pair distances and type dispatch -----

TEST(DescriptorDistance, TypedAndDispatched) {
  const Descriptors b = RandomBinary(20, 14);
  const Descriptors f = RandomUnit(20, 15);
  for (int i = 0; i < 20; ++i) {
    const int j = (i * 7 + 3) % 20;
    const double hamming = NaiveDistance(b, i, b, j);
    EXPECT_EQ(HammingDistance256(b.data.ptr<uint8_t>(i), b.data.ptr<uint8_t>(j)), hamming);
    EXPECT_EQ(DescriptorDistance(b.data.row(i), b.data.row(j)), hamming);
    EXPECT_EQ(DescriptorDistance(b, i, b, j), hamming);
    EXPECT_EQ(OrbDistance::Distance(b.data.ptr<uint8_t>(i), b.data.ptr<uint8_t>(j)), hamming);
    EXPECT_EQ(cv::norm(b.data.row(i), b.data.row(j), cv::NORM_HAMMING), hamming);
    const double l2 = NaiveDistance(f, i, f, j);
    EXPECT_NEAR(L2Distance128(f.data.ptr<float>(i), f.data.ptr<float>(j)), l2, 1e-6);
    EXPECT_NEAR(SquaredL2Distance128(f.data.ptr<float>(i), f.data.ptr<float>(j)), l2 * l2, 1e-5);
    EXPECT_NEAR(DescriptorDistance(f.data.row(i), f.data.row(j)), l2, 1e-6);
    EXPECT_NEAR(DescriptorDistance(f, i, f, j), l2, 1e-6);
    EXPECT_NEAR(TFeatDistance::Distance(f.data.ptr<float>(i), f.data.ptr<float>(j)), l2, 1e-6);
  }
  EXPECT_EQ(DescriptorDistance(f, 3, f, 3), 0.f);
  // Unaligned pointers are fine.
  uint8_t buffer[2 * kOrbDescriptorBytes + 1] = {};
  buffer[1] = 0xff;
  EXPECT_EQ(HammingDistance256(buffer + 1, buffer + 1 + kOrbDescriptorBytes), 8);
}

// The packing puts word k of descriptor j at [block][k][lane].
TEST(MatchKernels, PackTrainLayout) {
  const Descriptors b = RandomBinary(20, 16);
  const internal::PackedTrain p = internal::PackTrain(b, 16);
  EXPECT_EQ(p.num_blocks, 2);
  uint32_t w;
  std::memcpy(&w, b.data.ptr<uint8_t>(17) + 4 * 3, 4);
  EXPECT_EQ(p.words[1 * 8 * 16 + 3 * 16 + 1], w);
  const Descriptors f = RandomUnit(9, 17);
  const internal::PackedTrain pf = internal::PackTrain(f, 8);
  EXPECT_EQ(pf.values[1 * 128 * 8 + 5 * 8 + 0], f.data.at<float>(8, 5));
  EXPECT_EQ(pf.norms[15], kInf);
  EXPECT_NEAR(pf.norms[8], 1.0, 1e-6);
}

}  // namespace
}  // namespace dfslam
