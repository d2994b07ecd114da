// Links the installed library and checks a couple of results, so a broken package fails.
#include <cmath>
#include <cstdio>

#include "dfslam/geometry/camera.h"
#include "dfslam/util/types.h"

int main() {
  dfslam::Camera camera;
  camera.width = 640;
  camera.height = 480;
  camera.fx = camera.fy = 500.0;
  camera.cx = 320.0;
  camera.cy = 240.0;
  camera.distortion = {0.1, -0.05, 0.001, 0.0, 0.0};
  const Eigen::Vector2d pixel(100.0, 50.0);
  const double error = (camera.DistortPixel(camera.UndistortPixel(pixel)) - pixel).norm();
  std::string why;
  if (!camera.Check(&why) || !(error < 1e-8)) {
    std::printf("consumer: FAILED (round trip error %g, %s)\n", error, why.c_str());
    return 1;
  }
  std::printf("consumer: ok (%s), round trip error %.2e\n",
              dfslam::DescriptorTypeName(dfslam::DescriptorType::kTFeat), error);
  return 0;
}
