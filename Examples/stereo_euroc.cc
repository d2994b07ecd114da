// stereo_euroc: stereo SLAM on EuRoC MAV cam0/cam1 pairs, either ORB-SLAM2's way (left folder,
// right folder, timestamps file) or from the mav0 folder; dfslam's options (example_common.h,
// docs/examples.md). Raw pairs are rectified by the System with the LEFT.* / RIGHT.* block of the
// settings, as ORB-SLAM2's stereo_euroc does.
#include <memory>

#include "example_common.h"

namespace {

const dfslam::examples::ExampleInfo kInfo = {
    "stereo_euroc",
    dfslam::SensorType::kStereo,
    "VOCAB SETTINGS (LEFT_FOLDER RIGHT_FOLDER TIMES_FILE | MAV0)",
    "Stereo SLAM (dfslam::System) on the cam0 / cam1 pairs of a EuRoC MAV sequence. Raw images "
    "are\n"
    "rectified with the LEFT.* / RIGHT.* block of SETTINGS (Examples/Stereo/EuRoC.yaml); without\n"
    "that block the pairs must already be rectified (rendered sequences). The trajectory is\n"
    "metric: evaluate with SE3 alignment.\n",
    "  VOCAB          bag-of-words vocabulary of the descriptor used (Vocabulary/orb.dfvoc)\n"
    "  SETTINGS       settings YAML (Examples/Stereo/EuRoC.yaml, or the settings.yaml of a\n"
    "                 rendered sequence)\n"
    "  LEFT_FOLDER    folder of left <ns>.png images (mav0/cam0/data), as ORB-SLAM2\n"
    "  RIGHT_FOLDER   folder of right <ns>.png images (mav0/cam1/data), same names\n"
    "  TIMES_FILE     one integer nanosecond timestamp per line (ORB-SLAM2's EuRoC_TimeStamps,\n"
    "                 or the timestamps.txt of a rendered sequence)\n"
    "  MAV0           instead of the three above: the sequence folder holding mav0/ (or mav0/\n"
    "                 itself); cam0 and cam1 entries of data.csv are paired by timestamp\n",
    {3, 5},
    dfslam::TrajectoryFormat::kEuroc,
    "CameraTrajectory.csv",
};

}  // namespace

int main(int argc, char** argv) {
  return dfslam::examples::ExampleMain(
      kInfo, argc, argv,
      [](const dfslam::examples::ExampleArgs& args) -> std::unique_ptr<dfslam::DatasetReader> {
        if (args.positional.size() == 5) {
          return std::make_unique<dfslam::examples::TimesFileReader>(
              args.positional[2], args.positional[3], args.positional[4]);
        }
        return std::make_unique<dfslam::EurocReader>(args.positional[2], /*stereo=*/true);
      });
}
