// mono_kitti: monocular SLAM on a KITTI odometry sequence (image_0/, times.txt), ORB-SLAM2's
// mono_kitti arguments plus dfslam's options (example_common.h, docs/examples.md).
#include <memory>

#include "example_common.h"

namespace {

const dfslam::examples::ExampleInfo kInfo = {
    "mono_kitti",
    dfslam::SensorType::kMonocular,
    "VOCAB SETTINGS SEQUENCE",
    "Monocular SLAM (dfslam::System) on the left grey images of a KITTI odometry sequence. The\n"
    "trajectory has an arbitrary scale: evaluate with Sim3 alignment.\n",
    "  VOCAB      bag-of-words vocabulary of the descriptor used (Vocabulary/orb.dfvoc)\n"
    "  SETTINGS   settings YAML (Examples/Monocular/KITTI00-02.yaml, KITTI03.yaml, "
    "KITTI04-12.yaml)\n"
    "  SEQUENCE   sequences/XX folder holding times.txt and image_0/\n",
    {3},
    dfslam::TrajectoryFormat::kKitti,
    "CameraTrajectory.txt",
};

}  // namespace

int main(int argc, char** argv) {
  return dfslam::examples::ExampleMain(
      kInfo, argc, argv, [](const dfslam::examples::ExampleArgs& args) {
        return std::make_unique<dfslam::KittiReader>(args.positional[2], /*stereo=*/false);
      });
}
