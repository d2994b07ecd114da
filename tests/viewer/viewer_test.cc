// The live viewer's server: only its assets can be fetched (path traversal and files outside the
// asset table refused), the event stream carries snapshots only while a page is connected, and
// bad options / a port in use are clear errors.
#include "dfslam/viewer/viewer.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <thread>

#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "map/map_test_support.h"

namespace dfslam::viewer {
namespace {

// Sends `request` verbatim to 127.0.0.1:port and returns what comes back until the server closes
// the connection or `until` arrived (no client library: the request line is sent unchanged).
std::string Exchange(int port, const std::string& request, const std::string& until = "") {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  timeval timeout{5, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof(timeout));
  std::string reply;
  if (::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) == 0) {
    ::send(fd, request.data(), request.size(), 0);
    char buffer[65536];
    ssize_t n = 0;
    while ((until.empty() || reply.find(until) == std::string::npos) &&
           (n = ::recv(fd, buffer, sizeof(buffer), 0)) > 0) {
      reply.append(buffer, static_cast<size_t>(n));
    }
  }
  ::close(fd);
  return reply;
}

std::string Get(int port, const std::string& target) {
  return Exchange(port, "GET " + target + " HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n");
}

int Status(const std::string& reply) {
  return reply.size() > 12 ? std::stoi(reply.substr(9, 3)) : -1;
}

ViewerOptions AnyPort() {
  ViewerOptions options;
  options.port = 0;
  return options;
}

TEST(ViewerTest, ServesThePageAndItsAssets) {
  Viewer viewer(AnyPort());
  ASSERT_GT(viewer.port(), 0);
  EXPECT_EQ(viewer.url(), "http://127.0.0.1:" + std::to_string(viewer.port()) + "/");
  const std::string page = Get(viewer.port(), "/");
  EXPECT_EQ(Status(page), 200);
  EXPECT_NE(page.find("<script src=\"live.js\">"), std::string::npos);
  for (const char* asset : {"/index.html", "/live.js", "/scene.js", "/OrbitControls.js"})
    EXPECT_EQ(Status(Get(viewer.port(), asset)), 200) << asset;
  const std::string three = Get(viewer.port(), "/three.min.js");
  EXPECT_EQ(Status(three), 200);
  const std::string installed = ReadFileToString(std::string(kDefaultThreeJsDir) + "/three.min.js");
  EXPECT_EQ(three.substr(three.size() - installed.size()), installed);  // the package's file
}

TEST(ViewerTest, RefusesEverythingElse) {
  Viewer viewer(AnyPort());
  const int port = viewer.port();
  for (const char* target :
       {"/../../../../etc/passwd", "/%2e%2e/%2e%2e/%2e%2e/etc/passwd",
        "/..%2f..%2f..%2fetc%2fpasswd", "/etc/passwd", "//etc/passwd",
        "/live.js/../../../etc/passwd", "/./live.js/..", "/examples/js/controls/OrbitControls.js",
        "/three.js", "/build/three.min.js", "/usr/share/javascript/three/three.min.js",
        "/CMakeLists.txt", "/src/viewer/web/live.js", "/live.js?x=/../../etc/passwd",
        "/live.js%00.html", "/events/../../etc/passwd"}) {
    const std::string reply = Get(port, target);
    const int status = Status(reply);
    // A query string on an asset is that asset (200); anything else is not found / bad.
    if (std::string(target).rfind("/live.js?", 0) == 0) {
      EXPECT_EQ(status, 200) << target;
      continue;
    }
    EXPECT_TRUE(status == 404 || status == 400) << target << ": " << status;
    EXPECT_EQ(reply.find("root:"), std::string::npos) << target;
  }
  EXPECT_EQ(Status(Exchange(port,
                            "POST / HTTP/1.1\r\nHost: x\r\nContent-Length: 0\r\n"
                            "Connection: close\r\n\r\n")),
            405);
}

TEST(ViewerTest, StreamsSnapshotsOnlyToConnectedPages) {
  Viewer viewer(AnyPort());
  Map map;
  map_testing::MakeKeyFrame(map, 50, 3);
  cv::Mat image(48, 64, CV_8UC1, cv::Scalar(128));
  TrackedFrame frame;
  frame.image = &image;
  frame.map = &map;
  frame.state = TrackingState::kOk;
  frame.cam_from_world = Rigid3d();
  for (int i = 1; i <= 5; ++i) {
    frame.frames = i;
    viewer.OnFrame(frame);
  }
  EXPECT_EQ(viewer.snapshots(), 0u);  // no page: nothing copied or encoded
  std::string stream;
  std::thread reader([&] {
    stream = Exchange(viewer.port(), "GET /events HTTP/1.1\r\nHost: x\r\n\r\n", "}\n\n");
  });
  for (int i = 0; i < 50 && viewer.num_clients() == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(viewer.num_clients(), 1);
  frame.frames = 6;
  viewer.OnFrame(frame);
  reader.join();
  EXPECT_EQ(viewer.snapshots(), 1u);
  EXPECT_NE(stream.find("text/event-stream"), std::string::npos);
  EXPECT_NE(stream.find("data: {\"frame\":6,\"final\":false,\"state\":\"tracking\""),
            std::string::npos);
  EXPECT_NE(stream.find("\"keyframes\":1,"), std::string::npos);
  EXPECT_NE(stream.find("data:image/jpeg;base64,/9j/"), std::string::npos);
  viewer.OnDetach();
}

TEST(ViewerTest, BadOptionsAndPortInUseAreClearErrors) {
  ViewerOptions bad_port;
  bad_port.port = 70000;
  EXPECT_THROW(Viewer{bad_port}, InvalidArgument);
  ViewerOptions bad_rate = AnyPort();
  bad_rate.max_rate_hz = 50;
  EXPECT_THROW(Viewer{bad_rate}, InvalidArgument);
  Viewer first(AnyPort());
  ViewerOptions same;
  same.port = first.port();
  try {
    Viewer second(same);
    FAIL() << "bound twice";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("127.0.0.1:" + std::to_string(first.port())),
              std::string::npos);
    EXPECT_NE(std::string(e.what()).find("in use"), std::string::npos);
  }
  ViewerOptions remote = AnyPort();
  remote.bind_address = "203.0.113.7";  // not an address of this machine
  EXPECT_THROW(Viewer{remote}, Error);
  ViewerOptions no_three = AnyPort();
  no_three.three_js_dir = "/nonexistent";
  EXPECT_THROW(Viewer{no_three}, FileError);
}

}  // namespace
}  // namespace dfslam::viewer
