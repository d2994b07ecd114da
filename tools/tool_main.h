// The main() of a dfslam command-line tool: logging set up, then `body()` run; a dfslam::Error
// (bad option, missing or malformed file, ...) is printed as "<name>: error: <message>", any
// other exception as "<name>: unexpected error: <message>", both with exit status 1.
#ifndef DFSLAM_TOOLS_TOOL_MAIN_H_
#define DFSLAM_TOOLS_TOOL_MAIN_H_

#include <exception>
#include <iostream>
#include <string>

#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"

namespace dfslam::tools {

// True when any argument is -h or --help (wherever it stands, so that `tool --x 1 --help` shows
// the help instead of running).
inline bool HelpRequested(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") return true;
  }
  return false;
}

template <class Body>
int RunToolMain(const char* name, char** argv, const Body& body) {
  InitLogging(argv[0]);
  try {
    return body();
  } catch (const Error& e) {
    std::cerr << name << ": error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << name << ": unexpected error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace dfslam::tools

#endif  // DFSLAM_TOOLS_TOOL_MAIN_H_
