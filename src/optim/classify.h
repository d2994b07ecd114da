// Private helper of module `optim`: the unrobustified chi-square of one measurement, used to
// classify outliers between passes.
#ifndef DFSLAM_SRC_OPTIM_CLASSIFY_H_
#define DFSLAM_SRC_OPTIM_CLASSIFY_H_

#include <Eigen/Core>
#include <limits>

#include "dfslam/optim/residuals.h"

namespace dfslam::optim_internal {

// e^T Omega e of a mono (right_x < 0) or stereo measurement of the camera-frame point x_cam;
// +infinity when the point is not in front of the camera (z <= 0).
inline double MeasurementChi2(const PinholeIntrinsics& k, const Eigen::Vector2d& pixel,
                              double right_x, double sqrt_information,
                              const Eigen::Vector3d& x_cam) {
  if (!(x_cam.z() > 0.0)) return std::numeric_limits<double>::infinity();
  if (right_x < 0.0) {
    double r[2];
    ProjectionResidual<2, double>(k, pixel, sqrt_information, x_cam, r);
    return r[0] * r[0] + r[1] * r[1];
  }
  double r[3];
  ProjectionResidual<3, double>(k, Eigen::Vector3d(pixel.x(), pixel.y(), right_x), sqrt_information,
                                x_cam, r);
  return r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
}

}  // namespace dfslam::optim_internal

#endif  // DFSLAM_SRC_OPTIM_CLASSIFY_H_
