// Streaming readers of the public datasets' folder layouts (docs/datasets.md):
//   TumReader   - TUM RGB-D: rgb.txt (monocular), association file or rgb.txt+depth.txt (RGB-D)
//   EurocReader - EuRoC MAV: mav0/cam0 (+ cam1 for stereo) data.csv and sensor.yaml
//   KittiReader - KITTI odometry: sequences/XX/image_0 (+ image_1), times.txt
// Index files are parsed when a reader is constructed; images are read one frame at a time by
// Read(i) / Next(), never the whole sequence.
//
// Errors: FileError for a missing folder or index file; DatasetError for a malformed line,
// timestamps that do not strictly increase, left/right count mismatches (at construction, naming
// the file and line), and for a missing or unreadable image (at read time, naming the image).
//
// A reader is immutable after construction except for the Next() cursor; Read(i) is const and
// may be called from several threads.
#ifndef DFSLAM_IO_DATASETS_H_
#define DFSLAM_IO_DATASETS_H_

#include <cstddef>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "dfslam/geometry/camera.h"
#include "dfslam/geometry/rigid3.h"
#include "dfslam/util/types.h"

namespace dfslam {

// One frame of a sequence. Images are read with cv::IMREAD_UNCHANGED (grayscale stays
// CV_8UC1, colour is CV_8UC3 in OpenCV's BGR channel order).
struct DatasetFrame {
  double timestamp = 0.0;  // seconds
  cv::Mat image;           // the (left / colour) image
  cv::Mat second;          // right image (stereo) or raw depth CV_16UC1 (RGB-D); empty for mono
  std::string image_path;
  std::string second_path;  // "" for monocular
  size_t index = 0;         // position in the sequence
};

class DatasetReader {
 public:
  virtual ~DatasetReader() = default;

  virtual SensorType sensor() const = 0;
  virtual size_t size() const = 0;
  // Seconds; i < size().
  virtual double timestamp(size_t i) const = 0;
  // Reads frame i (InvalidArgument if i >= size(); DatasetError for a missing/unreadable image).
  virtual DatasetFrame Read(size_t i) const = 0;

  // Sequential access: reads the next frame into *frame; false (frame untouched) at the end.
  bool Next(DatasetFrame* frame);
  void Rewind() { next_ = 0; }
  std::vector<double> timestamps() const;

 protected:
  // Throws InvalidArgument naming `what` when i is out of range.
  void CheckIndex(size_t i, const std::string& what) const;

 private:
  size_t next_ = 0;
};

// An image file with its timestamp, as listed by a TUM rgb.txt / depth.txt.
struct TimedPath {
  double timestamp = 0.0;  // seconds
  std::string path;        // as written (relative to the sequence folder)
};

// Reads a TUM file list ("timestamp path" per line, '#' comments); strictly increasing times.
std::vector<TimedPath> ReadTumFileList(const std::string& path);

// Pairs each rgb entry with the nearest unused depth entry within max_difference seconds,
// greedily by smallest difference (as TUM's associate.py); result ordered by rgb time.
struct TumAssociation {
  TimedPath rgb;
  TimedPath depth;
};
std::vector<TumAssociation> AssociateTum(const std::vector<TimedPath>& rgb,
                                         const std::vector<TimedPath>& depth,
                                         double max_difference = 0.02);
// Reads an association file: "t_rgb rgb_path t_depth depth_path" per line.
std::vector<TumAssociation> ReadTumAssociations(const std::string& path);

class TumReader final : public DatasetReader {
 public:
  // Monocular: `sequence_dir`/rgb.txt.
  static TumReader Monocular(const std::string& sequence_dir);
  // RGB-D from an association file (paths inside relative to sequence_dir); with an empty
  // `association_file`, rgb.txt and depth.txt are associated (AssociateTum, 0.02 s).
  static TumReader Rgbd(const std::string& sequence_dir, const std::string& association_file = "");

  SensorType sensor() const override { return rgbd_ ? SensorType::kRgbd : SensorType::kMonocular; }
  size_t size() const override { return entries_.size(); }
  double timestamp(size_t i) const override;
  DatasetFrame Read(size_t i) const override;
  // Depth timestamp of frame i (RGB-D only; equals timestamp(i) for monocular).
  double depth_timestamp(size_t i) const;
  const std::string& sequence_dir() const { return sequence_dir_; }
  // `sequence_dir`/groundtruth.txt (TUM trajectory format).
  std::string groundtruth_path() const;

 private:
  TumReader(std::string sequence_dir, bool rgbd, std::vector<TumAssociation> entries);
  std::string sequence_dir_;
  bool rgbd_ = false;
  std::vector<TumAssociation> entries_;  // depth unused for monocular
};

// A EuRoC sensor.yaml of a camera.
struct EurocCameraSensor {
  Rigid3d body_from_sensor;      // T_BS
  Camera camera;                 // intrinsics, distortion (k3 = 0), resolution
  double rate_hz = 0.0;          // rate_hz
  std::string camera_model;      // "pinhole"
  std::string distortion_model;  // "radial-tangential"
};
// Parses a EuRoC camera sensor.yaml (tolerant of the `%YAML:1.0` + nested T_BS layout that
// cv::FileStorage rejects). Throws FileError / DatasetError naming the file and key.
EurocCameraSensor ReadEurocCameraSensor(const std::string& path);
// Parses only T_BS of any EuRoC sensor.yaml (cameras, imu0, ground truth).
Rigid3d ReadEurocBodyFromSensor(const std::string& path);

class EurocReader final : public DatasetReader {
 public:
  // `root` is the sequence folder holding mav0/, or mav0/ itself. Stereo pairs cam0 and cam1
  // entries by equal timestamps; cam1 entries outside cam0's time span are dropped (logged), any
  // other mismatch throws DatasetError.
  EurocReader(const std::string& root, bool stereo);

  SensorType sensor() const override {
    return stereo_ ? SensorType::kStereo : SensorType::kMonocular;
  }
  size_t size() const override { return timestamps_ns_.size(); }
  double timestamp(size_t i) const override;
  int64_t timestamp_ns(size_t i) const;
  DatasetFrame Read(size_t i) const override;

  const std::string& mav0_dir() const { return mav0_; }
  // cam0/sensor.yaml and cam1/sensor.yaml (stereo only), when the files exist.
  const std::optional<EurocCameraSensor>& cam0() const { return cam0_; }
  const std::optional<EurocCameraSensor>& cam1() const { return cam1_; }
  // mav0/state_groundtruth_estimate0/data.csv (EuRoC trajectory format; may not exist).
  std::string groundtruth_path() const;

 private:
  std::string mav0_;
  bool stereo_ = false;
  std::optional<EurocCameraSensor> cam0_, cam1_;
  std::vector<int64_t> timestamps_ns_;
  std::vector<std::string> left_files_, right_files_;
};

class KittiReader final : public DatasetReader {
 public:
  // `sequence_dir` is sequences/XX holding times.txt, image_0/ (and image_1/ for stereo).
  KittiReader(const std::string& sequence_dir, bool stereo);

  SensorType sensor() const override {
    return stereo_ ? SensorType::kStereo : SensorType::kMonocular;
  }
  size_t size() const override { return times_.size(); }
  double timestamp(size_t i) const override;
  DatasetFrame Read(size_t i) const override;
  const std::string& sequence_dir() const { return sequence_dir_; }
  // The ground truth of sequence XX by the devkit layout: sequences/XX -> poses/XX.txt (KITTI
  // format; exists for 00-10 only).
  std::string groundtruth_path() const;

 private:
  std::string sequence_dir_;
  bool stereo_ = false;
  std::vector<double> times_;
};

// Reads an image with cv::IMREAD_UNCHANGED; DatasetError naming `path` (and `what`) when it is
// missing or cannot be decoded.
cv::Mat ReadDatasetImage(const std::string& path, const std::string& what);

}  // namespace dfslam

#endif  // DFSLAM_IO_DATASETS_H_
