#include "match/search_utils.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace dfslam {

namespace {

bool Fail(std::string* why, const std::string& message) {
  if (why != nullptr) *why = message;
  return false;
}

bool IsRatio(double r) { return std::isfinite(r) && r > 0.0 && r <= 1.0; }

}  // namespace

bool SearchThresholds::Check(std::string* why) const {
  if (!std::isfinite(strict) || !(strict > 0.0)) return Fail(why, "strict must be > 0");
  if (!std::isfinite(loose) || loose < strict) return Fail(why, "loose must be >= strict");
  return true;
}

bool LocalMapSearchOptions::Check(std::string* why) const {
  if (!IsRatio(ratio)) return Fail(why, "ratio must be in (0, 1]");
  if (!(radius_factor > 0.0)) return Fail(why, "radius_factor must be > 0");
  if (!(narrow_radius > 0.0) || !(wide_radius > 0.0)) {
    return Fail(why, "narrow_radius and wide_radius must be > 0");
  }
  return true;
}

bool FrameToFrameSearchOptions::Check(std::string* why) const {
  if (!(radius > 0.0)) return Fail(why, "radius must be > 0");
  return true;
}

bool KeyFrameProjectionSearchOptions::Check(std::string* why) const {
  if (!(radius > 0.0)) return Fail(why, "radius must be > 0");
  if (!(max_distance > 0.0)) return Fail(why, "max_distance must be > 0");
  return true;
}

bool BowSearchOptions::Check(std::string* why) const {
  if (!IsRatio(ratio)) return Fail(why, "ratio must be in (0, 1]");
  return true;
}

bool InitializationSearchOptions::Check(std::string* why) const {
  if (!IsRatio(ratio)) return Fail(why, "ratio must be in (0, 1]");
  if (!(window > 0.0)) return Fail(why, "window must be > 0");
  if (max_level < 0) return Fail(why, "max_level must be >= 0");
  return true;
}

bool StereoMatchOptions::Check(std::string* why) const {
  if (!(row_tolerance >= 0.0)) return Fail(why, "row_tolerance must be >= 0");
  if (sad_half_window < 1) return Fail(why, "sad_half_window must be >= 1");
  if (sad_search_half_range < 1) return Fail(why, "sad_search_half_range must be >= 1");
  if (!(outlier_factor > 0.0)) return Fail(why, "outlier_factor must be > 0");
  if (!(min_depth_baselines > 0.0)) return Fail(why, "min_depth_baselines must be > 0");
  return true;
}

bool TriangulationSearchOptions::Check(std::string* why) const {
  if (!IsRatio(ratio)) return Fail(why, "ratio must be in (0, 1]");
  if (!(epipole_min_distance2 >= 0.0)) return Fail(why, "epipole_min_distance2 must be >= 0");
  return true;
}

bool FuseOptions::Check(std::string* why) const {
  if (!(radius > 0.0)) return Fail(why, "radius must be > 0");
  return true;
}

namespace match_internal {

void CheckDescriptorType(const Descriptors& d, DescriptorType type, const char* what) {
  CHECK(d.type == type) << what << ": descriptors are " << DescriptorTypeName(d.type)
                        << ", the thresholds are for " << DescriptorTypeName(type);
  if (d.empty()) return;
  CHECK(d.data.type() == DescriptorMatType(type) && d.data.cols == DescriptorCols(type) &&
        d.data.isContinuous())
      << what << ": descriptor matrix has the wrong layout for " << DescriptorTypeName(type);
}

int RotationHistogram::BinOf(double angle1_deg, double angle2_deg) {
  double rot = std::fmod(angle1_deg - angle2_deg, 360.0);
  if (rot < 0.0) rot += 360.0;
  int bin = static_cast<int>(std::lround(rot * kRotationHistogramBins / 360.0));
  if (bin >= kRotationHistogramBins) bin = 0;
  return bin;
}

void RotationHistogram::Add(float angle1_deg, float angle2_deg, int id) {
  bins_[BinOf(angle1_deg, angle2_deg)].push_back(id);
}

std::vector<int> RotationHistogram::Rejected() const {
  // The three most populated bins (ORB-SLAM2 ComputeThreeMaxima), first index wins ties.
  int best[3] = {-1, -1, -1};
  size_t count[3] = {0, 0, 0};
  for (int b = 0; b < kRotationHistogramBins; ++b) {
    const size_t n = bins_[b].size();
    if (n > count[0]) {
      best[2] = best[1], count[2] = count[1];
      best[1] = best[0], count[1] = count[0];
      best[0] = b, count[0] = n;
    } else if (n > count[1]) {
      best[2] = best[1], count[2] = count[1];
      best[1] = b, count[1] = n;
    } else if (n > count[2]) {
      best[2] = b, count[2] = n;
    }
  }
  if (static_cast<double>(count[1]) < 0.1 * static_cast<double>(count[0])) {
    best[1] = best[2] = -1;
  } else if (static_cast<double>(count[2]) < 0.1 * static_cast<double>(count[0])) {
    best[2] = -1;
  }
  std::vector<int> rejected;
  for (int b = 0; b < kRotationHistogramBins; ++b) {
    if (b == best[0] || b == best[1] || b == best[2]) continue;
    rejected.insert(rejected.end(), bins_[b].begin(), bins_[b].end());
  }
  return rejected;
}

}  // namespace match_internal
}  // namespace dfslam
