#include "viewer/web_assets.h"

#include "dfslam/util/logging.h"

namespace dfslam::viewer::web_internal {

std::string WebAssetText(const std::string& name) {
  for (int i = 0; i < kNumWebAssets; ++i) {
    if (name == kWebAssets[i].name) return kWebAssets[i].content;
  }
  LOG(FATAL) << "web asset " << name << " is not embedded (src/viewer/module.cmake)";
  return {};
}

}  // namespace dfslam::viewer::web_internal
