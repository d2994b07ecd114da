// Synthetic bundle-adjustment scenes with exact ground truth, for the optim tests and the
// dfslam_bench_ba benchmark: cameras on an arc looking at a box of points (every camera sees
// every point: a dense reduced camera system) or along a straight trajectory past a wall of
// points (each point seen by nearby cameras only: a banded, sparse one, as in a SLAM map);
// observations with seeded Gaussian pixel noise per pyramid level and optional gross outliers.
#ifndef DFSLAM_OPTIM_SYNTHETIC_SCENE_H_
#define DFSLAM_OPTIM_SYNTHETIC_SCENE_H_

#include <cstdint>
#include <string>
#include <vector>

#include "dfslam/geometry/camera.h"
#include "dfslam/geometry/rigid3.h"
#include "dfslam/optim/types.h"
#include "dfslam/util/random.h"

namespace dfslam {

enum class SyntheticLayout {
  kArc,         // cameras on an arc around a cube of points, all looking at its centre
  kTrajectory,  // cameras along the x axis looking along +z at a slab of points 4-8 m away
};

struct SyntheticSceneOptions {
  SyntheticLayout layout = SyntheticLayout::kArc;  // scene geometry
  double trajectory_step = 0.3;  // kTrajectory: metres between consecutive cameras
  int num_cameras = 20;          // kArc: on an arc of `arc_degrees`; kTrajectory: along x
  int num_points = 2000;         // kArc: uniform in a cube of side `box_size` at the arc's centre
  int observations_per_point = 10;  // random cameras per point among those that see it
  double arc_degrees = 70.0;        // angular extent of the camera arc
  double distance = 6.0;            // arc radius in metres (camera to box centre)
  double box_size = 4.0;            // side of the point cube in metres
  double pixel_noise = 0.0;         // Gaussian sigma in pixels at octave 0 (x scale_factor^octave)
  int num_levels = 8;               // pyramid levels of level_sigma2
  double scale_factor = 1.2;        // pyramid scale factor
  int max_octave = 3;               // octaves drawn uniformly in [0, max_octave]
  bool stereo = false;              // every observation also gets right_x (camera.bf = 40)
  double outlier_fraction = 0.0;    // fraction of observations moved 20-60 px (gross outliers)
  uint64_t seed = 1;                // seed of all random draws

  bool Check(std::string* why) const;
};

struct SyntheticScene {
  Camera camera;                        // 640 x 480, f = 500, no distortion (bf = 40 if stereo)
  std::vector<double> level_sigma2;     // MakeLevelSigma2(scale_factor, num_levels)
  std::vector<Rigid3d> cam_from_world;  // ground truth poses
  std::vector<Eigen::Vector3d> points_in_world;       // ground truth points
  std::vector<ReprojectionObservation> observations;  // noisy measurements
  std::vector<bool> observation_is_outlier;           // true for injected gross outliers

  // The observations of one camera as motion-only BA input; *is_outlier (optional) receives
  // the injected-outlier flags in the same order.
  std::vector<PoseObservation> PoseObservationsOf(int camera_index,
                                                  std::vector<bool>* is_outlier = nullptr) const;
};

SyntheticScene MakeSyntheticScene(const SyntheticSceneOptions& options);

// b_from_a composed with a random rotation of `rotation_degrees` about a random axis and a
// random translation of norm `translation` (applied on the left, in frame b).
Rigid3d PerturbPose(const Rigid3d& b_from_a, double rotation_degrees, double translation,
                    Random* random);

// Adds isotropic Gaussian noise of `sigma` (per axis) to every point.
void PerturbPoints(double sigma, Random* random, std::vector<Eigen::Vector3d>* points);

}  // namespace dfslam

#endif  // DFSLAM_OPTIM_SYNTHETIC_SCENE_H_
