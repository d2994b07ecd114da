#include "example_viewer.h"

#include <chrono>
#include <cstdio>
#include <cstring>
#include <thread>

#include "dfslam/io/parse_number.h"
#include "dfslam/util/error.h"

namespace dfslam::examples {

const char kViewerOptionsHelp[] =
    R"(  --viewer[=PORT]          live web viewer on http://127.0.0.1:PORT/ (default 8080; 0 = any
                           free port, printed): image and keypoints, map, keyframes, graph,
                           trajectory, state and events (docs/viewer.md). Off by default
  --viewer-bind ADDR       address the viewer listens on (default 127.0.0.1: this machine
                           only). Another address, e.g. 0.0.0.0, shows the camera images and the
                           map to anyone who can reach the port, without authentication
  --viewer-wait S          after the run, keep the viewer serving the final map S seconds
)";

bool ParseViewerOption(int argc, char** argv, int* i, ViewerArgs* args) {
  const std::string a = argv[*i];
  auto value = [&](const std::string& flag) -> std::string {
    if (a.size() > flag.size() && a[flag.size()] == '=') return a.substr(flag.size() + 1);
    if (*i + 1 >= argc) throw InvalidArgument(flag + " needs a value (try --help)");
    return argv[++*i];
  };
  if (a == "--viewer" || a.rfind("--viewer=", 0) == 0) {
    int port = 8080;
    if (a != "--viewer") {
      const std::string v = a.substr(std::strlen("--viewer="));
      if (!ParseInt(v, &port) || port < 0 || port > 65535)
        throw InvalidArgument("--viewer: expected a port 0..65535, got '" + v + "'");
    }
    args->port = port;
    return true;
  }
  if (a == "--viewer-bind" || a.rfind("--viewer-bind=", 0) == 0) {
    args->bind_address = value("--viewer-bind");
    if (args->bind_address.empty()) throw InvalidArgument("--viewer-bind: empty address");
    return true;
  }
  if (a == "--viewer-wait" || a.rfind("--viewer-wait=", 0) == 0) {
    const std::string v = value("--viewer-wait");
    if (!ParseDouble(v, &args->wait_seconds) || args->wait_seconds < 0)
      throw InvalidArgument("--viewer-wait: expected seconds >= 0, got '" + v + "'");
    return true;
  }
  return false;
}

std::unique_ptr<viewer::Viewer> StartViewer(const ViewerArgs& args) {
  if (!args.port) return nullptr;
  viewer::ViewerOptions options;
  options.port = *args.port;
  options.bind_address = args.bind_address;
  auto live = std::make_unique<viewer::Viewer>(options);
  std::printf("viewer: %s\n", live->url().c_str());
  std::fflush(stdout);
  return live;
}

void WaitWithViewer(const ViewerArgs& args, const viewer::Viewer* viewer) {
  if (viewer == nullptr || args.wait_seconds <= 0) return;
  std::printf("viewer: run finished; serving the final map on %s for %.0f s\n",
              viewer->url().c_str(), args.wait_seconds);
  std::fflush(stdout);
  std::this_thread::sleep_for(std::chrono::duration<double>(args.wait_seconds));
}

}  // namespace dfslam::examples
