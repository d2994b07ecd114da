// dfslam_train_vocabulary: trains a bag-of-words vocabulary (.dfvoc) from photographs and/or
// dataset sequences with the runtime feature extractor, or measures how well a vocabulary
// recognises revisited places on a sequence with ground truth. A thin main() over
// Vocabulary::Train / Vocabulary::Load; see --help and docs/vocabulary.md.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <thread>
#include <vector>

#include "dfslam/feature/extractor.h"
#include "dfslam/feature/onnx_descriptor.h"
#include "dfslam/io/datasets.h"
#include "dfslam/io/parse_number.h"
#include "dfslam/io/settings.h"
#include "dfslam/io/trajectory_io.h"
#include "dfslam/system/settings_options.h"
#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/random.h"
#include "dfslam/util/timer.h"
#include "dfslam/util/types.h"
#include "dfslam/vocabulary/vocabulary.h"

namespace {

using namespace dfslam;  // NOLINT: a tool's main file

constexpr const char* kUsage = R"(dfslam_train_vocabulary: bag-of-words vocabularies for dfslam.

usage:
  dfslam_train_vocabulary --output FILE [inputs] [options]     train a vocabulary
  dfslam_train_vocabulary --evaluate FILE [--evaluate FILE2 ...] (--tum DIR | --euroc DIR)
                        [options]                               measure place recognition

inputs (any number, mixed; at least one):
  --images DIR          folder of photographs (png jpg jpeg ppm pgm bmp tif tiff webp),
                        searched recursively, sorted by path; repeatable
  --tum DIR             TUM RGB-D layout sequence (DIR/rgb.txt); repeatable
  --euroc DIR           EuRoC layout sequence (DIR/mav0/cam0 or DIR = mav0); repeatable
  --frame-step N        use every N-th frame of each sequence (default 5)
  --photo-views N       also use N random views of each photograph: a crop of at most
                        640 x 480 at a random scale (0.35..1, log-uniform) and in-plane
                        rotation (+-25 degrees), drawn from --seed (default 0)
  --max-images N        use a seeded random subset of at most N images (default 0: all)

feature extraction (the runtime extractor, so words match what the SLAM sees):
  --descriptor orb|tfeat|onnx   descriptor type (default orb)
  --model FILE          TFeat ONNX model (required for --descriptor tfeat)
  --settings FILE       a settings file (docs/settings.md) that describes the descriptor and
                        the detector: Descriptor.* and ORBextractor.* of FILE are used, and
                        --model, --features, --levels, --scale-factor are ignored. Required
                        for --descriptor onnx (its patch, input and output keys); its
                        Descriptor.type must equal --descriptor. The vocabulary records the
                        hash of the model file (docs/vocabulary.md), and a run or evaluation
                        with another model refuses it
  --features N          features per image (default 1000)
  --levels N            pyramid levels (default 8)     --scale-factor F (default 1.2)

tree (docs/vocabulary.md):
  --branching K         children per node, 2..255 (default 10)
  --depth L             levels, 1..10 (default 5); at most K^L words
  --max-iterations N    k-means iterations per node (default 25)
  --max-descriptors N   cluster a seeded uniform sample of at most N descriptors; the IDF
                        weights always use every descriptor (default 2000000; 0: all)
  --seed S              seed of k-means++, the sample and the photo views (default 1)
  --shape K,L,FILE      also train a tree with branching K and depth L on the same
                        descriptors (extracted once) and write it to FILE; repeatable. Each
                        tree is exactly the one a separate run with --branching K --depth L
                        would give (used to compare shapes)
  --threads N           worker threads (default 0: all cores); the tree does not depend on it

output:
  --output FILE         the .dfvoc file to write (atomically)
  --overwrite           replace FILE if it exists (default: refuse)

evaluation (--evaluate FILE, repeatable: the features are extracted once and every
vocabulary is measured on them; all must be of --descriptor's type): frames every --frame-step of the one sequence given; every
--keyframe-step-th of them is a keyframe. For each frame that has a keyframe within --radius
metres and --max-angle degrees of viewing direction, among keyframes more than
--exclude-seconds away in time (a revisit), the keyframes are ranked by L1 score; top-1 is
correct when the best one is such a revisit keyframe (top-5: one of the best five). The score
AUC is over every (frame, keyframe) pair more than --exclude-seconds apart: the chance that a
revisit pair scores above a non-revisit pair. Needs the sequence's ground truth (TUM
groundtruth.txt; EuRoC state_groundtruth_estimate0/data.csv with cam0's T_BS).
  --keyframe-step N     (default 5)     --radius M (default 0.5)     --max-angle DEG (default 30)
  --exclude-seconds S   (default 5)
  --descriptor-cache FILE  evaluation only: read the sequence's descriptors from FILE if it
                        exists (it must hold as many frames, of --descriptor's type), else
                        extract them and write FILE, so that later evaluations of other
                        vocabularies skip the extraction. FILE does not record the extraction
                        options: use one file per sequence, descriptor and option set

other:
  --quiet               no progress bar
  -h, --help            this text

Errors (missing files, bad options, unreadable images) print one line and exit with status 1.
)";

struct Args {
  std::vector<std::string> image_dirs, tum_dirs, euroc_dirs;
  int frame_step = 5;
  int photo_views = 0;
  size_t max_images = 0;
  std::string descriptor = "orb";
  std::string model;
  std::string settings;  // --settings: the descriptor and detector of a settings file
  int features = 1000;
  int levels = 8;
  double scale_factor = 1.2;
  VocabularyTrainingOptions tree;
  std::string output;
  // Further (branching, depth, output) trees trained on the same descriptors (--shape).
  struct Shape {
    int branching = 0, depth = 0;
    std::string output;
  };
  std::vector<Shape> shapes;
  bool overwrite = false;
  std::vector<std::string> evaluate;  // vocabularies to measure
  int keyframe_step = 5;
  double radius = 0.5;
  double max_angle = 30.0;
  double exclude_seconds = 5.0;
  std::string descriptor_cache;  // --descriptor-cache
  bool quiet = false;
};

[[noreturn]] void UsageError(const std::string& message) {
  throw SettingsError("command line: " + message + " (see --help)");
}

// An option stored in a 64-bit count or seed (size_t, uint64_t).
long long ParseInteger(const std::string& flag, const std::string& text, long long min) {
  int64_t value = 0;
  if (!dfslam::ParseInt64(text, &value) || value < min) {
    UsageError(flag + " needs an integer >= " + std::to_string(min) + ", got '" + text + "'");
  }
  return value;
}

// An option stored in an int: refuses values above INT_MAX instead of wrapping them.
int ParseIntOption(const std::string& flag, const std::string& text, int min) {
  int value = 0;
  if (!dfslam::ParseInt(text, &value) || value < min) {
    UsageError(flag + " needs an integer from " + std::to_string(min) + " to " +
               std::to_string(std::numeric_limits<int>::max()) + ", got '" + text + "'");
  }
  return value;
}

double ParseNumber(const std::string& flag, const std::string& text, double min) {
  double value = 0;
  if (!dfslam::ParseDouble(text, &value) || !(value >= min)) {
    UsageError(flag + " needs a number >= " + std::to_string(min) + ", got '" + text + "'");
  }
  return value;
}

// "K,L,FILE" of --shape.
Args::Shape ParseShape(const std::string& text) {
  const size_t c1 = text.find(','), c2 = c1 == std::string::npos ? c1 : text.find(',', c1 + 1);
  if (c2 == std::string::npos || c2 + 1 >= text.size()) {
    UsageError("--shape needs K,L,FILE, got '" + text + "'");
  }
  Args::Shape shape;
  shape.branching = ParseIntOption("--shape", text.substr(0, c1), 2);
  shape.depth = ParseIntOption("--shape", text.substr(c1 + 1, c2 - c1 - 1), 1);
  shape.output = text.substr(c2 + 1);
  return shape;
}

// Returns false for --help.
bool ParseArgs(int argc, char** argv, Args* a) {
  a->tree.max_cluster_descriptors = 2000000;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "-h" || flag == "--help") return false;
    if (flag == "--overwrite") {
      a->overwrite = true;
      continue;
    }
    if (flag == "--quiet") {
      a->quiet = true;
      continue;
    }
    if (i + 1 >= argc) UsageError(flag + " needs a value or is unknown");
    const std::string v = argv[++i];
    if (flag == "--images")
      a->image_dirs.push_back(v);
    else if (flag == "--tum")
      a->tum_dirs.push_back(v);
    else if (flag == "--euroc")
      a->euroc_dirs.push_back(v);
    else if (flag == "--frame-step")
      a->frame_step = ParseIntOption(flag, v, 1);
    else if (flag == "--photo-views")
      a->photo_views = ParseIntOption(flag, v, 0);
    else if (flag == "--max-images")
      a->max_images = ParseInteger(flag, v, 0);
    else if (flag == "--descriptor")
      a->descriptor = v;
    else if (flag == "--model")
      a->model = v;
    else if (flag == "--settings")
      a->settings = v;
    else if (flag == "--features")
      a->features = ParseIntOption(flag, v, 1);
    else if (flag == "--levels")
      a->levels = ParseIntOption(flag, v, 1);
    else if (flag == "--scale-factor")
      a->scale_factor = ParseNumber(flag, v, 1.0);
    else if (flag == "--branching")
      a->tree.branching = ParseIntOption(flag, v, 0);
    else if (flag == "--depth")
      a->tree.depth = ParseIntOption(flag, v, 0);
    else if (flag == "--max-iterations")
      a->tree.max_iterations = ParseIntOption(flag, v, 1);
    else if (flag == "--max-descriptors")
      a->tree.max_cluster_descriptors = ParseInteger(flag, v, 0);
    else if (flag == "--seed")
      a->tree.seed = static_cast<uint64_t>(ParseInteger(flag, v, 0));
    else if (flag == "--threads")
      a->tree.num_threads = ParseIntOption(flag, v, 0);
    else if (flag == "--output")
      a->output = v;
    else if (flag == "--shape")
      a->shapes.push_back(ParseShape(v));
    else if (flag == "--evaluate")
      a->evaluate.push_back(v);
    else if (flag == "--keyframe-step")
      a->keyframe_step = ParseIntOption(flag, v, 1);
    else if (flag == "--radius")
      a->radius = ParseNumber(flag, v, 0.0);
    else if (flag == "--max-angle")
      a->max_angle = ParseNumber(flag, v, 0.0);
    else if (flag == "--exclude-seconds")
      a->exclude_seconds = ParseNumber(flag, v, 0.0);
    else if (flag == "--descriptor-cache")
      a->descriptor_cache = v;
    else
      UsageError("unknown option '" + flag + "'");
  }
  if (a->output.empty() == a->evaluate.empty()) {
    UsageError("give either --output FILE (train) or --evaluate FILE (one or more), not both");
  }
  const size_t inputs = a->image_dirs.size() + a->tum_dirs.size() + a->euroc_dirs.size();
  if (inputs == 0) UsageError("no input: give --images, --tum or --euroc");
  if (!a->evaluate.empty() && (inputs != 1 || !a->image_dirs.empty())) {
    UsageError("--evaluate needs exactly one --tum or --euroc sequence");
  }
  std::string why;
  if (a->output.size() && !a->tree.Check(&why)) UsageError(why);
  for (const Args::Shape& shape : a->shapes) {
    VocabularyTrainingOptions tree = a->tree;
    tree.branching = shape.branching;
    tree.depth = shape.depth;
    if (!tree.Check(&why)) UsageError("--shape " + shape.output + ": " + why);
  }
  if (!a->shapes.empty() && a->output.empty()) UsageError("--shape needs --output (training)");
  return true;
}

// One image to extract features from.
struct ImageTask {
  std::string path;                       // photograph (when reader is null)
  const DatasetReader* reader = nullptr;  // or frame `frame` of a sequence
  size_t frame = 0;
  int view = 0;  // 0: the image as is; > 0: a random view of a photograph
  double timestamp = 0.0;
};

bool IsImageFile(const std::filesystem::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  for (const char* known :
       {".png", ".jpg", ".jpeg", ".ppm", ".pgm", ".bmp", ".tif", ".tiff", ".webp"}) {
    if (ext == known) return true;
  }
  return false;
}

std::vector<std::string> ListImages(const std::string& dir) {
  RequireDirectory(dir, "image folder");
  std::vector<std::string> files;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(dir)) {
    if (entry.is_regular_file() && IsImageFile(entry.path()))
      files.push_back(entry.path().string());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) throw FileError(DescribeProblem(dir, "", "no images found"));
  return files;
}

// A random view of a photograph: downscale, rotate about a random centre, crop <= 640 x 480.
cv::Mat RandomView(const cv::Mat& gray, uint64_t seed) {
  Random random(seed);
  const double scale = std::exp(random.Uniform(std::log(0.35), 0.0));
  cv::Mat scaled;
  cv::resize(gray, scaled, cv::Size(), scale, scale, cv::INTER_AREA);
  const int w = std::min(640, scaled.cols), h = std::min(480, scaled.rows);
  const double angle = random.Uniform(-25.0, 25.0);
  const cv::Point2f centre(static_cast<float>(random.Uniform(w / 2.0, scaled.cols - w / 2.0)),
                           static_cast<float>(random.Uniform(h / 2.0, scaled.rows - h / 2.0)));
  cv::Mat m = cv::getRotationMatrix2D(centre, angle, 1.0);
  m.at<double>(0, 2) += w / 2.0 - centre.x;
  m.at<double>(1, 2) += h / 2.0 - centre.y;
  cv::Mat view;
  cv::warpAffine(scaled, view, m, cv::Size(w, h), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  return view;
}

// Stable across machines and folders: FNV-1a of the file name (not the path).
uint64_t NameHash(const std::string& path) {
  uint64_t h = 0xCBF29CE484222325ull;
  for (unsigned char c : std::filesystem::path(path).filename().string()) {
    h = (h ^ c) * 0x100000001B3ull;
  }
  return h;
}

cv::Mat LoadGray(const ImageTask& task, uint64_t seed) {
  cv::Mat image;
  if (task.reader != nullptr) {
    image = task.reader->Read(task.frame).image;
  } else {
    image = cv::imread(task.path, cv::IMREAD_GRAYSCALE);
    if (image.empty()) throw FileError(DescribeProblem(task.path, "", "cannot read image"));
  }
  if (image.channels() == 3) cv::cvtColor(image, image, cv::COLOR_BGR2GRAY);
  if (image.channels() == 4) cv::cvtColor(image, image, cv::COLOR_BGRA2GRAY);
  if (image.depth() != CV_8U) image.convertTo(image, CV_8U);
  if (task.view > 0) image = RandomView(image, seed * 1000003u + NameHash(task.path) + task.view);
  return image;
}

// Draws a progress bar on stderr when the percentage changes.
class ProgressBar {
 public:
  explicit ProgressBar(bool quiet) : quiet_(quiet) {}
  ~ProgressBar() { Finish(); }
  void Update(double fraction, const std::string& stage) {
    if (quiet_) return;
    std::lock_guard<std::mutex> lock(mutex_);
    const int percent = static_cast<int>(std::floor(100.0 * std::clamp(fraction, 0.0, 1.0)));
    if (percent == last_percent_ && stage == last_stage_) return;
    last_percent_ = percent;
    last_stage_ = stage;
    const int filled = percent * 30 / 100;
    std::fprintf(stderr, "\r[%s%s] %3d%% %-28s", std::string(filled, '#').c_str(),
                 std::string(30 - filled, '.').c_str(), percent, stage.c_str());
    std::fflush(stderr);
    active_ = true;
  }
  void Finish() {
    if (active_) std::fprintf(stderr, "\n");
    active_ = false;
    last_percent_ = -1;
  }

 private:
  bool quiet_;
  bool active_ = false;
  int last_percent_ = -1;
  std::string last_stage_;
  std::mutex mutex_;
};

// The descriptor model file of the options ("" for ORB): the settings' Descriptor.model with
// --settings, else --model.
std::string ModelPathOf(const Args& a) {
  const auto type = ParseDescriptorType(a.descriptor);
  if (!type || IsBinaryDescriptor(*type)) return "";
  if (!a.settings.empty()) return LoadSettings(a.settings).descriptor_model;
  return a.model;
}

FeatureExtractorOptions ExtractorOptions(const Args& a, int threads) {
  const auto type = ParseDescriptorType(a.descriptor);
  if (!type) UsageError("--descriptor must be orb, tfeat or onnx, got '" + a.descriptor + "'");
  if (!a.settings.empty()) {
    const Settings settings = LoadSettings(a.settings);
    if (settings.descriptor != *type) {
      UsageError("--descriptor " + a.descriptor + " but " + a.settings + " has Descriptor.type " +
                 DescriptorTypeName(settings.descriptor));
    }
    FeatureExtractorOptions options = ExtractorOptionsFromSettings(settings);
    options.tfeat.num_threads = threads;
    options.onnx.num_threads = threads;
    return options;
  }
  if (*type == DescriptorType::kOnnx) {
    UsageError("--descriptor onnx needs --settings FILE (the model's Descriptor.* keys)");
  }
  FeatureExtractorOptions options;
  options.descriptor = *type;
  options.detector.num_features = a.features;
  options.detector.pyramid.num_levels = a.levels;
  options.detector.pyramid.scale_factor = a.scale_factor;
  if (*type == DescriptorType::kTFeat) {
    if (a.model.empty()) UsageError("--descriptor tfeat needs --model FILE");
    RequireFile(a.model, "TFeat model");
    options.tfeat.model_path = a.model;
    options.tfeat.num_threads = threads;
  }
  return options;
}

// Extracts the descriptors of every task (order kept). ORB runs one extractor per thread; TFeat
// one extractor whose network uses all threads.
std::vector<Descriptors> ExtractAll(const std::vector<ImageTask>& tasks, const Args& a,
                                    ProgressBar* bar) {
  const int threads = a.tree.num_threads > 0
                          ? a.tree.num_threads
                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const FeatureExtractorOptions options = ExtractorOptions(a, threads);
  const int workers = IsBinaryDescriptor(options.descriptor) ? threads : 1;
  std::vector<Descriptors> result(tasks.size());
  std::atomic<size_t> next{0}, done{0};
  std::mutex error_mutex;
  std::exception_ptr error;
  auto work = [&]() {
    try {
      auto extractor = FeatureExtractor::Create(options);
      for (size_t i = next++; i < tasks.size(); i = next++) {
        result[i] = extractor->Extract(LoadGray(tasks[i], a.tree.seed)).descriptors;
        bar->Update(static_cast<double>(++done) / tasks.size(), "extracting features");
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
      next = tasks.size();
    }
  };
  std::vector<std::thread> pool;
  for (int w = 1; w < workers; ++w) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  bar->Finish();
  if (error) std::rethrow_exception(error);
  return result;
}

std::unique_ptr<DatasetReader> OpenSequence(const std::string& dir, bool tum) {
  if (tum) return std::make_unique<TumReader>(TumReader::Monocular(dir));
  return std::make_unique<EurocReader>(dir, /*stereo=*/false);
}

void AddSequenceTasks(const DatasetReader& reader, int step, std::vector<ImageTask>* tasks) {
  for (size_t i = 0; i < reader.size(); i += step) {
    ImageTask t;
    t.reader = &reader;
    t.frame = i;
    t.timestamp = reader.timestamp(i);
    tasks->push_back(t);
  }
}

// Trains one tree on the extracted descriptors, writes it and prints its statistics.
void TrainOne(const Args& a, const VocabularyTrainingOptions& tree, const std::string& output,
              const std::vector<Descriptors>& images, size_t total, ProgressBar* bar) {
  std::error_code ec;
  if (!a.overwrite && std::filesystem::exists(output, ec)) {
    throw FileError(DescribeProblem(output, "", "already exists (pass --overwrite to replace it)"));
  }
  Timer timer;
  const DescriptorType type = *ParseDescriptorType(a.descriptor);
  const auto vocabulary = Vocabulary::Train(
      type, images, tree, [bar](double f, const std::string& stage) { bar->Update(f, stage); });
  bar->Finish();
  std::printf("trained k=%d L=%d in %.1f s (clustered %zu descriptors)\n", tree.branching,
              tree.depth, timer.ElapsedSeconds(),
              tree.max_cluster_descriptors ? std::min(total, tree.max_cluster_descriptors) : total);
  vocabulary->Save(output, a.overwrite);
  timer.Restart();
  const auto loaded = Vocabulary::Load(output, type);
  const double load_s = timer.ElapsedSeconds();
  const VocabularyUsage u = vocabulary->MeasureUsage(images);
  std::printf("wrote %s: %zu bytes, %zu nodes; reloaded in %.1f ms\n", output.c_str(),
              static_cast<size_t>(std::filesystem::file_size(output)), loaded->num_nodes(),
              load_s * 1e3);
  std::printf("words: %zu (of at most %.0f), used by the training images: %zu\n", u.words,
              std::pow(tree.branching, tree.depth), u.words_used);
  std::printf("leaf depth: min %d, mean %.2f, max %d\n", u.min_leaf_depth, u.mean_leaf_depth,
              u.max_leaf_depth);
  std::printf(
      "balance (word-histogram entropy / log(words)): %.3f; largest word: %zu "
      "descriptors (mean %.1f)\n",
      u.balance, u.max_word_count, u.words ? double(u.descriptors) / u.words : 0.0);
  std::printf("distinct words per image: %.1f\n", u.mean_words_per_image);
  std::fflush(stdout);
}

int Train(const Args& a) {
  std::error_code ec;
  std::vector<std::string> outputs = {a.output};
  for (const Args::Shape& shape : a.shapes) outputs.push_back(shape.output);
  for (size_t i = 0; i < outputs.size(); ++i) {  // refuse before the long extraction
    const std::string& output = outputs[i];
    if (!a.overwrite && std::filesystem::exists(output, ec)) {
      throw FileError(
          DescribeProblem(output, "", "already exists (pass --overwrite to replace it)"));
    }
    if (std::filesystem::is_directory(output, ec)) {
      throw FileError(DescribeProblem(output, "", "is a folder; name a .dfvoc file"));
    }
    const std::filesystem::path parent = std::filesystem::path(output).parent_path();
    if (!parent.empty() && !std::filesystem::is_directory(parent, ec)) {
      throw FileError(DescribeProblem(output, "",
                                      "its folder '" + parent.string() + "' does not exist"));
    }
    for (size_t j = 0; j < i; ++j) {
      if (std::filesystem::weakly_canonical(std::filesystem::absolute(outputs[j]), ec) ==
          std::filesystem::weakly_canonical(std::filesystem::absolute(output), ec)) {
        throw FileError(DescribeProblem(output, "", "named twice (--output / --shape)"));
      }
    }
  }
  std::vector<ImageTask> tasks;
  size_t photos = 0;
  for (const std::string& dir : a.image_dirs) {
    for (const std::string& path : ListImages(dir)) {
      for (int view = 0; view <= a.photo_views; ++view)
        tasks.push_back({path, nullptr, 0, view, 0.0});
      ++photos;
    }
  }
  std::vector<std::unique_ptr<DatasetReader>> readers;
  for (const std::string& dir : a.tum_dirs) readers.push_back(OpenSequence(dir, true));
  for (const std::string& dir : a.euroc_dirs) readers.push_back(OpenSequence(dir, false));
  for (const auto& reader : readers) AddSequenceTasks(*reader, a.frame_step, &tasks);
  if (a.max_images > 0 && tasks.size() > a.max_images) {
    Random random(a.tree.seed ^ 0x1A2B3C4Dull);
    std::shuffle(tasks.begin(), tasks.end(), random.engine());
    tasks.resize(a.max_images);
  }
  std::printf("images: %zu (%zu photographs x %d views, %zu sequences every %d frames)\n",
              tasks.size(), photos, a.photo_views + 1, readers.size(), a.frame_step);
  ProgressBar bar(a.quiet);
  Timer timer;
  const std::vector<Descriptors> images = ExtractAll(tasks, a, &bar);
  size_t total = 0;
  for (const Descriptors& d : images) total += d.size();
  std::printf("descriptors: %zu (%.0f per image) in %.1f s\n", total,
              images.empty() ? 0.0 : double(total) / images.size(), timer.ElapsedSeconds());
  if (total == 0) {
    throw DatasetError(DescribeProblem(a.output, "", "the " + std::to_string(tasks.size()) +
                                                         " input images gave no features "
                                                         "(black or textureless images?)"));
  }
  std::vector<Args::Shape> shapes = {{a.tree.branching, a.tree.depth, a.output}};
  shapes.insert(shapes.end(), a.shapes.begin(), a.shapes.end());
  // The vocabulary remembers the model that made its descriptors (float types).
  const std::string model = ModelPathOf(a);
  const uint64_t model_hash = model.empty() ? 0 : ModelFileHash(model);
  const int model_dims = model.empty() ? 0
                         : a.settings.empty() || images.front().type != DescriptorType::kOnnx
                             ? kTFeatDescriptorDims
                             : LoadSettings(a.settings).onnx.output_dims;
  if (!model.empty()) {
    std::printf("model: %s (hash %s, %d outputs)\n", model.c_str(), HashText(model_hash).c_str(),
                model_dims);
  }
  for (const Args::Shape& shape : shapes) {
    VocabularyTrainingOptions tree = a.tree;
    tree.model_hash = model_hash;
    tree.model_dims = model_dims;
    tree.branching = shape.branching;
    tree.depth = shape.depth;
    TrainOne(a, tree, shape.output, images, total, &bar);
  }
  return 0;
}

// Pose of each task by the nearest ground-truth time (within 20 ms); false when none.
std::vector<bool> LookUpPoses(const std::vector<ImageTask>& tasks, const Trajectory& truth,
                              std::vector<Rigid3d>* world_from_cam) {
  std::vector<bool> found(tasks.size(), false);
  world_from_cam->resize(tasks.size());
  for (size_t i = 0; i < tasks.size(); ++i) {
    const auto it = std::lower_bound(truth.begin(), truth.end(), tasks[i].timestamp,
                                     [](const TimedPose& p, double t) { return p.timestamp < t; });
    const TimedPose* best = nullptr;
    if (it != truth.end()) best = &*it;
    if (it != truth.begin() &&
        (best == nullptr || std::abs((it - 1)->timestamp - tasks[i].timestamp) <
                                std::abs(best->timestamp - tasks[i].timestamp))) {
      best = &*(it - 1);
    }
    if (best != nullptr && std::abs(best->timestamp - tasks[i].timestamp) < 0.02) {
      found[i] = true;
      (*world_from_cam)[i] = best->world_from_cam;
    }
  }
  return found;
}

// Probability that a random revisit pair scores above a random other pair (ties count half):
// the area under the ROC curve of the score as a revisit detector.
double ScoreAuc(std::vector<std::pair<double, bool>> pairs) {
  std::sort(pairs.begin(), pairs.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  double rank_sum = 0.0;  // ranks (1-based, ties averaged) of the revisit pairs
  size_t positives = 0;
  for (size_t i = 0; i < pairs.size();) {
    size_t j = i;
    while (j < pairs.size() && pairs[j].first == pairs[i].first) ++j;
    const double rank = 0.5 * (i + 1 + j);
    for (size_t t = i; t < j; ++t) {
      if (pairs[t].second) {
        rank_sum += rank;
        ++positives;
      }
    }
    i = j;
  }
  const size_t negatives = pairs.size() - positives;
  if (positives == 0 || negatives == 0) return 0.0;
  return (rank_sum - 0.5 * positives * (positives + 1.0)) / (double(positives) * negatives);
}

Trajectory ReadGroundTruth(const DatasetReader& reader, bool tum) {
  if (tum) {
    const auto& r = static_cast<const TumReader&>(reader);
    return ReadTrajectory(r.groundtruth_path(), TrajectoryFormat::kTum);
  }
  const auto& r = static_cast<const EurocReader&>(reader);
  Trajectory truth = ReadTrajectory(r.groundtruth_path(), TrajectoryFormat::kEuroc);
  if (r.cam0()) {
    for (TimedPose& p : truth) p.world_from_cam = p.world_from_cam * r.cam0()->body_from_sensor;
  }
  return truth;
}

// The frames of an evaluation sequence: their features and ground-truth poses.
struct EvaluationFrames {
  std::vector<ImageTask> tasks;
  std::vector<Descriptors> images;
  std::vector<Rigid3d> poses;
  std::vector<bool> has_pose;
};

// Measures one vocabulary on the frames and prints its top-1 / top-5 rates and score AUC.
void EvaluateVocabulary(const Args& a, const std::string& path, const EvaluationFrames& f) {
  const DescriptorType type = *ParseDescriptorType(a.descriptor);
  Timer timer;
  const auto vocabulary = Vocabulary::Load(path, type);
  const std::string model = ModelPathOf(a);
  if (!model.empty()) CheckVocabularyModel(*vocabulary, path, ModelFileHash(model), model);
  std::printf("loaded %s in %.1f ms: k=%d L=%d, %zu words\n", path.c_str(), timer.ElapsedMs(),
              vocabulary->branching(), vocabulary->depth(), vocabulary->size());
  std::vector<BowVector> bows(f.images.size());
  timer.Restart();
  for (size_t i = 0; i < f.images.size(); ++i)
    vocabulary->Transform(f.images[i], &bows[i], nullptr, 0);
  const double transform_ms = timer.ElapsedMs() / std::max<size_t>(1, f.images.size());
  std::vector<size_t> keyframes;
  for (size_t i = 0; i < f.tasks.size(); i += a.keyframe_step) {
    if (f.has_pose[i]) keyframes.push_back(i);
  }
  const double cos_max_angle = std::cos(a.max_angle * M_PI / 180.0);
  int queries = 0, top1 = 0, top5 = 0;
  std::vector<std::pair<double, bool>> pairs;  // every eligible (query, keyframe) pair
  for (size_t q = 0; q < f.tasks.size(); ++q) {
    if (!f.has_pose[q]) continue;
    std::vector<std::pair<double, bool>> ranked;  // (score, is a revisit)
    bool any_revisit = false;
    for (size_t k : keyframes) {
      if (std::abs(f.tasks[k].timestamp - f.tasks[q].timestamp) <= a.exclude_seconds) continue;
      const double distance = (f.poses[k].translation - f.poses[q].translation).norm();
      const Eigen::Vector3d axis_k = f.poses[k].rotation * Eigen::Vector3d::UnitZ();
      const Eigen::Vector3d axis_q = f.poses[q].rotation * Eigen::Vector3d::UnitZ();
      const bool revisit = distance <= a.radius && axis_k.dot(axis_q) >= cos_max_angle;
      any_revisit |= revisit;
      ranked.emplace_back(vocabulary->Score(bows[q], bows[k]), revisit);
    }
    pairs.insert(pairs.end(), ranked.begin(), ranked.end());
    if (!any_revisit) continue;
    std::stable_sort(ranked.begin(), ranked.end(),
                     [](const auto& x, const auto& y) { return x.first > y.first; });
    ++queries;
    top1 += ranked[0].second;
    bool in5 = false;
    for (size_t r = 0; r < std::min<size_t>(5, ranked.size()); ++r) in5 |= ranked[r].second;
    top5 += in5;
  }
  std::printf("frames: %zu, keyframes: %zu, queries with a revisit: %d\n", f.tasks.size(),
              keyframes.size(), queries);
  std::printf("top-1 correct: %d (%.1f%%), top-5: %d (%.1f%%); transform %.2f ms per frame\n", top1,
              queries ? 100.0 * top1 / queries : 0.0, top5, queries ? 100.0 * top5 / queries : 0.0,
              transform_ms);
  std::printf("score AUC, revisit vs other pairs: %.4f (%zu pairs)\n", ScoreAuc(pairs),
              pairs.size());
  std::fflush(stdout);
}

// Descriptor cache of --descriptor-cache: "DFDESC01", u64 image count, then per image u32 type
// (0 orb, 1 tfeat), u32 rows, u32 columns and rows x columns elements (native endianness).
constexpr char kCacheMagic[] = "DFDESC01";

void WriteDescriptorCache(const std::string& path, const std::vector<Descriptors>& images) {
  std::string out(kCacheMagic, 8);
  auto put32 = [&out](uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); };
  const uint64_t n = images.size();
  out.append(reinterpret_cast<const char*>(&n), 8);
  for (const Descriptors& d : images) {
    put32(d.type == DescriptorType::kOrb ? 0 : 1);
    put32(static_cast<uint32_t>(d.data.rows));
    put32(static_cast<uint32_t>(d.data.cols));
    const cv::Mat m = d.data.isContinuous() ? d.data : d.data.clone();
    out.append(reinterpret_cast<const char*>(m.data), m.total() * m.elemSize());
  }
  WriteFileAtomically(path, out);
}

// Empty when the file does not match (wrong magic, count or type); throws on truncation.
std::vector<Descriptors> ReadDescriptorCache(const std::string& path, size_t count,
                                             DescriptorType type) {
  const std::string in = ReadFileToString(path);
  size_t at = 0;
  auto take = [&](void* dst, size_t bytes) {
    if (at + bytes > in.size()) throw FileError(DescribeProblem(path, "", "truncated cache"));
    std::memcpy(dst, in.data() + at, bytes);
    at += bytes;
  };
  char magic[8];
  uint64_t n = 0;
  take(magic, 8);
  take(&n, 8);
  if (std::memcmp(magic, kCacheMagic, 8) != 0 || n != count) return {};
  std::vector<Descriptors> images(count);
  for (Descriptors& d : images) {
    uint32_t t = 0, rows = 0, cols = 0;
    take(&t, 4);
    take(&rows, 4);
    take(&cols, 4);
    d.type = static_cast<DescriptorType>(t);
    if (d.type != type || (rows > 0 && static_cast<int>(cols) != DescriptorCols(type))) return {};
    d.data.create(static_cast<int>(rows), DescriptorCols(type), DescriptorMatType(type));
    take(d.data.data, d.data.total() * d.data.elemSize());
  }
  return images;
}

int Evaluate(const Args& a) {
  const bool tum = !a.tum_dirs.empty();
  const auto reader = OpenSequence(tum ? a.tum_dirs[0] : a.euroc_dirs[0], tum);
  EvaluationFrames frames;
  AddSequenceTasks(*reader, a.frame_step, &frames.tasks);
  frames.has_pose = LookUpPoses(frames.tasks, ReadGroundTruth(*reader, tum), &frames.poses);
  for (const std::string& path : a.evaluate) RequireFile(path, "vocabulary");
  const DescriptorType type = *ParseDescriptorType(a.descriptor);
  std::error_code ec;
  if (!a.descriptor_cache.empty() && std::filesystem::exists(a.descriptor_cache, ec)) {
    frames.images = ReadDescriptorCache(a.descriptor_cache, frames.tasks.size(), type);
    if (frames.images.empty()) {
      throw FileError(DescribeProblem(a.descriptor_cache, "",
                                      "descriptor cache of another sequence or descriptor type"));
    }
    std::printf("descriptors of %zu frames read from %s\n", frames.images.size(),
                a.descriptor_cache.c_str());
  } else {
    ProgressBar bar(a.quiet);
    frames.images = ExtractAll(frames.tasks, a, &bar);
    if (!a.descriptor_cache.empty()) WriteDescriptorCache(a.descriptor_cache, frames.images);
  }
  for (const std::string& path : a.evaluate) EvaluateVocabulary(a, path, frames);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  InitLogging(argv[0]);
  try {
    Args args;
    if (!ParseArgs(argc, argv, &args)) {
      std::fputs(kUsage, stdout);
      return 0;
    }
    return args.evaluate.empty() ? Train(args) : Evaluate(args);
  } catch (const Error& e) {
    std::fprintf(stderr, "dfslam_train_vocabulary: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dfslam_train_vocabulary: error: %s\n", e.what());
    return 1;
  }
}
