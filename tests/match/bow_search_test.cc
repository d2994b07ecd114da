// BoW-guided searches (keyframe-frame, keyframe-keyframe), the epipolar search for triangulation
// and the monocular initialisation search on synthetic scenes, for both descriptor types.
#include <gtest/gtest.h>

#include <set>

#include "dfslam/match/searches.h"
#include "dfslam/vocabulary/vocabulary.h"
#include "match/match_scene.h"

namespace dfslam {
namespace {

using match_testing::BuildSceneMap;
using match_testing::DefaultThresholds;
using match_testing::PoseAt;
using match_testing::Scene;
using match_testing::SceneMap;
using match_testing::SceneOptions;
using match_testing::ScenePointOf;
using match_testing::View;

// Vocabulary k = 8, L = 2 (64 words). Feature vectors with levels_up = 2 put every feature under
// the root (the search reduces to the matching logic); levels_up = 1 uses the 8 depth-1 nodes.
constexpr int kRootLevelsUp = 2;
constexpr int kNodeLevelsUp = 1;

class BowSearchTest : public ::testing::TestWithParam<DescriptorType> {
 protected:
  void SetUp() override {
    SceneOptions options;
    options.type = GetParam();
    scene_ = std::make_unique<Scene>(options);
    v1_ = scene_->Render(PoseAt({0.0, 0.0, 0.0}));
    v2_ = scene_->Render(PoseAt({0.3, 0.0, 0.0}, 2.0));
    v3_ = scene_->Render(PoseAt({0.15, 0.05, 0.2}, -1.0));
    VocabularyTrainingOptions training;
    training.branching = 8;
    training.depth = 2;
    training.num_threads = 1;
    vocabulary_ = Vocabulary::Train(GetParam(),
                                    {v1_.features.descriptors, v2_.features.descriptors}, training);
  }

  // Points seen by both views (the ones a search between them can find).
  static int Common(const View& a, const View& b) {
    int n = 0;
    for (size_t p = 0; p < a.keypoint_of_point.size(); ++p) {
      n += a.keypoint_of_point[p] >= 0 && b.keypoint_of_point[p] >= 0;
    }
    return n;
  }

  std::unique_ptr<Scene> scene_;
  View v1_, v2_, v3_;
  std::unique_ptr<Vocabulary> vocabulary_;
};

TEST_P(BowSearchTest, KeyFrameToFrame) {
  SceneMap m;
  BuildSceneMap(*scene_, {&v1_}, &m);
  const std::shared_ptr<KeyFrame>& kf = m.keyframes[0];
  ASSERT_NE(kf, nullptr);
  for (int levels_up : {kRootLevelsUp, kNodeLevelsUp}) {
    // A keyframe's BoW is computed once: a fresh keyframe (same features and points) per level.
    Frame kf_frame = scene_->MonocularFrame(v1_, 10 + levels_up);
    for (size_t p = 0; p < m.point_of_scene.size(); ++p) {
      if (v1_.keypoint_of_point[p] >= 0) {
        kf_frame.SetMapPoint(v1_.keypoint_of_point[p], m.point_of_scene[p]);
      }
    }
    kf_frame.ComputeBow(*vocabulary_, levels_up);
    const std::shared_ptr<KeyFrame> kf_level = m.map.NewKeyFrame(kf_frame);
    Frame frame = scene_->MonocularFrame(v2_, 2);
    frame.ComputeBow(*vocabulary_, levels_up);
    std::vector<std::shared_ptr<MapPoint>> matches;
    const int n = SearchByBow(*kf_level, frame, DefaultThresholds(GetParam()), {}, &matches);
    ASSERT_EQ(matches.size(), static_cast<size_t>(frame.size()));
    int count = 0, correct = 0;
    for (int i = 0; i < frame.size(); ++i) {
      if (matches[i] == nullptr) continue;
      ++count;
      correct += ScenePointOf(m, matches[i].get()) == v2_.point_of_keypoint[i];
    }
    EXPECT_EQ(n, count);
    EXPECT_EQ(frame.NumTrackedPoints(), 0);  // the frame is not modified
    const double precision = double(correct) / std::max(count, 1);
    const double recall = double(correct) / Common(v1_, v2_);
    RecordProperty("recall_levels_up_" + std::to_string(levels_up), std::to_string(recall));
    RecordProperty("precision_levels_up_" + std::to_string(levels_up), std::to_string(precision));
    EXPECT_GE(precision, 0.98) << "levels_up " << levels_up;
    EXPECT_GE(recall, levels_up == kRootLevelsUp ? 0.95 : 0.6) << "levels_up " << levels_up;
  }
}

TEST_P(BowSearchTest, KeyFrameToKeyFrame) {
  // Two maps over the same scene (as before a loop closure): points are distinct objects.
  SceneMap a, b;
  Frame fa = scene_->MonocularFrame(v1_, 1);
  Frame fb = scene_->MonocularFrame(v3_, 3);
  fa.ComputeBow(*vocabulary_, kRootLevelsUp);
  fb.ComputeBow(*vocabulary_, kRootLevelsUp);
  BuildSceneMap(*scene_, {&v1_}, &a);
  BuildSceneMap(*scene_, {&v3_}, &b);
  a.keyframes[0]->ComputeBow(*vocabulary_, kRootLevelsUp);
  b.keyframes[0]->ComputeBow(*vocabulary_, kRootLevelsUp);
  std::vector<std::shared_ptr<MapPoint>> matches;
  BowSearchOptions options;
  options.ratio = 0.75;
  const int n = SearchByBow(*a.keyframes[0], *b.keyframes[0], DefaultThresholds(GetParam()),
                            options, &matches);
  ASSERT_EQ(matches.size(), static_cast<size_t>(a.keyframes[0]->size()));
  int count = 0, correct = 0;
  std::set<const MapPoint*> used;
  for (size_t i1 = 0; i1 < matches.size(); ++i1) {
    if (matches[i1] == nullptr) continue;
    ++count;
    EXPECT_TRUE(used.insert(matches[i1].get()).second) << "keyframe2 point matched twice";
    correct += ScenePointOf(b, matches[i1].get()) == v1_.point_of_keypoint[i1];
  }
  EXPECT_EQ(n, count);
  RecordProperty("precision", std::to_string(double(correct) / std::max(count, 1)));
  RecordProperty("recall", std::to_string(double(correct) / Common(v1_, v3_)));
  EXPECT_GE(double(correct) / std::max(count, 1), 0.98);
  EXPECT_GE(double(correct) / Common(v1_, v3_), 0.95);
}

TEST_P(BowSearchTest, RatioTestRejectsAmbiguousNeighbour) {
  SceneMap m;
  BuildSceneMap(*scene_, {&v1_}, &m);
  Frame kf_frame = scene_->MonocularFrame(v1_, 1);
  kf_frame.ComputeBow(*vocabulary_, kRootLevelsUp);
  for (size_t p = 0; p < m.point_of_scene.size(); ++p) {
    if (v1_.keypoint_of_point[p] >= 0) {
      kf_frame.SetMapPoint(v1_.keypoint_of_point[p], m.point_of_scene[p]);
    }
  }
  const std::shared_ptr<KeyFrame> kf = m.map.NewKeyFrame(kf_frame);
  // v2 with a second keypoint per point 3 px away: a view of the same point as close to the
  // keyframe's as the true one (ambiguous) or, with `farther`, perturbed three times.
  auto doubled_search = [&](bool farther, double ratio) {
    View doubled = v2_;
    std::vector<cv::Mat> rows = {doubled.features.descriptors.data};
    const size_t n0 = doubled.features.keypoints.size();
    for (size_t i = 0; i < n0; ++i) {
      const int p = doubled.point_of_keypoint[i];
      if (p < 0) continue;
      cv::KeyPoint kp = doubled.features.keypoints[i];
      kp.pt.x += 3.0f;
      doubled.features.keypoints.push_back(kp);
      cv::Mat d = scene_->Perturb(scene_->point_descriptor(p));
      if (farther) d = scene_->Perturb(scene_->Perturb(d));
      rows.push_back(d);
    }
    cv::vconcat(rows, doubled.features.descriptors.data);
    Frame frame = Frame::Monocular(2, 0.2, doubled.features, scene_->camera(), scene_->scales());
    frame.ComputeBow(*vocabulary_, kRootLevelsUp);
    std::vector<std::shared_ptr<MapPoint>> matches;
    BowSearchOptions options;
    options.ratio = ratio;
    return SearchByBow(*kf, frame, DefaultThresholds(GetParam()), options, &matches);
  };
  EXPECT_LT(doubled_search(false, 0.7), 0.1 * Common(v1_, v2_));
  EXPECT_GE(doubled_search(true, 0.9), 0.9 * Common(v1_, v2_));
}

TEST_P(BowSearchTest, InitializationMatchesLevelZeroPoints) {
  const Frame f1 = scene_->MonocularFrame(v1_, 1);
  const Frame f2 = scene_->MonocularFrame(v2_, 2);
  std::vector<Eigen::Vector2d> previous;
  std::vector<int> matches12;
  const int n = SearchForInitialization(f1.features(), f2.features(), DefaultThresholds(GetParam()),
                                        {}, &previous, &matches12);
  ASSERT_EQ(matches12.size(), static_cast<size_t>(f1.size()));
  int count = 0, correct = 0, expected = 0;
  std::set<int> used;
  for (int i1 = 0; i1 < f1.size(); ++i1) {
    const int p = v1_.point_of_keypoint[i1];
    const bool level0 = f1.features().undistorted(i1).octave == 0;
    if (p >= 0 && level0 && v2_.keypoint_of_point[p] >= 0) ++expected;
    const int i2 = matches12[i1];
    if (i2 < 0) continue;
    ++count;
    EXPECT_TRUE(level0);
    EXPECT_TRUE(used.insert(i2).second) << "f2 keypoint " << i2 << " matched twice";
    correct += p >= 0 && v2_.point_of_keypoint[i2] == p;
    const cv::Point2f& pt = f2.features().undistorted(i2).pt;
    EXPECT_DOUBLE_EQ(previous[i1].x(), pt.x);
    EXPECT_DOUBLE_EQ(previous[i1].y(), pt.y);
  }
  EXPECT_EQ(n, count);
  ASSERT_GT(expected, 50);
  RecordProperty("precision", std::to_string(double(correct) / count));
  RecordProperty("recall", std::to_string(double(correct) / expected));
  EXPECT_GE(double(correct) / count, 0.98);
  EXPECT_GE(double(correct) / expected, 0.9);

  // A window too small for the motion (v2 moved ~ 15-30 px) finds far fewer.
  std::vector<Eigen::Vector2d> fresh;
  InitializationSearchOptions tight;
  tight.window = 5.0;
  EXPECT_LT(SearchForInitialization(f1.features(), f2.features(), DefaultThresholds(GetParam()),
                                    tight, &fresh, &matches12),
            0.2 * n);
}

TEST_P(BowSearchTest, InitializationMaxLevelAddsCoarserKeypointsWithinTheirOwnLevel) {
  const Frame f1 = scene_->MonocularFrame(v1_, 1);
  const Frame f2 = scene_->MonocularFrame(v2_, 2);
  std::vector<Eigen::Vector2d> previous0, previous_all;
  std::vector<int> level0, all_levels;
  const int n0 = SearchForInitialization(f1.features(), f2.features(),
                                         DefaultThresholds(GetParam()), {}, &previous0, &level0);
  InitializationSearchOptions options;
  options.max_level = f1.features().num_levels() - 1;
  const int n_all = SearchForInitialization(f1.features(), f2.features(),
                                            DefaultThresholds(GetParam()), options,
                                            &previous_all, &all_levels);
  int correct = 0, coarse = 0;
  for (int i1 = 0; i1 < f1.size(); ++i1) {
    const int i2 = all_levels[i1];
    if (i2 < 0) continue;
    const int octave = f1.features().undistorted(i1).octave;
    EXPECT_EQ(f2.features().undistorted(i2).octave, octave);  // never across levels
    coarse += octave > 0;
    const int p = v1_.point_of_keypoint[i1];
    correct += p >= 0 && v2_.point_of_keypoint[i2] == p;
  }
  EXPECT_GT(coarse, 0);
  EXPECT_GT(n_all, n0 + coarse / 2);
  EXPECT_GE(double(correct) / n_all, 0.98);
  InitializationSearchOptions bad;
  bad.max_level = -1;
  std::string why;
  EXPECT_FALSE(bad.Check(&why));
}

TEST_P(BowSearchTest, InitializationRotationCheckDropsTurnedKeypoints) {
  View turned = v2_;
  std::set<int> turned_points;
  for (size_t i = 0; i < turned.features.keypoints.size() && turned_points.size() < 8; i += 3) {
    const int p = turned.point_of_keypoint[i];
    if (p < 0 || turned.features.keypoints[i].octave != 0 || v1_.keypoint_of_point[p] < 0) {
      continue;
    }
    turned.features.keypoints[i].angle =
        std::fmod(turned.features.keypoints[i].angle + 120.0f, 360.0f);
    turned_points.insert(p);
  }
  const Frame f1 = scene_->MonocularFrame(v1_, 1);
  const Frame f2 = scene_->MonocularFrame(turned, 2);
  for (bool check : {true, false}) {
    InitializationSearchOptions options;
    options.check_orientation = check;
    std::vector<Eigen::Vector2d> previous;
    std::vector<int> matches12;
    SearchForInitialization(f1.features(), f2.features(), DefaultThresholds(GetParam()), options,
                            &previous, &matches12);
    int turned_matched = 0;
    for (int p : turned_points) turned_matched += matches12[v1_.keypoint_of_point[p]] >= 0;
    EXPECT_EQ(turned_matched, check ? 0 : static_cast<int>(turned_points.size()));
  }
}

TEST(FundamentalFromPosesTest, TrueCorrespondencesSatisfyTheEpipolarConstraint) {
  const Camera camera = match_testing::SceneCamera();
  const Rigid3d cam1_from_world = PoseAt({0.1, -0.2, 0.0}, 5.0);
  const Rigid3d cam2_from_world = PoseAt({0.5, 0.1, 0.3}, -8.0);
  const Eigen::Matrix3d f = FundamentalFromPoses(cam1_from_world, cam2_from_world, camera);
  for (const Eigen::Vector3d& x :
       {Eigen::Vector3d(0.3, 0.2, 6.0), Eigen::Vector3d(-1, 1, 4), Eigen::Vector3d(2, -1, 9)}) {
    const Eigen::Vector2d u1 = camera.Project(cam1_from_world * x);
    const Eigen::Vector2d u2 = camera.Project(cam2_from_world * x);
    const Eigen::Vector3d line = f * u1.homogeneous();
    const double distance = std::abs(u2.homogeneous().dot(line)) / line.head<2>().norm();
    EXPECT_LT(distance, 1e-6);
  }
}

TEST_P(BowSearchTest, TriangulationFindsEpipolarMatches) {
  Map map;
  Frame f1 = scene_->MonocularFrame(v1_, 1);
  Frame f2 = scene_->MonocularFrame(v2_, 2);
  f1.ComputeBow(*vocabulary_, kRootLevelsUp);
  f2.ComputeBow(*vocabulary_, kRootLevelsUp);
  const auto kf1 = map.NewKeyFrame(f1);
  const auto kf2 = map.NewKeyFrame(f2);
  const Eigen::Matrix3d f21 =
      FundamentalFromPoses(kf1->cam_from_world(), kf2->cam_from_world(), scene_->camera());
  TriangulationSearchOptions options;
  const auto pairs =
      SearchForTriangulation(*kf1, *kf2, f21, DefaultThresholds(GetParam()), options);
  int correct = 0;
  std::set<int> used;
  for (size_t k = 0; k < pairs.size(); ++k) {
    if (k > 0) {
      EXPECT_LT(pairs[k - 1].first, pairs[k].first);
    }
    EXPECT_TRUE(used.insert(pairs[k].second).second);
    const int p = v1_.point_of_keypoint[pairs[k].first];
    correct += p >= 0 && v2_.point_of_keypoint[pairs[k].second] == p;
  }
  RecordProperty("precision", std::to_string(double(correct) / std::max<size_t>(pairs.size(), 1)));
  RecordProperty("recall", std::to_string(double(correct) / Common(v1_, v2_)));
  EXPECT_GE(double(correct) / std::max<size_t>(pairs.size(), 1), 0.98);
  EXPECT_GE(double(correct) / Common(v1_, v2_), 0.9);

  // Consistent orientations: the (optional) rotation check keeps nearly all of them (it drops
  // the ~3% whose angle difference, noise std 2.8 degrees, falls into a neighbour bin holding
  // less than 10% of the central one).
  TriangulationSearchOptions with_rotation = options;
  with_rotation.check_orientation = true;
  EXPECT_GE(
      SearchForTriangulation(*kf1, *kf2, f21, DefaultThresholds(GetParam()), with_rotation).size(),
      0.95 * pairs.size());

  // Keypoints already holding a map point are skipped.
  SceneMap with_points;
  BuildSceneMap(*scene_, {&v1_, &v2_}, &with_points);
  with_points.keyframes[0]->ComputeBow(*vocabulary_, kRootLevelsUp);
  with_points.keyframes[1]->ComputeBow(*vocabulary_, kRootLevelsUp);
  const auto none = SearchForTriangulation(*with_points.keyframes[0], *with_points.keyframes[1],
                                           f21, DefaultThresholds(GetParam()), options);
  for (const auto& [i1, i2] : none) {
    EXPECT_LT(v1_.point_of_keypoint[i1], 0);  // only distractors remain
  }
  EXPECT_LT(none.size(), 0.1 * pairs.size());

  // Keypoints of keyframe2 moved 6 px off their epipolar lines (vertical shift for this
  // horizontal baseline) fall outside the 95% band at every level used here.
  View shifted = v2_;
  for (auto& kp : shifted.features.keypoints) kp.pt.y += 6.0f;
  Frame f2s = scene_->MonocularFrame(shifted, 3);
  f2s.ComputeBow(*vocabulary_, kRootLevelsUp);
  const auto kf2s = map.NewKeyFrame(f2s);
  const auto off = SearchForTriangulation(*kf1, *kf2s, f21, DefaultThresholds(GetParam()), options);
  EXPECT_LT(off.size(), 0.05 * pairs.size());
}

INSTANTIATE_TEST_SUITE_P(BothDescriptors, BowSearchTest,
                         ::testing::Values(DescriptorType::kOrb, DescriptorType::kTFeat),
                         [](const auto& info) {
                           return std::string(DescriptorTypeName(info.param));
                         });

}  // namespace
}  // namespace dfslam
