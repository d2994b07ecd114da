// The main() of a dfslam command-line tool: logging set up, then `body()` run; a dfslam::Error
// (bad option, missing or malformed file, ...) is printed as "<name>: error: <message>", any
// other exception as "<name>: unexpected error: <message>", both with exit status 1.
#ifndef DFSLAM_TOOLS_TOOL_MAIN_H_
#define DFSLAM_TOOLS_TOOL_MAIN_H_

#include <exception>
#include <iostream>

#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"

namespace dfslam::tools {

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
