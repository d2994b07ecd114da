// The web pages and scripts of src/viewer/web/, compiled into the library
// (src/viewer/embed_web_assets.cmake generates the table).
#ifndef DFSLAM_SRC_VIEWER_WEB_ASSETS_H_
#define DFSLAM_SRC_VIEWER_WEB_ASSETS_H_

#include <string>

namespace dfslam::viewer::web_internal {

struct WebAsset {
  const char* name;     // file name under src/viewer/web/, e.g. "scene.js"
  const char* content;  // the whole file
};
extern const WebAsset kWebAssets[];
extern const int kNumWebAssets;

// The content of the asset `name`; CHECK-fails for a name the build did not embed.
std::string WebAssetText(const std::string& name);

}  // namespace dfslam::viewer::web_internal

#endif  // DFSLAM_SRC_VIEWER_WEB_ASSETS_H_
