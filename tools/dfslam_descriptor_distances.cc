// dfslam_descriptor_distances: distance distributions of true and false correspondences for ORB
// and TFeat on the same dfslam FAST keypoints, on training photographs warped by random known
// homographies with photometric change; the measurement behind the Matcher.<descriptor>.*
// defaults. Thin main() over dfslam::feature and tools/dfslam_descriptor_distances.h; see --help
// and docs/features.md ("Matching thresholds").
#include "dfslam_descriptor_distances.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <iostream>
#include <memory>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "dfslam/feature/detector.h"
#include "dfslam/feature/extractor.h"
#include "dfslam/feature/onnx_descriptor.h"
#include "dfslam/feature/orb.h"
#include "dfslam/feature/pyramid.h"
#include "dfslam/feature/tfeat.h"
#include "dfslam/io/parse_number.h"
#include "dfslam/io/settings.h"
#include "dfslam/system/settings_options.h"
#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/random.h"
#include "tool_main.h"

namespace {

using namespace dfslam;            // NOLINT(build/namespaces): a tool's main file
using namespace dfslam::descdist;  // NOLINT(build/namespaces)

constexpr const char* kUsage =
    R"(dfslam_descriptor_distances: descriptor distances of true and false correspondences.

usage:
  dfslam_descriptor_distances [--images DIR] [--model [LABEL=]FILE ...] [options]
  dfslam_descriptor_distances --settings FILE [--write-settings OUT] [options]

Every image of DIR (*.png, *.jpg; default $HOME/.cache/dfslam/training_images, the training
photographs of scripts/training_images.txt; never use evaluation data here) is reduced to at most
--max-size pixels, converted to grey and warped --pairs-per-image times by a random homography
(rotation +-25 deg, scale 0.8..1.25, projective terms +-0.15 / size, shift +-8%) with random
gain (+-30%), bias (+-20), gamma (0.78..1.28), blur (sigma 0..1) and noise (sigma 3). ORB
(dfslam's, with the pattern compiled in), OpenCV's ORB on the same keypoints (reference for the
pattern) and each TFeat model describe the same dfslam FAST keypoints of both images.

options:
  --images DIR          folder of photographs (see above)
  --model [LABEL=]FILE  a TFeat ONNX model; repeatable. Default: models/tfeat.onnx if it exists
                        and neither --model nor --settings is given
  --settings FILE       also measure the descriptor of a settings file (its Descriptor.*
                        keys: any Descriptor.type, e.g. a generic onnx model)
  --write-settings OUT  write the suggested thresholds of --settings' descriptor as a settings
                        snippet to OUT (Matcher.<type>.strict / loose / ratio, no %YAML line,
                        so it can be appended to a settings file); loose is raised to strict
                        if it falls below it, and ratio is 0.6 if no listed r reaches 95%
  --features N          keypoints per image (default 1000)
  --pairs-per-image N   random warps per photograph (default 2)
  --max-size N          longest image side after reduction (default 640)
  --seed S              seed of the warps (default 1)
  --true-px PX          reprojection error of a true correspondence (default 3; also the
                        limit between a correct and a wrong nearest neighbour)
  --no-opencv-orb       leave OpenCV's ORB out
  -h, --help            this text

definitions: keypoint j of image 2 is a TRUE correspondence of keypoint i of image 1 when
|H p_i - p_j| < --true-px (3 px) and their octaves differ by at most 1 (the nearest such j).
For every image-1 keypoint with a true correspondence: its distance ("true"), and the distance
of its nearest non-matching descriptor ("nearest non-match": any j at >= --true-px). For every
image-1 keypoint inside image 2: its nearest neighbour over all of image 2, correct
(< --true-px) or wrong, and the ratio best / second-best distance. Output: percentiles
5/25/50/75/95 of each distribution and, per candidate threshold t, the fraction of true /
nearest non-match / arbitrary non-match / correct-NN / wrong-NN distances <= t and the precision
of the nearest neighbours accepted at t; per candidate ratio r (queries with a true
correspondence), the fraction of correct and wrong nearest neighbours with best < r * second.
"arbitrary non-match" is the distance to one unrelated keypoint (the typical competitor inside
a small projection-search window). Suggested defaults (docs/features.md): strict = 85th
percentile of the correct-NN distances; loose = 15th percentile of the arbitrary non-match
distances; ratio = largest listed r whose kept nearest neighbours are >= 95% correct.
Exit status: 0 ok, 1 error (message on stderr).
)";

struct ModelArg {
  std::string label, path;
};

struct Args {
  std::string images;
  std::vector<ModelArg> models;
  int features = 1000;
  int pairs_per_image = 2;
  int max_size = 640;
  uint64_t seed = 1;
  bool opencv_orb = true;
  double true_px = kTrueMatchPx;
  std::string settings;        // --settings
  std::string write_settings;  // --write-settings
};

int ParseInt(const std::string& flag, const std::string& value, int min_value) {
  int v = 0;
  if (!dfslam::ParseInt(value, &v) || v < min_value) {
    throw InvalidArgument(flag + ": expected an integer >= " + std::to_string(min_value) +
                          ", got '" + value + "'");
  }
  return v;
}

Args ParseArgs(int argc, char** argv) {
  Args a;
  const char* home = std::getenv("HOME");
  a.images = std::string(home ? home : ".") + "/.cache/dfslam/training_images";
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw InvalidArgument(flag + ": missing value (see --help)");
      return argv[++i];
    };
    if (flag == "--images") {
      a.images = value();
    } else if (flag == "--model") {
      const std::string v = value();
      const size_t eq = v.find('=');
      a.models.push_back(eq != std::string::npos && eq > 0
                             ? ModelArg{v.substr(0, eq), v.substr(eq + 1)}
                             : ModelArg{std::filesystem::path(v).stem().string(), v});
    } else if (flag == "--features") {
      a.features = ParseInt(flag, value(), 1);
    } else if (flag == "--pairs-per-image") {
      a.pairs_per_image = ParseInt(flag, value(), 1);
    } else if (flag == "--max-size") {
      a.max_size = ParseInt(flag, value(), 64);
    } else if (flag == "--seed") {
      a.seed = static_cast<uint64_t>(ParseInt(flag, value(), 0));
    } else if (flag == "--true-px") {
      const std::string v = value();
      if (!dfslam::ParseDouble(v, &a.true_px) || !(a.true_px > 0)) {
        throw InvalidArgument("--true-px: expected a positive number, got '" + v + "'");
      }
    } else if (flag == "--settings") {
      a.settings = value();
    } else if (flag == "--write-settings") {
      a.write_settings = value();
    } else if (flag == "--no-opencv-orb") {
      a.opencv_orb = false;
    } else {
      throw InvalidArgument("unknown option '" + flag + "' (see --help)");
    }
  }
  if (!a.write_settings.empty() && a.settings.empty()) {
    throw InvalidArgument("--write-settings needs --settings FILE (the descriptor to measure)");
  }
  if (a.models.empty() && a.settings.empty() && std::filesystem::exists("models/tfeat.onnx")) {
    a.models.push_back({"tfeat", "models/tfeat.onnx"});
  }
  return a;
}

std::vector<std::string> ListImages(const std::string& dir) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(dir)) {
    throw DatasetError(DescribeProblem(dir, "",
                                       "not a directory (run scripts/fetch_training_images.sh, "
                                       "or give --images DIR)"));
  }
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string ext = e.path().extension().string();
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg") files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) throw DatasetError(DescribeProblem(dir, "", "no .png / .jpg image in it"));
  return files;
}

cv::Mat LoadReduced(const std::string& path, int max_size) {
  cv::Mat gray = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (gray.empty()) throw DatasetError(DescribeProblem(path, "", "cannot read the image"));
  const int longest = std::max(gray.cols, gray.rows);
  if (longest > max_size) {
    const double f = static_cast<double>(max_size) / longest;
    cv::resize(gray, gray, cv::Size(), f, f, cv::INTER_AREA);
  }
  return gray;
}

// One descriptor under test and its samples.
struct Method {
  std::string name;
  std::unique_ptr<DescriptorComputer> computer;  // null: OpenCV's ORB
  int norm = cv::NORM_HAMMING;
  DistanceSamples samples;
};

struct Described {
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
};

Described Describe(Method& m, const ImagePyramid& pyramid, const cv::Mat& gray,
                   const std::vector<cv::KeyPoint>& keypoints) {
  Described out;
  if (m.computer) {
    out.keypoints = keypoints;
    out.descriptors = m.computer->Compute(pyramid, keypoints).data;
    return out;
  }
  // OpenCV's ORB may drop keypoints near the border: it describes its own subset.
  out.keypoints = keypoints;
  cv::ORB::create(static_cast<int>(keypoints.size()), 1.2f, 8)
      ->compute(gray, out.keypoints, out.descriptors);
  return out;
}

cv::Mat DistanceMatrix(const cv::Mat& d1, const cv::Mat& d2, int norm) {
  cv::Mat dist;
  cv::batchDistance(d1, d2, dist, norm == cv::NORM_HAMMING ? CV_32S : CV_32F, cv::noArray(), norm);
  dist.convertTo(dist, CV_32F);
  return dist;
}

std::string Num(double v, int digits) {
  if (!std::isfinite(v)) return "-";
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

// The thresholds the rules of docs/features.md suggest.
struct Suggestion {
  double strict = NAN, loose = NAN, ratio = NAN;
};

Suggestion PrintMethod(const Method& m) {
  const DistanceSamples& s = m.samples;
  const bool orb = m.norm == cv::NORM_HAMMING;
  const int digits = orb ? 0 : 3;
  std::cout
      << "### " << m.name << "\n\n"
      << s.queries << " image-1 keypoints inside image 2, " << s.with_true_partner
      << " with a true correspondence; nearest neighbour correct for " << s.correct_nn.size()
      << ", wrong for " << s.false_nn.size() << "\n\n"
      << "| distribution | n | p5 | p25 | p50 | p75 | p95 |\n|---|---:|---:|---:|---:|---:|---:|\n";
  const std::pair<const char*, const std::vector<double>*> rows[] = {
      {"true correspondence", &s.true_distance}, {"nearest non-match", &s.nearest_false},
      {"arbitrary non-match", &s.random_false},  {"correct NN distance", &s.correct_nn},
      {"wrong NN distance", &s.false_nn},        {"ratio, correct NN", &s.ratio_correct},
      {"ratio, wrong NN", &s.ratio_wrong}};
  for (const auto& [label, v] : rows) {
    const int dg = std::string(label).rfind("ratio", 0) == 0 ? 3 : digits;
    std::cout << "| " << label << " | " << v->size();
    for (double q : {5.0, 25.0, 50.0, 75.0, 95.0}) std::cout << " | " << Num(Percentile(*v, q), dg);
    std::cout << " |\n";
  }
  std::vector<double> thresholds;
  if (orb) {
    for (int t = 20; t <= 120; t += 10) thresholds.push_back(t);
  } else {
    for (int t = 3; t <= 14; ++t) thresholds.push_back(0.1 * t);
  }
  std::cout << "\n| threshold t | true <= t | nearest non-match <= t | arbitrary non-match <= t | "
               "correct NN <= t | wrong NN <= t | NN precision at t |\n"
               "|---:|---:|---:|---:|---:|---:|---:|\n";
  for (double t : thresholds) {
    const double c = FractionAtMost(s.correct_nn, t) * s.correct_nn.size();
    const double w = FractionAtMost(s.false_nn, t) * s.false_nn.size();
    std::cout << "| " << Num(t, orb ? 0 : 2) << " | "
              << Num(100 * FractionAtMost(s.true_distance, t), 1) << "% | "
              << Num(100 * FractionAtMost(s.nearest_false, t), 1) << "% | "
              << Num(100 * FractionAtMost(s.random_false, t), 1) << "% | "
              << Num(100 * FractionAtMost(s.correct_nn, t), 1) << "% | "
              << Num(100 * FractionAtMost(s.false_nn, t), 1) << "% | "
              << Num(c + w > 0 ? 100 * c / (c + w) : NAN, 1) << "% |\n";
  }
  std::cout << "\n| ratio r | correct NN kept | wrong NN kept | precision of the kept |\n"
               "|---:|---:|---:|---:|\n";
  double suggested_ratio = NAN;
  for (double r : {0.6, 0.65, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95}) {
    const double c = FractionBelow(s.ratio_correct, r) * s.ratio_correct.size();
    const double w = FractionBelow(s.ratio_wrong, r) * s.ratio_wrong.size();
    const double precision = c + w > 0 ? c / (c + w) : NAN;
    if (precision >= 0.95) suggested_ratio = r;
    std::cout << "| " << Num(r, 2) << " | " << Num(100 * FractionBelow(s.ratio_correct, r), 1)
              << "% | " << Num(100 * FractionBelow(s.ratio_wrong, r), 1) << "% | "
              << Num(100 * precision, 1) << "% |\n";
  }
  std::cout << "\nsuggested (rules of docs/features.md): strict = p85 of correct-NN distances = "
            << Num(Percentile(s.correct_nn, 85), digits)
            << "; loose = p15 of arbitrary non-match distances = "
            << Num(Percentile(s.random_false, 15), digits)
            << "; ratio = largest r above with precision >= 95% = " << Num(suggested_ratio, 2)
            << "\n\n";
  return {Percentile(s.correct_nn, 85), Percentile(s.random_false, 15), suggested_ratio};
}

// The Matcher.<type>.* snippet of --write-settings.
void WriteThresholds(const Args& args, const Settings& settings, const Suggestion& raw,
                     size_t images) {
  if (!std::isfinite(raw.strict) || !std::isfinite(raw.loose)) {
    throw DatasetError(
        DescribeProblem(args.images, "", "too few correspondences to measure thresholds"));
  }
  const bool binary = IsBinaryDescriptor(settings.descriptor);
  const double top = binary ? 256.0 : 2.0;
  Suggestion t = raw;
  t.strict = std::clamp(t.strict, 0.0, top);
  t.loose = std::clamp(std::max(t.loose, t.strict), 0.0, top);
  t.ratio = std::isfinite(t.ratio) ? t.ratio : 0.6;
  const std::string prefix =
      std::string("Matcher.") + DescriptorTypeName(settings.descriptor) + ".";
  std::ostringstream out;
  out << "# Matcher thresholds of " << settings.descriptor_model << " ("
      << DescriptorTypeName(settings.descriptor) << ", settings " << args.settings << "),\n"
      << "# measured by dfslam_descriptor_distances on " << images << " images of " << args.images
      << ", " << args.pairs_per_image << " warps each, seed " << args.seed << ", --true-px "
      << args.true_px << ":\n"
      << "# strict = p85 of correct-NN distances (" << Num(raw.strict, 3)
      << "), loose = p15 of arbitrary non-match distances (" << Num(raw.loose, 3)
      << "), ratio = largest r with >= 95% correct kept (" << Num(raw.ratio, 2) << ")\n"
      << prefix << "strict: " << Num(t.strict, binary ? 0 : 3) << "\n"
      << prefix << "loose: " << Num(t.loose, binary ? 0 : 3) << "\n"
      << prefix << "ratio: " << Num(t.ratio, 2) << "\n";
  WriteFileAtomically(args.write_settings, out.str());
  std::cout << "wrote " << args.write_settings << "\n";
}

int Main(int argc, char** argv) {
  if (tools::HelpRequested(argc, argv)) {
    std::cout << kUsage;
    return 0;
  }
  const Args args = ParseArgs(argc, argv);
  const std::vector<std::string> images = ListImages(args.images);
  std::vector<Method> methods;
  methods.push_back({"ORB (dfslam pattern)", CreateOrbDescriptor(), cv::NORM_HAMMING, {}});
  if (args.opencv_orb)
    methods.push_back({"ORB (OpenCV, same keypoints)", nullptr, cv::NORM_HAMMING, {}});
  std::optional<Settings> settings;
  if (!args.settings.empty()) {
    settings = LoadSettings(args.settings);
    FeatureExtractorOptions options = ExtractorOptionsFromSettings(*settings);
    std::unique_ptr<DescriptorComputer> computer = CreateDescriptorComputer(options);
    const int norm = IsBinaryDescriptor(options.descriptor) ? cv::NORM_HAMMING : cv::NORM_L2;
    methods.push_back({"settings " + args.settings + " (" + computer->Describe() + ")",
                       std::move(computer),
                       norm,
                       {}});
  }
  for (const ModelArg& m : args.models) {
    TFeatOptions options;
    options.model_path = m.path;
    methods.push_back({"TFeat " + m.label + " (" + m.path + ")",
                       CreateTFeatDescriptor(CreateTFeatNetwork(options)),
                       cv::NORM_L2,
                       {}});
  }
  DetectorOptions detector_options;
  detector_options.num_features = args.features;
  const KeypointDetector detector(detector_options);
  const WarpOptions warp;
  Random random(args.seed);
  for (size_t n = 0; n < images.size(); ++n) {
    std::cerr << "[" << n + 1 << "/" << images.size() << "] " << images[n] << "\n";
    const cv::Mat gray1 = LoadReduced(images[n], args.max_size);
    const ImagePyramid pyramid1(gray1, detector_options.pyramid);
    const std::vector<cv::KeyPoint> k1 = detector.Detect(pyramid1);
    for (int p = 0; p < args.pairs_per_image; ++p) {
      const cv::Matx33d h = RandomHomography(gray1.size(), warp, &random);
      const cv::Mat gray2 = WarpAndDegrade(gray1, h, warp, &random);
      const ImagePyramid pyramid2(gray2, detector_options.pyramid);
      const std::vector<cv::KeyPoint> k2 = detector.Detect(pyramid2);
      for (Method& m : methods) {
        const Described a = Describe(m, pyramid1, gray1, k1);
        const Described b = Describe(m, pyramid2, gray2, k2);
        if (a.descriptors.empty() || b.descriptors.empty()) continue;
        CollectPair(a.keypoints, b.keypoints, DistanceMatrix(a.descriptors, b.descriptors, m.norm),
                    h, gray2.size(), &m.samples, args.true_px);
      }
    }
  }
  std::cout << "## Descriptor distances: " << images.size() << " photographs of " << args.images
            << ", " << args.pairs_per_image << " random warps each (seed " << args.seed
            << "), --true-px " << args.true_px << ", --features " << args.features
            << ", --max-size " << args.max_size << "\n\n";
  Suggestion from_settings;
  for (const Method& m : methods) {
    const Suggestion suggestion = PrintMethod(m);
    if (m.name.rfind("settings ", 0) == 0) from_settings = suggestion;
  }
  if (!args.write_settings.empty()) {
    WriteThresholds(args, *settings, from_settings, images.size());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  dfslam::InitLogging(argv[0]);
  try {
    return Main(argc, argv);
  } catch (const dfslam::Error& e) {
    std::cerr << "dfslam_descriptor_distances: " << e.what() << "\n";
  } catch (const cv::Exception& e) {
    std::cerr << "dfslam_descriptor_distances: OpenCV: " << e.what() << "\n";
  }
  return 1;
}
