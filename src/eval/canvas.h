// The drawing primitives the evaluation plots need, so that one layout (plot.cc) renders both
// to a PNG (OpenCV) and to an SVG (text). Coordinates are pixels, origin top-left, y down.
#ifndef DFSLAM_SRC_EVAL_CANVAS_H_
#define DFSLAM_SRC_EVAL_CANVAS_H_

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace dfslam::eval {

struct Rgb {
  uint8_t r = 0;
  uint8_t g = 0;
  uint8_t b = 0;
  static Rgb FromHex(unsigned hex) {
    return {static_cast<uint8_t>((hex >> 16) & 0xff), static_cast<uint8_t>((hex >> 8) & 0xff),
            static_cast<uint8_t>(hex & 0xff)};
  }
};

enum class TextAlign { kLeft, kCenter, kRight };

class Canvas {
 public:
  virtual ~Canvas() = default;
  virtual void FillRect(const Eigen::Vector2d& top_left, const Eigen::Vector2d& bottom_right,
                        Rgb color) = 0;
  virtual void StrokeRect(const Eigen::Vector2d& top_left, const Eigen::Vector2d& bottom_right,
                          Rgb color, double width) = 0;
  virtual void Line(const Eigen::Vector2d& a, const Eigen::Vector2d& b, Rgb color,
                    double width) = 0;
  virtual void Polyline(const std::vector<Eigen::Vector2d>& points, Rgb color, double width) = 0;
  // A filled disc with an outline (`outline_width` 0 for none).
  virtual void Disc(const Eigen::Vector2d& center, double radius, Rgb fill, Rgb outline,
                    double outline_width) = 0;
  // A circle outline only.
  virtual void Ring(const Eigen::Vector2d& center, double radius, Rgb color, double width) = 0;
  // `anchor` is on the text's baseline; `height` is the height of capital letters in pixels.
  virtual void Text(const Eigen::Vector2d& anchor, const std::string& text, double height,
                    Rgb color, TextAlign align, bool bold) = 0;
  // Width in pixels of `text` at cap height `height`.
  virtual double TextWidth(const std::string& text, double height, bool bold) const = 0;
};

// Raster canvas over an 8-bit BGR OpenCV image, anti-aliased, white background.
class PngCanvas : public Canvas {
 public:
  PngCanvas(int width, int height);
  void FillRect(const Eigen::Vector2d& top_left, const Eigen::Vector2d& bottom_right,
                Rgb color) override;
  void StrokeRect(const Eigen::Vector2d& top_left, const Eigen::Vector2d& bottom_right, Rgb color,
                  double width) override;
  void Line(const Eigen::Vector2d& a, const Eigen::Vector2d& b, Rgb color, double width) override;
  void Polyline(const std::vector<Eigen::Vector2d>& points, Rgb color, double width) override;
  void Disc(const Eigen::Vector2d& center, double radius, Rgb fill, Rgb outline,
            double outline_width) override;
  void Ring(const Eigen::Vector2d& center, double radius, Rgb color, double width) override;
  void Text(const Eigen::Vector2d& anchor, const std::string& text, double height, Rgb color,
            TextAlign align, bool bold) override;
  double TextWidth(const std::string& text, double height, bool bold) const override;

  const cv::Mat& image() const { return image_; }
  // cv::imwrite; throws FileError on failure.
  void Save(const std::string& path) const;

 private:
  cv::Mat image_;
};

// Vector canvas that accumulates SVG elements.
class SvgCanvas : public Canvas {
 public:
  SvgCanvas(int width, int height);
  void FillRect(const Eigen::Vector2d& top_left, const Eigen::Vector2d& bottom_right,
                Rgb color) override;
  void StrokeRect(const Eigen::Vector2d& top_left, const Eigen::Vector2d& bottom_right, Rgb color,
                  double width) override;
  void Line(const Eigen::Vector2d& a, const Eigen::Vector2d& b, Rgb color, double width) override;
  void Polyline(const std::vector<Eigen::Vector2d>& points, Rgb color, double width) override;
  void Disc(const Eigen::Vector2d& center, double radius, Rgb fill, Rgb outline,
            double outline_width) override;
  void Ring(const Eigen::Vector2d& center, double radius, Rgb color, double width) override;
  void Text(const Eigen::Vector2d& anchor, const std::string& text, double height, Rgb color,
            TextAlign align, bool bold) override;
  double TextWidth(const std::string& text, double height, bool bold) const override;

  // The complete document.
  std::string Document() const;

 private:
  int width_;
  int height_;
  std::string body_;
};

}  // namespace dfslam::eval

#endif  // DFSLAM_SRC_EVAL_CANVAS_H_
