// SystemObserver: how a live viewer (dfslam::viewer::Viewer, docs/viewer.md) or any app follows
// a System without slowing it. System::SetObserver(&observer); after every Track* call the
// System hands the observer a TrackedFrame in the tracking thread. The observer must return
// quickly: copy what it needs (only when it wants a snapshot) and do the work in its own thread.
//
// Lifetime: the observer must outlive its attachment. SetObserver(other or nullptr) and
// ~System call OnDetach(), after which the observer must not touch the map any more.
#ifndef DFSLAM_SYSTEM_SYSTEM_OBSERVER_H_
#define DFSLAM_SYSTEM_SYSTEM_OBSERVER_H_

#include <opencv2/core.hpp>
#include <optional>

#include "dfslam/geometry/rigid3.h"
#include "dfslam/map/frame.h"
#include "dfslam/map/map.h"
#include "dfslam/tracking/tracker.h"

namespace dfslam {

// Valid only during the OnFrame call (pointers into the System).
struct TrackedFrame {
  const cv::Mat* image = nullptr;  // the image given to Track* (the left one for stereo)
  const Frame* frame = nullptr;    // the frame as tracked (keypoints, matched map points)
  TrackingState state = TrackingState::kNoImagesYet;
  std::optional<Rigid3d> cam_from_world;  // when tracked
  // The System's map: the observer may read it from its own thread (every accessor locks)
  // until OnDetach().
  const Map* map = nullptr;
  double tracking_ms = 0.0;  // this Track* call
  int frames = 0, frames_tracked = 0, resets = 0, relocalizations = 0, loops_closed = 0;
  // True once, after Shutdown(): the final map, no image or frame; take a snapshot now.
  bool final = false;
};

class SystemObserver {
 public:
  virtual ~SystemObserver() = default;
  // Tracking thread, after each Track* (and once with final = true after Shutdown()).
  virtual void OnFrame(const TrackedFrame& frame) = 0;
  // The System lets go: return only when no thread of the observer reads the map any more.
  virtual void OnDetach() = 0;
};

}  // namespace dfslam

#endif  // DFSLAM_SYSTEM_SYSTEM_OBSERVER_H_
