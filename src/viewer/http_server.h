// The viewer's HTTP side (cpp-httplib, kept out of the public headers): a fixed table of
// in-memory assets, and one server-sent-events stream that carries the newest published text.
// Any other path, a path with "..", or a method other than GET is refused (404 / 405).
#ifndef DFSLAM_SRC_VIEWER_HTTP_SERVER_H_
#define DFSLAM_SRC_VIEWER_HTTP_SERVER_H_

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>

namespace dfslam::viewer::viewer_internal {

// The newest event text and its version; any thread. Readers wait for a newer one.
class EventHub {
 public:
  void Publish(std::string text);
  // Waits up to `timeout` for a version newer than *version; then sets both and returns true.
  bool WaitNewer(uint64_t* version, std::string* text, std::chrono::milliseconds timeout);
  void Close();  // wakes every reader; WaitNewer returns false from then on
  bool closed() const;
  uint64_t version() const;
  int clients() const { return clients_.load(); }
  void AddClient() { clients_.fetch_add(1); }
  void RemoveClient() { clients_.fetch_sub(1); }

 private:
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::shared_ptr<const std::string> text_;
  uint64_t version_ = 0;
  bool closed_ = false;
  std::atomic<int> clients_{0};
};

struct Asset {
  std::string content_type;
  std::string body;
};

class HttpServer {
 public:
  // Binds address:port (port 0: any free one) and serves in its own thread. `events_path` is
  // the SSE stream of `hub` (not owned; must outlive the server). Throws Error when binding
  // fails, naming address:port.
  HttpServer(const std::string& address, int port, std::map<std::string, Asset> assets,
             const std::string& events_path, EventHub* hub);
  ~HttpServer();  // stops serving and joins
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;
  int port() const { return port_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int port_ = 0;
};

}  // namespace dfslam::viewer::viewer_internal

#endif  // DFSLAM_SRC_VIEWER_HTTP_SERVER_H_
