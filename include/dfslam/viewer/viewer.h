// Viewer: the live web viewer (docs/viewer.md). A SystemObserver that serves one page and its
// scripts over HTTP and streams snapshots (current image with keypoints, map, keyframes,
// trajectory, graphs, state, counters, events) to every open page as server-sent events.
//
//   dfslam::viewer::ViewerOptions options;        // 127.0.0.1:8080
//   dfslam::viewer::Viewer viewer(options);       // listening now; open viewer.url()
//   slam.SetObserver(&viewer);
//   ... Track* ...
//   slam.Shutdown();                              // the viewer shows the final map
//   slam.SetObserver(nullptr);                    // or destroy the System before the viewer
//
// Cost to tracking: OnFrame returns at once unless a page is connected and the last snapshot is
// older than 1 / max_rate_hz; then it copies the image header's pixels and the keypoints (about
// 0.2 ms for 640x480). Reading the map, JPEG encoding and JSON happen in the viewer's own
// thread; a page that reads slowly only ever gets the newest snapshot (older ones are dropped).
//
// Security: only the page, its two scripts, three.js (read once at start from Debian's
// libjs-three) and the event stream can be fetched; nothing is served from the disk per request.
// The default address 127.0.0.1 lets only this machine connect; another bind address exposes
// the map and the camera images to the network, unauthenticated.
//
// Threads: OnFrame / OnDetach from the System's tracking thread; the getters from any thread.
#ifndef DFSLAM_VIEWER_VIEWER_H_
#define DFSLAM_VIEWER_VIEWER_H_

#include <cstdint>
#include <memory>
#include <string>

#include "dfslam/system/system_observer.h"
#include "dfslam/viewer/report.h"

namespace dfslam::viewer {

struct ViewerOptions {
  int port = 8080;                         // TCP port; 0 = any free port (see Viewer::port())
  std::string bind_address = "127.0.0.1";  // IPv4 address to listen on (0.0.0.0: every one)
  double max_rate_hz = 5.0;                // snapshots per second at most, in (0, 10]
  int jpeg_quality = 70;                   // of the streamed image, 1..100
  std::string three_js_dir = kDefaultThreeJsDir;  // Debian libjs-three's files
  bool Check(std::string* why) const;
};

class Viewer final : public SystemObserver {
 public:
  // Starts listening. Throws InvalidArgument for invalid options, FileError when three.js is
  // missing, Error when the address cannot be bound (in use, not local), naming address:port.
  explicit Viewer(const ViewerOptions& options);
  ~Viewer() override;
  Viewer(const Viewer&) = delete;
  Viewer& operator=(const Viewer&) = delete;

  int port() const;            // the port listened on
  std::string url() const;     // http://address:port/
  int num_clients() const;     // pages connected to the event stream now
  uint64_t snapshots() const;  // snapshots published so far

  void OnFrame(const TrackedFrame& frame) override;
  void OnDetach() override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dfslam::viewer

#endif  // DFSLAM_VIEWER_VIEWER_H_
