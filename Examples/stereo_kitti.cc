// stereo_kitti: stereo SLAM on a KITTI odometry sequence (image_0/, image_1/, times.txt),
// ORB-SLAM2's stereo_kitti arguments plus dfslam's options (example_common.h, docs/examples.md).
#include <memory>

#include "example_common.h"

namespace {

const dfslam::examples::ExampleInfo kInfo = {
    "stereo_kitti",
    dfslam::SensorType::kStereo,
    "VOCAB SETTINGS SEQUENCE",
    "Stereo SLAM (dfslam::System) on the rectified grey pairs of a KITTI odometry sequence. The\n"
    "trajectory is metric: evaluate with SE3 alignment.\n",
    "  VOCAB      bag-of-words vocabulary of the descriptor used (Vocabulary/orb.dfvoc)\n"
    "  SETTINGS   settings YAML (Examples/Stereo/KITTI00-02.yaml, KITTI03.yaml, KITTI04-12.yaml)\n"
    "  SEQUENCE   sequences/XX folder holding times.txt, image_0/ and image_1/\n",
    {3},
    dfslam::TrajectoryFormat::kKitti,
    "CameraTrajectory.txt",
};

}  // namespace

int main(int argc, char** argv) {
  return dfslam::examples::ExampleMain(
      kInfo, argc, argv, [](const dfslam::examples::ExampleArgs& args) {
        return std::make_unique<dfslam::KittiReader>(args.positional[2], /*stereo=*/true);
      });
}
