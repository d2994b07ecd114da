// Small text helpers shared by the modules that write markup (SVG plots, HTML reports).
#ifndef DFSLAM_UTIL_TEXT_H_
#define DFSLAM_UTIL_TEXT_H_

#include <string>

namespace dfslam {

// Escapes & < > " ' for XML / HTML text and attribute values.
std::string EscapeXml(const std::string& text);

}  // namespace dfslam

#endif  // DFSLAM_UTIL_TEXT_H_
