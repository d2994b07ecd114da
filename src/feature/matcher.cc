#include "dfslam/feature/matcher.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <thread>

#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "feature/match_kernels.h"

namespace dfslam {
namespace {

using internal::KernelSet;
using internal::kStripRows;
using internal::LaneTop2;
using internal::PackedTrain;
using internal::StripQueries;

constexpr int kChunkTrain = 1024;                // train descriptors per strip (multiple of 16)
constexpr int64_t kMinPairsPerThread = 1 << 16;  // below this a thread costs more than it saves

void Validate(const Descriptors& d, const char* name) {
  if (d.data.rows == 0) return;
  if (d.data.type() != DescriptorMatType(d.type) || d.data.cols != DescriptorCols(d.type) ||
      d.data.dims != 2) {
    std::ostringstream out;
    out << "matcher: the " << name << " descriptors are " << DescriptorTypeName(d.type)
        << " but their matrix is " << d.data.rows << "x" << d.data.cols << " of type "
        << d.data.type() << " (expected " << DescriptorCols(d.type) << " columns of type "
        << DescriptorMatType(d.type) << ")";
    throw InvalidArgument(out.str());
  }
}

// Nearest query of each train descriptor, over one thread's query rows.
struct ColumnBest {
  std::vector<float> distance;
  std::vector<int32_t> query;
};

struct Problem {
  const Descriptors* query = nullptr;
  PackedTrain train;
  PackedTrain query_words;         // binary queries as row-major words
  std::vector<float> query_norms;  // float queries
  KernelSet kernels;
  bool need_columns = false;
};

// kNN-2 (squared distances for float) of query rows [begin, end) and their column bests.
void RunRows(const Problem& p, int begin, int end, std::vector<KnnMatch2>* rows,
             ColumnBest* columns) {
  const int lanes = p.kernels.lanes;
  const int chunk_blocks = kChunkTrain / lanes;
  const int stride = chunk_blocks * lanes;
  const bool binary = p.train.type == DescriptorType::kOrb;
  std::vector<float> dist(static_cast<size_t>(kStripRows) * stride);
  if (p.need_columns) {
    columns->distance.assign(p.train.padded(), std::numeric_limits<float>::infinity());
    columns->query.assign(p.train.padded(), -1);
  }
  float* col_d = p.need_columns ? columns->distance.data() : nullptr;
  int32_t* col_q = p.need_columns ? columns->query.data() : nullptr;
  LaneTop2 tops[kStripRows];
  for (int q0 = begin; q0 < end; q0 += kStripRows) {
    StripQueries strip;
    strip.rows = std::min(kStripRows, end - q0);
    for (int r = 0; r < strip.rows; ++r) {
      if (binary) {
        strip.binary[r] =
            &p.query_words.words[static_cast<size_t>(q0 + r) * internal::kBinaryWords];
      } else {
        strip.values[r] = p.query->data.ptr<float>(q0 + r);
        strip.norms[r] = p.query_norms[q0 + r];
      }
      tops[r].Reset();
    }
    const internal::StripKernel kernel = binary ? p.kernels.binary_strip : p.kernels.float_strip;
    for (int b0 = 0; b0 < p.train.num_blocks; b0 += chunk_blocks) {
      const int b1 = std::min(b0 + chunk_blocks, p.train.num_blocks);
      kernel(strip, p.train, b0, b1, dist.data(), stride);
      for (int r = 0; r < strip.rows; ++r) {
        p.kernels.scan(dist.data() + r * stride, (b1 - b0) * lanes, b0 * lanes, q0 + r, &tops[r],
                       col_d, col_q);
      }
    }
    for (int r = 0; r < strip.rows; ++r) (*rows)[q0 + r] = tops[r].Reduce(lanes);
  }
}

int ResolveThreads(int requested, int64_t pairs, int query_rows) {
  int threads = requested > 0 ? requested
                              : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  threads = static_cast<int>(
      std::min<int64_t>(threads, std::max<int64_t>(1, pairs / kMinPairsPerThread)));
  threads = std::min(threads, std::max(1, query_rows / kStripRows));
  return std::max(threads, 1);
}

// Runs the whole query set, splitting rows over threads; fills `columns` (merged) if needed.
std::vector<KnnMatch2> Run(const Descriptors& query, const Descriptors& train,
                           const MatcherOptions& options, bool need_columns, ColumnBest* columns) {
  std::string why;
  if (!options.Check(&why)) throw SettingsError("matcher." + why);
  Validate(query, "query");
  Validate(train, "train");
  if (!query.empty() && !train.empty() && query.type != train.type) {
    throw InvalidArgument(std::string("matcher: cannot match ") + DescriptorTypeName(query.type) +
                          " query descriptors against " + DescriptorTypeName(train.type) +
                          " train descriptors");
  }
  std::vector<KnnMatch2> rows(query.size());
  if (query.empty() || train.empty()) return rows;

  Problem p;
  p.query = &query;
  p.kernels = internal::KernelsFor(ResolveSimdLevel(options.simd));
  p.train = internal::PackTrain(train, p.kernels.lanes);
  p.need_columns = need_columns;
  if (query.type == DescriptorType::kOrb) {
    p.query_words = internal::PackTrain(query, 1);
  } else {
    p.query_norms.resize(query.size());
    for (int i = 0; i < query.size(); ++i) {
      const float* v = query.data.ptr<float>(i);
      double norm = 0.0;
      for (int k = 0; k < kTFeatDescriptorDims; ++k) norm += static_cast<double>(v[k]) * v[k];
      p.query_norms[i] = static_cast<float>(norm);
    }
  }

  const int threads = ResolveThreads(
      options.num_threads, static_cast<int64_t>(query.size()) * train.size(), query.size());
  std::vector<ColumnBest> partial(threads);
  if (threads == 1) {
    RunRows(p, 0, query.size(), &rows, &partial[0]);
  } else {
    // Contiguous row ranges in thread order, so merging keeps "lower query index wins ties".
    const int per_thread = (query.size() + threads - 1) / threads;
    std::vector<std::thread> workers;
    for (int t = 0; t < threads; ++t) {
      const int begin = std::min(t * per_thread, query.size());
      const int end = std::min(begin + per_thread, query.size());
      workers.emplace_back(RunRows, std::cref(p), begin, end, &rows, &partial[t]);
    }
    for (std::thread& w : workers) w.join();
  }
  if (need_columns) {
    *columns = std::move(partial[0]);
    for (int t = 1; t < threads; ++t) {
      for (size_t j = 0; j < columns->distance.size(); ++j) {
        if (partial[t].distance[j] < columns->distance[j]) {
          columns->distance[j] = partial[t].distance[j];
          columns->query[j] = partial[t].query[j];
        }
      }
    }
  }
  if (!IsBinaryDescriptor(query.type)) {
    for (KnnMatch2& m : rows) {
      m.best_distance = std::sqrt(m.best_distance);
      m.second_distance = std::sqrt(m.second_distance);
    }
  }
  return rows;
}

}  // namespace

const char* SimdLevelName(SimdLevel level) {
  switch (level) {
    case SimdLevel::kAuto:
      return "auto";
    case SimdLevel::kScalar:
      return "scalar";
    case SimdLevel::kAvx2:
      return "avx2";
    case SimdLevel::kAvx512:
      return "avx512";
  }
  return "unknown";
}

SimdLevel SupportedSimdLevel() {
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
      __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512vpopcntdq") &&
      __builtin_cpu_supports("fma")) {
    return SimdLevel::kAvx512;
  }
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return SimdLevel::kAvx2;
  return SimdLevel::kScalar;
}

SimdLevel ResolveSimdLevel(SimdLevel requested) {
  const SimdLevel best = SupportedSimdLevel();
  if (requested == SimdLevel::kAuto) return best;
  return static_cast<int>(requested) <= static_cast<int>(best) ? requested : best;
}

bool MatcherOptions::Check(std::string* why) const {
  auto fail = [why](const std::string& message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (!(ratio > 0.f)) return fail("ratio: must be > 0 (>= 1 disables the ratio test)");
  if (std::isnan(max_distance) || max_distance < 0.f) {
    return fail("max_distance: must be >= 0 (infinity disables the cap)");
  }
  if (num_threads < 0 || num_threads > 256) {
    return fail("num_threads: must be in [0, 256] (0: all cores)");
  }
  if (simd != SimdLevel::kAuto && simd != SimdLevel::kScalar && simd != SimdLevel::kAvx2 &&
      simd != SimdLevel::kAvx512) {
    return fail("simd: unknown SIMD level");
  }
  return true;
}

namespace internal {

KernelSet KernelsFor(SimdLevel resolved_level) {
  switch (resolved_level) {
    case SimdLevel::kAvx512:
      return Avx512Kernels();
    case SimdLevel::kAvx2:
      return Avx2Kernels();
    default:
      return ScalarKernels();
  }
}

}  // namespace internal

std::vector<KnnMatch2> KnnMatch(const Descriptors& query, const Descriptors& train,
                                const MatcherOptions& options) {
  return Run(query, train, options, /*need_columns=*/false, nullptr);
}

std::vector<cv::DMatch> MatchDescriptors(const Descriptors& query, const Descriptors& train,
                                         const MatcherOptions& options) {
  ColumnBest columns;
  const std::vector<KnnMatch2> knn = Run(query, train, options, options.mutual, &columns);
  std::vector<cv::DMatch> matches;
  matches.reserve(knn.size());
  const bool use_ratio = options.ratio < 1.f;
  for (int q = 0; q < static_cast<int>(knn.size()); ++q) {
    const KnnMatch2& m = knn[q];
    if (m.best < 0) continue;
    if (use_ratio && m.second >= 0 && !(m.best_distance < options.ratio * m.second_distance)) {
      continue;
    }
    if (!(m.best_distance <= options.max_distance)) continue;
    if (options.mutual && columns.query[m.best] != q) continue;
    matches.emplace_back(q, m.best, m.best_distance);
  }
  return matches;
}

}  // namespace dfslam
