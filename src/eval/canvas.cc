#include "eval/canvas.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "dfslam/util/error.h"
#include "dfslam/util/text.h"

namespace dfslam::eval {
namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
// FONT_HERSHEY_SIMPLEX at scale 1 has capitals about 22 px high.
constexpr double kHersheyCapHeight = 22.0;
// Sub-pixel bits for OpenCV's anti-aliased drawing.
constexpr int kShift = 3;
constexpr double kSubpixel = 1 << kShift;

cv::Scalar Bgr(Rgb c) { return cv::Scalar(c.b, c.g, c.r); }
cv::Point Fixed(const Eigen::Vector2d& p) {
  return cv::Point(static_cast<int>(std::lround(p.x() * kSubpixel)),
                   static_cast<int>(std::lround(p.y() * kSubpixel)));
}
int Thickness(double width) { return std::max(1, static_cast<int>(std::lround(width))); }
int FontThickness(double height, bool bold) {
  return std::max(1, static_cast<int>(std::lround(height / (bold ? 7.0 : 12.0))));
}

std::string Hex(Rgb c) {
  char buf[8];
  std::snprintf(buf, sizeof(buf), "#%02x%02x%02x", c.r, c.g, c.b);
  return buf;
}
std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.2f", v);
  return buf;
}

}  // namespace

PngCanvas::PngCanvas(int width, int height)
    : image_(height, width, CV_8UC3, cv::Scalar(255, 255, 255)) {}

void PngCanvas::FillRect(const Eigen::Vector2d& top_left, const Eigen::Vector2d& bottom_right,
                         Rgb color) {
  cv::rectangle(image_, Fixed(top_left), Fixed(bottom_right), Bgr(color), cv::FILLED, cv::LINE_AA,
                kShift);
}

void PngCanvas::StrokeRect(const Eigen::Vector2d& top_left, const Eigen::Vector2d& bottom_right,
                           Rgb color, double width) {
  cv::rectangle(image_, Fixed(top_left), Fixed(bottom_right), Bgr(color), Thickness(width),
                cv::LINE_AA, kShift);
}

void PngCanvas::Line(const Eigen::Vector2d& a, const Eigen::Vector2d& b, Rgb color, double width) {
  cv::line(image_, Fixed(a), Fixed(b), Bgr(color), Thickness(width), cv::LINE_AA, kShift);
}

void PngCanvas::Polyline(const std::vector<Eigen::Vector2d>& points, Rgb color, double width) {
  if (points.empty()) return;
  std::vector<cv::Point> fixed;
  fixed.reserve(points.size());
  for (const Eigen::Vector2d& p : points) fixed.push_back(Fixed(p));
  cv::polylines(image_, std::vector<std::vector<cv::Point>>{fixed}, false, Bgr(color),
                Thickness(width), cv::LINE_AA, kShift);
}

void PngCanvas::Disc(const Eigen::Vector2d& center, double radius, Rgb fill, Rgb outline,
                     double outline_width) {
  const int r = static_cast<int>(std::lround(radius * kSubpixel));
  cv::circle(image_, Fixed(center), r, Bgr(fill), cv::FILLED, cv::LINE_AA, kShift);
  if (outline_width > 0)
    cv::circle(image_, Fixed(center), r, Bgr(outline), Thickness(outline_width), cv::LINE_AA,
               kShift);
}

void PngCanvas::Ring(const Eigen::Vector2d& center, double radius, Rgb color, double width) {
  cv::circle(image_, Fixed(center), static_cast<int>(std::lround(radius * kSubpixel)), Bgr(color),
             Thickness(width), cv::LINE_AA, kShift);
}

void PngCanvas::Text(const Eigen::Vector2d& anchor, const std::string& text, double height,
                     Rgb color, TextAlign align, bool bold) {
  double x = anchor.x();
  const double w = TextWidth(text, height, bold);
  if (align == TextAlign::kCenter) x -= w / 2;
  if (align == TextAlign::kRight) x -= w;
  cv::putText(
      image_, text,
      cv::Point(static_cast<int>(std::lround(x)), static_cast<int>(std::lround(anchor.y()))), kFont,
      height / kHersheyCapHeight, Bgr(color), FontThickness(height, bold), cv::LINE_AA);
}

double PngCanvas::TextWidth(const std::string& text, double height, bool bold) const {
  int baseline = 0;
  return cv::getTextSize(text, kFont, height / kHersheyCapHeight, FontThickness(height, bold),
                         &baseline)
      .width;
}

void PngCanvas::Save(const std::string& path) const {
  bool ok = false;
  try {
    ok = cv::imwrite(path, image_);
  } catch (const cv::Exception& e) {
    throw FileError(DescribeProblem(path, "", std::string("cannot write the PNG: ") + e.what()));
  }
  if (!ok)
    throw FileError(
        DescribeProblem(path, "", "cannot write the PNG (missing folder or bad extension?)"));
}

SvgCanvas::SvgCanvas(int width, int height) : width_(width), height_(height) {}

void SvgCanvas::FillRect(const Eigen::Vector2d& top_left, const Eigen::Vector2d& bottom_right,
                         Rgb color) {
  body_ += "<rect x=\"" + Num(top_left.x()) + "\" y=\"" + Num(top_left.y()) + "\" width=\"" +
           Num(bottom_right.x() - top_left.x()) + "\" height=\"" +
           Num(bottom_right.y() - top_left.y()) + "\" fill=\"" + Hex(color) + "\"/>\n";
}

void SvgCanvas::StrokeRect(const Eigen::Vector2d& top_left, const Eigen::Vector2d& bottom_right,
                           Rgb color, double width) {
  body_ += "<rect x=\"" + Num(top_left.x()) + "\" y=\"" + Num(top_left.y()) + "\" width=\"" +
           Num(bottom_right.x() - top_left.x()) + "\" height=\"" +
           Num(bottom_right.y() - top_left.y()) + "\" fill=\"none\" stroke=\"" + Hex(color) +
           "\" stroke-width=\"" + Num(width) + "\"/>\n";
}

void SvgCanvas::Line(const Eigen::Vector2d& a, const Eigen::Vector2d& b, Rgb color, double width) {
  body_ += "<line x1=\"" + Num(a.x()) + "\" y1=\"" + Num(a.y()) + "\" x2=\"" + Num(b.x()) +
           "\" y2=\"" + Num(b.y()) + "\" stroke=\"" + Hex(color) + "\" stroke-width=\"" +
           Num(width) + "\"/>\n";
}

void SvgCanvas::Polyline(const std::vector<Eigen::Vector2d>& points, Rgb color, double width) {
  if (points.empty()) return;
  body_ += "<polyline fill=\"none\" stroke=\"" + Hex(color) + "\" stroke-width=\"" + Num(width) +
           "\" stroke-linejoin=\"round\" stroke-linecap=\"round\" points=\"";
  for (size_t i = 0; i < points.size(); ++i) {
    if (i > 0) body_ += ' ';
    body_ += Num(points[i].x()) + "," + Num(points[i].y());
  }
  body_ += "\"/>\n";
}

void SvgCanvas::Disc(const Eigen::Vector2d& center, double radius, Rgb fill, Rgb outline,
                     double outline_width) {
  body_ += "<circle cx=\"" + Num(center.x()) + "\" cy=\"" + Num(center.y()) + "\" r=\"" +
           Num(radius) + "\" fill=\"" + Hex(fill) + "\"";
  if (outline_width > 0)
    body_ += " stroke=\"" + Hex(outline) + "\" stroke-width=\"" + Num(outline_width) + "\"";
  body_ += "/>\n";
}

void SvgCanvas::Ring(const Eigen::Vector2d& center, double radius, Rgb color, double width) {
  body_ += "<circle cx=\"" + Num(center.x()) + "\" cy=\"" + Num(center.y()) + "\" r=\"" +
           Num(radius) + "\" fill=\"none\" stroke=\"" + Hex(color) + "\" stroke-width=\"" +
           Num(width) + "\"/>\n";
}

void SvgCanvas::Text(const Eigen::Vector2d& anchor, const std::string& text, double height,
                     Rgb color, TextAlign align, bool bold) {
  const char* anchor_name = align == TextAlign::kLeft     ? "start"
                            : align == TextAlign::kCenter ? "middle"
                                                          : "end";
  // Sans-serif capitals are about 0.72 em high.
  body_ += "<text x=\"" + Num(anchor.x()) + "\" y=\"" + Num(anchor.y()) + "\" font-size=\"" +
           Num(height / 0.72) + "\" text-anchor=\"" + anchor_name + "\" fill=\"" + Hex(color) +
           "\"" + (bold ? " font-weight=\"bold\"" : "") + ">" + EscapeXml(text) + "</text>\n";
}

double SvgCanvas::TextWidth(const std::string& text, double height, bool bold) const {
  // Roughly 0.55 em per character for a sans-serif font.
  return static_cast<double>(text.size()) * 0.55 * (height / 0.72) * (bold ? 1.05 : 1.0);
}

std::string SvgCanvas::Document() const {
  const std::string w = std::to_string(width_);
  const std::string h = std::to_string(height_);
  return "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" "
         "width=\"" +
         w + "\" height=\"" + h + "\" viewBox=\"0 0 " + w + " " + h +
         "\" font-family=\"DejaVu Sans, Helvetica, Arial, sans-serif\">\n" + body_ + "</svg>\n";
}

}  // namespace dfslam::eval
