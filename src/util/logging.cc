#include "dfslam/util/logging.h"

#include <atomic>

namespace dfslam {

void InitLogging(const char* argv0) {
  static std::atomic<bool> initialised{false};
  if (initialised.exchange(true)) return;
  FLAGS_logtostderr = true;
  google::InitGoogleLogging(argv0 != nullptr ? argv0 : "dfslam");
}

}  // namespace dfslam
