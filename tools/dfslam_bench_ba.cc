// dfslam_bench_ba: times a synthetic bundle adjustment with each Schur linear solver.
// Thin main() over dfslam::MakeSyntheticScene and dfslam::BundleAdjust.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "dfslam/io/parse_number.h"
#include "dfslam/optim/bundle_adjustment.h"
#include "dfslam/optim/pose_optimization.h"
#include "dfslam/optim/synthetic_scene.h"
#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/timer.h"

namespace {

const char kUsage[] =
    "Usage: dfslam_bench_ba [--option=value ...]\n"
    "Times a synthetic bundle adjustment (cameras on an arc around a box of points, Gaussian\n"
    "pixel noise, poses and points perturbed from the truth) with DENSE_SCHUR, SPARSE_SCHUR and\n"
    "ITERATIVE_SCHUR, and prints the median / min wall time of the Ceres solve per solver;\n"
    "then times motion-only BA (4 rounds x 10 iterations) of camera 2 from a perturbed pose.\n"
    "Options:\n"
    "  --cameras=N        number of cameras (default 20); the first 2 are fixed\n"
    "  --points=N         number of points (default 2000)\n"
    "  --obs_per_point=N  observations per point (default 10; 20 cameras x 2000 points x 10 =\n"
    "                     20k observations)\n"
    "  --noise=PX         pixel noise sigma at octave 0 (default 1.0)\n"
    "  --iterations=N     LM iterations per solve (default 10)\n"
    "  --runs=N           timed runs per solver; the median is reported (default 5)\n"
    "  --threads=N        Ceres threads (default 1)\n"
    "  --solvers=LIST     comma-separated subset of dense,sparse,iterative (default all three)\n"
    "  --autodiff=0|1     1: autodiff Jacobians instead of the analytic ones (default 0)\n"
    "  --layout=NAME      arc (every camera sees every point: dense reduced system) or\n"
    "                     trajectory (cameras along a line, 0.3 m apart, past a wall of points:\n"
    "                     banded, like a SLAM map) (default arc)\n"
    "  --step=M           trajectory: metres between cameras (default 0.3; larger is sparser)\n"
    "  --seed=N           seed of the scene and the perturbation (default 1)\n"
    "  --help             this text\n";

struct Args {
  int cameras = 20, points = 2000, obs_per_point = 10, iterations = 10, runs = 5, threads = 1;
  int autodiff = 0;
  double noise = 1.0;
  double step = 0.3;
  std::string solvers = "dense,sparse,iterative";
  std::string layout = "arc";
  uint64_t seed = 1;
};

int ToInt(const std::string& key, const std::string& value) {
  int v = 0;
  if (!dfslam::ParseInt(value, &v) || v < 0) {
    throw dfslam::InvalidArgument(dfslam::DescribeProblem(
        "command line", key, "expected a non-negative integer, got '" + value + "'"));
  }
  return v;
}

double ToReal(const std::string& key, const std::string& value) {
  double v = 0.0;
  if (!dfslam::ParseDouble(value, &v) || v < 0.0) {
    throw dfslam::InvalidArgument(dfslam::DescribeProblem(
        "command line", key, "expected a non-negative number, got '" + value + "'"));
  }
  return v;
}

Args Parse(int argc, char** argv, bool* help) {
  Args args;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      *help = true;
      return args;
    }
    const size_t eq = arg.find('=');
    if (arg.rfind("--", 0) != 0 || eq == std::string::npos) {
      throw dfslam::InvalidArgument(
          dfslam::DescribeProblem("command line", arg, "expected --option=value (see --help)"));
    }
    const std::string key = arg.substr(2, eq - 2), value = arg.substr(eq + 1);
    if (key == "cameras")
      args.cameras = ToInt(key, value);
    else if (key == "points")
      args.points = ToInt(key, value);
    else if (key == "obs_per_point")
      args.obs_per_point = ToInt(key, value);
    else if (key == "iterations")
      args.iterations = ToInt(key, value);
    else if (key == "runs")
      args.runs = ToInt(key, value);
    else if (key == "threads")
      args.threads = ToInt(key, value);
    else if (key == "autodiff")
      args.autodiff = ToInt(key, value);
    else if (key == "seed")
      args.seed = static_cast<uint64_t>(ToInt(key, value));
    else if (key == "noise")
      args.noise = ToReal(key, value);
    else if (key == "step")
      args.step = ToReal(key, value);
    else if (key == "solvers")
      args.solvers = value;
    else if (key == "layout")
      args.layout = value;
    else
      throw dfslam::InvalidArgument(
          dfslam::DescribeProblem("command line", "--" + key, "unknown option (see --help)"));
  }
  if (args.layout != "arc" && args.layout != "trajectory") {
    throw dfslam::InvalidArgument(
        dfslam::DescribeProblem("command line", "--layout", "expected arc or trajectory"));
  }
  if (args.cameras < 3 || args.runs < 1 || args.iterations < 1 || args.threads < 1) {
    throw dfslam::InvalidArgument(dfslam::DescribeProblem(
        "command line", "", "need cameras >= 3, runs >= 1, iterations >= 1, threads >= 1"));
  }
  return args;
}

std::vector<dfslam::LinearSolverChoice> ParseSolvers(const std::string& list) {
  const std::map<std::string, dfslam::LinearSolverChoice> names = {
      {"dense", dfslam::LinearSolverChoice::kDense},
      {"sparse", dfslam::LinearSolverChoice::kSparse},
      {"iterative", dfslam::LinearSolverChoice::kIterative}};
  std::vector<dfslam::LinearSolverChoice> result;
  std::stringstream stream(list);
  std::string name;
  while (std::getline(stream, name, ',')) {
    const auto it = names.find(name);
    if (it == names.end()) {
      throw dfslam::InvalidArgument(dfslam::DescribeProblem(
          "command line", "--solvers", "unknown solver '" + name + "' (dense, sparse, iterative)"));
    }
    result.push_back(it->second);
  }
  return result;
}

// Motion-only BA of camera 2 (all its observations, points at the truth), perturbed start.
void RunPoseOnly(const Args& args, const dfslam::SyntheticScene& scene) {
  const std::vector<dfslam::PoseObservation> observations = scene.PoseObservationsOf(2);
  dfslam::Random random(args.seed + 2000);
  const dfslam::Rigid3d start = dfslam::PerturbPose(scene.cam_from_world[2], 2.0, 0.1, &random);
  std::vector<double> seconds;
  dfslam::PoseOptimizationResult result;
  for (int run = 0; run < args.runs; ++run) {
    dfslam::Rigid3d pose = start;
    dfslam::PoseOptimizationOptions options;
    options.solver.num_threads = args.threads;
    dfslam::Timer timer;
    result = dfslam::OptimizePose(scene.camera, scene.level_sigma2, observations, &pose, nullptr,
                                  options);
    seconds.push_back(timer.ElapsedSeconds());
  }
  const dfslam::SampleStats stats = dfslam::Summarize(seconds);
  std::printf(
      "motion-only BA: %zu observations, %d rounds, %d iterations, %d inliers: "
      "median %.2f ms, min %.2f ms\n",
      observations.size(), result.num_rounds, result.num_iterations, result.num_inliers,
      1e3 * stats.median, 1e3 * stats.min);
}

void Run(const Args& args) {
  dfslam::SyntheticSceneOptions scene_options;
  scene_options.num_cameras = args.cameras;
  scene_options.num_points = args.points;
  scene_options.observations_per_point = args.obs_per_point;
  scene_options.pixel_noise = args.noise;
  scene_options.seed = args.seed;
  scene_options.trajectory_step = args.step;
  scene_options.layout =
      args.layout == "arc" ? dfslam::SyntheticLayout::kArc : dfslam::SyntheticLayout::kTrajectory;
  const dfslam::SyntheticScene scene = dfslam::MakeSyntheticScene(scene_options);
  dfslam::Random random(args.seed + 1000);
  std::vector<dfslam::Rigid3d> start_poses = scene.cam_from_world;
  std::vector<bool> fixed(start_poses.size(), false);
  fixed[0] = fixed[1] = true;
  for (size_t c = 2; c < start_poses.size(); ++c) {
    start_poses[c] = dfslam::PerturbPose(start_poses[c], 1.0, 0.1, &random);
  }
  std::vector<Eigen::Vector3d> start_points = scene.points_in_world;
  dfslam::PerturbPoints(0.1, &random, &start_points);
  std::printf(
      "scene: %s, %d cameras, %d points, %zu observations, noise %.2f px, %d iterations, "
      "%d threads, %s Jacobians\n",
      args.layout.c_str(), args.cameras, args.points, scene.observations.size(), args.noise,
      args.iterations, args.threads, args.autodiff ? "autodiff" : "analytic");
  std::printf("%-16s %10s %10s %10s %6s %14s %14s\n", "solver", "median_s", "min_s", "total_s",
              "iters", "initial_cost", "final_cost");
  for (const dfslam::LinearSolverChoice choice : ParseSolvers(args.solvers)) {
    std::vector<double> solve_seconds, total_seconds;
    dfslam::BundleAdjustmentResult last;
    for (int run = 0; run < args.runs; ++run) {
      std::vector<dfslam::Rigid3d> poses = start_poses;
      std::vector<Eigen::Vector3d> points = start_points;
      dfslam::BundleAdjustmentOptions options =
          dfslam::GlobalBundleAdjustmentOptions(args.iterations);
      options.solver.linear_solver = choice;
      options.solver.num_threads = args.threads;
      options.analytic_jacobians = args.autodiff == 0;
      last = dfslam::BundleAdjust(scene.camera, scene.level_sigma2, &poses, fixed, &points,
                                  scene.observations, nullptr, options);
      solve_seconds.push_back(last.first_pass.seconds);
      total_seconds.push_back(last.seconds);
    }
    const dfslam::SampleStats solve = dfslam::Summarize(solve_seconds);
    const dfslam::SampleStats total = dfslam::Summarize(total_seconds);
    std::printf("%-16s %10.4f %10.4f %10.4f %6d %14.2f %14.2f\n",
                ceres::LinearSolverTypeToString(last.first_pass.linear_solver), solve.median,
                solve.min, total.median, last.first_pass.num_iterations,
                last.first_pass.initial_cost, last.first_pass.final_cost);
  }
  RunPoseOnly(args, scene);
}

}  // namespace

int main(int argc, char** argv) {
  dfslam::InitLogging(argv[0]);
  try {
    bool help = false;
    const Args args = Parse(argc, argv, &help);
    if (help) {
      std::cout << kUsage;
      return 0;
    }
    Run(args);
  } catch (const dfslam::Error& e) {
    std::cerr << "dfslam_bench_ba: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
