#include "tracking/stereo_initializer.h"

#include <optional>

#include "dfslam/map/map_point.h"
#include "dfslam/util/logging.h"

namespace dfslam::tracking {

int CountDepthMeasurements(const Frame& frame) {
  int n = 0;
  for (int i = 0; i < frame.size(); ++i) {
    if (frame.features().HasDepth(i)) ++n;
  }
  return n;
}

std::shared_ptr<KeyFrame> InitializeFromDepth(int min_points, const Vocabulary& vocabulary,
                                              Map* map, Frame* frame) {
  CHECK(map != nullptr && frame != nullptr);
  const int measurements = CountDepthMeasurements(*frame);
  if (measurements <= min_points) {
    VLOG(1) << "frame " << frame->index() << ": " << measurements
            << " depth measurements, too few to initialise";
    return nullptr;
  }
  frame->SetPose(Rigid3d());
  frame->ComputeBow(vocabulary);
  std::shared_ptr<KeyFrame> keyframe = map->NewKeyFrame(*frame);
  map->AddKeyFrame(keyframe);
  for (int i = 0; i < frame->size(); ++i) {
    const std::optional<Eigen::Vector3d> position = frame->UnprojectStereo(i);
    if (!position) continue;
    std::shared_ptr<MapPoint> point = map->NewMapPoint(*position, keyframe);
    Associate(keyframe, i, point);
    point->ComputeDistinctiveDescriptor();
    point->UpdateNormalAndDepth();
    map->AddMapPoint(point);
    frame->SetMapPoint(i, std::move(point));
  }
  map->AddKeyFrameOrigin(keyframe);
  LOG(INFO) << "New map from frame " << frame->index() << " with " << map->NumMapPoints()
            << " points";
  return keyframe;
}

}  // namespace dfslam::tracking
