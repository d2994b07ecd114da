// The --viewer options of the example binaries (docs/viewer.md): parsing, starting the live
// viewer before the System, and keeping it up after the run (--viewer-wait).
#ifndef DFSLAM_EXAMPLES_EXAMPLE_VIEWER_H_
#define DFSLAM_EXAMPLES_EXAMPLE_VIEWER_H_

#include <memory>
#include <optional>
#include <string>

#include "dfslam/viewer/viewer.h"

namespace dfslam::examples {

struct ViewerArgs {
  std::optional<int> port;                 // --viewer[=PORT] (8080 without a value); off if unset
  std::string bind_address = "127.0.0.1";  // --viewer-bind ADDR
  double wait_seconds = 0.0;               // --viewer-wait S: keep serving the final map S seconds
};

// The help lines of the options.
extern const char kViewerOptionsHelp[];

// Handles argv[*i] when it is one of the viewer options (advancing *i past a value) and returns
// true; false for any other argument. Throws InvalidArgument naming the option for a bad value.
bool ParseViewerOption(int argc, char** argv, int* i, ViewerArgs* args);

// Null without --viewer; otherwise a listening viewer (its URL printed on stdout). Throws
// InvalidArgument / Error naming --viewer or --viewer-bind (bad port, port in use, bad address).
std::unique_ptr<viewer::Viewer> StartViewer(const ViewerArgs& args);

// After the run: keeps `viewer` up for --viewer-wait seconds (printing that it does).
void WaitWithViewer(const ViewerArgs& args, const viewer::Viewer* viewer);

}  // namespace dfslam::examples

#endif  // DFSLAM_EXAMPLES_EXAMPLE_VIEWER_H_
