// Searches by projection (local map, frame to frame, keyframe to frame) on synthetic scenes, for
// both descriptor types.
#include <gtest/gtest.h>

#include <unordered_set>

#include "dfslam/match/searches.h"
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

// Counts of a search result against the ground truth of `view`.
struct Score {
  int matches = 0;
  int correct = 0;
  int visible = 0;  // points of the map with a keypoint in the view
  double Precision() const { return matches > 0 ? double(correct) / matches : 0.0; }
  double Recall() const { return visible > 0 ? double(correct) / visible : 0.0; }
};

// `visible` counts the map's points with a keypoint in `view` (and in `also_in`, if given: the
// last frame of a frame-to-frame search).
void Record(const std::string& name, const Score& s) {
  ::testing::Test::RecordProperty(name + "_precision", std::to_string(s.Precision()));
  ::testing::Test::RecordProperty(name + "_recall", std::to_string(s.Recall()));
}

Score ScoreFrame(const SceneMap& m, const View& view, const Frame& frame,
                 const View* also_in = nullptr) {
  Score s;
  for (size_t p = 0; p < m.point_of_scene.size(); ++p) {
    if (m.point_of_scene[p] == nullptr || view.keypoint_of_point[p] < 0) continue;
    if (also_in != nullptr && also_in->keypoint_of_point[p] < 0) continue;
    ++s.visible;
  }
  for (int i = 0; i < frame.size(); ++i) {
    if (frame.map_point(i) == nullptr) continue;
    ++s.matches;
    if (ScenePointOf(m, frame.map_point(i).get()) == view.point_of_keypoint[i]) ++s.correct;
  }
  return s;
}

class ProjectionSearchTest : public ::testing::TestWithParam<DescriptorType> {
 protected:
  void SetUp() override {
    SceneOptions options;
    options.type = GetParam();
    scene_ = std::make_unique<Scene>(options);
    v1_ = scene_->Render(PoseAt({0.0, 0.0, 0.0}));
    v2_ = scene_->Render(PoseAt({0.3, 0.0, 0.0}, 2.0));
    v3_ = scene_->Render(PoseAt({0.15, 0.05, 0.2}, -1.0));
    BuildSceneMap(*scene_, {&v1_, &v2_}, &map_);
  }

  std::vector<ProjectedMapPoint> Candidates(const Frame& frame) const {
    std::vector<ProjectedMapPoint> out;
    for (const auto& p : map_.point_of_scene) {
      if (p == nullptr) continue;
      if (auto proj = frame.ProjectInFrustum(*p, 0.5)) out.push_back({p, *proj});
    }
    return out;
  }

  // A frame of v2 tracking the map's points (as the last frame of the tracker).
  Frame TrackedFrame(const View& view, bool stereo) const {
    Frame f = stereo ? scene_->StereoFrame(view, 2) : scene_->MonocularFrame(view, 2);
    for (size_t p = 0; p < map_.point_of_scene.size(); ++p) {
      if (map_.point_of_scene[p] != nullptr && view.keypoint_of_point[p] >= 0) {
        f.SetMapPoint(view.keypoint_of_point[p], map_.point_of_scene[p]);
      }
    }
    return f;
  }

  std::unique_ptr<Scene> scene_;
  View v1_, v2_, v3_;
  SceneMap map_;
};

TEST_P(ProjectionSearchTest, LocalMapFindsVisiblePoints) {
  Frame frame = scene_->MonocularFrame(v3_, 3);
  const std::vector<ProjectedMapPoint> candidates = Candidates(frame);
  ASSERT_GT(candidates.size(), 250u);
  const int n = SearchLocalMapByProjection(candidates, DefaultThresholds(GetParam()), {}, &frame);
  const Score s = ScoreFrame(map_, v3_, frame);
  EXPECT_EQ(n, s.matches);
  Record("local_map", s);
  EXPECT_GE(s.Precision(), 0.98);
  EXPECT_GE(s.Recall(), 0.95);
  // Keypoints that already hold an observed point are not searched again.
  EXPECT_EQ(SearchLocalMapByProjection(candidates, DefaultThresholds(GetParam()), {}, &frame), 0);
}

TEST_P(ProjectionSearchTest, LocalMapStereoChecksRightCoordinate) {
  // Right coordinates off by 20 px (> the 4 px window) hide every stereo keypoint.
  View shifted = v3_;
  for (double& r : shifted.right_x) {
    if (r >= 0.0) r += 20.0;
  }
  Frame wrong = scene_->StereoFrame(shifted, 3);
  EXPECT_EQ(
      SearchLocalMapByProjection(Candidates(wrong), DefaultThresholds(GetParam()), {}, &wrong), 0);
  Frame right = scene_->StereoFrame(v3_, 3);
  SearchLocalMapByProjection(Candidates(right), DefaultThresholds(GetParam()), {}, &right);
  EXPECT_GE(ScoreFrame(map_, v3_, right).Recall(), 0.95);
}

TEST_P(ProjectionSearchTest, FrameToFrameMonocularAndStereo) {
  for (bool stereo : {false, true}) {
    const Frame last = TrackedFrame(v2_, stereo);
    Frame current = stereo ? scene_->StereoFrame(v3_, 3) : scene_->MonocularFrame(v3_, 3);
    FrameToFrameSearchOptions options;
    options.radius = stereo ? 7.0 : 15.0;
    const int n = SearchByProjection(last, DefaultThresholds(GetParam()), options, &current);
    const Score s = ScoreFrame(map_, v3_, current, &v2_);
    EXPECT_EQ(n, s.matches) << "stereo " << stereo;
    Record(stereo ? "stereo" : "mono", s);
    EXPECT_GE(s.Precision(), 0.98) << "stereo " << stereo;
    EXPECT_GE(s.Recall(), 0.9) << "stereo " << stereo;
  }
}

TEST_P(ProjectionSearchTest, FrameToFrameForwardMotionSearchesCoarserLevels) {
  // Stereo camera moving 0.5 m (> baseline) forward: only levels >= the last keypoint's level.
  View ahead = scene_->Render(PoseAt({0.3, 0.0, 0.5}, 2.0));
  const Frame last = TrackedFrame(v2_, true);
  Frame current = scene_->StereoFrame(ahead, 3);
  SearchByProjection(last, DefaultThresholds(GetParam()), {}, &current);
  const Score s = ScoreFrame(map_, ahead, current, &v2_);
  EXPECT_GE(s.Precision(), 0.98);
  EXPECT_GE(s.Recall(), 0.9);
  // Now every current keypoint one level below its last-frame level: none can be matched.
  View finer = ahead;
  for (auto& kp : finer.features.keypoints) kp.octave = 0;
  View last_coarse = v2_;
  for (auto& kp : last_coarse.features.keypoints) kp.octave = 1;
  Frame last1 = TrackedFrame(last_coarse, true);
  Frame current1 = scene_->StereoFrame(finer, 3);
  EXPECT_EQ(SearchByProjection(last1, DefaultThresholds(GetParam()), {}, &current1), 0);
}

TEST_P(ProjectionSearchTest, FrameToFrameRotationHistogramDropsRotatedKeypoints) {
  View rotated = v3_;
  std::unordered_set<int> turned;  // keypoint indices turned by 90 degrees
  for (int i = 0; i < static_cast<int>(rotated.point_of_keypoint.size()) && turned.size() < 12;
       i += 7) {
    const int p = rotated.point_of_keypoint[i];
    if (p < 0 || v2_.keypoint_of_point[p] < 0) continue;  // must be tracked in the last frame
    auto& kp = rotated.features.keypoints[i];
    kp.angle = std::fmod(kp.angle + 90.0f, 360.0f);
    turned.insert(i);
  }
  const Frame last = TrackedFrame(v2_, false);
  for (bool check : {true, false}) {
    Frame current = scene_->MonocularFrame(rotated, 3);
    FrameToFrameSearchOptions options;
    options.check_orientation = check;
    const int n = SearchByProjection(last, DefaultThresholds(GetParam()), options, &current);
    int turned_matched = 0;
    for (int i : turned) turned_matched += current.map_point(i) != nullptr;
    const Score s = ScoreFrame(map_, rotated, current, &v2_);
    EXPECT_EQ(n, s.matches);
    EXPECT_GE(s.Precision(), 0.98);
    EXPECT_GE(s.Recall(), 0.88);
    if (check) {
      EXPECT_EQ(turned_matched, 0);
    } else {
      EXPECT_EQ(turned_matched, static_cast<int>(turned.size()));
    }
  }
}

TEST_P(ProjectionSearchTest, KeyFrameProjectionSkipsAlreadyFound) {
  std::unordered_set<MapPointId> found;
  const std::shared_ptr<KeyFrame>& kf = map_.keyframes[1];  // v2
  const auto points = kf->MapPoints();
  for (size_t k = 0; k < points.size(); k += 3) found.insert(points[k]->id());
  Frame current = scene_->MonocularFrame(v3_, 3);
  const int n = SearchByProjection(*kf, found, DefaultThresholds(GetParam()), {}, &current);
  const Score s = ScoreFrame(map_, v3_, current);
  EXPECT_EQ(n, s.matches);
  Record("keyframe", s);
  EXPECT_GE(s.Precision(), 0.98);
  int expected = 0;  // kf's points not in `found` with a keypoint in v3
  for (const auto& p : points) {
    const int sp = ScenePointOf(map_, p.get());
    if (found.count(p->id()) == 0 && v3_.keypoint_of_point[sp] >= 0) ++expected;
  }
  RecordProperty("keyframe_recall_of_not_found", std::to_string(double(s.correct) / expected));
  EXPECT_GE(s.correct, 0.9 * expected);
  for (int i = 0; i < current.size(); ++i) {
    if (current.map_point(i) != nullptr) {
      EXPECT_EQ(found.count(current.map_point(i)->id()), 0u);
    }
  }
  // A tight descriptor cap (below every true distance) leaves nothing.
  Frame strict = scene_->MonocularFrame(v3_, 3);
  KeyFrameProjectionSearchOptions options;
  options.max_distance = GetParam() == DescriptorType::kOrb ? 1.0 : 0.01;
  EXPECT_EQ(SearchByProjection(*kf, {}, DefaultThresholds(GetParam()), options, &strict), 0);
}

// A point with a second candidate nearly as close is rejected when both are on the same level,
// accepted when the second is on another level (ORB-SLAM2's rule), and rejected above `loose`.
TEST_P(ProjectionSearchTest, LocalMapRatioTestAndThreshold) {
  const DescriptorType type = GetParam();
  Frame probe = scene_->MonocularFrame(v3_, 3);
  const std::vector<ProjectedMapPoint> all = Candidates(probe);
  const ProjectedMapPoint* found = nullptr;
  for (const auto& c : all) {  // levels 2 and more test every rule below
    if (c.projection.predicted_level >= 2) found = &c;
  }
  ASSERT_NE(found, nullptr);
  const ProjectedMapPoint& c = *found;
  const cv::Mat d = c.point->descriptor().data;
  const int level = c.projection.predicted_level;
  // A descriptor at `distance` from the point's descriptor (exact for both types).
  auto near = [&](double distance) {
    cv::Mat out = d.clone();
    if (type == DescriptorType::kOrb) {
      for (int bit = 0; bit < static_cast<int>(distance); ++bit) {
        out.at<uint8_t>(0, bit / 8) ^= static_cast<uint8_t>(1u << (bit % 8));
      }
      return out;
    }
    cv::Mat other = scene_->RandomDescriptor();
    other -= d * d.dot(other);  // orthogonal to d
    other /= cv::norm(other);
    const double t = 2.0 * std::asin(distance / 2.0);
    return cv::Mat(d * std::cos(t) + other * std::sin(t));
  };
  // Keypoints at the projection with the given levels and descriptor distances; true if the
  // point is matched to keypoint 0.
  auto run = [&](const std::vector<int>& levels, const std::vector<double>& distances) {
    Features f;
    f.descriptors.type = type;
    std::vector<cv::Mat> rows;
    for (size_t k = 0; k < levels.size(); ++k) {
      f.keypoints.emplace_back(c.projection.u + k, c.projection.v, 31.0f, 0.0f, 1.0f, levels[k]);
      rows.push_back(near(distances[k]));
    }
    cv::vconcat(rows, f.descriptors.data);
    Frame frame = Frame::Monocular(9, 0.9, f, scene_->camera(), scene_->scales());
    frame.SetPose(v3_.cam_from_world);
    const int n = SearchLocalMapByProjection({c}, DefaultThresholds(type), {}, &frame);
    return n == 1 && frame.map_point(0) == c.point;
  };
  const double a = type == DescriptorType::kOrb ? 20 : 0.40;
  const double b = type == DescriptorType::kOrb ? 22 : 0.44;     // a > 0.8 * b
  const double small = type == DescriptorType::kOrb ? 10 : 0.2;  // < 0.8 * b
  EXPECT_FALSE(run({level, level}, {a, b}));
  EXPECT_TRUE(run({level, level - 1}, {a, b}));
  EXPECT_TRUE(run({level, level}, {small, b}));
  // Outside the levels predicted_level-1 .. predicted_level: not searched.
  EXPECT_FALSE(run({level - 2}, {small}));
  EXPECT_FALSE(run({level + 1}, {small}));
  // Above `loose` nothing matches, even alone; at `loose` it does (ORB-SLAM2: <= TH_HIGH).
  const double loose = DefaultThresholds(type).loose;
  EXPECT_FALSE(run({level}, {type == DescriptorType::kOrb ? loose + 1 : loose + 0.01}));
  if (type == DescriptorType::kOrb) {
    EXPECT_TRUE(run({level}, {loose}));
  }
}

INSTANTIATE_TEST_SUITE_P(BothDescriptors, ProjectionSearchTest,
                         ::testing::Values(DescriptorType::kOrb, DescriptorType::kTFeat),
                         [](const auto& info) {
                           return std::string(DescriptorTypeName(info.param));
                         });

}  // namespace
}  // namespace dfslam
