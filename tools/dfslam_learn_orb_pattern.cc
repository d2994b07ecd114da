// dfslam_learn_orb_pattern: learns the ORB test pattern (rBRIEF, Rublee et al., ICCV 2011) from
// keypoints of dfslam's own detector on training photographs, and measures the quality of the
// compiled pattern (--eval). See --help and docs/orb_pattern.md.
//
// Learning, as in the ORB paper but with single-pixel tests (what OrbDescriptorComputer
// evaluates): every keypoint's smoothed, steered patch is sampled at every lattice point of the
// radius-15 disc exactly as the runtime samples its pattern points (7x7 Gaussian, sigma 2, on the
// reflect-101-padded level; rotation by the keypoint angle in float, rounded to the nearest
// pixel). A candidate test is an unordered pair of lattice points at least --min-separation apart
// (Chebyshev distance); its mean over the keypoints is computed, candidates are ordered by
// |mean - 0.5|, and a greedy pass keeps a candidate when its absolute correlation with every kept
// test is below a threshold, raised by --threshold-step until 256 tests are kept.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "dfslam/feature/detector.h"
#include "dfslam/feature/distance.h"
#include "dfslam/feature/orb.h"
#include "dfslam/io/parse_number.h"
#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/random.h"
#include "dfslam_descbench.h"
#include "tool_main.h"

namespace dfslam {
namespace {

constexpr char kUsage[] = R"(dfslam_learn_orb_pattern: learn the ORB (rBRIEF) test pattern from photographs.

usage:
  dfslam_learn_orb_pattern --images DIR --out FILE [options]     learn a pattern
  dfslam_learn_orb_pattern --eval IMAGE [--eval IMAGE ...]       measure the compiled pattern

learning:
  --images DIR          training photographs (*.png, *.jpg, *.jpeg, *.ppm in DIR, sorted by name;
                        read as grey). Files named graf*, and anything under /work/shared/data,
                        are refused: they are evaluation data.
  --out FILE            write the learned table as C++ initialiser rows {x1, y1, x2, y2}, five
                        per line (paste into src/feature/orb_pattern.cc), most balanced test
                        first; FILE is replaced if it exists
  --features N          keypoints detected per image (dfslam detector, ORB-SLAM2 defaults
                        otherwise; default 1000)
  --max-keypoints N     keep at most N keypoints in total, chosen by seeded subsampling
                        (default 40000; 0 = all)
  --seed S              seed of every subsampling (default 20261212)
  --min-separation D    minimum Chebyshev distance between the two points of a test (default 5,
                        as ORB's non-overlapping 5x5 sub-windows)
  --candidates N        keep N candidate tests by seeded subsampling of all pairs (default 0 =
                        all pairs of lattice points of the radius-15 disc)
  --max-imbalance B     only candidates with |mean - 0.5| <= B over the training keypoints are
                        eligible (default 0.15). Without it the greedy pass digs deep into the
                        sorted list and keeps skewed tests (bits set in < 20% or > 80% of the
                        descriptors on other images); ORB's paper has no such bound.
  --threshold T         initial correlation threshold of the greedy pass (default 0.2)
  --threshold-step T    increase of the threshold when fewer than 256 tests are found
                        (default 0.025)

evaluation (--eval, repeatable; no learning):
  for every image: --features keypoints of the dfslam detector, described by the compiled
  OrbDescriptorComputer and by OpenCV's ORB (cv::ORB::compute on the same keypoints); prints the
  median Hamming distance over all pairs of keypoints more than 32 px apart ("unrelated"), and the
  number of bits set in fewer than 20% or more than 80% of the descriptors ("unbalanced").

matching (--match-hpatches DIR, repeatable, and/or --match-graf DIR; no learning):
  dfslam_descbench's evaluation (same pairs, metrics and code: tools/dfslam_descbench.h) for the
  compiled dfslam ORB and for OpenCV's ORB pattern (cv::ORB::compute) on the SAME dfslam
  keypoints (OpenCV drops a few near the border); prints one summary row per descriptor.
  --match-hpatches DIR  an HPatches sequence folder, or a folder of them
  --match-graf DIR      the folder with graf1.png, graf3.png and H1to3p.xml

  -h, --help            this text
)";

struct Args {
  std::string images;
  std::string out;
  std::vector<std::string> eval;
  std::vector<std::string> match_hpatches;
  std::string match_graf;
  int features = 1000;
  int max_keypoints = 40000;
  uint64_t seed = 20261212;
  int min_separation = 5;
  int candidates = 0;
  double max_imbalance = 0.15;
  double threshold = 0.2;
  double threshold_step = 0.025;
};

Args ParseArgs(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw InvalidArgument(flag + ": missing value (see --help)");
      return argv[++i];
    };
    auto number = [&](double lo, double hi) {
      const std::string v = value();
      double x = 0.0;
      if (!ParseDouble(v, &x) || !(x >= lo && x <= hi)) {
        throw InvalidArgument(flag + ": '" + v + "' is not a number in [" +
                              std::to_string(lo) + ", " + std::to_string(hi) + "]");
      }
      return x;
    };
    // Integer options: no decimals or exponents ('500.5', '1e3'), and nothing that would wrap.
    auto integer = [&](int64_t lo, int64_t hi) {
      const std::string v = value();
      int64_t x = 0;
      if (!ParseInt64(v, &x) || x < lo || x > hi) {
        throw InvalidArgument(flag + ": '" + v + "' is not an integer in [" +
                              std::to_string(lo) + ", " + std::to_string(hi) + "]");
      }
      return x;
    };
    if (flag == "--images") {
      a.images = value();
    } else if (flag == "--out") {
      a.out = value();
    } else if (flag == "--eval") {
      a.eval.push_back(value());
    } else if (flag == "--match-hpatches") {
      a.match_hpatches.push_back(value());
    } else if (flag == "--match-graf") {
      a.match_graf = value();
    } else if (flag == "--features") {
      a.features = static_cast<int>(integer(10, 100000));
    } else if (flag == "--max-keypoints") {
      a.max_keypoints = static_cast<int>(integer(0, 10000000));
    } else if (flag == "--seed") {
      a.seed = static_cast<uint64_t>(integer(0, 9000000000000000));
    } else if (flag == "--min-separation") {
      a.min_separation = static_cast<int>(integer(1, 20));
    } else if (flag == "--candidates") {
      a.candidates = static_cast<int>(integer(0, 100000000));
    } else if (flag == "--max-imbalance") {
      a.max_imbalance = number(0.01, 0.5);
    } else if (flag == "--threshold") {
      a.threshold = number(0.01, 1.0);
    } else if (flag == "--threshold-step") {
      a.threshold_step = number(0.001, 1.0);
    } else {
      throw InvalidArgument("unknown option '" + flag + "' (see --help)");
    }
  }
  if (a.eval.empty() && a.match_hpatches.empty() && a.match_graf.empty() &&
      (a.images.empty() || a.out.empty())) {
    throw InvalidArgument(
        "give --images DIR and --out FILE, --eval IMAGE, or --match-hpatches / --match-graf "
        "(see --help)");
  }
  return a;
}

// Portable seeded shuffle (the standard fixes mt19937_64's output, not std::shuffle's use of it).
template <typename T>
void SeededShuffle(std::vector<T>* v, uint64_t seed) {
  Random random(seed);
  for (size_t i = v->size(); i > 1; --i) std::swap((*v)[i - 1], (*v)[random.engine()() % i]);
}

// The lattice points of the disc of radius kOrbPatternRadius, row by row.
std::vector<cv::Point> DiscPoints() {
  std::vector<cv::Point> points;
  const int r = kOrbPatternRadius;
  for (int y = -r; y <= r; ++y) {
    for (int x = -r; x <= r; ++x) {
      if (x * x + y * y <= r * r) points.push_back({x, y});
    }
  }
  return points;
}

cv::Mat ReadGrey(const std::string& path) {
  const cv::Mat image = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (image.empty()) throw FileError(DescribeProblem(path, "", "cannot read the image"));
  return image;
}

// Detects keypoints and appends, per keypoint, the smoothed steered intensities at every disc
// point (one row of points.size() bytes), sampled exactly as orb.cc samples pattern points.
std::vector<cv::KeyPoint> SampleImage(const cv::Mat& grey, int features,
                                      const std::vector<cv::Point>& points,
                                      std::vector<uint8_t>* samples) {
  DetectorOptions options;
  options.num_features = features;
  const ImagePyramid pyramid(grey, options.pyramid);
  const std::vector<cv::KeyPoint> keypoints = KeypointDetector(options).Detect(pyramid);
  const int pad = kOrbPatternRadius + 1;
  cv::Mat padded, smoothed;
  int smoothed_level = -1;
  for (const cv::KeyPoint& kp : keypoints) {
    if (kp.octave != smoothed_level) {
      cv::copyMakeBorder(pyramid.level(kp.octave), padded, pad, pad, pad, pad,
                         cv::BORDER_REFLECT_101);
      cv::GaussianBlur(padded, smoothed, cv::Size(7, 7), 2.0, 2.0, cv::BORDER_REFLECT_101);
      smoothed_level = kp.octave;
    }
    const cv::Mat& level = pyramid.level(kp.octave);
    const float inv_scale = static_cast<float>(1.0 / pyramid.ScaleOfLevel(kp.octave));
    const int x = std::clamp(cvRound(kp.pt.x * inv_scale), 0, level.cols - 1);
    const int y = std::clamp(cvRound(kp.pt.y * inv_scale), 0, level.rows - 1);
    const float angle = kp.angle * static_cast<float>(CV_PI / 180.0);
    const float c = std::cos(angle), s = std::sin(angle);
    for (const cv::Point& p : points) {
      const float px = static_cast<float>(p.x), py = static_cast<float>(p.y);
      const int col = cvRound(px * c - py * s);
      const int row = cvRound(px * s + py * c);
      samples->push_back(smoothed.at<uint8_t>(y + pad + row, x + pad + col));
    }
  }
  return keypoints;
}

// Checks that the sampler reproduces OrbDescriptorComputer with the compiled table (so a learned
// table means on the runtime what it meant here). Returns the number of differing bits.
int64_t CheckAgainstRuntime(const cv::Mat& grey, int features,
                            const std::vector<cv::Point>& points) {
  std::vector<uint8_t> samples;
  const std::vector<cv::KeyPoint> keypoints = SampleImage(grey, features, points, &samples);
  DetectorOptions options;
  options.num_features = features;
  const ImagePyramid pyramid(grey, options.pyramid);
  const Descriptors d = OrbDescriptorComputer().Compute(pyramid, keypoints);
  auto index = [&](int x, int y) {
    return static_cast<int>(std::find(points.begin(), points.end(), cv::Point(x, y)) -
                            points.begin());
  };
  const size_t n = points.size();
  int64_t wrong = 0;
  for (int k = 0; k < kOrbPatternPairs; ++k) {
    const BriefPair& p = OrbPattern()[k];
    const int a = index(p.x1, p.y1), b = index(p.x2, p.y2);
    for (size_t i = 0; i < keypoints.size(); ++i) {
      const int bit = samples[i * n + a] < samples[i * n + b];
      wrong += bit != ((d.data.at<uint8_t>(static_cast<int>(i), k / 8) >> (k % 8)) & 1);
    }
  }
  return wrong;
}

struct Candidate {
  int a, b;     // indices into the disc points; the test is I(a) < I(b)
  double mean;  // fraction of keypoints where the test is 1
};

// Packed bits of one test over all keypoints (position-major samples: row p = point p).
std::vector<uint64_t> TestBits(const cv::Mat& by_point, const Candidate& c) {
  const int n = by_point.cols;
  std::vector<uint64_t> bits((n + 63) / 64, 0);
  const uint8_t* a = by_point.ptr<uint8_t>(c.a);
  const uint8_t* b = by_point.ptr<uint8_t>(c.b);
  for (int i = 0; i < n; ++i) bits[i / 64] |= static_cast<uint64_t>(a[i] < b[i]) << (i % 64);
  return bits;
}

double AbsCorrelation(const std::vector<uint64_t>& x, double mx, const std::vector<uint64_t>& y,
                      double my, int n) {
  int64_t both = 0;
  for (size_t w = 0; w < x.size(); ++w) both += __builtin_popcountll(x[w] & y[w]);
  const double cov = static_cast<double>(both) / n - mx * my;
  return std::abs(cov) / std::sqrt(mx * (1.0 - mx) * my * (1.0 - my));
}

struct Learned {
  std::vector<Candidate> tests;
  double threshold = 0.0;
  int64_t examined = 0;
};

// ORB's greedy search over candidates sorted by |mean - 0.5|.
Learned GreedySelect(const cv::Mat& by_point, const std::vector<Candidate>& sorted,
                     const Args& args) {
  const int n = by_point.cols;
  // Bits of the candidates examined so far (a prefix of `sorted`), reused after a restart.
  std::vector<std::vector<uint64_t>> cache;
  const size_t max_cache = (size_t{1} << 31) / (((n + 63) / 64) * 8);  // ~2 GiB
  for (double t = args.threshold; t <= 1.0 + 1e-9; t += args.threshold_step) {
    Learned result;
    result.threshold = t;
    std::vector<std::vector<uint64_t>> kept_bits;
    std::vector<uint64_t> scratch;
    for (size_t i = 0; i < sorted.size() && result.tests.size() < kOrbPatternPairs; ++i) {
      const Candidate& c = sorted[i];
      // Sorted by |mean - 0.5|: the rest is too skewed (constant tests come last).
      if (std::abs(c.mean - 0.5) > args.max_imbalance || c.mean <= 0.0 || c.mean >= 1.0) break;
      if (i == cache.size() && cache.size() < max_cache) cache.push_back(TestBits(by_point, c));
      if (i >= cache.size()) scratch = TestBits(by_point, c);
      const std::vector<uint64_t>& bits = i < cache.size() ? cache[i] : scratch;
      ++result.examined;
      bool ok = true;
      for (size_t k = 0; k < kept_bits.size() && ok; ++k) {
        ok = AbsCorrelation(bits, c.mean, kept_bits[k], result.tests[k].mean, n) < t;
      }
      if (!ok) continue;
      result.tests.push_back(c);
      kept_bits.push_back(bits);
    }
    std::cerr << "threshold " << t << ": " << result.tests.size() << " tests after examining "
              << result.examined << " candidates\n";
    if (result.tests.size() == kOrbPatternPairs) return result;
  }
  throw InvalidArgument("fewer than 256 tests even at threshold 1 (too few keypoints?)");
}

std::vector<std::string> TrainingImages(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path canonical = fs::weakly_canonical(dir, ec);
  if (canonical.string().rfind("/work/shared/data", 0) == 0) {
    throw InvalidArgument("--images " + dir + ": /work/shared/data is evaluation data");
  }
  if (!fs::is_directory(dir, ec)) {
    throw FileError(DescribeProblem(dir, "--images", "is not a directory"));
  }
  std::vector<std::string> paths;
  for (const auto& entry : fs::directory_iterator(dir)) {
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (ext != ".png" && ext != ".jpg" && ext != ".jpeg" && ext != ".ppm") continue;
    const std::string name = entry.path().filename().string();
    if (name.find("graf") != std::string::npos) {
      throw InvalidArgument("--images: " + entry.path().string() +
                            " looks like the graffiti evaluation pair; remove it");
    }
    paths.push_back(entry.path().string());
  }
  std::sort(paths.begin(), paths.end());
  if (paths.empty()) throw FileError(DescribeProblem(dir, "--images", "holds no images"));
  return paths;
}

// Samples every training image; returns the position-major samples (row p = disc point p,
// column i = keypoint i), after seeded subsampling to --max-keypoints.
cv::Mat CollectSamples(const Args& args, const std::vector<cv::Point>& points) {
  const std::vector<std::string> paths = TrainingImages(args.images);
  const size_t n_points = points.size();
  std::vector<uint8_t> samples;
  for (size_t i = 0; i < paths.size(); ++i) {
    const cv::Mat grey = ReadGrey(paths[i]);
    if (i == 0) {
      const int64_t wrong = CheckAgainstRuntime(grey, args.features, points);
      if (wrong != 0) {
        throw InvalidArgument("internal: the sampler disagrees with OrbDescriptorComputer on " +
                              std::to_string(wrong) + " bits of " + paths[i]);
      }
      std::cerr << "sampler reproduces OrbDescriptorComputer bit for bit on " << paths[i] << "\n";
    }
    const size_t before = samples.size() / n_points;
    SampleImage(grey, args.features, points, &samples);
    std::cerr << "[" << i + 1 << "/" << paths.size() << "] " << paths[i] << ": "
              << samples.size() / n_points - before << " keypoints\n";
  }
  const int total = static_cast<int>(samples.size() / n_points);
  if (total == 0) {  // the correlation pass divides by the keypoint count
    throw DatasetError(DescribeProblem(args.images, "--images",
                                       "no keypoints detected in its " +
                                           std::to_string(paths.size()) +
                                           " images (black or textureless?)"));
  }
  std::vector<int> chosen(total);
  for (int i = 0; i < total; ++i) chosen[i] = i;
  if (args.max_keypoints > 0 && total > args.max_keypoints) {
    SeededShuffle(&chosen, args.seed);
    chosen.resize(args.max_keypoints);
    std::sort(chosen.begin(), chosen.end());
  }
  std::cerr << "keypoints: " << total << " detected, " << chosen.size() << " used\n";
  cv::Mat by_point(static_cast<int>(n_points), static_cast<int>(chosen.size()), CV_8UC1);
  for (size_t p = 0; p < n_points; ++p) {
    uint8_t* row = by_point.ptr<uint8_t>(static_cast<int>(p));
    for (size_t i = 0; i < chosen.size(); ++i) row[i] = samples[chosen[i] * n_points + p];
  }
  return by_point;
}

// All unordered pairs of disc points at least --min-separation apart (Chebyshev), optionally
// subsampled, with their means; sorted by |mean - 0.5| (ties: enumeration order).
std::vector<Candidate> RankCandidates(const cv::Mat& by_point, const std::vector<cv::Point>& points,
                                      const Args& args) {
  std::vector<Candidate> candidates;
  for (int a = 0; a < static_cast<int>(points.size()); ++a) {
    for (int b = a + 1; b < static_cast<int>(points.size()); ++b) {
      const cv::Point d = points[a] - points[b];
      if (std::max(std::abs(d.x), std::abs(d.y)) < args.min_separation) continue;
      candidates.push_back({a, b, 0.0});
    }
  }
  std::cerr << "candidate tests: " << candidates.size();
  if (args.candidates > 0 && static_cast<int>(candidates.size()) > args.candidates) {
    SeededShuffle(&candidates, args.seed + 1);
    candidates.resize(args.candidates);
    std::sort(candidates.begin(), candidates.end(), [](const Candidate& x, const Candidate& y) {
      return std::make_pair(x.a, x.b) < std::make_pair(y.a, y.b);
    });
    std::cerr << ", " << candidates.size() << " kept by subsampling";
  }
  std::cerr << "\n";
  const int n = by_point.cols;
  for (size_t k = 0; k < candidates.size(); ++k) {
    Candidate& c = candidates[k];
    const uint8_t* a = by_point.ptr<uint8_t>(c.a);
    const uint8_t* b = by_point.ptr<uint8_t>(c.b);
    int ones = 0;
    for (int i = 0; i < n; ++i) ones += a[i] < b[i];
    c.mean = static_cast<double>(ones) / n;
    if (k % 50000 == 0) std::cerr << "  means: " << k << " / " << candidates.size() << "\n";
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& x, const Candidate& y) {
                     return std::abs(x.mean - 0.5) < std::abs(y.mean - 0.5);
                   });
  const size_t eligible = std::count_if(candidates.begin(), candidates.end(), [&](auto& c) {
    return std::abs(c.mean - 0.5) <= args.max_imbalance;
  });
  std::cerr << "eligible (|mean - 0.5| <= " << args.max_imbalance << "): " << eligible << "\n";
  return candidates;
}

void WriteTable(const Args& args, const std::vector<cv::Point>& points, const Learned& learned,
                int num_keypoints) {
  std::ostringstream s;
  s << "// Learned by dfslam_learn_orb_pattern --images " << args.images << " --features "
    << args.features << " --max-keypoints " << args.max_keypoints << " --seed " << args.seed
    << " --min-separation " << args.min_separation << " --candidates " << args.candidates
    << " --max-imbalance " << args.max_imbalance
    << " --threshold " << args.threshold << " --threshold-step " << args.threshold_step << "\n"
    << "// keypoints used: " << num_keypoints << "; final correlation threshold "
    << learned.threshold << "; candidates examined " << learned.examined << "\n";
  double worst = 0.0;
  for (size_t k = 0; k < learned.tests.size(); ++k) {
    const Candidate& c = learned.tests[k];
    worst = std::max(worst, std::abs(c.mean - 0.5));
    s << (k % 5 == 0 ? (k == 0 ? "    " : "\n    ") : " ") << "{" << points[c.a].x << ", "
      << points[c.a].y << ", " << points[c.b].x << ", " << points[c.b].y << "},";
  }
  s << "\n";
  WriteFileAtomically(args.out, s.str());
  std::cerr << "wrote " << args.out << ": 256 tests, max |mean - 0.5| = " << worst
            << ", threshold " << learned.threshold << "\n";
}

// ---- evaluation -----------------------------------------------------------------------------

struct Quality {
  int descriptors = 0;
  int median_unrelated = 0;
  int unbalanced = 0;
};

Quality Measure(const cv::Mat& d, const std::vector<cv::KeyPoint>& keypoints) {
  Quality q;
  q.descriptors = d.rows;
  std::vector<int> distances;
  for (int i = 0; i < d.rows; ++i) {
    for (int j = i + 1; j < d.rows; ++j) {
      if (cv::norm(keypoints[i].pt - keypoints[j].pt) <= 32.0) continue;
      distances.push_back(HammingDistance256(d.ptr<uint8_t>(i), d.ptr<uint8_t>(j)));
    }
  }
  if (!distances.empty()) {
    std::nth_element(distances.begin(), distances.begin() + distances.size() / 2,
                     distances.end());
    q.median_unrelated = distances[distances.size() / 2];
  }
  for (int bit = 0; bit < 256; ++bit) {
    int ones = 0;
    for (int i = 0; i < d.rows; ++i) ones += (d.at<uint8_t>(i, bit / 8) >> (bit % 8)) & 1;
    const double f = d.rows > 0 ? static_cast<double>(ones) / d.rows : 0.5;
    q.unbalanced += f < 0.2 || f > 0.8;
  }
  return q;
}

void Evaluate(const Args& args) {
  std::cout << "| image | keypoints | dfslam median unrelated | dfslam unbalanced bits "
               "| OpenCV ORB descriptors | OpenCV median unrelated | OpenCV unbalanced bits |\n"
               "|---|---:|---:|---:|---:|---:|---:|\n";
  for (const std::string& path : args.eval) {
    const cv::Mat grey = ReadGrey(path);
    DetectorOptions options;
    options.num_features = args.features;
    const ImagePyramid pyramid(grey, options.pyramid);
    const std::vector<cv::KeyPoint> keypoints = KeypointDetector(options).Detect(pyramid);
    const Descriptors ours = OrbDescriptorComputer().Compute(pyramid, keypoints);
    const Quality q = Measure(ours.data, keypoints);
    // OpenCV's ORB on the same keypoints (same pyramid scale and level count; it drops
    // keypoints too close to the border of their level).
    cv::Ptr<cv::ORB> orb = cv::ORB::create(args.features, static_cast<float>(
                                                              options.pyramid.scale_factor),
                                           options.pyramid.num_levels);
    std::vector<cv::KeyPoint> cv_keypoints = keypoints;
    cv::Mat cv_descriptors;
    orb->compute(grey, cv_keypoints, cv_descriptors);
    const Quality o = Measure(cv_descriptors, cv_keypoints);
    std::cout << "| " << std::filesystem::path(path).filename().string() << " | "
              << keypoints.size() << " | " << q.median_unrelated << " | " << q.unbalanced
              << " | " << o.descriptors << " | " << o.median_unrelated << " | " << o.unbalanced
              << " |\n";
  }
}

// dfslam ORB (compiled table) and OpenCV's ORB on the same dfslam keypoints of one image.
std::pair<descbench::DescribedImage, descbench::DescribedImage> DescribeBoth(const cv::Mat& grey,
                                                                             int features) {
  DetectorOptions options;
  options.num_features = features;
  const ImagePyramid pyramid(grey, options.pyramid);
  descbench::DescribedImage ours, theirs;
  ours.keypoints = KeypointDetector(options).Detect(pyramid);
  ours.descriptors = OrbDescriptorComputer().Compute(pyramid, ours.keypoints).data;
  ours.norm = cv::NORM_HAMMING;
  theirs.keypoints = ours.keypoints;
  theirs.norm = cv::NORM_HAMMING;
  cv::ORB::create(features, static_cast<float>(options.pyramid.scale_factor),
                  options.pyramid.num_levels)
      ->compute(grey, theirs.keypoints, theirs.descriptors);
  return {ours, theirs};
}

void Match(const Args& args) {
  std::vector<descbench::ImagePair> pairs;
  for (const std::string& dir : args.match_hpatches) {
    for (descbench::ImagePair& p : descbench::LoadHPatches(dir)) pairs.push_back(std::move(p));
  }
  if (!args.match_graf.empty()) pairs.push_back(descbench::LoadGrafPair(args.match_graf));
  std::vector<descbench::PairMetrics> ours, theirs;
  for (const descbench::ImagePair& pair : pairs) {
    const auto one = DescribeBoth(pair.gray1, args.features);
    const auto two = DescribeBoth(pair.gray2, args.features);
    ours.push_back(descbench::Evaluate(pair, one.first, two.first));
    theirs.push_back(descbench::Evaluate(pair, one.second, two.second));
    std::cerr << pair.name << ": correct " << ours.back().correct << " (dfslam) / "
              << theirs.back().correct << " (OpenCV pattern)\n";
  }
  std::cout << "| ORB pattern | pairs | keypoints | matches | correct | precision | matching score "
               "| H ok | median corner err [px] |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const auto& [label, metrics] : {std::make_pair("dfslam (compiled)", &ours),
                                       std::make_pair("OpenCV ORB, same keypoints", &theirs)}) {
    const descbench::Summary s = descbench::Summarise(*metrics);
    std::cout << std::fixed << "| " << label << " | " << s.pairs << " | " << std::setprecision(0)
              << s.keypoints << " | " << std::setprecision(1) << s.matches << " | " << s.correct
              << " | " << std::setprecision(3) << s.precision << " | " << s.matching_score << " | "
              << std::setprecision(0) << 100.0 * s.homography_rate << "% | "
              << std::setprecision(2) << s.median_corner_error << " |\n";
  }
}

int Main(int argc, char** argv) {
  if (tools::HelpRequested(argc, argv)) {
    std::cout << kUsage;
    return 0;
  }
  const Args args = ParseArgs(argc, argv);
  if (!args.eval.empty() || !args.match_hpatches.empty() || !args.match_graf.empty()) {
    if (!args.eval.empty()) Evaluate(args);
    if (!args.match_hpatches.empty() || !args.match_graf.empty()) Match(args);
    return 0;
  }
  const std::vector<cv::Point> points = DiscPoints();
  const cv::Mat by_point = CollectSamples(args, points);
  const std::vector<Candidate> ranked = RankCandidates(by_point, points, args);
  const Learned learned = GreedySelect(by_point, ranked, args);
  WriteTable(args, points, learned, by_point.cols);
  return 0;
}

}  // namespace
}  // namespace dfslam

int main(int argc, char** argv) {
  dfslam::InitLogging(argv[0]);
  try {
    return dfslam::Main(argc, argv);
  } catch (const dfslam::Error& e) {
    std::cerr << "dfslam_learn_orb_pattern: " << e.what() << "\n";
  } catch (const cv::Exception& e) {
    std::cerr << "dfslam_learn_orb_pattern: OpenCV: " << e.what() << "\n";
  }
  return 1;
}
