// Small helpers shared by the benchmark tools (dfslam_bench_features, dfslam_descbench,
// dfslam_bench_onednn): the process's CPU time and the machine's load average, printed beside
// every timing so that a loaded machine shows in the numbers.
#ifndef DFSLAM_TOOLS_BENCH_UTIL_H_
#define DFSLAM_TOOLS_BENCH_UTIL_H_

#include <time.h>

#include <fstream>
#include <string>

namespace dfslam::tools {

// CPU time of the whole process (all threads) in ms.
inline double ProcessCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return 1e3 * ts.tv_sec + 1e-6 * ts.tv_nsec;
}

// "1-min 5-min 15-min" load averages from /proc/loadavg, or "unknown".
inline std::string LoadAverage() {
  std::ifstream in("/proc/loadavg");
  std::string one, five, fifteen;
  return (in >> one >> five >> fifteen) ? one + " " + five + " " + fifteen : "unknown";
}

}  // namespace dfslam::tools

#endif  // DFSLAM_TOOLS_BENCH_UTIL_H_
