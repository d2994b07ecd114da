#include "dfslam/eval/association.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <tuple>

namespace dfslam::eval {

bool AssociationOptions::Check(std::string* why) const {
  std::ostringstream problem;
  if (!std::isfinite(max_difference) || max_difference <= 0.0) {
    problem << "max_difference must be a positive number of seconds, got " << max_difference;
  } else if (!std::isfinite(time_offset)) {
    problem << "time_offset must be finite, got " << time_offset;
  }
  if (problem.str().empty()) return true;
  if (why != nullptr) *why = problem.str();
  return false;
}

namespace {

struct Candidate {
  double abs_dt;
  int est_index;
  int gt_index;
};

}  // namespace

Association AssociateByTimestamp(const Trajectory& estimate, const Trajectory& ground_truth,
                                 const AssociationOptions& options) {
  // Ground-truth indices in time order, so that the candidates of one estimate are a range.
  std::vector<int> gt_order(ground_truth.size());
  std::iota(gt_order.begin(), gt_order.end(), 0);
  std::stable_sort(gt_order.begin(), gt_order.end(), [&](int a, int b) {
    return ground_truth[a].timestamp < ground_truth[b].timestamp;
  });
  std::vector<double> gt_times(gt_order.size());
  for (size_t k = 0; k < gt_order.size(); ++k) gt_times[k] = ground_truth[gt_order[k]].timestamp;

  std::vector<Candidate> candidates;
  for (int i = 0; i < static_cast<int>(estimate.size()); ++i) {
    const double t = estimate[i].timestamp + options.time_offset;
    auto it = std::lower_bound(gt_times.begin(), gt_times.end(), t - options.max_difference);
    for (; it != gt_times.end() && *it <= t + options.max_difference; ++it) {
      const double abs_dt = std::abs(*it - t);
      if (abs_dt <= options.max_difference) {
        candidates.push_back({abs_dt, i, gt_order[it - gt_times.begin()]});
      }
    }
  }
  // Closest pairs first; ties broken by index so the result does not depend on sort internals.
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    return std::tie(a.abs_dt, a.est_index, a.gt_index) <
           std::tie(b.abs_dt, b.est_index, b.gt_index);
  });

  std::vector<char> est_used(estimate.size(), 0);
  std::vector<char> gt_used(ground_truth.size(), 0);
  Association association;
  for (const Candidate& c : candidates) {
    if (est_used[c.est_index] || gt_used[c.gt_index]) continue;
    est_used[c.est_index] = 1;
    gt_used[c.gt_index] = 1;
    association.matches.push_back({c.est_index, c.gt_index});
  }
  std::sort(association.matches.begin(), association.matches.end(),
            [&](const PoseMatch& a, const PoseMatch& b) {
              return std::tie(estimate[a.est_index].timestamp, a.est_index) <
                     std::tie(estimate[b.est_index].timestamp, b.est_index);
            });
  const int num_matches = static_cast<int>(association.matches.size());
  association.num_unmatched_estimates = static_cast<int>(estimate.size()) - num_matches;
  association.num_unmatched_ground_truth = static_cast<int>(ground_truth.size()) - num_matches;
  return association;
}

}  // namespace dfslam::eval
