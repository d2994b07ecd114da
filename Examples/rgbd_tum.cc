// rgbd_tum: RGB-D SLAM on a TUM RGB-D sequence folder with an association file, ORB-SLAM2's
// rgbd_tum arguments plus dfslam's options (example_common.h, docs/examples.md).
#include <memory>

#include "example_common.h"

namespace {

const dfslam::examples::ExampleInfo kInfo = {
    "rgbd_tum",
    dfslam::SensorType::kRgbd,
    "VOCAB SETTINGS SEQUENCE [ASSOCIATIONS]",
    "RGB-D SLAM (dfslam::System) on a TUM RGB-D sequence: colour images and registered 16-bit\n"
    "depth (DepthMapFactor of SETTINGS). The trajectory is metric: evaluate with SE3 alignment.\n",
    "  VOCAB          bag-of-words vocabulary of the descriptor used (Vocabulary/orb.dfvoc)\n"
    "  SETTINGS       settings YAML (Examples/RGB-D/TUM1.yaml, or the settings.yaml that\n"
    "                 dfslam_synth writes next to a rendered sequence)\n"
    "  SEQUENCE       sequence folder holding rgb/ and depth/\n"
    "  ASSOCIATIONS   association file, \"t_rgb rgb/x.png t_depth depth/x.png\" per line (as\n"
    "                 ORB-SLAM2). Without it, SEQUENCE/rgb.txt and depth.txt are associated\n"
    "                 (nearest timestamps within 0.02 s, as TUM's associate.py)\n",
    {3, 4},
    dfslam::TrajectoryFormat::kTum,
    "CameraTrajectory.txt",
};

}  // namespace

int main(int argc, char** argv) {
  return dfslam::examples::ExampleMain(
      kInfo, argc, argv, [](const dfslam::examples::ExampleArgs& args) {
        const std::string associations = args.positional.size() > 3 ? args.positional[3] : "";
        return std::make_unique<dfslam::TumReader>(
            dfslam::TumReader::Rgbd(args.positional[2], associations));
      });
}
