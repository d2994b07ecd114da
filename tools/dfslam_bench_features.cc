// dfslam_bench_features: milliseconds per frame of the feature layer (docs/features.md).
//
// Detection (pyramid + FAST grid + quadtree + orientation), ORB, TFeat (each executor, 1 and 2
// threads, when the model file exists), and brute-force kNN-2 matching of 1000 x 1000
// descriptors (our kernels and OpenCV's BFMatcher side by side). Medians over --runs.
#include <filesystem>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <functional>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "dfslam/feature/detector.h"
#include "dfslam/feature/extractor.h"
#include "dfslam/feature/matcher.h"
#include "dfslam/feature/orb.h"
#include "dfslam/io/parse_number.h"
#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/random.h"
#include "dfslam/util/timer.h"
#include "bench_util.h"
#if defined(DFSLAM_HAVE_TFEAT) && DFSLAM_HAVE_TFEAT
#include "dfslam/feature/tfeat.h"
#endif

namespace dfslam {
namespace {

constexpr char kUsage[] = R"(dfslam_bench_features: timings of the feature layer, medians of N runs.

Usage: dfslam_bench_features [options]

  --runs N             timed repetitions of every case (default 20); the median is reported
  --warmup N           untimed repetitions before timing (default 2)
  --features LIST      feature counts, comma separated (default 500,1000,2000)
  --sizes LIST         image sizes WxH, comma separated (default 640x480,752x480)
  --images DIR         folder with photos (default /usr/share/doc/opencv-doc/examples/data);
                       the first few of a fixed list found there are resized and centre-cropped
                       to each size and used in turn; without any of those names, four frames
                       spread over the folder's sorted .png / .jpg / .ppm files (a dataset's
                       image folder); a generated texture if none is found
  --model PATH         TFeat ONNX model (default models/tfeat.onnx); the TFeat columns are
                       skipped when the file does not exist
  --tfeat-threads LIST TFeat executor threads (default 1,2)
  --precisions LIST    native TFeat precisions, comma separated: fp32, bf16, int8 (default all
                       three); one this CPU cannot run (or that fails its load-time check) is
                       left out with a note on stderr
  --match-size N       query and train descriptors for the matching table (default 1000)
  --match-threads LIST matcher threads (default 1,2)
  --skip LIST          parts to skip: detection, tfeat, matching (comma separated)
  --clock wall|cpu     what to time (default wall): wall-clock time, or the CPU time of the
                       whole process (all threads; robust against other processes' load, but
                       for t threads it is the sum over threads, not the latency)
  --json PATH          also write all results as JSON to PATH
  --help               this text

Columns: "detect" = pyramid + detection (FAST grid, quadtree, orientation); "orb" = ORB
descriptors for those keypoints; "tfeat <executor> <t>t" = TFeat descriptors (patch cutting +
network) with t threads (executor: dnn = OpenCV DNN; native = our kernels in fp32; bf16, int8 =
our kernels in that precision); "frame orb", "frame tfeat <precision> <t>t" = a whole
FeatureExtractor::Extract of the image as the tracker calls it (pyramid, detection, descriptors;
native TFeat describes pyramid level 0 while the other levels are detected); "kNN-2" = two
nearest neighbours of every query (one pass), "filtered" = kNN-2 + ratio 0.8 + mutual check
(MatchDescriptors).
)";

struct Args {
  int runs = 20;
  int warmup = 2;
  std::vector<int> features = {500, 1000, 2000};
  std::vector<cv::Size> sizes = {{640, 480}, {752, 480}};
  std::string images = "/usr/share/doc/opencv-doc/examples/data";
  std::string model = "models/tfeat.onnx";
  std::vector<int> tfeat_threads = {1, 2};
  std::vector<std::string> precisions = {"fp32", "bf16", "int8"};
  int match_size = 1000;
  std::vector<int> match_threads = {1, 2};
  bool detection = true, tfeat = true, matching = true;
  bool cpu_clock = false;
  std::string json;
};

// The comma-separated items of `flag`'s value; refuses an empty list and empty items
// ("", "1,,2", "1,").
std::vector<std::string> SplitList(const std::string& flag, const std::string& text,
                                   const std::string& what) {
  std::vector<std::string> items;
  for (size_t begin = 0;;) {
    const size_t comma = std::min(text.find(',', begin), text.size());
    items.push_back(text.substr(begin, comma - begin));
    if (items.back().empty()) {
      throw SettingsError(DescribeProblem(
          "", flag, "expected a comma-separated list of " + what + ", got '" + text + "'"));
    }
    if (comma == text.size()) return items;
    begin = comma + 1;
  }
}

int ParseInt(const std::string& flag, const std::string& text, int min_value) {
  constexpr int kMaxValue = 1000000;
  int value = 0;
  if (!dfslam::ParseInt(text, &value) || value < min_value || value > kMaxValue) {
    throw SettingsError(DescribeProblem("", flag,
                                        "expected an integer from " + std::to_string(min_value) +
                                            " to " + std::to_string(kMaxValue) + ", got '" +
                                            text + "'"));
  }
  return value;
}

std::vector<int> ParseIntList(const std::string& flag, const std::string& text, int min_value) {
  std::vector<int> values;
  for (const std::string& item : SplitList(flag, text, "integers")) {
    values.push_back(ParseInt(flag, item, min_value));
  }
  return values;
}

cv::Size ParseSize(const std::string& text) {
  const size_t x = text.find('x');
  if (x == std::string::npos) {
    throw SettingsError(DescribeProblem("", "--sizes", "expected WxH, got '" + text + "'"));
  }
  return {ParseInt("--sizes", text.substr(0, x), 64), ParseInt("--sizes", text.substr(x + 1), 64)};
}

Args ParseArgs(int argc, char** argv) {
  Args args;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--help" || flag == "-h") {
      std::cout << kUsage;
      std::exit(0);
    }
    if (i + 1 >= argc) throw SettingsError(DescribeProblem("", flag, "missing value (see --help)"));
    const std::string value = argv[++i];
    if (flag == "--runs") {
      args.runs = ParseInt(flag, value, 1);
    } else if (flag == "--warmup") {
      args.warmup = ParseInt(flag, value, 0);
    } else if (flag == "--features") {
      args.features = ParseIntList(flag, value, 1);
    } else if (flag == "--sizes") {
      args.sizes.clear();
      for (const std::string& s : SplitList(flag, value, "WxH sizes")) {
        args.sizes.push_back(ParseSize(s));
      }
    } else if (flag == "--images") {
      args.images = value;
    } else if (flag == "--model") {
      args.model = value;
    } else if (flag == "--tfeat-threads") {
      args.tfeat_threads = ParseIntList(flag, value, 1);
    } else if (flag == "--precisions") {
      args.precisions = SplitList(flag, value, "precisions");
      for (const std::string& p : args.precisions) {
        if (p != "fp32" && p != "bf16" && p != "int8") {
          throw SettingsError(
              DescribeProblem("", flag, "expected fp32, bf16 or int8, got '" + p + "'"));
        }
      }
    } else if (flag == "--match-size") {
      args.match_size = ParseInt(flag, value, 1);
    } else if (flag == "--match-threads") {
      args.match_threads = ParseIntList(flag, value, 1);
    } else if (flag == "--skip") {
      const std::string kParts = "parts (detection, tfeat, matching)";
      for (const std::string& part : SplitList(flag, value, kParts)) {
        if (part == "detection")
          args.detection = false;
        else if (part == "tfeat")
          args.tfeat = false;
        else if (part == "matching")
          args.matching = false;
        else
          throw SettingsError(DescribeProblem("", "--skip", "unknown part '" + part + "'"));
      }
    } else if (flag == "--clock") {
      if (value != "wall" && value != "cpu") {
        throw SettingsError(
            DescribeProblem("", "--clock", "expected wall or cpu, got '" + value + "'"));
      }
      args.cpu_clock = value == "cpu";
    } else if (flag == "--json") {
      args.json = value;
    } else {
      throw SettingsError(DescribeProblem("", flag, "unknown option (see --help)"));
    }
  }
  return args;
}

// ----- inputs -----

// Resize so the image covers `size`, then crop the centre.
cv::Mat CoverAndCrop(const cv::Mat& image, cv::Size size) {
  const double scale = std::max(static_cast<double>(size.width) / image.cols,
                                static_cast<double>(size.height) / image.rows);
  cv::Mat resized;
  cv::resize(image, resized, cv::Size(), scale, scale,
             scale < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  const cv::Rect crop((resized.cols - size.width) / 2, (resized.rows - size.height) / 2, size.width,
                      size.height);
  return resized(crop).clone();
}

cv::Mat GeneratedTexture(cv::Size size, uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat noise(size.height / 4 + 1, size.width / 4 + 1, CV_8UC1);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
  cv::Mat image;
  cv::resize(noise, image, cv::Size(), 4, 4, cv::INTER_CUBIC);
  image = image(cv::Rect(0, 0, size.width, size.height)).clone();
  for (int i = 0; i < 80; ++i) {
    // One draw per declarator, in the order GCC evaluated them as arguments of one call (right
    // to left; clang goes left to right, which drew another image).
    const int y = rng.uniform(0, size.height), x = rng.uniform(0, size.width);
    const int grey = rng.uniform(0, 256), radius = rng.uniform(4, 30);
    cv::circle(image, cv::Point(x, y), radius, cv::Scalar(grey), cv::FILLED);
  }
  return image;
}

// Up to four photos from a fixed list (all in opencv-doc's examples/data), else a texture.
std::vector<cv::Mat> LoadImages(const std::string& folder, cv::Size size, std::string* source) {
  static const char* kNames[] = {"graf1.png",        "building.jpg", "home.jpg",
                                 "box_in_scene.png", "aero1.jpg",    "left01.jpg"};
  std::vector<cv::Mat> images;
  std::vector<std::string> used;
  for (const char* name : kNames) {
    const std::string path = folder + "/" + name;
    if (images.size() >= 4 || !std::filesystem::exists(path)) continue;
    const cv::Mat image = cv::imread(path, cv::IMREAD_GRAYSCALE);
    if (image.empty()) continue;
    images.push_back(CoverAndCrop(image, size));
    used.push_back(name);
  }
  if (images.empty() && std::filesystem::is_directory(folder)) {
    // None of the fixed names: a folder of frames (a dataset's image folder). Four frames spread
    // evenly over its sorted .png / .jpg files.
    std::vector<std::string> frames;
    for (const auto& entry : std::filesystem::directory_iterator(folder)) {
      const std::string ext = entry.path().extension().string();
      if (entry.is_regular_file() && (ext == ".png" || ext == ".jpg" || ext == ".ppm")) {
        frames.push_back(entry.path().string());
      }
    }
    std::sort(frames.begin(), frames.end());
    for (size_t i = 0; i < 4 && !frames.empty(); ++i) {
      const std::string& path = frames[i * frames.size() / 4];
      const cv::Mat image = cv::imread(path, cv::IMREAD_GRAYSCALE);
      if (image.empty()) continue;
      images.push_back(CoverAndCrop(image, size));
      used.push_back(std::filesystem::path(path).filename().string());
    }
  }
  if (images.empty()) {
    images.push_back(GeneratedTexture(size, 1));
    *source = "generated texture";
  } else {
    *source = "";
    for (const std::string& name : used) *source += (source->empty() ? "" : " ") + name;
  }
  return images;
}

// ----- timing -----

using tools::ProcessCpuMs;

// Median ms (wall or process CPU, see --clock) of `runs` calls of fn(i) after `warmup` calls.
double MedianMs(const Args& args, const std::function<void(int)>& fn) {
  for (int i = 0; i < args.warmup; ++i) fn(i);
  std::vector<double> ms;
  for (int i = 0; i < args.runs; ++i) {
    Timer timer;
    const double cpu_start = ProcessCpuMs();
    fn(i);
    ms.push_back(args.cpu_clock ? ProcessCpuMs() - cpu_start : timer.ElapsedMs());
  }
  return Summarize(ms).median;
}

struct Row {
  std::string section, name;
  std::vector<std::pair<std::string, double>> values;  // column -> value (ms or count)
};

void Progress(const std::string& what) { std::fprintf(stderr, "  %s...\n", what.c_str()); }

// ----- detection, ORB, TFeat -----

#if defined(DFSLAM_HAVE_TFEAT) && DFSLAM_HAVE_TFEAT
struct TFeatVariant {
  std::string column;
  std::unique_ptr<DescriptorComputer> computer;
};

std::vector<TFeatVariant> MakeTFeatVariants(const Args& args) {
  std::vector<TFeatVariant> variants;
  if (!args.tfeat || !std::filesystem::exists(args.model)) return variants;
  for (int threads : args.tfeat_threads) {
    TFeatOptions options;
    options.model_path = args.model;
    options.executor = TFeatExecutor::kOpenCvDnn;
    options.num_threads = threads;
    variants.push_back(
        {"tfeat dnn " + std::to_string(threads) + "t", CreateTFeatDescriptor(options)});
  }
  for (const std::string& name : args.precisions) {
    for (int threads : args.tfeat_threads) {
      TFeatOptions options;
      options.model_path = args.model;
      options.num_threads = threads;
      options.precision = *ParseTFeatPrecision(name);
      TFeatSelfCheck check;
      auto network = CreateTFeatNetwork(options, TFeatIsa::kAuto, &check);
      if (check.used != options.precision) {
        std::fprintf(stderr, "tfeat %s left out: %s\n", name.c_str(), check.warning.c_str());
        break;
      }
      variants.push_back({"tfeat " + std::string(name == "fp32" ? "native" : name) + " " +
                              std::to_string(threads) + "t",
                          CreateTFeatDescriptor(std::move(network))});
    }
  }
  return variants;
}
#else
struct TFeatVariant {
  std::string column;
  std::unique_ptr<DescriptorComputer> computer;
};
std::vector<TFeatVariant> MakeTFeatVariants(const Args&) { return {}; }
#endif

struct WholeFrameVariant {
  std::string column;
  std::unique_ptr<FeatureExtractor> extractor;
};

// "frame orb" and "frame tfeat <precision> <t>t" for every native precision and thread count.
std::vector<WholeFrameVariant> MakeWholeFrameVariants(const Args& args,
                                                      const DetectorOptions& detector) {
  std::vector<WholeFrameVariant> variants;
  FeatureExtractorOptions options;
  options.detector = detector;
  options.descriptor = DescriptorType::kOrb;
  variants.push_back({"frame orb", FeatureExtractor::Create(options)});
#if defined(DFSLAM_HAVE_TFEAT) && DFSLAM_HAVE_TFEAT
  if (!args.tfeat || !std::filesystem::exists(args.model)) return variants;
  options.descriptor = DescriptorType::kTFeat;
  options.tfeat.model_path = args.model;
  for (const std::string& name : args.precisions) {
    for (int threads : args.tfeat_threads) {
      options.tfeat.num_threads = threads;
      options.tfeat.precision = *ParseTFeatPrecision(name);
      std::unique_ptr<FeatureExtractor> extractor = FeatureExtractor::Create(options);
      if (!extractor->DescriptorWarning().empty()) break;  // not run here (noted above)
      variants.push_back({"frame tfeat " + name + " " + std::to_string(threads) + "t",
                          std::move(extractor)});
    }
  }
#else
  (void)args;
#endif
  return variants;
}

std::vector<Row> BenchDetection(const Args& args) {
  std::vector<Row> rows;
  std::vector<TFeatVariant> tfeat = MakeTFeatVariants(args);
  if (args.tfeat && tfeat.empty()) {
    std::fprintf(stderr, "TFeat skipped: %s\n",
                 std::filesystem::exists(args.model) ? "not built in"
                                                     : ("no model at " + args.model).c_str());
  }
  for (const cv::Size& size : args.sizes) {
    std::string source;
    const std::vector<cv::Mat> images = LoadImages(args.images, size, &source);
    std::fprintf(stderr, "%dx%d: %s\n", size.width, size.height, source.c_str());
    for (int n : args.features) {
      DetectorOptions options;
      options.num_features = n;
      const KeypointDetector detector(options);
      std::vector<ImagePyramid> pyramids;
      std::vector<std::vector<cv::KeyPoint>> keypoints;
      for (const cv::Mat& image : images) {
        pyramids.emplace_back(image, options.pyramid);
        keypoints.push_back(detector.Detect(pyramids.back()));
      }
      const size_t k = images.size();
      Row row;
      row.section = "extraction";
      row.name =
          std::to_string(size.width) + "x" + std::to_string(size.height) + " " + std::to_string(n);
      double mean_kps = 0;
      for (const auto& kps : keypoints) mean_kps += static_cast<double>(kps.size()) / k;
      row.values.push_back({"keypoints", mean_kps});
      Progress(row.name + " detection");
      row.values.push_back({"detect", MedianMs(args, [&](int i) {
                              const ImagePyramid pyramid(images[i % k], options.pyramid);
                              detector.Detect(pyramid);
                            })});
      OrbDescriptorComputer orb;
      row.values.push_back(
          {"orb", MedianMs(args, [&](int i) { orb.Compute(pyramids[i % k], keypoints[i % k]); })});
      for (TFeatVariant& v : tfeat) {
        Progress(row.name + " " + v.column);
        row.values.push_back({v.column, MedianMs(args, [&](int i) {
                                v.computer->Compute(pyramids[i % k], keypoints[i % k]);
                              })});
      }
      // Whole frames as the tracker extracts them (FeatureExtractor::Extract: pyramid, detection
      // and descriptors; the native TFeat executors describe level 0 while the other levels are
      // detected, so this is less than detect + tfeat).
      for (WholeFrameVariant& v : MakeWholeFrameVariants(args, options)) {
        Progress(row.name + " " + v.column);
        row.values.push_back(
            {v.column, MedianMs(args, [&](int i) { v.extractor->Extract(images[i % k]); })});
      }
      rows.push_back(std::move(row));
    }
  }
  return rows;
}

// ----- matching -----

Descriptors RandomDescriptors(DescriptorType type, int n, uint64_t seed) {
  Random random(seed);
  Descriptors d;
  d.type = type;
  d.data.create(n, DescriptorCols(type), DescriptorMatType(type));
  if (type == DescriptorType::kOrb) {
    for (int i = 0; i < n; ++i) {
      for (int b = 0; b < kOrbDescriptorBytes; ++b) {
        d.data.at<uint8_t>(i, b) = static_cast<uint8_t>(random.UniformInt(0, 255));
      }
    }
    return d;
  }
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < kTFeatDescriptorDims; ++k) {
      d.data.at<float>(i, k) = static_cast<float>(random.Gaussian());
    }
    cv::Mat row = d.data.row(i);
    row /= cv::norm(row);
  }
  return d;
}

// Queries: half noisy copies of train rows (true matches), half fresh random rows.
Descriptors MakeQueries(const Descriptors& train, uint64_t seed) {
  Descriptors q = RandomDescriptors(train.type, train.size(), seed);
  Random random(seed + 7);
  for (int i = 0; i < q.size() / 2; ++i) {
    const int j = random.UniformInt(0, train.size() - 1);
    if (train.type == DescriptorType::kOrb) {
      train.data.row(j).copyTo(q.data.row(i));
      for (int f = 0; f < 20; ++f) {
        const int bit = random.UniformInt(0, 255);
        q.data.at<uint8_t>(i, bit / 8) ^= 1 << (bit % 8);
      }
    } else {
      cv::Mat row = q.data.row(i);
      row = train.data.row(j) + 0.03 * row;
      row /= cv::norm(row);
    }
  }
  return q;
}

std::vector<Row> BenchMatching(const Args& args) {
  std::vector<Row> rows;
  std::vector<SimdLevel> levels = {SimdLevel::kScalar};
  if (static_cast<int>(SupportedSimdLevel()) >= static_cast<int>(SimdLevel::kAvx2)) {
    levels.push_back(SimdLevel::kAvx2);
  }
  if (SupportedSimdLevel() == SimdLevel::kAvx512) levels.push_back(SimdLevel::kAvx512);
  const int cv_threads_before = cv::getNumThreads();
  for (DescriptorType type : {DescriptorType::kOrb, DescriptorType::kTFeat}) {
    const Descriptors train = RandomDescriptors(type, args.match_size, 1);
    const Descriptors query = MakeQueries(train, 2);
    const std::string type_name = type == DescriptorType::kOrb ? "hamming" : "l2";
    for (int threads : args.match_threads) {
      for (SimdLevel level : levels) {
        Row row;
        row.section = "matching";
        row.name = std::string("dfslam ") + SimdLevelName(level) + " " + type_name + " " +
                   std::to_string(threads) + "t";
        Progress(row.name);
        MatcherOptions options;
        options.simd = level;
        options.num_threads = threads;
        row.values.push_back(
            {"knn2", MedianMs(args, [&](int) { KnnMatch(query, train, options); })});
        row.values.push_back(
            {"filtered", MedianMs(args, [&](int) { MatchDescriptors(query, train, options); })});
        rows.push_back(std::move(row));
      }
      Row row;
      row.section = "matching";
      row.name = "opencv BFMatcher " + type_name + " " + std::to_string(threads) + "t";
      Progress(row.name);
      cv::setNumThreads(threads);
      const int norm = type == DescriptorType::kOrb ? cv::NORM_HAMMING : cv::NORM_L2;
      cv::BFMatcher knn_matcher(norm, false), cross_matcher(norm, true);
      std::vector<std::vector<cv::DMatch>> knn;
      std::vector<cv::DMatch> cross;
      row.values.push_back({"knn2", MedianMs(args, [&](int) {
                              knn_matcher.knnMatch(query.data, train.data, knn, 2);
                            })});
      row.values.push_back({"crosscheck", MedianMs(args, [&](int) {
                              cross_matcher.match(query.data, train.data, cross);
                            })});
      rows.push_back(std::move(row));
    }
  }
  cv::setNumThreads(cv_threads_before);
  return rows;
}

// ----- output -----

std::string CpuModel() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  }
  return "unknown";
}

std::string LoadAverage() {
  std::ifstream in("/proc/loadavg");
  std::string one, five;
  in >> one >> five;
  return one.empty() ? "unknown" : one + " " + five;
}

std::string Format(const std::string& column, double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), column == "keypoints" ? "%.0f" : "%.2f", value);
  return buffer;
}

void PrintTable(const std::vector<Row>& rows, const std::string& section, const char* first) {
  std::vector<std::string> columns;
  for (const Row& row : rows) {
    if (row.section != section) continue;
    for (const auto& [column, value] : row.values) {
      if (std::find(columns.begin(), columns.end(), column) == columns.end()) {
        columns.push_back(column);
      }
    }
  }
  if (columns.empty()) return;
  std::printf("\n| %s |", first);
  for (const std::string& c : columns) std::printf(" %s |", c.c_str());
  std::printf("\n|---|");
  for (size_t i = 0; i < columns.size(); ++i) std::printf("---:|");
  std::printf("\n");
  for (const Row& row : rows) {
    if (row.section != section) continue;
    std::printf("| %s |", row.name.c_str());
    for (const std::string& c : columns) {
      auto it = std::find_if(row.values.begin(), row.values.end(),
                             [&](const auto& v) { return v.first == c; });
      std::printf(" %s |", it == row.values.end() ? "" : Format(c, it->second).c_str());
    }
    std::printf("\n");
  }
}

void WriteJson(const std::string& path, const Args& args, const std::vector<Row>& rows) {
  std::ostringstream out;
  out << "{\n  \"cpu\": \"" << CpuModel() << "\",\n  \"simd\": \""
      << SimdLevelName(SupportedSimdLevel()) << "\",\n  \"load_average\": \"" << LoadAverage()
      << "\",\n  \"runs\": " << args.runs << ",\n  \"clock\": \""
      << (args.cpu_clock ? "process cpu" : "wall") << "\",\n  \"unit\": \"ms (median)\",\n"
      << "  \"rows\": [\n";
  for (size_t i = 0; i < rows.size(); ++i) {
    out << "    {\"section\": \"" << rows[i].section << "\", \"name\": \"" << rows[i].name << "\"";
    for (const auto& [column, value] : rows[i].values) out << ", \"" << column << "\": " << value;
    out << "}" << (i + 1 < rows.size() ? "," : "") << "\n";
  }
  out << "  ]\n}\n";
  WriteFileAtomically(path, out.str());  // never a half-written report or a replaced device
}

int Main(int argc, char** argv) {
  const Args args = ParseArgs(argc, argv);
  if (!args.json.empty() && SameFile(args.json, args.model)) {
    throw FileError(DescribeProblem(args.json, "--json", "is the --model file; not replaced"));
  }
  std::vector<Row> rows;
  if (args.detection) {
    for (Row& r : BenchDetection(args)) rows.push_back(std::move(r));
  }
  if (args.matching) {
    for (Row& r : BenchMatching(args)) rows.push_back(std::move(r));
  }
  std::printf(
      "CPU: %s, %u hardware threads, load average %s; matcher SIMD: %s\n"
      "Medians of %d runs (%s time), ms per frame / per call\n",
      CpuModel().c_str(), std::thread::hardware_concurrency(), LoadAverage().c_str(),
      SimdLevelName(SupportedSimdLevel()), args.runs,
      args.cpu_clock ? "process CPU" : "wall-clock");
  PrintTable(rows, "extraction", "image features");
  PrintTable(rows, "matching",
             (std::to_string(args.match_size) + "x" + std::to_string(args.match_size)).c_str());
  if (!args.json.empty()) WriteJson(args.json, args, rows);
  return 0;
}

}  // namespace
}  // namespace dfslam

int main(int argc, char** argv) {
  dfslam::InitLogging(argv[0]);
  try {
    return dfslam::Main(argc, argv);
  } catch (const dfslam::Error& e) {
    std::fprintf(stderr, "dfslam_bench_features: %s\n", e.what());
    return 1;
  }
}
