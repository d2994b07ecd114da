// The live viewer: rate-limited copies in the tracking thread, snapshots (map, JPEG, JSON) in
// the viewer's thread, and the newest one streamed to every connected page.
#include "dfslam/viewer/viewer.h"

#include <chrono>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>
#include <utility>
#include <vector>

#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "viewer/http_server.h"
#include "viewer/web_assets.h"

namespace dfslam::viewer {
namespace {

using Clock = std::chrono::steady_clock;
constexpr int kMaxEvents = 50;  // events kept and sent with every snapshot
// The map (points, keyframes, graphs) goes into at most 2 snapshots a second; the others carry
// the image, keypoints, pose, trajectory and counters only. Map reads and the page's rebuilds
// of the 3-D map are the expensive part, and the map changes slowly.
constexpr auto kMapPeriod = std::chrono::milliseconds(500);

// What OnFrame copies for one snapshot (owned data only).
struct FrameCopy {
  cv::Mat image;
  std::vector<float> keypoints;  // x, y, state (1: matched to a map point, 0: not)
  TrackedFrame info;             // image and frame pointers cleared; counters and pose kept
  double fps = 0.0;              // frames per second since the previous copy
};

std::string Base64(const std::vector<uchar>& bytes) {
  static const char kTable[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const uint32_t n = (bytes[i] << 16) | (i + 1 < bytes.size() ? bytes[i + 1] << 8 : 0) |
                       (i + 2 < bytes.size() ? bytes[i + 2] : 0);
    out += kTable[(n >> 18) & 63];
    out += kTable[(n >> 12) & 63];
    out += i + 1 < bytes.size() ? kTable[(n >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kTable[n & 63] : '=';
  }
  return out;
}

std::string JsonString(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    if (static_cast<unsigned char>(c) >= 0x20) out += c;
  }
  return out + "\"";
}

std::string StateName(TrackingState state) {
  switch (state) {
    case TrackingState::kNoImagesYet:
      return "no images yet";
    case TrackingState::kNotInitialized:
      return "initialising";
    case TrackingState::kOk:
      return "tracking";
    case TrackingState::kLost:
      return "lost";
    case TrackingState::kRotationOnly:
      return "rotation only";
  }
  return "unknown";
}

std::map<std::string, viewer_internal::Asset> PageAssets(const ViewerOptions& options) {
  const ThreeJs three = LoadThreeJs(options.three_js_dir);
  const std::string js = "application/javascript; charset=utf-8";
  std::map<std::string, viewer_internal::Asset> assets;
  assets["/"] = {"text/html; charset=utf-8", web_internal::WebAssetText("live.html")};
  assets["/index.html"] = assets["/"];
  assets["/live.js"] = {js, web_internal::WebAssetText("live.js")};
  assets["/scene.js"] = {js, web_internal::WebAssetText("scene.js")};
  assets["/three.min.js"] = {js, three.three};
  assets["/OrbitControls.js"] = {js, three.orbit_controls};
  return assets;
}

}  // namespace

bool ViewerOptions::Check(std::string* why) const {
  std::string problem;
  if (port < 0 || port > 65535) problem = "port must be in 0..65535, got " + std::to_string(port);
  if (bind_address.empty()) problem = "bind address is empty";
  if (!(max_rate_hz > 0.0 && max_rate_hz <= 10.0)) problem = "max_rate_hz must be in (0, 10]";
  if (jpeg_quality < 1 || jpeg_quality > 100) problem = "jpeg_quality must be in 1..100";
  if (!problem.empty() && why != nullptr) *why = "ViewerOptions: " + problem;
  return problem.empty();
}

struct Viewer::Impl {
  explicit Impl(const ViewerOptions& options);
  ~Impl();
  void Run();  // the snapshot thread
  // Map read + JPEG + JSON, in the snapshot thread.
  std::string Snapshot(const FrameCopy& copy, std::vector<Eigen::Vector3d> trajectory);
  void AddEvents(const TrackedFrame& now);
  FrameCopy Copy(const TrackedFrame& frame) const;

  const ViewerOptions options;
  viewer_internal::EventHub hub;
  std::unique_ptr<viewer_internal::HttpServer> server;

  // Tracking thread only.
  Clock::time_point last_copy{};
  TrackedFrame previous;                    // counters of the previous frame (events)
  std::vector<Eigen::Vector3d> trajectory;  // camera centres of tracked frames
  FrameCopy last;  // image (shared pixels) and keypoints of the last copy, for the final one
  int frames_since_copy = 0;

  std::mutex mutex;  // guards the fields below
  std::condition_variable wake;
  std::condition_variable idle;
  std::optional<FrameCopy> pending;
  std::vector<Eigen::Vector3d> pending_trajectory;
  bool busy = false;               // the snapshot thread works on a copy (and may read `map`)
  std::deque<std::string> events;  // JSON objects
  bool stop = false;
  std::atomic<uint64_t> published{0};
  Clock::time_point last_map_snapshot{};  // snapshot thread only
  std::thread thread;
};

Viewer::Impl::Impl(const ViewerOptions& opts) : options(opts) {
  std::string why;
  if (!options.Check(&why)) throw InvalidArgument(why);
  server = std::make_unique<viewer_internal::HttpServer>(options.bind_address, options.port,
                                                         PageAssets(options), "/events", &hub);
  thread = std::thread([this] { Run(); });
}

Viewer::Impl::~Impl() {
  {
    std::lock_guard<std::mutex> lock(mutex);
    stop = true;
  }
  wake.notify_all();
  if (thread.joinable()) thread.join();
  hub.Close();
  server.reset();
}

FrameCopy Viewer::Impl::Copy(const TrackedFrame& frame) const {
  FrameCopy copy;
  if (frame.image != nullptr) frame.image->copyTo(copy.image);
  if (frame.frame != nullptr) {
    const Frame& f = *frame.frame;
    const std::vector<cv::KeyPoint>& keypoints = f.features().keypoints();
    copy.keypoints.reserve(3 * keypoints.size());
    for (int i = 0; i < f.size(); ++i) {
      const bool matched = f.map_point(i) != nullptr && !f.IsOutlier(i);
      copy.keypoints.insert(copy.keypoints.end(),
                            {keypoints[i].pt.x, keypoints[i].pt.y, matched ? 1.0f : 0.0f});
    }
  }
  copy.info = frame;
  copy.info.image = nullptr;
  copy.info.frame = nullptr;
  return copy;
}

void Viewer::Impl::AddEvents(const TrackedFrame& now) {
  auto add = [&](const std::string& kind, const std::string& text) {
    events.push_back("{\"frame\":" + std::to_string(now.frames) + ",\"kind\":" + JsonString(kind) +
                     ",\"text\":" + JsonString(text) + "}");
    if (events.size() > kMaxEvents) events.pop_front();
  };
  std::lock_guard<std::mutex> lock(mutex);
  if (now.loops_closed > previous.loops_closed)
    add("loop", "loop closed (" + std::to_string(now.loops_closed) + " so far)");
  if (now.resets > previous.resets) add("reset", "map reset");
  if (now.relocalizations > previous.relocalizations) add("relocalization", "relocalized");
  if (now.state != previous.state) add("state", StateName(now.state));
}

void Viewer::Impl::Run() {
  // Normal priority on purpose: the thread takes locks that tracking takes too, and a niced
  // lock holder can stall tracking (priority inversion; a niced version measured slower).
  for (;;) {
    FrameCopy copy;
    std::vector<Eigen::Vector3d> centres;
    {
      std::unique_lock<std::mutex> lock(mutex);
      wake.wait(lock, [this] { return stop || pending.has_value(); });
      if (stop) return;
      copy = std::move(*pending);
      pending.reset();
      centres = std::move(pending_trajectory);
      busy = true;
    }
    std::string text = Snapshot(copy, std::move(centres));
    published.fetch_add(1);  // before the text is visible: a reader of it sees the count
    hub.Publish(std::move(text));
    {
      std::lock_guard<std::mutex> lock(mutex);
      busy = false;
    }
    idle.notify_all();
  }
}

std::string Viewer::Impl::Snapshot(const FrameCopy& copy, std::vector<Eigen::Vector3d> centres) {
  Scene scene;
  const Clock::time_point now = Clock::now();
  const bool with_map = copy.info.final || now - last_map_snapshot >= kMapPeriod;
  // The map stays valid while busy: OnDetach waits for the snapshot in progress.
  if (with_map && copy.info.map != nullptr) {
    scene = SceneFromMap(*copy.info.map);
    last_map_snapshot = now;
  }
  scene.trajectory = std::move(centres);
  if (copy.info.cam_from_world) scene.current_world_from_cam = copy.info.cam_from_world->Inverse();
  const TrackedFrame& f = copy.info;
  // Counters: the scene's (live objects) when it holds the map, else the map's own sizes.
  const Map* map = f.map;
  const size_t keyframes =
      with_map || map == nullptr ? scene.keyframes.size() : map->NumKeyFrames();
  const size_t points = with_map || map == nullptr ? scene.points.size() : map->NumMapPoints();
  std::string out =
      "{\"frame\":" + std::to_string(f.frames) + ",\"final\":" + (f.final ? "true" : "false") +
      ",\"state\":" + JsonString(StateName(f.state)) +
      ",\"tracking_ms\":" + std::to_string(f.tracking_ms) + ",\"fps\":" + std::to_string(copy.fps) +
      ",\"counters\":{\"frames\":" + std::to_string(f.frames) +
      ",\"tracked\":" + std::to_string(f.frames_tracked) +
      ",\"keyframes\":" + std::to_string(keyframes) + ",\"map_points\":" + std::to_string(points) +
      ",\"resets\":" + std::to_string(f.resets) +
      ",\"relocalizations\":" + std::to_string(f.relocalizations) +
      ",\"loops_closed\":" + std::to_string(f.loops_closed) +
      "},\"map_included\":" + (with_map ? "true" : "false");
  cv::Mat image = copy.image;
  double scale = 1.0;
  if (!image.empty() && image.cols > 640) {
    scale = 640.0 / image.cols;
    cv::resize(copy.image, image, cv::Size(), scale, scale, cv::INTER_AREA);
  }
  std::vector<uchar> jpeg;
  if (!image.empty()) {
    cv::imencode(".jpg", image, jpeg, {cv::IMWRITE_JPEG_QUALITY, options.jpeg_quality});
  }
  out += ",\"width\":" + std::to_string(image.cols) + ",\"height\":" + std::to_string(image.rows);
  out +=
      ",\"image\":\"" + (jpeg.empty() ? std::string() : "data:image/jpeg;base64," + Base64(jpeg));
  out += "\",\"keypoints\":[";
  for (size_t i = 0; i < copy.keypoints.size(); ++i) {
    if (i > 0) out += ',';
    const float v = i % 3 == 2 ? copy.keypoints[i] : static_cast<float>(copy.keypoints[i] * scale);
    out += std::to_string(static_cast<int>(std::lround(v)));
  }
  out += "],\"events\":[";
  {
    std::lock_guard<std::mutex> lock(mutex);
    for (size_t i = 0; i < events.size(); ++i) out += (i > 0 ? "," : "") + events[i];
  }
  return out + "],\"scene\":" + SceneToJson(scene) + "}";
}

Viewer::Viewer(const ViewerOptions& options) : impl_(std::make_unique<Impl>(options)) {}

Viewer::~Viewer() = default;

int Viewer::port() const { return impl_->server->port(); }

std::string Viewer::url() const {
  return "http://" + impl_->options.bind_address + ":" + std::to_string(port()) + "/";
}

int Viewer::num_clients() const { return impl_->hub.clients(); }

uint64_t Viewer::snapshots() const { return impl_->published.load(); }

void Viewer::OnFrame(const TrackedFrame& frame) {
  Impl& s = *impl_;
  if (frame.cam_from_world) s.trajectory.push_back(frame.cam_from_world->Inverse().translation);
  const TrackedFrame& p = s.previous;
  if (frame.loops_closed != p.loops_closed || frame.resets != p.resets ||
      frame.relocalizations != p.relocalizations || frame.state != p.state) {
    s.AddEvents(frame);
  }
  s.previous = frame;
  ++s.frames_since_copy;
  const Clock::time_point now = Clock::now();
  const auto period = std::chrono::duration<double>(1.0 / s.options.max_rate_hz);
  if (!frame.final && (s.hub.clients() == 0 || now - s.last_copy < period)) return;
  FrameCopy copy = s.Copy(frame);
  if (frame.final) {  // no image: keep showing the last one
    copy.image = s.last.image;
    copy.keypoints = s.last.keypoints;
  } else {
    s.last.image = copy.image;
    s.last.keypoints = copy.keypoints;
  }
  const double seconds = std::chrono::duration<double>(now - s.last_copy).count();
  if (s.last_copy != Clock::time_point{} && seconds > 0.0) copy.fps = s.frames_since_copy / seconds;
  {
    std::lock_guard<std::mutex> lock(s.mutex);
    s.pending = std::move(copy);
    s.pending_trajectory = s.trajectory;
  }
  s.last_copy = now;
  s.frames_since_copy = 0;
  s.wake.notify_one();
}

void Viewer::OnDetach() {
  Impl& s = *impl_;
  std::unique_lock<std::mutex> lock(s.mutex);
  s.idle.wait(lock, [&s] { return s.stop || (!s.pending.has_value() && !s.busy); });
}

}  // namespace dfslam::viewer
