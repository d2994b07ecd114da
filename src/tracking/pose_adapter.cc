#include "tracking/pose_adapter.h"

#include "dfslam/util/logging.h"

namespace dfslam::tracking {

bool IsMapped(const MapPoint& point, const TemporaryPoints& temporaries) {
  return temporaries.count(&point) == 0 && point.NumObservations() > 0;
}

std::vector<PoseObservation> MakePoseObservations(const Frame& frame, std::vector<int>* indices) {
  const FrameFeatures& features = frame.features();
  std::vector<PoseObservation> observations;
  if (indices != nullptr) indices->clear();
  for (int i = 0; i < frame.size(); ++i) {
    const std::shared_ptr<MapPoint>& point = frame.map_point(i);
    if (point == nullptr) continue;
    const cv::KeyPoint& kp = features.undistorted(i);
    PoseObservation observation;
    observation.pixel = Eigen::Vector2d(kp.pt.x, kp.pt.y);
    // A near RGB-D point can have a negative virtual right x, which PoseObservation reads as
    // monocular; it then simply contributes a 2-D residual.
    observation.right_x = features.HasDepth(i) ? features.right_x(i) : -1.0;
    observation.octave = kp.octave;
    observation.point_in_world = point->position();
    observations.push_back(observation);
    if (indices != nullptr) indices->push_back(i);
  }
  return observations;
}

PoseOptimizationResult OptimizeFramePose(const PoseOptimizationOptions& options, Frame* frame) {
  CHECK(frame != nullptr);
  const FrameFeatures& features = frame->features();
  std::vector<int> indices;
  const std::vector<PoseObservation> observations = MakePoseObservations(*frame, &indices);
  std::vector<double> level_sigma2(features.num_levels());
  for (int l = 0; l < features.num_levels(); ++l) level_sigma2[l] = features.LevelSigma2(l);

  Rigid3d cam_from_world = frame->cam_from_world();
  std::vector<bool> outliers;
  const PoseOptimizationResult result = OptimizePose(features.camera(), level_sigma2, observations,
                                                     &cam_from_world, &outliers, options);
  if (result.optimized) frame->SetPose(cam_from_world);
  for (size_t k = 0; k < indices.size(); ++k) {
    frame->SetOutlier(indices[k], k < outliers.size() && outliers[k]);
  }
  VLOG(2) << "frame " << frame->index() << ": pose BA over " << observations.size()
          << " correspondences, " << result.num_inliers << " inliers";
  return result;
}

DiscardResult DiscardOutliers(const TemporaryPoints& temporaries, Frame* frame) {
  CHECK(frame != nullptr);
  DiscardResult result;
  for (int i = 0; i < frame->size(); ++i) {
    const std::shared_ptr<MapPoint> point = frame->map_point(i);
    if (point == nullptr) continue;
    if (frame->IsOutlier(i)) {
      frame->ClearMapPoint(i);
      result.discarded.push_back(point);
      continue;
    }
    ++result.remaining;
    if (IsMapped(*point, temporaries)) ++result.remaining_mapped;
  }
  return result;
}

}  // namespace dfslam::tracking
