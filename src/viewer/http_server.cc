// cpp-httplib behind the viewer: exact-path asset table, one SSE stream, nothing else.
#include "viewer/http_server.h"

#include <httplib.h>
#include <sys/socket.h>

#include <thread>
#include <utility>

#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"

namespace dfslam::viewer::viewer_internal {

void EventHub::Publish(std::string text) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    text_ = std::make_shared<const std::string>(std::move(text));
    ++version_;
  }
  changed_.notify_all();
}

bool EventHub::WaitNewer(uint64_t* version, std::string* text, std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait_for(lock, timeout, [&] { return closed_ || version_ > *version; });
  if (closed_ || version_ <= *version) return false;
  *version = version_;
  *text = *text_;
  return true;
}

void EventHub::Close() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
  }
  changed_.notify_all();
}

bool EventHub::closed() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return closed_;
}

uint64_t EventHub::version() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return version_;
}

struct HttpServer::Impl {
  httplib::Server server;
  std::thread thread;
};

namespace {

// The stream: the newest event as soon as it is newer than the last one sent, a comment line
// every second otherwise (so a closed page is noticed); older events are never queued.
void ServeEvents(EventHub* hub, httplib::Response& res) {
  res.set_header("Cache-Control", "no-cache");
  hub->AddClient();
  auto sent = std::make_shared<uint64_t>(0);
  res.set_chunked_content_provider(
      "text/event-stream",
      [hub, sent](size_t, httplib::DataSink& sink) {
        std::string text;
        std::string chunk = ": idle\n\n";
        if (hub->WaitNewer(sent.get(), &text, std::chrono::milliseconds(1000))) {
          chunk = "data: " + text + "\n\n";
        }
        if (hub->closed()) return false;
        return sink.write(chunk.data(), chunk.size());
      },
      [hub](bool) { hub->RemoveClient(); });
}

}  // namespace

HttpServer::HttpServer(const std::string& address, int port, std::map<std::string, Asset> assets,
                       const std::string& events_path, EventHub* hub)
    : impl_(std::make_unique<Impl>()) {
  httplib::Server& server = impl_->server;
  // SO_REUSEADDR only: httplib's default adds SO_REUSEPORT, with which a second server binds a
  // port already in use without an error.
  server.set_socket_options([](socket_t socket) {
    const int yes = 1;
    setsockopt(socket, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
  });
  auto table = std::make_shared<const std::map<std::string, Asset>>(std::move(assets));
  server.Get(".*", [table, hub, events_path](const httplib::Request& req, httplib::Response& res) {
    if (req.path == events_path) {
      ServeEvents(hub, res);
      return;
    }
    const auto it = table->find(req.path);
    if (it == table->end()) {
      res.status = 404;
      res.set_content("not found: only the viewer's page and scripts are served\n", "text/plain");
      return;
    }
    res.set_header("Cache-Control", "no-store");
    res.set_content(it->second.body, it->second.content_type);
  });
  const auto refuse = [](const httplib::Request&, httplib::Response& res) {
    res.status = 405;
    res.set_content("method not allowed\n", "text/plain");
  };
  server.Post(".*", refuse);
  server.Put(".*", refuse);
  server.Delete(".*", refuse);
  server.Patch(".*", refuse);
  const std::string where = address + ":" + (port == 0 ? "any port" : std::to_string(port));
  if (port == 0) {
    port_ = server.bind_to_any_port(address);
  } else {
    port_ = server.bind_to_port(address, port) ? port : -1;
  }
  if (port_ <= 0) {
    throw Error("viewer: cannot listen on " + where + " (port in use, or not an IPv4 address " +
                "of this machine: see --viewer / --viewer-bind)");
  }
  impl_->thread = std::thread([this] { impl_->server.listen_after_bind(); });
  LOG(INFO) << "viewer: serving http://" << address << ":" << port_ << "/";
}

HttpServer::~HttpServer() {
  impl_->server.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
}

}  // namespace dfslam::viewer::viewer_internal
