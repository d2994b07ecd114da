// The load-time check of a reduced-precision TFeat network against fp32, and the choice of
// precision with its fallback (CreateTFeatNetwork's second half; tfeat.h describes both).
#include "feature/tfeat_precision.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <utility>

#include "dfslam/feature/patch.h"
#include "dfslam/feature/tfeat.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/random.h"

namespace dfslam {
namespace {

constexpr uint64_t kPrecisionCheckSeed = 20161105;  // fixed: the same patches on every run
constexpr int kTextureSide = 256;

// Blurred noise at two scales with a few solid shapes: corners, edges and blobs, like the
// neighbourhoods of detected keypoints.
cv::Mat CheckTexture(Random* random) {
  cv::Mat fine(kTextureSide, kTextureSide, CV_32FC1),
      coarse(kTextureSide / 8, kTextureSide / 8, CV_32FC1);
  for (int y = 0; y < fine.rows; ++y) {
    for (int x = 0; x < fine.cols; ++x) fine.at<float>(y, x) = random->Uniform(0, 255);
  }
  for (int y = 0; y < coarse.rows; ++y) {
    for (int x = 0; x < coarse.cols; ++x) coarse.at<float>(y, x) = random->Uniform(0, 255);
  }
  cv::GaussianBlur(fine, fine, cv::Size(0, 0), 1.5);
  cv::resize(coarse, coarse, fine.size(), 0, 0, cv::INTER_CUBIC);
  cv::Mat mixed = 0.5 * fine + 0.5 * coarse, image;
  mixed.convertTo(image, CV_8UC1);
  for (int i = 0; i < 12; ++i) {
    // One draw per declarator, in the order GCC evaluated the former calls' arguments (right to
    // left; clang goes left to right): draws as arguments of one call made the texture depend on
    // the compiler.
    const int corner_y = random->UniformInt(0, kTextureSide - 40),
              corner_x = random->UniformInt(0, kTextureSide - 40);
    const cv::Point corner(corner_x, corner_y);
    const cv::Scalar shade(random->UniformInt(0, 1) == 0 ? random->UniformInt(0, 50)
                                                         : random->UniformInt(200, 255));
    if (i % 2 == 0) {
      const int height = random->UniformInt(12, 40), width = random->UniformInt(12, 40);
      cv::rectangle(image, cv::Rect(corner, cv::Size(width, height)), shade, cv::FILLED);
    } else {
      cv::circle(image, corner + cv::Point(20, 20), random->UniformInt(6, 18), shade, cv::FILLED);
    }
  }
  return image;
}

// Squared L2 distance of two 128-D rows.
double Distance(const float* a, const float* b) {
  double sum = 0.0;
  for (int k = 0; k < kTFeatOutputs; ++k) {
    const double d = static_cast<double>(a[k]) - b[k];
    sum += d * d;
  }
  return std::sqrt(sum);
}

// distances(i, j) = L2 distance of query i and database row j.
cv::Mat DistanceMatrix(const cv::Mat& queries, const cv::Mat& database) {
  cv::Mat distances(queries.rows, database.rows, CV_64FC1);
  for (int i = 0; i < queries.rows; ++i) {
    for (int j = 0; j < database.rows; ++j) {
      distances.at<double>(i, j) = Distance(queries.ptr<float>(i), database.ptr<float>(j));
    }
  }
  return distances;
}

int NearestColumn(const cv::Mat& distances, int row) {
  cv::Point min_at;
  cv::minMaxLoc(distances.row(row), nullptr, nullptr, &min_at);
  return min_at.x;
}

std::string DescribeFailure(const TFeatPrecisionCheck& c) {
  std::ostringstream out;
  out << "nearest neighbours agree with fp32 for " << 100.0 * c.nn_agreement << "% of "
      << c.num_queries << " patches (need >= " << 100.0 * kTFeatMinNnAgreement
      << "%), distances differ by up to " << c.max_distance_difference << " (need < "
      << TFeatMaxDistanceDifference(c.precision) << ")";
  return out.str();
}

}  // namespace

double TFeatMaxDistanceDifference(TFeatPrecision precision) {
  return precision == TFeatPrecision::kInt8 ? 0.05 : 0.02;
}

void TFeatPrecisionCheckInput(cv::Mat* database, cv::Mat* queries) {
  Random random(kPrecisionCheckSeed);
  const cv::Mat image = CheckTexture(&random);
  std::vector<PatchSpec> base(kTFeatPrecisionCheckPatches), moved(kTFeatPrecisionCheckPatches);
  for (int i = 0; i < kTFeatPrecisionCheckPatches; ++i) {
    PatchSpec& s = base[i];
    s.x = random.Uniform(48, kTextureSide - 48);
    s.y = random.Uniform(48, kTextureSide - 48);
    s.angle_deg = random.Uniform(0, 360);
    s.scale = random.Uniform(0.8, 1.3);
    PatchSpec& m = moved[i];
    m = s;
    m.x += random.Uniform(-1.5, 1.5);
    m.y += random.Uniform(-1.5, 1.5);
    m.angle_deg += random.Uniform(-8, 8);
    m.scale *= random.Uniform(0.93, 1.07);
  }
  *database = NormalizePatches(CutPatches(image, base));
  *queries = NormalizePatches(CutPatches(image, moved));
}

TFeatPrecisionCheck CheckTFeatPrecision(TFeatNetwork& candidate, TFeatNetwork& reference) {
  cv::Mat database, queries;
  TFeatPrecisionCheckInput(&database, &queries);
  const cv::Mat want = DistanceMatrix(RunTFeat(reference, queries), RunTFeat(reference, database));
  const cv::Mat got = DistanceMatrix(RunTFeat(candidate, queries), RunTFeat(candidate, database));
  TFeatPrecisionCheck c;
  c.precision = candidate.precision();
  c.num_queries = queries.rows;
  int same = 0;
  for (int i = 0; i < queries.rows; ++i) same += NearestColumn(want, i) == NearestColumn(got, i);
  c.nn_agreement = static_cast<double>(same) / queries.rows;
  cv::Mat diff;
  cv::absdiff(want, got, diff);
  cv::minMaxLoc(diff, nullptr, &c.max_distance_difference);
  if (cv::checkRange(got)) {
    c.passed = c.nn_agreement >= kTFeatMinNnAgreement &&
               c.max_distance_difference < TFeatMaxDistanceDifference(c.precision);
  } else {
    c.max_distance_difference = std::numeric_limits<double>::infinity();  // NaN outputs
  }
  if (!c.passed) c.problem = DescribeFailure(c);
  return c;
}

namespace tfeat_internal {

std::unique_ptr<TFeatNetwork> ChooseTFeatPrecision(
    std::unique_ptr<TFeatNetwork> fp32, const TFeatWeights& weights, const NativeTFeatOptions& base,
    TFeatPrecision requested, const std::string& model_path, TFeatSelfCheck* check) {
  check->requested = requested;
  check->used = TFeatPrecision::kFp32;
  if (requested == TFeatPrecision::kFp32) return fp32;
  const bool by_name = requested != TFeatPrecision::kAuto;
  std::vector<TFeatPrecision> order = {TFeatPrecision::kInt8, TFeatPrecision::kBf16};
  if (by_name) order = {requested};
  for (TFeatPrecision precision : order) {
    NativeTFeatOptions options = base;
    options.precision = precision;
    std::string why;
    TFeatPrecisionCheck result;
    result.precision = precision;
    std::unique_ptr<TFeatNetwork> candidate;
    if (options.Check(&why)) {
      candidate = CreateNativeTFeatNetwork(weights, options);
      result = CheckTFeatPrecision(*candidate, *fp32);
    } else {
      result.problem = why;
    }
    check->precision_checks.push_back(result);
    if (result.passed) {
      VLOG(1) << model_path << ": TFeat " << candidate->Describe() << " agrees with fp32 (nearest "
              << "neighbours " << 100.0 * result.nn_agreement << "%, distances within "
              << result.max_distance_difference << ")";
      check->used = precision;
      return candidate;
    }
    if (by_name) {
      check->warning = std::string("TFeat precision ") + TFeatPrecisionName(precision) +
                       " not used: " + result.problem + "; using fp32 (" + fp32->Describe() + ")";
      LOG(WARNING) << model_path << ": " << check->warning;
    } else {
      VLOG(1) << model_path << ": TFeat precision auto skips " << TFeatPrecisionName(precision)
              << ": " << result.problem;
    }
  }
  return fp32;
}

}  // namespace tfeat_internal
}  // namespace dfslam
