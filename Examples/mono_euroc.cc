// mono_euroc: monocular SLAM on EuRoC MAV cam0 images, either ORB-SLAM2's way (image folder +
// timestamps file) or from the mav0 folder; dfslam's options (example_common.h, docs/examples.md).
#include <memory>

#include "example_common.h"

namespace {

const dfslam::examples::ExampleInfo kInfo = {
    "mono_euroc",
    dfslam::SensorType::kMonocular,
    "VOCAB SETTINGS (IMAGE_FOLDER TIMES_FILE | MAV0)",
    "Monocular SLAM (dfslam::System) on the cam0 images of a EuRoC MAV sequence. The trajectory\n"
    "has an arbitrary scale: evaluate with Sim3 alignment (dfslam_eval --align sim3).\n",
    "  VOCAB          bag-of-words vocabulary of the descriptor used (Vocabulary/orb.dfvoc)\n"
    "  SETTINGS       settings YAML (Examples/Monocular/EuRoC.yaml with the published cam0\n"
    "                 calibration, or the settings.yaml of a rendered sequence)\n"
    "  IMAGE_FOLDER   folder of <ns>.png images (mav0/cam0/data), as ORB-SLAM2\n"
    "  TIMES_FILE     one integer nanosecond timestamp per line (ORB-SLAM2's EuRoC_TimeStamps,\n"
    "                 or the timestamps.txt of a rendered sequence); only these frames are run\n"
    "  MAV0           instead of the two above: the sequence folder holding mav0/ (or mav0/\n"
    "                 itself); every frame of mav0/cam0/data.csv is run\n",
    {3, 4},
    dfslam::TrajectoryFormat::kEuroc,
    "CameraTrajectory.csv",
};

}  // namespace

int main(int argc, char** argv) {
  return dfslam::examples::ExampleMain(
      kInfo, argc, argv,
      [](const dfslam::examples::ExampleArgs& args) -> std::unique_ptr<dfslam::DatasetReader> {
        if (args.positional.size() == 4) {
          return std::make_unique<dfslam::examples::TimesFileReader>(args.positional[2], "",
                                                                     args.positional[3]);
        }
        return std::make_unique<dfslam::EurocReader>(args.positional[2], /*stereo=*/false);
      });
}
