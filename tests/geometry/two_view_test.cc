#include "dfslam/geometry/two_view.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "dfslam/util/error.h"
#include "dfslam/util/random.h"
#include "geometry/two_view_internal.h"

namespace dfslam {
namespace {

constexpr double kDegToRad = M_PI / 180.0;
constexpr double kWidth = 640.0;
constexpr double kHeight = 480.0;

Eigen::Matrix3d Calibration() {
  Eigen::Matrix3d K;
  K << 500, 0, 320, 0, 500, 240, 0, 0, 1;
  return K;
}

Eigen::Vector2d Project(const Eigen::Matrix3d& K, const Eigen::Vector3d& point_in_cam) {
  return (K * point_in_cam).hnormalized();
}

bool InImage(const Eigen::Vector2d& p) {
  return p.x() >= 0 && p.x() < kWidth && p.y() >= 0 && p.y() < kHeight;
}

// A synthetic two-view scene with exact answers.
struct Scene {
  Rigid3d cam2_from_cam1;
  std::vector<Eigen::Vector3d> points_in_cam1;  // ground truth (metric)
  std::vector<Eigen::Vector2d> pixels1, pixels2;
  std::vector<bool> is_outlier;
};

struct SceneSpec {
  Rigid3d cam2_from_cam1;
  int num_points = 300;
  double min_depth = 2.0, max_depth = 6.0;
  bool planar = false;  // points on the plane normal . X = plane_distance instead of random depths
  Eigen::Vector3d plane_normal = Eigen::Vector3d(0.2, -0.1, 1.0).normalized();
  double plane_distance = 4.0;
  double noise_px = 1.0;
  double outlier_fraction = 0.0;
  uint64_t seed = 1;
};

// Draws are never arguments of one call: their order would be unspecified (GCC evaluates a
// call's arguments right to left, clang left to right), and the same seed gave each compiler
// another scene. One draw per declarator, in GCC's former order, keeps the tuned scenes.
Scene MakeScene(const SceneSpec& spec) {
  const Eigen::Matrix3d K = Calibration();
  Random random(spec.seed);
  Scene scene;
  scene.cam2_from_cam1 = spec.cam2_from_cam1;
  while (static_cast<int>(scene.pixels1.size()) < spec.num_points) {
    const double pixel_y = random.Uniform(10, kHeight - 10),
                 pixel_x = random.Uniform(10, kWidth - 10);
    const Eigen::Vector2d pixel(pixel_x, pixel_y);
    const Eigen::Vector3d ray = K.inverse() * pixel.homogeneous();
    const double depth = spec.planar ? spec.plane_distance / spec.plane_normal.dot(ray)
                                     : random.Uniform(spec.min_depth, spec.max_depth);
    const Eigen::Vector3d point1 = depth * ray;
    const Eigen::Vector3d point2 = spec.cam2_from_cam1 * point1;
    if (point2.z() <= 0.1 || !InImage(Project(K, point2))) continue;
    scene.points_in_cam1.push_back(point1);
    const double noise1_y = random.Gaussian(0, spec.noise_px),
                 noise1_x = random.Gaussian(0, spec.noise_px);
    const double noise2_y = random.Gaussian(0, spec.noise_px),
                 noise2_x = random.Gaussian(0, spec.noise_px);
    const Eigen::Vector2d noise1(noise1_x, noise1_y), noise2(noise2_x, noise2_y);
    scene.pixels1.push_back(pixel + noise1);
    scene.pixels2.push_back(Project(K, point2) + noise2);
    const bool outlier = random.Uniform() < spec.outlier_fraction;
    if (outlier) {
      const double y = random.Uniform(0, kHeight), x = random.Uniform(0, kWidth);
      scene.pixels2.back() = Eigen::Vector2d(x, y);
    }
    scene.is_outlier.push_back(outlier);
  }
  return scene;
}

Rigid3d Motion(double angle_deg, const Eigen::Vector3d& axis, const Eigen::Vector3d& translation) {
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(angle_deg * kDegToRad, axis.normalized())),
                 translation);
}

// Accuracy of an accepted reconstruction against the scene's ground truth.
struct Accuracy {
  double rotation_deg = 0;
  double translation_deg = 0;
  double triangulated_inlier_fraction = 0;  // true inliers with triangulated[i]
  int triangulated_outliers = 0;
  double median_point_error = 0;  // |p - p_true / |t_true|| / |p_true / |t_true||
  double max_point_error = 0;
};

Accuracy Evaluate(const Scene& scene, const TwoViewResult& r) {
  Accuracy a;
  const Rigid3d& truth = scene.cam2_from_cam1;
  a.rotation_deg =
      RotationAngle(r.cam2_from_cam1.rotation * truth.rotation.conjugate()) / kDegToRad;
  const double cos_t =
      r.cam2_from_cam1.translation.normalized().dot(truth.translation.normalized());
  a.translation_deg = std::acos(std::clamp(cos_t, -1.0, 1.0)) / kDegToRad;
  const double scale = 1.0 / truth.translation.norm();
  int inliers = 0, triangulated = 0;
  std::vector<double> errors;
  for (size_t i = 0; i < scene.pixels1.size(); ++i) {
    if (scene.is_outlier[i]) {
      a.triangulated_outliers += r.triangulated[i] ? 1 : 0;
      continue;
    }
    ++inliers;
    if (!r.triangulated[i]) continue;
    ++triangulated;
    const Eigen::Vector3d expected = scale * scene.points_in_cam1[i];
    errors.push_back((r.points_in_cam1[i] - expected).norm() / expected.norm());
  }
  a.triangulated_inlier_fraction = static_cast<double>(triangulated) / inliers;
  if (!errors.empty()) {
    std::sort(errors.begin(), errors.end());
    a.median_point_error = errors[errors.size() / 2];
    a.max_point_error = errors.back();
  }
  return a;
}

void ExpectConsistent(const TwoViewResult& r, size_t n) {
  ASSERT_EQ(r.points_in_cam1.size(), n);
  ASSERT_EQ(r.triangulated.size(), n);
  EXPECT_EQ(r.num_triangulated, std::count(r.triangulated.begin(), r.triangulated.end(), true));
  EXPECT_NEAR(r.cam2_from_cam1.translation.norm(), 1.0, 1e-12);
  EXPECT_TRUE(r.failure.empty()) << r.failure;
}

const Rigid3d kSidewaysForward = Motion(5.0, {0.2, 1.0, 0.1}, {0.4, 0.05, 0.2});

// With 1 px noise in BOTH images the point-to-epipolar-line distance has about twice the
// variance the 3.841 gate assumes for sigma = 1, so only ~83% of the true matches are F inliers
// (ORB-SLAM2 behaves the same); ">= 90% triangulated" is asserted against the model's inliers.
// For H the 2-D transfer error has twice the variance the 5.991 gate assumes: ~78% pass.
// Point errors are relative to the true point in baseline units (|t| = 1); a rotation error of
// 0.4 deg against 5.5 deg of parallax alone moves depths by ~7%, hence the looser bound for H.
void ExpectAccurate(const Scene& scene, const TwoViewResult& r, double max_median_point_error,
                    double min_true_inlier_fraction) {
  const Accuracy a = Evaluate(scene, r);
  EXPECT_LT(a.rotation_deg, 0.5);
  EXPECT_LT(a.translation_deg, 2.0);
  EXPECT_GE(r.num_triangulated, 0.9 * r.num_inliers);
  EXPECT_GE(a.triangulated_inlier_fraction, min_true_inlier_fraction);
  EXPECT_LE(a.triangulated_outliers, 3);
  EXPECT_LT(a.median_point_error, max_median_point_error);
  EXPECT_GT(r.parallax_deg, 1.0);
  std::printf(
      "  rotation %.3f deg, translation %.3f deg, triangulated %d of %d inliers (%.1f%% of true "
      "inliers, %d outliers), median point error %.2f%%, parallax %.2f deg\n",
      a.rotation_deg, a.translation_deg, r.num_triangulated, r.num_inliers,
      100 * a.triangulated_inlier_fraction, a.triangulated_outliers, 100 * a.median_point_error,
      r.parallax_deg);
}

TEST(TwoViewTest, GeneralSceneChoosesFundamental) {
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    SCOPED_TRACE("scene seed " + std::to_string(seed));
    SceneSpec spec;
    spec.cam2_from_cam1 = kSidewaysForward;
    spec.outlier_fraction = 0.2;
    spec.seed = seed;
    const Scene scene = MakeScene(spec);
    const TwoViewResult r = ReconstructTwoView(Calibration(), scene.pixels1, scene.pixels2);
    ASSERT_TRUE(r.success) << r.failure;
    ExpectConsistent(r, scene.pixels1.size());
    EXPECT_FALSE(r.used_homography);
    EXPECT_LT(r.score_h / (r.score_h + r.score_f), 0.40);
    ExpectAccurate(scene, r, 0.04, 0.75);
  }
}

// A planar scene has two physically valid homography decompositions when the translation points
// roughly along the plane normal (the "twin" solution has all points in front of both cameras and
// ORB-SLAM2's ambiguity test rightly refuses it). Sideways motion in front of a tilted plane leaves
// one valid solution.
TEST(TwoViewTest, PlanarSceneChoosesHomography) {
  // R_H sits near 0.40 on planes; h_inlier_fraction must rescue the scenes where it falls below.
  int chosen_by_inlier_rule = 0;
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    SCOPED_TRACE("scene seed " + std::to_string(seed));
    SceneSpec spec;
    spec.cam2_from_cam1 = Motion(5.0, {0.2, 1.0, 0.1}, {0.5, 0.0, 0.0});
    spec.planar = true;
    spec.plane_normal = Eigen::Vector3d(0.6, 0.0, 1.0).normalized();
    spec.outlier_fraction = 0.2;
    spec.seed = seed;
    const Scene scene = MakeScene(spec);
    const TwoViewResult r = ReconstructTwoView(Calibration(), scene.pixels1, scene.pixels2);
    ASSERT_TRUE(r.success) << r.failure;
    ExpectConsistent(r, scene.pixels1.size());
    EXPECT_TRUE(r.used_homography);
    ExpectAccurate(scene, r, 0.10, 0.65);
    if (r.score_h / (r.score_h + r.score_f) <= 0.40) ++chosen_by_inlier_rule;
  }
  EXPECT_GE(chosen_by_inlier_rule, 2);
}

// ORB-SLAM2's rule alone (h_inlier_fraction disabled) takes F on such a plane, whose motion is
// unreliable; scene seed 5 has R_H = 0.395.
TEST(TwoViewTest, PlaneWithoutInlierRuleFallsToFundamental) {
  SceneSpec spec;
  spec.cam2_from_cam1 = Motion(5.0, {0.2, 1.0, 0.1}, {0.5, 0.0, 0.0});
  spec.planar = true;
  spec.plane_normal = Eigen::Vector3d(0.6, 0.0, 1.0).normalized();
  spec.outlier_fraction = 0.2;
  spec.seed = 5;
  const Scene scene = MakeScene(spec);
  TwoViewOptions options;
  options.h_inlier_fraction = 2.0;
  EXPECT_FALSE(
      ReconstructTwoView(Calibration(), scene.pixels1, scene.pixels2, options).used_homography);
  EXPECT_TRUE(ReconstructTwoView(Calibration(), scene.pixels1, scene.pixels2).used_homography);
}

// The twin ambiguity above must fail safely (no false map), not pick one of the two.
TEST(TwoViewTest, AmbiguousPlanarSceneFails) {
  SceneSpec spec;
  spec.cam2_from_cam1 = Motion(5.0, {0.2, 1.0, 0.1}, {0.3, 0.0, 0.3});
  spec.planar = true;
  spec.plane_normal = Eigen::Vector3d::UnitZ();
  spec.outlier_fraction = 0.2;
  const Scene scene = MakeScene(spec);
  const TwoViewResult r = ReconstructTwoView(Calibration(), scene.pixels1, scene.pixels2);
  EXPECT_FALSE(r.success);
  EXPECT_TRUE(r.used_homography);
  EXPECT_NE(r.failure.find("ambiguous"), std::string::npos) << r.failure;
}

TEST(TwoViewTest, PureRotationFailsForLackOfParallax) {
  SceneSpec spec;
  spec.cam2_from_cam1 = Motion(8.0, {0.1, 1.0, 0.0}, Eigen::Vector3d::Zero());
  spec.outlier_fraction = 0.1;
  const Scene scene = MakeScene(spec);
  const TwoViewResult r = ReconstructTwoView(Calibration(), scene.pixels1, scene.pixels2);
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.failure.find("parallax"), std::string::npos) << r.failure;
}

TEST(TwoViewTest, NearlyStaticCameraNeverInitialises) {
  for (uint64_t seed = 1; seed <= 10; ++seed) {
    SceneSpec spec;
    spec.cam2_from_cam1 = Motion(0.0, Eigen::Vector3d::UnitY(), {0.001, 0.0, 0.0});
    spec.min_depth = 2.5;
    spec.max_depth = 3.5;
    spec.noise_px = 0.5;
    spec.seed = seed;
    const Scene scene = MakeScene(spec);
    TwoViewOptions options;
    options.seed = seed;
    const TwoViewResult r =
        ReconstructTwoView(Calibration(), scene.pixels1, scene.pixels2, options);
    EXPECT_FALSE(r.success) << "seed " << seed << " parallax " << r.parallax_deg;
    EXPECT_NE(r.failure.find("parallax"), std::string::npos) << r.failure;
  }
}

TEST(TwoViewTest, TooFewMatchesFails) {
  SceneSpec spec;
  spec.cam2_from_cam1 = kSidewaysForward;
  spec.num_points = 7;
  const Scene scene = MakeScene(spec);
  const TwoViewResult r = ReconstructTwoView(Calibration(), scene.pixels1, scene.pixels2);
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.failure.find("too few matches"), std::string::npos) << r.failure;
  // 40 good matches pass RANSAC but not min_triangulated = 50.
  spec.num_points = 40;
  const Scene small = MakeScene(spec);
  const TwoViewResult r40 = ReconstructTwoView(Calibration(), small.pixels1, small.pixels2);
  EXPECT_FALSE(r40.success);
  EXPECT_NE(r40.failure.find("too few triangulated"), std::string::npos) << r40.failure;
}

TEST(TwoViewTest, InvalidInputThrows) {
  const std::vector<Eigen::Vector2d> ten(10, Eigen::Vector2d(1, 2));
  const std::vector<Eigen::Vector2d> nine(9, Eigen::Vector2d(1, 2));
  EXPECT_THROW(ReconstructTwoView(Calibration(), ten, nine), InvalidArgument);
  TwoViewOptions bad;
  bad.sigma = 0;
  EXPECT_THROW(ReconstructTwoView(Calibration(), ten, ten, bad), InvalidArgument);
  EXPECT_THROW(ReconstructTwoView(Eigen::Matrix3d::Zero(), ten, ten), InvalidArgument);
  std::vector<Eigen::Vector2d> nan = ten;
  nan[3].x() = std::nan("");
  EXPECT_THROW(ReconstructTwoView(Calibration(), ten, nan), InvalidArgument);
  EXPECT_THROW(ComputeHomography(nine, ten), InvalidArgument);
  EXPECT_THROW(ComputeHomography({ten.begin(), ten.begin() + 3}, {ten.begin(), ten.begin() + 3}),
               InvalidArgument);
  EXPECT_THROW(ComputeFundamental({ten.begin(), ten.begin() + 7}, {ten.begin(), ten.begin() + 7}),
               InvalidArgument);
}

TEST(TwoViewOptionsTest, CheckNamesTheField) {
  std::string why;
  EXPECT_TRUE(TwoViewOptions().Check(&why));
  const auto expect_bad = [](TwoViewOptions o, const std::string& field) {
    std::string why;
    EXPECT_FALSE(o.Check(&why));
    EXPECT_NE(why.find(field), std::string::npos) << why;
    EXPECT_FALSE(o.Check(nullptr));
  };
  TwoViewOptions o;
  o.sigma = -1;
  expect_bad(o, "sigma");
  o = {};
  o.ransac_iterations = 0;
  expect_bad(o, "ransac_iterations");
  o = {};
  o.h_selection_ratio = 1.5;
  expect_bad(o, "h_selection_ratio");
  o = {};
  o.h_inlier_fraction = -1;
  expect_bad(o, "h_inlier_fraction");
  o = {};
  o.refine_iterations = -1;
  expect_bad(o, "refine_iterations");
  o = {};
  o.min_parallax_deg = -1;
  expect_bad(o, "min_parallax_deg");
  o = {};
  o.min_triangulated = -1;
  expect_bad(o, "min_triangulated");
  o = {};
  o.ambiguity_ratio_h = 0;
  expect_bad(o, "ambiguity_ratio_h");
  o = {};
  o.ambiguity_ratio_f = 2;
  expect_bad(o, "ambiguity_ratio_f");
  o = {};
  o.min_good_fraction = -0.1;
  expect_bad(o, "min_good_fraction");
}

void ExpectIdentical(const TwoViewResult& a, const TwoViewResult& b) {
  EXPECT_EQ(a.success, b.success);
  EXPECT_EQ(a.used_homography, b.used_homography);
  EXPECT_EQ(a.score_h, b.score_h);
  EXPECT_EQ(a.score_f, b.score_f);
  EXPECT_EQ(a.num_inliers, b.num_inliers);
  EXPECT_EQ(a.num_triangulated, b.num_triangulated);
  EXPECT_EQ(a.cam2_from_cam1.ToMatrix(), b.cam2_from_cam1.ToMatrix());
  EXPECT_EQ(a.triangulated, b.triangulated);
  ASSERT_EQ(a.points_in_cam1.size(), b.points_in_cam1.size());
  for (size_t i = 0; i < a.points_in_cam1.size(); ++i)
    EXPECT_EQ(a.points_in_cam1[i], b.points_in_cam1[i]);
}

TEST(TwoViewTest, DeterministicForASeedWithOrWithoutThreads) {
  SceneSpec spec;
  spec.cam2_from_cam1 = kSidewaysForward;
  spec.outlier_fraction = 0.2;
  const Scene scene = MakeScene(spec);
  TwoViewOptions options;
  options.seed = 42;
  const TwoViewResult first =
      ReconstructTwoView(Calibration(), scene.pixels1, scene.pixels2, options);
  const TwoViewResult again =
      ReconstructTwoView(Calibration(), scene.pixels1, scene.pixels2, options);
  options.use_threads = false;
  const TwoViewResult inline_run =
      ReconstructTwoView(Calibration(), scene.pixels1, scene.pixels2, options);
  ASSERT_TRUE(first.success) << first.failure;
  ExpectIdentical(first, again);
  ExpectIdentical(first, inline_run);
  // Another seed draws other sets (other scores) but still finds the motion.
  options.seed = 43;
  const TwoViewResult other =
      ReconstructTwoView(Calibration(), scene.pixels1, scene.pixels2, options);
  ASSERT_TRUE(other.success) << other.failure;
  EXPECT_NE(other.score_f, first.score_f);
  EXPECT_LT(Evaluate(scene, other).rotation_deg, 0.5);
}

TEST(TwoViewTest, HomographyExactOnNoiseFreePlane) {
  SceneSpec spec;
  spec.cam2_from_cam1 = kSidewaysForward;
  spec.planar = true;
  spec.noise_px = 0.0;
  spec.num_points = 50;
  const Scene scene = MakeScene(spec);
  const Eigen::Matrix3d h = ComputeHomography(scene.pixels1, scene.pixels2);
  for (size_t i = 0; i < scene.pixels1.size(); ++i) {
    EXPECT_LT(((h * scene.pixels1[i].homogeneous()).hnormalized() - scene.pixels2[i]).norm(), 1e-6);
  }
  // Also from the minimal 4 matches.
  const std::vector<Eigen::Vector2d> p1(scene.pixels1.begin(), scene.pixels1.begin() + 4);
  const std::vector<Eigen::Vector2d> p2(scene.pixels2.begin(), scene.pixels2.begin() + 4);
  const Eigen::Matrix3d h4 = ComputeHomography(p1, p2);
  for (size_t i = 0; i < scene.pixels1.size(); ++i) {
    EXPECT_LT(((h4 * scene.pixels1[i].homogeneous()).hnormalized() - scene.pixels2[i]).norm(),
              1e-6);
  }
}

TEST(TwoViewTest, FundamentalExactOnNoiseFreeScene) {
  SceneSpec spec;
  spec.cam2_from_cam1 = kSidewaysForward;
  spec.noise_px = 0.0;
  spec.num_points = 50;
  const Scene scene = MakeScene(spec);
  const Eigen::Matrix3d K = Calibration();
  const Eigen::Matrix3d f = ComputeFundamental(scene.pixels1, scene.pixels2);
  EXPECT_NEAR(f.norm(), 1.0, 1e-12);
  EXPECT_LT(std::abs(f.determinant()), 1e-12);
  for (size_t i = 0; i < scene.pixels1.size(); ++i) {
    const Eigen::Vector3d line = f * scene.pixels1[i].homogeneous();
    const double distance_px = line.dot(scene.pixels2[i].homogeneous()) / line.head<2>().norm();
    EXPECT_LT(std::abs(distance_px), 1e-6);
  }
  // Equal (up to scale and sign) to K^-T [t]x R K^-1.
  const Eigen::Vector3d t = scene.cam2_from_cam1.translation;
  Eigen::Matrix3d tx;
  tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  Eigen::Matrix3d truth =
      K.inverse().transpose() * tx * scene.cam2_from_cam1.rotation.toRotationMatrix() * K.inverse();
  truth /= truth.norm();
  EXPECT_LT(std::min((f - truth).norm(), (f + truth).norm()), 1e-7);
}

TEST(TwoViewTest, TriangulateDltExactOnNoiseFreeData) {
  Random random(7);
  const Eigen::Matrix3d K = Calibration();
  for (int trial = 0; trial < 100; ++trial) {
    // One draw per declarator, in the order GCC evaluated the former calls' arguments (see
    // MakeScene).
    const Eigen::Vector3d t1{random.Gaussian(), random.Gaussian(), random.Gaussian()};
    const Eigen::Vector3d axis1{random.Gaussian(), random.Gaussian(), 1.0};
    const double angle1 = random.Uniform(0, 30);
    const Rigid3d cam1_from_world = Motion(angle1, axis1, t1);
    const double t2_y = random.Gaussian(0, 0.2), t2_x = random.Uniform(0.2, 1.0);
    const Eigen::Vector3d axis2{random.Gaussian(), 1.0, random.Gaussian()};
    const double angle2 = random.Uniform(0, 10);
    const Rigid3d cam2_from_world =
        Motion(angle2, axis2, Eigen::Vector3d(t2_x, t2_y, 0.0)) * cam1_from_world;
    const double pz = random.Uniform(2, 8), py = random.Uniform(-2, 2), px = random.Uniform(-2, 2);
    const Eigen::Vector3d point_in_cam1(px, py, pz);
    const Eigen::Vector3d point_in_world = cam1_from_world.Inverse() * point_in_cam1;
    const Eigen::Matrix<double, 3, 4> p1 = K * cam1_from_world.ToMatrix3x4();
    const Eigen::Matrix<double, 3, 4> p2 = K * cam2_from_world.ToMatrix3x4();
    const Eigen::Vector3d x =
        TriangulateDlt(p1, p2, (p1 * point_in_world.homogeneous()).hnormalized(),
                       (p2 * point_in_world.homogeneous()).hnormalized());
    EXPECT_LT((x - point_in_world).norm(), 1e-8 * point_in_world.norm()) << "trial " << trial;
  }
}

TEST(TwoViewInternalTest, ScoresCountExactInliersAndGates) {
  SceneSpec spec;
  spec.cam2_from_cam1 = kSidewaysForward;
  spec.noise_px = 0.0;
  spec.num_points = 30;
  const Scene scene = MakeScene(spec);
  const Eigen::Matrix3d f = ComputeFundamental(scene.pixels1, scene.pixels2);
  std::vector<Eigen::Vector2d> pixels2 = scene.pixels2;
  pixels2[0] +=
      Eigen::Vector2d(0, 50);  // far off its epipolar line (the lines are nearly horizontal)
  const two_view_internal::ModelScore s =
      two_view_internal::ScoreFundamental(f, scene.pixels1, pixels2, 1.0);
  EXPECT_FALSE(s.inliers[0]);
  EXPECT_EQ(s.num_inliers, 29);
  // Every exact inlier scores the full 2 x 5.991; the outlier at most one direction's share.
  const double inlier_score = 29 * 2 * two_view_internal::kChi2TwoDof;
  EXPECT_GT(s.score, inlier_score - 1e-6);
  EXPECT_LT(s.score, inlier_score + two_view_internal::kChi2TwoDof);
}

}  // namespace
}  // namespace dfslam
