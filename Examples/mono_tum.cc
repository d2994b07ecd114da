// mono_tum: monocular SLAM on a TUM RGB-D sequence folder (rgb.txt + rgb/), ORB-SLAM2's
// mono_tum arguments plus dfslam's options (example_common.h, docs/examples.md).
#include <memory>

#include "example_common.h"

namespace {

const dfslam::examples::ExampleInfo kInfo = {
    "mono_tum",
    dfslam::SensorType::kMonocular,
    "VOCAB SETTINGS SEQUENCE",
    "Monocular SLAM (dfslam::System) on the colour images of a TUM RGB-D sequence. The map and "
    "the\n"
    "trajectory have an arbitrary scale: evaluate with Sim3 alignment (dfslam_eval --align "
    "sim3).\n",
    "  VOCAB      bag-of-words vocabulary of the descriptor used (Vocabulary/orb.dfvoc)\n"
    "  SETTINGS   settings YAML (Examples/Monocular/TUM1.yaml, or the settings.yaml that\n"
    "             dfslam_synth writes next to a rendered sequence)\n"
    "  SEQUENCE   sequence folder holding rgb.txt and rgb/\n",
    {3},
    dfslam::TrajectoryFormat::kTum,
    "CameraTrajectory.txt",
};

}  // namespace

int main(int argc, char** argv) {
  return dfslam::examples::ExampleMain(kInfo, argc, argv,
                                       [](const dfslam::examples::ExampleArgs& args) {
                                         return std::make_unique<dfslam::TumReader>(
                                             dfslam::TumReader::Monocular(args.positional[2]));
                                       });
}
