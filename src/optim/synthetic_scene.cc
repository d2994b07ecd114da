#include "dfslam/optim/synthetic_scene.h"

#include <glog/logging.h>

#include <algorithm>
#include <cmath>

namespace dfslam {

bool SyntheticSceneOptions::Check(std::string* why) const {
  auto fail = [why](const char* message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (num_cameras < 1 || num_points < 0) return fail("SyntheticSceneOptions: bad counts");
  if (observations_per_point < 1) {
    return fail("SyntheticSceneOptions.observations_per_point must be >= 1");
  }
  if (!(trajectory_step > 0.0)) return fail("SyntheticSceneOptions.trajectory_step must be > 0");
  if (!(distance > box_size) || !(box_size > 0.0)) {
    return fail("SyntheticSceneOptions: need distance > box_size > 0");
  }
  if (pixel_noise < 0.0 || scale_factor < 1.0 || num_levels < 1 || max_octave < 0 ||
      max_octave >= num_levels) {
    return fail("SyntheticSceneOptions: bad noise or pyramid settings");
  }
  if (outlier_fraction < 0.0 || outlier_fraction > 1.0) {
    return fail("SyntheticSceneOptions.outlier_fraction must be in [0, 1]");
  }
  return true;
}

namespace {

// Several draws are never arguments of one call: the order in which a call's arguments are
// evaluated is unspecified (GCC evaluates them right to left, clang left to right), so the same
// seed gave each compiler another scene. One draw per declarator, in GCC's order (z, y, x), keeps
// the scenes the tests were tuned on.
Eigen::Vector3d RandomUnitVector(Random* random) {
  const double z = random->Gaussian(), y = random->Gaussian(), x = random->Gaussian();
  const Eigen::Vector3d v(x, y, z);
  return v.norm() > 1e-12 ? Eigen::Vector3d(v.normalized()) : Eigen::Vector3d::UnitX();
}

// cam_from_world of a camera at `position` looking at the origin, image y along world +y.
Rigid3d LookAtOrigin(const Eigen::Vector3d& position) {
  const Eigen::Vector3d z = (-position).normalized();
  const Eigen::Vector3d x = Eigen::Vector3d::UnitY().cross(z).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d world_from_cam_rotation;
  world_from_cam_rotation << x, y, z;
  const Rigid3d world_from_cam(Eigen::Quaterniond(world_from_cam_rotation), position);
  return world_from_cam.Inverse();
}

void AddObservations(const SyntheticSceneOptions& options, int point_index, Random* random,
                     SyntheticScene* scene) {
  const Eigen::Vector3d& point = scene->points_in_world[point_index];
  std::vector<int> visible;
  for (int c = 0; c < options.num_cameras; ++c) {
    const Eigen::Vector3d x_cam = scene->cam_from_world[c] * point;
    if (x_cam.z() > 0.1 && scene->camera.InImage(scene->camera.Project(x_cam), 5.0)) {
      visible.push_back(c);
    }
  }
  std::shuffle(visible.begin(), visible.end(), random->engine());
  if (static_cast<int>(visible.size()) > options.observations_per_point) {
    visible.resize(options.observations_per_point);
  }
  std::sort(visible.begin(), visible.end());
  for (int c : visible) {
    const Eigen::Vector3d x_cam = scene->cam_from_world[c] * point;
    ReprojectionObservation obs;
    obs.pose_index = c;
    obs.point_index = point_index;
    obs.octave = random->UniformInt(0, options.max_octave);
    const double sigma = options.pixel_noise * std::pow(options.scale_factor, obs.octave);
    const Eigen::Vector2d ideal = scene->camera.Project(x_cam);
    const double noise_y = random->Gaussian(0, sigma), noise_x = random->Gaussian(0, sigma);
    obs.pixel = ideal + Eigen::Vector2d(noise_x, noise_y);
    if (options.stereo) {
      obs.right_x = scene->camera.RightX(ideal.x(), x_cam.z()) + random->Gaussian(0, sigma);
    }
    bool outlier = random->Uniform() < options.outlier_fraction;
    if (outlier) {
      const double angle = random->Uniform(0.0, 2.0 * M_PI);
      const Eigen::Vector2d offset =
          random->Uniform(20.0, 60.0) * Eigen::Vector2d(std::cos(angle), std::sin(angle));
      obs.pixel += offset;
      if (options.stereo) obs.right_x = std::max(0.0, obs.right_x + offset.x());
    }
    scene->observations.push_back(obs);
    scene->observation_is_outlier.push_back(outlier);
  }
}

void MakeArc(const SyntheticSceneOptions& options, Random* random, SyntheticScene* scene) {
  const double arc = options.arc_degrees * M_PI / 180.0;
  for (int c = 0; c < options.num_cameras; ++c) {
    const double t = options.num_cameras > 1 ? c / (options.num_cameras - 1.0) - 0.5 : 0.0;
    const double angle = arc * t;
    const Eigen::Vector3d position(options.distance * std::sin(angle),
                                   0.3 * std::sin(5.0 * angle),  // a little height variation
                                   -options.distance * std::cos(angle));
    scene->cam_from_world.push_back(LookAtOrigin(position));
  }
  const double half = 0.5 * options.box_size;
  for (int p = 0; p < options.num_points; ++p) {
    const double z = random->Uniform(-half, half), y = random->Uniform(-half, half),
                 x = random->Uniform(-half, half);
    scene->points_in_world.emplace_back(x, y, z);
  }
}

void MakeTrajectory(const SyntheticSceneOptions& options, Random* random, SyntheticScene* scene) {
  const double length = options.trajectory_step * (options.num_cameras - 1);
  for (int c = 0; c < options.num_cameras; ++c) {
    const double x = options.trajectory_step * c;
    // Small rotation and height wiggles so that no two cameras are parallel.
    const Eigen::Quaterniond world_from_cam(
        Eigen::AngleAxisd(0.05 * std::sin(0.7 * c), Eigen::Vector3d::UnitY()) *
        Eigen::AngleAxisd(0.03 * std::cos(0.9 * c), Eigen::Vector3d::UnitX()));
    scene->cam_from_world.push_back(
        Rigid3d(world_from_cam, Eigen::Vector3d(x, 0.1 * std::sin(0.5 * c), 0.0)).Inverse());
  }
  for (int p = 0; p < options.num_points; ++p) {
    const double z = random->Uniform(4.0, 8.0), y = random->Uniform(-2.0, 2.0),
                 x = random->Uniform(-2.0, length + 2.0);
    scene->points_in_world.emplace_back(x, y, z);
  }
}

}  // namespace

SyntheticScene MakeSyntheticScene(const SyntheticSceneOptions& options) {
  std::string why;
  CHECK(options.Check(&why)) << why;
  Random random(options.seed);
  SyntheticScene scene;
  scene.camera.width = 640;
  scene.camera.height = 480;
  scene.camera.fx = scene.camera.fy = 500.0;
  scene.camera.cx = 320.0;
  scene.camera.cy = 240.0;
  scene.camera.bf = options.stereo ? 40.0 : 0.0;
  scene.level_sigma2 = MakeLevelSigma2(options.scale_factor, options.num_levels);

  if (options.layout == SyntheticLayout::kArc) {
    MakeArc(options, &random, &scene);
  } else {
    MakeTrajectory(options, &random, &scene);
  }
  for (int p = 0; p < options.num_points; ++p) AddObservations(options, p, &random, &scene);
  return scene;
}

std::vector<PoseObservation> SyntheticScene::PoseObservationsOf(
    int camera_index, std::vector<bool>* is_outlier) const {
  std::vector<PoseObservation> result;
  if (is_outlier != nullptr) is_outlier->clear();
  for (size_t i = 0; i < observations.size(); ++i) {
    const ReprojectionObservation& obs = observations[i];
    if (obs.pose_index != camera_index) continue;
    PoseObservation pose_obs;
    pose_obs.pixel = obs.pixel;
    pose_obs.right_x = obs.right_x;
    pose_obs.octave = obs.octave;
    pose_obs.point_in_world = points_in_world[obs.point_index];
    result.push_back(pose_obs);
    if (is_outlier != nullptr) is_outlier->push_back(observation_is_outlier[i]);
  }
  return result;
}

Rigid3d PerturbPose(const Rigid3d& b_from_a, double rotation_degrees, double translation,
                    Random* random) {
  const Eigen::Quaterniond delta(
      Eigen::AngleAxisd(rotation_degrees * M_PI / 180.0, RandomUnitVector(random)));
  const Rigid3d perturbation(delta, translation * RandomUnitVector(random));
  return perturbation * b_from_a;
}

void PerturbPoints(double sigma, Random* random, std::vector<Eigen::Vector3d>* points) {
  for (Eigen::Vector3d& p : *points) {
    const double z = random->Gaussian(0, sigma), y = random->Gaussian(0, sigma),
                 x = random->Gaussian(0, sigma);
    p += Eigen::Vector3d(x, y, z);
  }
}

}  // namespace dfslam
