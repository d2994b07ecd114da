// The logging facade: glog (already a dependency of Ceres). Library code logs with LOG(...)
// and VLOG(n) (per-frame detail at VLOG(1) and above) and never writes to std::cout.
// Binaries call InitLogging() once from main().
#ifndef DFSLAM_UTIL_LOGGING_H_
#define DFSLAM_UTIL_LOGGING_H_

#include <glog/logging.h>

namespace dfslam {

// Initialises glog for a command-line program: log to stderr, INFO and above unless
// the environment (GLOG_minloglevel, GLOG_v) says otherwise. Safe to call more than once.
void InitLogging(const char* argv0);

}  // namespace dfslam

#endif  // DFSLAM_UTIL_LOGGING_H_
