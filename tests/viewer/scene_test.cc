// Scene snapshots, their JSON, the PLY export and the report page, on a small synthetic map.
#include "dfslam/viewer/scene.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <sstream>
#include <string>

#include "dfslam/map/map_point.h"
#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/viewer/report.h"
#include "map/map_test_support.h"
#include "testing/test_support.h"

namespace dfslam::viewer {
namespace {

using map_testing::MakeKeyFrame;

// 5 keyframes along x; point p is seen by keyframes p%5 .. p%5 + 1 + p%2 (2 or 3, clamped);
// one keyframe and two points made bad (they must not be drawn); the last 10 points are local.
struct TestMap {
  Map map;
  std::vector<std::shared_ptr<KeyFrame>> keyframes;
  int live_points = 0;
};

void Build(TestMap* t) {
  for (int k = 0; k < 5; ++k) {
    t->keyframes.push_back(
        MakeKeyFrame(t->map, 300, 10 + k,
                     Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-0.1 * k, 0, 0))));
  }
  std::vector<int> next(5, 0);
  std::vector<std::shared_ptr<MapPoint>> points;
  for (int p = 0; p < 200; ++p) {
    auto point = t->map.NewMapPoint(Eigen::Vector3d(0.01 * p, 0.1, 2.0), t->keyframes[p % 5]);
    for (int k = p % 5; k <= std::min(4, p % 5 + 1 + p % 2); ++k) {
      t->keyframes[k]->AddMapPoint(next[k], point);
      point->AddObservation(t->keyframes[k], next[k]++);
    }
    t->map.AddMapPoint(point);
    points.push_back(point);
  }
  for (const auto& kf : t->keyframes) kf->UpdateConnections(15);
  t->keyframes[0]->AddLoopEdge(t->keyframes[4]);
  t->keyframes[4]->AddLoopEdge(t->keyframes[0]);
  points[7]->SetBadFlag();
  points[8]->SetBadFlag();
  t->map.SetReferenceMapPoints(
      std::vector<std::shared_ptr<MapPoint>>(points.end() - 10, points.end()));
  t->live_points = 198;
}

// The numbers of the JSON array `name` of `json`.
std::vector<double> JsonArray(const std::string& json, const std::string& name) {
  const size_t at = json.find("\"" + name + "\":[");
  EXPECT_NE(at, std::string::npos) << name;
  const size_t open = json.find('[', at), close = json.find(']', at);
  std::string body = json.substr(open + 1, close - open - 1);
  std::replace(body.begin(), body.end(), ',', ' ');
  std::istringstream in(body);
  std::vector<double> values;
  double v = 0;
  while (in >> v) values.push_back(v);
  return values;
}

TEST(SceneTest, CopiesLiveObjectsAndBothGraphs) {
  TestMap t;
  Build(&t);
  const Scene scene = SceneFromMap(t.map);
  EXPECT_EQ(scene.keyframes.size(), 5u);
  EXPECT_EQ(static_cast<int>(scene.points.size()), t.live_points);
  EXPECT_EQ(std::count_if(scene.points.begin(), scene.points.end(),
                          [](const ScenePoint& p) { return p.local; }),
            10);
  EXPECT_NEAR(scene.keyframes[3].world_from_cam.translation.x(), 0.3, 1e-12);
  EXPECT_EQ(scene.keyframes[0].width, 640);
  // Covisibility: every connection once, weights as the keyframes hold them.
  for (const SceneEdge& e : scene.covisibility) {
    EXPECT_LT(e.a, e.b);
    EXPECT_EQ(e.weight, t.keyframes[e.a]->Weight(t.keyframes[e.b]->id()));
    EXPECT_GE(e.weight, 15);
  }
  // Neighbours share 40 or 60 points, keyframes two apart 20 (the 3-observation points).
  EXPECT_EQ(scene.covisibility.size(), 7u);
  // Essential: spanning tree (4 edges, all of weight < 100) + the loop edge 0-4.
  EXPECT_EQ(scene.essential.size(), 5u);
  EXPECT_TRUE(std::any_of(scene.essential.begin(), scene.essential.end(),
                          [](const SceneEdge& e) { return e.a == 0 && e.b == 4; }));

  ASSERT_TRUE(t.keyframes[2]->SetBadFlag());
  t.map.EraseKeyFrame(t.keyframes[2]->id());
  EXPECT_EQ(SceneFromMap(t.map).keyframes.size(), 4u);
}

TEST(SceneTest, JsonHoldsEveryNumber) {
  TestMap t;
  Build(&t);
  Scene scene = SceneFromMap(t.map);
  scene.trajectory = {Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(4, 5, 6)};
  scene.trajectory_error = {0.5, -1};
  const std::string json = SceneToJson(scene);
  EXPECT_EQ(JsonArray(json, "points").size(), 3u * t.live_points);
  EXPECT_EQ(JsonArray(json, "point_local").size(), static_cast<size_t>(t.live_points));
  EXPECT_EQ(JsonArray(json, "keyframe_poses").size(), 7u * 5);
  EXPECT_EQ(JsonArray(json, "keyframe_intrinsics").size(), 6u * 5);
  EXPECT_EQ(JsonArray(json, "covisibility").size(), 3 * scene.covisibility.size());
  EXPECT_EQ(JsonArray(json, "essential").size(), 3 * scene.essential.size());
  EXPECT_EQ(JsonArray(json, "trajectory"), (std::vector<double>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(JsonArray(json, "trajectory_error"), (std::vector<double>{0.5, -1}));
  EXPECT_NE(json.find("\"current_pose\":null"), std::string::npos);
  scene.current_world_from_cam = Rigid3d();
  EXPECT_NE(SceneToJson(scene).find("\"current_pose\":[0.00000,0.00000,0.00000,0.00000,"),
            std::string::npos);
}

TEST(SceneTest, PlyHasOneVertexPerPointAndKeyFrame) {
  TestMap t;
  Build(&t);
  const Scene scene = SceneFromMap(t.map);
  const std::string ply = RenderPly(scene);
  const int vertices = t.live_points + 5;
  EXPECT_NE(ply.find("element vertex " + std::to_string(vertices) + "\n"), std::string::npos);
  const size_t body = ply.find("end_header\n") + std::string("end_header\n").size();
  EXPECT_EQ(std::count(ply.begin() + body, ply.end(), '\n'), vertices);
  // The first point (2 observations) and the last camera centre (white).
  std::istringstream first(ply.substr(body));
  double x, y, z;
  int r, g, b;
  first >> x >> y >> z >> r >> g >> b;
  EXPECT_NEAR(x, 0.0, 1e-6);
  EXPECT_NEAR(z, 2.0, 1e-6);
  const auto colour = PointColour(scene.points[0].observations);
  EXPECT_EQ((std::array<int, 3>{r, g, b}), (std::array<int, 3>{colour[0], colour[1], colour[2]}));
  EXPECT_NE(ply.find("0.400000 0.000000 0.000000 255 255 255\n"), std::string::npos);
  EXPECT_EQ(PointColour(2), (std::array<uint8_t, 3>{40, 90, 255}));
  EXPECT_EQ(PointColour(50), (std::array<uint8_t, 3>{255, 90, 40}));

  testing::TempDir dir;
  WritePly(dir.File("map.ply"), scene);
  EXPECT_EQ(ReadFileToString(dir.File("map.ply")), ply);
  EXPECT_THROW(WritePly(dir.File("missing/folder/map.ply"), scene), FileError);
}

TEST(ReportTest, PageEmbedsEverythingAndEscapesText) {
  TestMap t;
  Build(&t);
  ThreeJs three{"/*three-marker*/", "/*orbit-marker*/"};
  ReportContent content{
      "<b>room</b>", "sub & title", {{"keyframes", "5"}}, "<?xml?><svg>plot</svg>"};
  const std::string page = RenderReportHtml(SceneFromMap(t.map), content, three);
  EXPECT_NE(page.find("&lt;b&gt;room&lt;/b&gt;"), std::string::npos);
  EXPECT_NE(page.find("sub &amp; title"), std::string::npos);
  EXPECT_NE(page.find("<tr><td>keyframes</td><td>5</td></tr>"), std::string::npos);
  EXPECT_NE(page.find("<svg>plot</svg>"), std::string::npos);
  EXPECT_EQ(page.find("<?xml"), std::string::npos);
  EXPECT_NE(page.find("/*three-marker*/"), std::string::npos);
  EXPECT_NE(page.find("/*orbit-marker*/"), std::string::npos);
  EXPECT_NE(page.find("function DfslamView"), std::string::npos);
  EXPECT_NE(page.find("const DFSLAM_SCENE = {\"points\":["), std::string::npos);
  EXPECT_EQ(page.find("@TITLE@"), std::string::npos);
  EXPECT_EQ(page.find("/*@"), std::string::npos);
  EXPECT_EQ(page.find("<script src"), std::string::npos);  // nothing fetched: opens from disk
}

TEST(ReportTest, MissingThreeJsNamesTheFileAndPackage) {
  try {
    LoadThreeJs("/nonexistent/three");
    FAIL() << "no error";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/three/three.min.js"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("libjs-three"), std::string::npos);
  }
}

}  // namespace
}  // namespace dfslam::viewer
