// dfslam_descbench: compares local descriptors (ORB and TFeat on the same dfslam FAST keypoints,
// OpenCV SIFT with its own detector for reference) on image pairs with a known homography, and
// times the two TFeat executors side by side (--speed). Thin main() over dfslam::feature and
// tools/dfslam_descbench.h; see --help and docs/features.md.
#include "dfslam_descbench.h"

#include <time.h>

#include <cctype>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <opencv2/core/utility.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "dfslam/feature/detector.h"
#include "dfslam/feature/extractor.h"
#include "dfslam/feature/onnx_descriptor.h"
#include "dfslam/feature/orb.h"
#include "dfslam/feature/patch.h"
#include "dfslam/feature/pyramid.h"
#include "dfslam/feature/tfeat.h"
#include "dfslam/io/parse_number.h"
#include "dfslam/io/settings.h"
#include "dfslam/system/settings_options.h"
#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/random.h"
#include "dfslam/util/timer.h"
#include "bench_util.h"
#include "tool_main.h"

namespace {

using namespace dfslam;             // NOLINT(build/namespaces): a tool's main file
using namespace dfslam::descbench;  // NOLINT(build/namespaces)

constexpr const char* kGrafDir = "/usr/share/doc/opencv-doc/examples/data";

constexpr const char* kUsage =
    R"(dfslam_descbench: local descriptors on image pairs with a known homography.

usage:
  dfslam_descbench [--hpatches DIR ...] [--graf [DIR]] [--model [LABEL=]FILE ...] [options]
  dfslam_descbench --speed [--model FILE] [--speed-patches N] [--speed-runs R]

data (at least one, unless --speed):
  --hpatches DIR        an HPatches sequence folder (1.ppm .. 6.ppm, H_1_k: 3x3 text homographies
                        mapping image-1 pixels to image k; pairs 1-2 .. 1-6), or a folder of such
                        sequences. Repeatable.
  --graf [DIR]          OpenCV's sample pair graf1.png / graf3.png with H1to3p.xml (key H13) in
                        DIR (default /usr/share/doc/opencv-doc/examples/data)

descriptors (ORB and every TFeat model run on the SAME keypoints of dfslam's FAST/quadtree
detector; SIFT uses OpenCV's own detector):
  --model [LABEL=]FILE  a TFeat ONNX model; repeat to compare models (LABEL defaults to the file
                        name without .onnx). Default: models/tfeat.onnx if it exists and no
                        --model is given. A FILE ending in .yaml or .yml is a settings file
                        (docs/settings.md) whose Descriptor.* keys describe the model, e.g. a
                        generic Descriptor.type onnx one: it runs as "<type> LABEL" (OpenCV DNN
                        unless its graph is of TFeat's shape; --executor, --threads apply,
                        --precision does not)
  --features N          keypoints per image for the detector and for SIFT (default 1000)
  --executor E          native | opencv: TFeat executor (default native, self-checked at load)
  --threads N           TFeat threads, 0 = all cores (default 0)
  --precision LIST      TFeat precisions to evaluate, comma separated: fp32, bf16, int8, auto
                        (default fp32); each model runs once per precision, named "TFeat LABEL"
                        for fp32 and "TFeat LABEL PRECISION" otherwise. A precision this CPU
                        cannot run, or that fails its load-time check, falls back to fp32 with a
                        warning (the method's detail says what ran)
  --no-orb, --no-sift   leave ORB / SIFT out

output:
  (default)             a markdown table per descriptor, means over all pairs, then a paired
                        comparison of every two descriptors: per threshold, the pairs only A /
                        only B estimates within t px, and the two-sided sign test p of that split
  --per-pair            also a markdown table per pair
  --json FILE           write every number as JSON to FILE (schema in docs/features.md)
  --matches DIR         write every match of every pair and descriptor as CSV into DIR (created;
                        it must be empty or absent), one file DESCRIPTOR__PAIR.csv each with the
                        columns x1,y1,x2,y2,octave1,octave2,distance,error_px,ransac_inlier

speed (TFeat executors side by side on the same batch):
  --speed               time OpenCV DNN and the native executor (fp32, and bf16 / int8 where the
                        CPU runs them) at 1 and 2 threads; runs are
                        interleaved, medians reported (wall clock and process CPU time). Uses the
                        first --model, else models/tfeat_random.onnx (speed does not depend on
                        the weights); patches come from the first image pair if data is given,
                        else from a synthetic texture. Runs after the matching benchmark if data
                        is given too. Columns: median and minimum wall time per patch, median
                        process CPU time per patch (all threads summed), CPU / threads (the wall
                        time an idle machine would show with perfect scaling: on a shared,
                        loaded machine the wall clock measures the scheduler, not the code),
                        and the speed-ups over OpenCV DNN and over native fp32 at the same
                        thread count.
  --speed-patches N     batch size (default 1000)
  --speed-runs R        timed runs per configuration (default 7)
  --speed-isa all       also time the AVX2 and scalar kernels (default: the best ISA only)
  -h, --help            this text

metrics (per pair, docs/features.md): matches = mutual nearest neighbours (Hamming for ORB, L2
otherwise); correct = matches whose image-1 keypoint maps under the true H within 3 px of its
partner; precision = correct / matches; matching score = correct / min(keypoints of image 1
inside image 2, keypoints of image 2 inside image 1); homography ok = cv::findHomography
(RANSAC, 3 px) on the matches maps the four image-1 corners within 5 px (mean) of the truth;
H@1px .. H@10px = the share of pairs whose estimate has a mean corner error under 1, 3, 5, 10 px
(HPatches homography accuracy as in the SuperPoint paper; H@5px equals H ok); RANSAC inliers
(per pair) = inliers of that estimate; of them wrong = those that are not correct matches;
oracle corner err (per pair, and its H@t shares) = the same corner error for a least-squares
homography fitted to the correct matches only (uses the truth to choose the matches: a
diagnostic of how well the correct matches fix H, not a result).
Exit status: 0 ok, 1 error (message on stderr).
)";

struct ModelArg {
  std::string label;
  std::string path;
};

struct Args {
  std::vector<std::string> hpatches;
  std::string graf;  // empty: not requested
  std::vector<ModelArg> models;
  int features = 1000;
  TFeatExecutor executor = TFeatExecutor::kNative;
  std::vector<TFeatPrecision> precisions = {TFeatPrecision::kFp32};
  int threads = 0;
  bool orb = true;
  bool sift = true;
  bool per_pair = false;
  std::string json;
  std::string matches_dir;  // empty: no match export
  bool speed = false;
  int speed_patches = 1000;
  int speed_runs = 7;
  bool speed_all_isas = false;
};

int ParsePositive(const std::string& flag, const std::string& value, int min_value) {
  int v = 0;
  if (!dfslam::ParseInt(value, &v) || v < min_value) {
    throw InvalidArgument(flag + ": expected an integer >= " + std::to_string(min_value) +
                          ", got '" + value + "'");
  }
  return v;
}

// "fp32,int8" -> {kFp32, kInt8}.
std::vector<TFeatPrecision> ParsePrecisions(const std::string& value) {
  std::vector<TFeatPrecision> precisions;
  std::stringstream items(value);
  for (std::string item; std::getline(items, item, ',');) {
    const std::optional<TFeatPrecision> p = ParseTFeatPrecision(item);
    if (!p) {
      throw InvalidArgument(
          "--precision: expected a comma-separated list of fp32, bf16, int8, "
          "auto; got '" +
          value + "'");
    }
    precisions.push_back(*p);
  }
  if (precisions.empty()) throw InvalidArgument("--precision: empty list");
  return precisions;
}

ModelArg ParseModel(const std::string& value) {
  const size_t eq = value.find('=');
  if (eq != std::string::npos && eq > 0) return {value.substr(0, eq), value.substr(eq + 1)};
  return {std::filesystem::path(value).stem().string(), value};
}

Args ParseArgs(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    auto value = [&]() -> std::string {
      // An empty value or a following option ("--matches --per-pair") is a missing value, not
      // a file name.
      const bool missing = i + 1 >= argc || argv[i + 1][0] == '\0' ||
                           std::string(argv[i + 1]).rfind("--", 0) == 0;
      if (missing) {
        throw InvalidArgument(flag + ": missing value (see --help)");
      }
      return argv[++i];
    };
    if (flag == "--hpatches") {
      a.hpatches.push_back(value());
    } else if (flag == "--graf") {
      a.graf = (i + 1 < argc && argv[i + 1][0] != '-') ? argv[++i] : kGrafDir;
    } else if (flag == "--model") {
      a.models.push_back(ParseModel(value()));
    } else if (flag == "--features") {
      a.features = ParsePositive(flag, value(), 1);
    } else if (flag == "--executor") {
      const std::string e = value();
      if (e != "native" && e != "opencv") throw InvalidArgument("--executor: native or opencv");
      a.executor = e == "native" ? TFeatExecutor::kNative : TFeatExecutor::kOpenCvDnn;
    } else if (flag == "--threads") {
      a.threads = ParsePositive(flag, value(), 0);
    } else if (flag == "--precision") {
      a.precisions = ParsePrecisions(value());
    } else if (flag == "--no-orb") {
      a.orb = false;
    } else if (flag == "--no-sift") {
      a.sift = false;
    } else if (flag == "--per-pair") {
      a.per_pair = true;
    } else if (flag == "--json") {
      a.json = value();
    } else if (flag == "--matches") {
      a.matches_dir = value();
    } else if (flag == "--speed") {
      a.speed = true;
    } else if (flag == "--speed-patches") {
      a.speed_patches = ParsePositive(flag, value(), 1);
    } else if (flag == "--speed-runs") {
      a.speed_runs = ParsePositive(flag, value(), 1);
    } else if (flag == "--speed-isa") {
      const std::string v = value();
      if (v != "all" && v != "best") throw InvalidArgument("--speed-isa: all or best");
      a.speed_all_isas = v == "all";
    } else {
      throw InvalidArgument("unknown option '" + flag + "' (see --help)");
    }
  }
  if (a.hpatches.empty() && a.graf.empty() && !a.speed) {
    throw InvalidArgument("no data: give --hpatches DIR and/or --graf, or --speed (see --help)");
  }
  if (a.models.empty() && std::filesystem::exists("models/tfeat.onnx")) {
    a.models.push_back({"tfeat", "models/tfeat.onnx"});
  }
  return a;
}

// The dfslam detector's pyramid and keypoints of one image (shared by ORB and TFeat).
struct Detection {
  ImagePyramid pyramid;
  std::vector<cv::KeyPoint> keypoints;
};

// One descriptor under test.
struct Method {
  std::string name;
  std::string detail;                            // model file and executor, for the JSON
  std::unique_ptr<DescriptorComputer> computer;  // ORB / TFeat; null for SIFT
  std::vector<PairMetrics> metrics;
};

DetectorOptions DetectorOptionsFor(const Args& args) {
  DetectorOptions options;  // ORB-SLAM2's defaults: 8 levels, scale 1.2, FAST 20 / 7
  options.num_features = args.features;
  return options;
}

class Bench {
 public:
  explicit Bench(const Args& args) : args_(args), detector_(DetectorOptionsFor(args)) {}

  void AddMethods() {
    if (args_.orb) methods_.push_back({"ORB", "dfslam ORB, 256 bits", CreateOrbDescriptor(), {}});
    for (const ModelArg& m : args_.models) {
      if (IsSettingsFile(m.path)) {
        AddFromSettings(m);
        continue;
      }
      for (TFeatPrecision precision : args_.precisions) AddTFeat(m, precision);
    }
    if (args_.sift) methods_.push_back({"SIFT", "OpenCV SIFT, own detector", nullptr, {}});
  }

  static bool IsSettingsFile(const std::string& path) {
    const std::string ext = std::filesystem::path(path).extension().string();
    return ext == ".yaml" || ext == ".yml";
  }

  // The descriptor of a settings file (its Descriptor.* keys; ORBextractor.* are not used: the
  // bench's detector is shared by every method).
  void AddFromSettings(const ModelArg& m) {
    FeatureExtractorOptions options = ExtractorOptionsFromSettings(LoadSettings(m.path));
    options.onnx.executor = options.tfeat.executor = args_.executor;
    options.onnx.num_threads = options.tfeat.num_threads = args_.threads;
    std::unique_ptr<DescriptorComputer> computer = CreateDescriptorComputer(options);
    const std::string name = std::string(DescriptorTypeName(options.descriptor)) + " " + m.label;
    const std::string detail = m.path + ", " + computer->Describe();
    std::cerr << name << ": " << detail << "\n";
    methods_.push_back({name, detail, std::move(computer), {}});
  }

  void AddTFeat(const ModelArg& m, TFeatPrecision precision) {
    TFeatOptions options;
    options.model_path = m.path;
    options.executor = args_.executor;
    options.num_threads = args_.threads;
    options.precision = precision;
    TFeatSelfCheck check;
    std::unique_ptr<TFeatNetwork> network = CreateTFeatNetwork(options, TFeatIsa::kAuto, &check);
    std::ostringstream detail;
    detail << m.path << ", " << network->Describe();
    if (check.ran) {
      detail << ", self-check " << (check.passed ? "passed" : "FAILED") << " (max abs diff "
             << check.max_abs_diff << ")";
    }
    for (const TFeatPrecisionCheck& c : check.precision_checks) {
      detail << ", " << TFeatPrecisionName(c.precision) << " check "
             << (c.passed ? "passed" : "FAILED") << " (NN agreement " << c.nn_agreement
             << ", max distance difference " << c.max_distance_difference << ")";
    }
    const std::string name =
        "TFeat " + m.label +
        (precision == TFeatPrecision::kFp32 ? ""
                                            : std::string(" ") + TFeatPrecisionName(precision));
    std::cerr << name << ": " << detail.str() << "\n";
    methods_.push_back({name, detail.str(), CreateTFeatDescriptor(std::move(network)), {}});
  }

  void Run(const std::vector<ImagePair>& pairs) {
    for (size_t i = 0; i < pairs.size(); ++i) {
      std::cerr << "[" << i + 1 << "/" << pairs.size() << "] " << pairs[i].name << "\n";
      for (Method& m : methods_) {
        std::vector<MatchRecord> records;
        const bool keep = !args_.matches_dir.empty();
        m.metrics.push_back(Evaluate(pairs[i], Describe(m, pairs[i].gray1),
                                     Describe(m, pairs[i].gray2), keep ? &records : nullptr));
        if (keep) WriteMatches(m.name, pairs[i].name, records);
      }
    }
  }

  const std::vector<Method>& methods() const { return methods_; }
  const Detection& Detect(const cv::Mat& gray) {
    auto it = detections_.find(gray.data);
    if (it == detections_.end()) {
      Detection d;
      d.pyramid = ImagePyramid(gray, detector_.options().pyramid);
      d.keypoints = detector_.Detect(d.pyramid);
      it = detections_.emplace(gray.data, std::move(d)).first;
    }
    return it->second;
  }

 private:
  DescribedImage Describe(Method& m, const cv::Mat& gray) {
    DescribedImage out;
    if (m.computer == nullptr) {  // SIFT
      cv::Ptr<cv::SIFT> sift = cv::SIFT::create(args_.features);
      sift->detectAndCompute(gray, cv::noArray(), out.keypoints, out.descriptors);
      out.norm = cv::NORM_L2;
      return out;
    }
    const Detection& d = Detect(gray);
    out.keypoints = d.keypoints;
    out.descriptors = m.computer->Compute(d.pyramid, d.keypoints).data;
    out.norm = IsBinaryDescriptor(m.computer->type()) ? cv::NORM_HAMMING : cv::NORM_L2;
    return out;
  }

  // DIR/DESCRIPTOR__PAIR.csv, names with every character other than [A-Za-z0-9.-] as '_'.
  void WriteMatches(const std::string& method, const std::string& pair,
                    const std::vector<MatchRecord>& records) const {
    auto clean = [](std::string s) {
      for (char& c : s) {
        if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '-') c = '_';
      }
      return s;
    };
    const std::filesystem::path path =
        std::filesystem::path(args_.matches_dir) / (clean(method) + "__" + clean(pair) + ".csv");
    if (std::filesystem::exists(path)) {
      throw InvalidArgument(DescribeProblem(
          path.string(), "", "--matches: file exists (two pairs or descriptors with one name?)"));
    }
    std::ofstream out(path);
    out << "x1,y1,x2,y2,octave1,octave2,distance,error_px,ransac_inlier\n";
    out.precision(7);
    for (const MatchRecord& r : records) {
      out << r.p1.x << ',' << r.p1.y << ',' << r.p2.x << ',' << r.p2.y << ',' << r.octave1 << ','
          << r.octave2 << ',' << r.distance << ',' << r.error << ',' << (r.inlier ? 1 : 0)
          << '\n';
    }
    if (!out) throw FileError(DescribeProblem(path.string(), "", "cannot write the match export"));
  }

  const Args& args_;
  KeypointDetector detector_;
  std::vector<Method> methods_;
  std::map<const uchar*, Detection> detections_;  // by image data (image 1 recurs in pairs)
};

std::string Fixed(double v, int digits) {
  if (!std::isfinite(v)) return "inf";
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

using ThresholdRates = double[kNumHomographyAccuracyThresholds];

// " 18% | 36% | 73% | 82% |": one table cell per homography accuracy threshold.
std::string RateCells(const ThresholdRates& rates) {
  std::string cells;
  for (double rate : rates) cells += " " + Fixed(100.0 * rate, 0) + "% |";
  return cells;
}

// Fixed, or "-" for a value that does not exist (NaN: no correct match).
std::string OrDash(double v, int digits) { return std::isnan(v) ? "-" : Fixed(v, digits); }

// A p-value for a table: two decimals, or one significant digit below 0.0095 ("3e-05"; one
// that underflows to 0 as "<1e-300").
std::string PValue(double p) {
  if (p >= 0.0095) return Fixed(p, 2);
  if (p <= 0.0) return "<1e-300";
  std::ostringstream s;
  s.precision(0);
  s.setf(std::ios::scientific);
  s << p;
  return s.str();
}

// The paired comparison of methods[a] with methods[b], a < b.
struct MethodComparison {
  size_t a, b;
  PairedComparison c;
};

// Every pair of descriptors: per threshold, the pairs only A estimates within t px, the pairs
// only B does, and the sign test's p-value of that split (docs/features.md).
std::vector<MethodComparison> CompareAllMethods(const std::vector<Method>& methods) {
  std::vector<MethodComparison> out;
  for (size_t a = 0; a < methods.size(); ++a) {
    for (size_t b = a + 1; b < methods.size(); ++b) {
      out.push_back({a, b, ComparePaired(methods[a].metrics, methods[b].metrics)});
    }
  }
  return out;
}

void PrintPairedTable(const std::vector<Method>& methods,
                      const std::vector<MethodComparison>& paired) {
  if (paired.empty()) return;
  std::cout << "\nPaired homography comparison: pairs within t px for A only / for B only (two-sided "
               "sign test p)\n\n"
            << "| A | B | H@1px | H@3px | H@5px | H@10px |\n"
            << "|---|---|---|---|---|---|\n";
  for (const MethodComparison& m : paired) {
    std::cout << "| " << methods[m.a].name << " | " << methods[m.b].name << " |";
    for (int t = 0; t < kNumHomographyAccuracyThresholds; ++t) {
      std::cout << " " << m.c.only_a[t] << " / " << m.c.only_b[t] << " (p "
                << PValue(m.c.p_value[t]) << ") |";
    }
    std::cout << "\n";
  }
}

void PrintTables(const Args& args, const std::vector<ImagePair>& pairs,
                 const std::vector<Method>& methods, const std::vector<MethodComparison>& paired) {
  std::cout << "## Descriptors on " << pairs.size() << " image pairs (--features " << args.features
            << ")\n\n"
            << "| descriptor | pairs | keypoints | matches | correct | precision | matching score "
               "| H ok | median corner err [px] | H@1px | H@3px | H@5px | H@10px |\n"
            << "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const Method& m : methods) {
    const Summary s = Summarise(m.metrics);
    std::cout << "| " << m.name << " | " << s.pairs << " | " << Fixed(s.keypoints, 0) << " | "
              << Fixed(s.matches, 1) << " | " << Fixed(s.correct, 1) << " | "
              << Fixed(s.precision, 3) << " | " << Fixed(s.matching_score, 3) << " | "
              << Fixed(100.0 * s.homography_rate, 0) << "% | " << Fixed(s.median_corner_error, 2)
              << " |";
    std::cout << RateCells(s.homography_accuracy) << "\n";
  }
  PrintPairedTable(methods, paired);
  if (!args.per_pair) return;
  std::cout << "\n| pair | descriptor | kp1 | kp2 | overlap | matches | correct | precision | "
               "matching score | H ok | corner err [px] | RANSAC inliers | of them wrong | "
               "correct: mean err [px] | "
               "correct: mean kp size 1 / 2 [px] | oracle corner err [px] |\n"
            << "|---|---|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|\n";
  for (size_t i = 0; i < pairs.size(); ++i) {
    for (const Method& m : methods) {
      const PairMetrics& p = m.metrics[i];
      std::cout << "| " << pairs[i].name << " | " << m.name << " | " << p.keypoints1 << " | "
                << p.keypoints2 << " | " << p.overlap << " | " << p.matches << " | " << p.correct
                << " | " << Fixed(p.precision, 3) << " | " << Fixed(p.matching_score, 3) << " | "
                << (p.homography_ok ? "yes" : "no") << " | " << Fixed(p.corner_error, 2) << " | "
                << p.inliers << " | " << p.wrong_inliers << " | " << OrDash(p.correct_error, 2)
                << " | "
                << OrDash(p.correct_size1, 1) << " / " << OrDash(p.correct_size2, 1) << " | "
                << OrDash(p.oracle_corner_error, 2) << " |\n";
    }
  }
  std::cout << "\nOracle (least squares on the correct matches only, a diagnostic): share of pairs "
               "with a mean corner error under t px\n\n"
            << "| descriptor | oracle H@1px | H@3px | H@5px | H@10px |\n"
            << "|---|---:|---:|---:|---:|\n";
  for (const Method& m : methods) {
    const Summary s = Summarise(m.metrics);
    std::cout << "| " << m.name << " |" << RateCells(s.oracle_homography_accuracy) << "\n";
  }
}

std::string JsonNumber(double v) { return std::isfinite(v) ? Fixed(v, 6) : "null"; }

// "1px", "3px", ...: the JSON key of accuracy threshold t.
std::string ThresholdKey(int t) {
  return "\"" + Fixed(kHomographyAccuracyThresholdsPx[t], 0) + "px\": ";
}

// {"1px": value_at(0), "3px": value_at(1), ...}: one JSON member per accuracy threshold.
template <typename ValueAt>
std::string ThresholdJson(ValueAt value_at) {
  std::string j = "{";
  for (int t = 0; t < kNumHomographyAccuracyThresholds; ++t) {
    j += (t ? ", " : "") + ThresholdKey(t) + value_at(t);
  }
  return j + "}";
}

std::string RatesJson(const ThresholdRates& rates) {
  return ThresholdJson([&](int t) { return JsonNumber(rates[t]); });
}

std::string CountsJson(const int (&counts)[kNumHomographyAccuracyThresholds]) {
  return ThresholdJson([&](int t) { return std::to_string(counts[t]); });
}

// Three significant digits: p-values can be far below 1e-6.
std::string PValuesJson(const double (&p)[kNumHomographyAccuracyThresholds]) {
  return ThresholdJson([&](int t) {
    std::ostringstream v;
    v.precision(3);
    v << p[t];
    return v.str();
  });
}

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

// ---- speed ------------------------------------------------------------------------------

struct SpeedConfig {
  std::string name;
  int threads;
  std::unique_ptr<TFeatNetwork> network;
  std::vector<double> wall_ms, cpu_ms;
};

using tools::LoadAverage;
using tools::ProcessCpuMs;

double Median(const std::vector<double>& v) { return Summarize(v).median; }

// `count` normalised patches: detected keypoints of `gray` (cycled), or a synthetic texture.
cv::Mat SpeedInput(Bench& bench, const std::vector<ImagePair>& pairs, int count) {
  std::vector<PatchSpec> specs;
  cv::Mat source;
  if (!pairs.empty()) {
    source = pairs[0].gray1;
    for (const cv::KeyPoint& k : bench.Detect(source).keypoints) {
      specs.push_back({k.pt.x, k.pt.y, k.angle, std::pow(1.2, k.octave)});
    }
  }
  if (specs.empty()) {
    Random random(7);
    cv::Mat noise(480, 640, CV_8UC1);
    for (int y = 0; y < noise.rows; ++y) {
      for (int x = 0; x < noise.cols; ++x) noise.at<uint8_t>(y, x) = random.UniformInt(0, 255);
    }
    cv::GaussianBlur(noise, source, cv::Size(0, 0), 2.0);
    for (int k = 0; k < count; ++k) {
      specs.push_back({random.Uniform(16, 624), random.Uniform(16, 464), random.Uniform(0, 360),
                       random.Uniform(1, 3)});
    }
  }
  std::vector<PatchSpec> cycled(count);
  for (int k = 0; k < count; ++k) cycled[k] = specs[k % specs.size()];
  return NormalizePatches(CutPatches(source, cycled));
}

void RunSpeed(const Args& args, Bench& bench, const std::vector<ImagePair>& pairs,
              std::ostringstream* json) {
  const std::string model = args.models.empty() ? "models/tfeat_random.onnx" : args.models[0].path;
  const TFeatWeights weights = LoadTFeatOnnx(model);
  const cv::Mat input = SpeedInput(bench, pairs, args.speed_patches);
  std::vector<TFeatIsa> isas = {BestTFeatIsa()};
  if (args.speed_all_isas) {
    for (TFeatIsa isa : {TFeatIsa::kAvx2, TFeatIsa::kScalar}) {
      if (isa != isas[0] && TFeatIsaSupported(isa)) isas.push_back(isa);
    }
  }
  std::vector<SpeedConfig> configs;
  for (int threads : {1, 2}) {
    configs.push_back({"opencv-dnn", threads, CreateOpenCvTFeatNetwork(model, threads), {}, {}});
    for (TFeatIsa isa : isas) {
      NativeTFeatOptions options;
      options.isa = isa;
      options.num_threads = threads;
      configs.push_back({std::string("native ") + TFeatIsaName(isa),
                         threads,
                         CreateNativeTFeatNetwork(weights, options),
                         {},
                         {}});
    }
    for (TFeatPrecision precision : {TFeatPrecision::kBf16, TFeatPrecision::kInt8}) {
      NativeTFeatOptions options;
      options.precision = precision;
      options.num_threads = threads;
      if (!options.Check(nullptr)) continue;  // this CPU cannot run it
      configs.push_back({std::string("native ") + TFeatPrecisionName(precision),
                         threads,
                         CreateNativeTFeatNetwork(weights, options),
                         {},
                         {}});
    }
  }
  const cv::Mat check_input = TFeatSelfCheckInput();
  const double diff = MaxAbsDifference(*configs[1].network, *configs[0].network, check_input);
  const std::string load_before = LoadAverage();
  cv::Mat output(input.rows, kTFeatOutputs, CV_32FC1);
  for (SpeedConfig& c : configs)
    c.network->Run(input.ptr<float>(), input.rows, output.ptr<float>());
  for (int run = 0; run < args.speed_runs; ++run) {  // interleaved: load changes hit all alike
    std::cerr << "speed run " << run + 1 << "/" << args.speed_runs << "\n";
    for (SpeedConfig& c : configs) {
      const double cpu0 = ProcessCpuMs();
      Timer timer;
      c.network->Run(input.ptr<float>(), input.rows, output.ptr<float>());
      c.wall_ms.push_back(timer.ElapsedMs());
      c.cpu_ms.push_back(ProcessCpuMs() - cpu0);
    }
  }
  const int n = input.rows;
  std::cout << "\n## TFeat executors, batch of " << n << " patches, median of " << args.speed_runs
            << " interleaved runs\n\nmodel " << model << "; native " << TFeatIsaName(isas[0])
            << " vs OpenCV DNN on the self-check patches: max abs diff " << diff
            << "; load average before " << load_before << ", after " << LoadAverage()
            << "; cv::getNumThreads after the runs: " << cv::getNumThreads() << "\n\n"
            << "| executor | threads | wall us/patch | wall ms/batch | min wall us/patch | CPU "
               "us/patch | CPU / threads | speed-up vs OpenCV (wall) | speed-up (CPU) | "
               "speed-up vs native fp32 (wall) |\n"
            << "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  *json << "  \"speed\": {\"model\": " << JsonString(model) << ", \"patches\": " << n
        << ", \"runs\": " << args.speed_runs
        << ", \"self_check_max_abs_diff\": " << JsonNumber(diff)
        << ", \"load_average\": " << JsonString(load_before) << ", \"configs\": [";
  double reference_us = 0.0, reference_cpu_us = 0.0, fp32_us = 0.0;
  for (size_t k = 0; k < configs.size(); ++k) {
    const SpeedConfig& c = configs[k];
    const double wall_us = 1e3 * Median(c.wall_ms) / n;
    const double min_us = 1e3 * *std::min_element(c.wall_ms.begin(), c.wall_ms.end()) / n;
    const double cpu_us = 1e3 * Median(c.cpu_ms) / n;
    if (c.name == "opencv-dnn") reference_us = wall_us, reference_cpu_us = cpu_us;
    if (c.name == std::string("native ") + TFeatIsaName(isas[0])) fp32_us = wall_us;
    std::cout << "| " << c.name << " | " << c.threads << " | " << Fixed(wall_us, 1) << " | "
              << Fixed(wall_us * n / 1e3, 1) << " | " << Fixed(min_us, 1) << " | "
              << Fixed(cpu_us, 1) << " | " << Fixed(cpu_us / c.threads, 1) << " | "
              << Fixed(reference_us / wall_us, 2) << "x | " << Fixed(reference_cpu_us / cpu_us, 2)
              << "x | " << (c.name == "opencv-dnn" ? "" : Fixed(fp32_us / wall_us, 2) + "x")
              << " |\n";
    *json << (k ? ", " : "") << "{\"executor\": " << JsonString(c.name)
          << ", \"threads\": " << c.threads << ", \"wall_us_per_patch\": " << JsonNumber(wall_us)
          << ", \"min_wall_us_per_patch\": " << JsonNumber(min_us)
          << ", \"cpu_us_per_patch\": " << JsonNumber(cpu_us) << "}";
  }
  *json << "]},\n";
}

void WriteJson(const Args& args, const std::vector<ImagePair>& pairs,
               const std::vector<Method>& methods, const std::vector<MethodComparison>& paired,
               const std::string& speed_json) {
  std::ostringstream j;
  j << "{\n  \"features\": " << args.features << ",\n" << speed_json << "  \"pairs\": [";
  for (size_t i = 0; i < pairs.size(); ++i) j << (i ? ", " : "") << JsonString(pairs[i].name);
  j << "],\n  \"descriptors\": [\n";
  for (size_t k = 0; k < methods.size(); ++k) {
    const Method& m = methods[k];
    const Summary s = Summarise(m.metrics);
    j << "    {\"name\": " << JsonString(m.name) << ", \"detail\": " << JsonString(m.detail)
      << ",\n     \"mean\": {\"keypoints\": " << JsonNumber(s.keypoints)
      << ", \"matches\": " << JsonNumber(s.matches) << ", \"correct\": " << JsonNumber(s.correct)
      << ", \"precision\": " << JsonNumber(s.precision)
      << ", \"matching_score\": " << JsonNumber(s.matching_score)
      << ", \"homography_rate\": " << JsonNumber(s.homography_rate)
      << ", \"median_corner_error\": " << JsonNumber(s.median_corner_error)
      << ", \"homography_accuracy\": " << RatesJson(s.homography_accuracy)
      << ", \"oracle_homography_accuracy\": " << RatesJson(s.oracle_homography_accuracy)
      << "},\n"
      << "     \"per_pair\": [";
    for (size_t i = 0; i < m.metrics.size(); ++i) {
      const PairMetrics& p = m.metrics[i];
      j << (i ? ",\n       " : "\n       ") << "{\"keypoints1\": " << p.keypoints1
        << ", \"keypoints2\": " << p.keypoints2 << ", \"overlap\": " << p.overlap
        << ", \"matches\": " << p.matches << ", \"correct\": " << p.correct
        << ", \"precision\": " << JsonNumber(p.precision)
        << ", \"matching_score\": " << JsonNumber(p.matching_score)
        << ", \"homography_ok\": " << (p.homography_ok ? "true" : "false")
        << ", \"corner_error\": " << JsonNumber(p.corner_error)
        << ", \"inliers\": " << p.inliers << ", \"wrong_inliers\": " << p.wrong_inliers
        << ", \"correct_error\": " << JsonNumber(p.correct_error)
        << ", \"correct_size1\": " << JsonNumber(p.correct_size1)
        << ", \"correct_size2\": " << JsonNumber(p.correct_size2)
        << ", \"oracle_corner_error\": " << JsonNumber(p.oracle_corner_error) << "}";
    }
    j << "]}" << (k + 1 < methods.size() ? "," : "") << "\n";
  }
  j << "  ],\n  \"paired\": [";
  for (size_t k = 0; k < paired.size(); ++k) {
    const MethodComparison& m = paired[k];
    j << (k ? ",\n" : "\n") << "    {\"a\": " << JsonString(methods[m.a].name)
      << ", \"b\": " << JsonString(methods[m.b].name)
      << ", \"only_a\": " << CountsJson(m.c.only_a) << ", \"only_b\": " << CountsJson(m.c.only_b)
      << ", \"p_value\": " << PValuesJson(m.c.p_value) << "}";
  }
  j << "\n  ]\n}\n";
  std::ofstream out(args.json);
  out << j.str();
  if (!out) throw FileError(DescribeProblem(args.json, "", "cannot write the JSON output"));
}

int Main(int argc, char** argv) {
  if (tools::HelpRequested(argc, argv)) {
    std::cout << kUsage;
    return 0;
  }
  const Args args = ParseArgs(argc, argv);
  // An existing DIR must be empty, so that no earlier export is overwritten or mixed in.
  if (!args.matches_dir.empty()) {
    PrepareOutputFolder(args.matches_dir, /*allow_non_empty=*/false,
                        "--matches needs a new or empty folder");
  }
  std::vector<ImagePair> pairs;
  for (const std::string& dir : args.hpatches) {
    for (ImagePair& p : LoadHPatches(dir)) pairs.push_back(std::move(p));
  }
  if (!args.graf.empty()) pairs.push_back(LoadGrafPair(args.graf));
  Bench bench(args);
  std::ostringstream speed_json;
  std::vector<MethodComparison> paired;
  if (!pairs.empty()) {
    bench.AddMethods();
    bench.Run(pairs);
    paired = CompareAllMethods(bench.methods());
    PrintTables(args, pairs, bench.methods(), paired);
  }
  if (args.speed) RunSpeed(args, bench, pairs, &speed_json);
  if (!args.json.empty()) WriteJson(args, pairs, bench.methods(), paired, speed_json.str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  dfslam::InitLogging(argv[0]);
  try {
    return Main(argc, argv);
  } catch (const dfslam::Error& e) {
    std::cerr << "dfslam_descbench: " << e.what() << "\n";
  } catch (const cv::Exception& e) {
    std::cerr << "dfslam_descbench: OpenCV: " << e.what() << "\n";
  }
  return 1;
}
