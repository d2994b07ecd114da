#include "make_patches/dataset_builder.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "dfslam/feature/patch.h"
#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/random.h"
#include "hpatches_homography.h"

namespace dfslam {
namespace {

namespace fs = std::filesystem;

bool IsImageFile(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  static const std::set<std::string> kExtensions = {".png", ".jpg",  ".jpeg", ".ppm", ".pgm",
                                                    ".bmp", ".tif", ".tiff", ".webp"};
  return kExtensions.count(ext) > 0;
}

bool IsSequence(const fs::path& dir) {
  return fs::is_regular_file(dir / "1.ppm") && fs::is_regular_file(dir / "H_1_2");
}

// SplitMix64 finaliser: independent seeds for (seed, source, scene).
uint64_t MixSeed(uint64_t seed, uint64_t a, uint64_t b) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ull * (a + 1) + 0xBF58476D1CE4E5B9ull * (b + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

cv::Mat ReadGray(const std::string& path) {
  cv::Mat image = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (image.empty()) throw FileError(DescribeProblem(path, "", "cannot read image"));
  if (image.cols < 64 || image.rows < 64) {
    throw DatasetError(DescribeProblem(path, "", "image smaller than 64 x 64"));
  }
  return image;
}

// The strict reader shared with dfslam_descbench, plus what the view synthesis needs.
cv::Matx33d ReadHomography(const std::string& path) {
  const cv::Matx33d h = ReadHPatchesHomography(path);
  if (std::abs(cv::determinant(h)) < 1e-12) {
    throw DatasetError(DescribeProblem(path, "", "singular homography"));
  }
  return h;
}

// Views of one HPatches-layout sequence: 1.ppm is the reference, k.ppm maps by H_1_k.
SceneViews LoadSequence(const std::string& dir, const DatasetBuildOptions& options, Random& rng) {
  SceneViews scene;
  scene.images.push_back(ReadGray((fs::path(dir) / "1.ppm").string()));
  scene.view_from_ref.push_back(cv::Matx33d::eye());
  for (int k = 2; fs::is_regular_file(fs::path(dir) / (std::to_string(k) + ".ppm")); ++k) {
    scene.images.push_back(ReadGray((fs::path(dir) / (std::to_string(k) + ".ppm")).string()));
    scene.view_from_ref.push_back(
        ReadHomography((fs::path(dir) / ("H_1_" + std::to_string(k))).string()));
  }
  if (options.sequence_photometric) {
    for (cv::Mat& image : scene.images) {
      ApplyPhotometricChanges(options.views.photometric, rng, &image);
    }
  }
  return scene;
}

// Which sources are held out for validation.
std::vector<bool> ChooseValidation(const std::vector<PatchSource>& sources,
                                   const DatasetBuildOptions& options) {
  std::vector<bool> val(sources.size(), false);
  if (!options.val_sources.empty()) {
    for (const std::string& name : options.val_sources) {
      auto it = std::find_if(sources.begin(), sources.end(),
                             [&](const PatchSource& s) { return s.name == name; });
      if (it == sources.end()) {
        throw SettingsError(DescribeProblem("", "--val-sources", "no source named '" + name + "'"));
      }
      val[it - sources.begin()] = true;
    }
    return val;
  }
  int count = static_cast<int>(std::lround(options.val_fraction * sources.size()));
  if (options.val_fraction > 0 && sources.size() >= 2) count = std::max(count, 1);
  count = std::min<int>(count, static_cast<int>(sources.size()) - 1);
  std::vector<int> order(sources.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  Random rng(MixSeed(options.seed, 0xFFFF, 0xFFFF));
  std::shuffle(order.begin(), order.end(), rng.engine());
  for (int i = 0; i < count; ++i) val[order[i]] = true;
  return val;
}

struct Task {
  int source = 0;
  int scene = 0;  // index within the source
};

struct TaskResult {
  std::vector<MinedPoint> points;
  std::string description;
};

void DumpViews(const SceneViews& scene, const std::string& dir, const std::string& stem) {
  MakeDirectories(dir);
  for (size_t k = 0; k < scene.images.size(); ++k) {
    const std::string path = (fs::path(dir) / (stem + "_v" + std::to_string(k) + ".png")).string();
    if (!cv::imwrite(path, scene.images[k])) throw FileError(DescribeProblem(path, "", "cannot write"));
  }
}

TaskResult RunTask(const Task& task, int task_index, const std::vector<PatchSource>& sources,
                   const std::vector<cv::Mat>& photos, const DatasetBuildOptions& options) {
  const PatchSource& source = sources[task.source];
  Random rng(MixSeed(options.seed, task.source, task.scene));
  const SceneViews scene = source.is_sequence
                               ? LoadSequence(source.path, options, rng)
                               : SynthesizeScene(photos[task.source], options.views, rng);
  if (!options.dump_dir.empty() && task_index < options.dump_scenes) {
    DumpViews(scene, options.dump_dir, source.name + "_s" + std::to_string(task.scene));
  }
  SceneMiningStats stats;
  TaskResult result;
  result.points = MineScenePoints(scene.images, scene.view_from_ref, options.mining, &stats);
  std::ostringstream text;
  text << source.name << " scene " << task.scene << ": " << stats.reference_keypoints
       << " keypoints, matched per view";
  for (size_t k = 1; k < stats.matches_per_view.size(); ++k) text << ' ' << stats.matches_per_view[k];
  text << " -> " << stats.points << " points, " << stats.patches << " patches";
  result.description = text.str();
  return result;
}

void Append(const std::vector<MinedPoint>& points, int source_id, PatchDataset* dataset) {
  const int scene_id = dataset->num_scenes++;
  for (const MinedPoint& point : points) {
    const int point_id = static_cast<int>(dataset->num_points++);
    for (const Observation& obs : point.observations) {
      PatchRecord r;
      r.point_id = point_id;
      r.source_id = source_id;
      r.scene_id = scene_id;
      r.view_id = static_cast<int16_t>(obs.view);
      r.octave = static_cast<int16_t>(obs.keypoint.octave);
      r.x = obs.keypoint.pt.x;
      r.y = obs.keypoint.pt.y;
      r.angle = obs.keypoint.angle;
      dataset->records.push_back(r);
    }
    dataset->patches.insert(dataset->patches.end(), point.patches.begin(), point.patches.end());
  }
}

}  // namespace

bool DatasetBuildOptions::Check(std::string* why) const {
  if (!views.Check(why) || !mining.Check(why)) return false;
  auto fail = [why](const char* message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (scenes_per_image < 1) return fail("scenes_per_image must be >= 1");
  if (val_fraction < 0 || val_fraction >= 1) return fail("val_fraction must be in [0, 1)");
  if (threads < 1 || threads > 256) return fail("threads must be in [1, 256]");
  if (dump_scenes < 0) return fail("dump_scenes must be >= 0");
  return true;
}

std::vector<PatchSource> ListPatchSources(const std::vector<std::string>& image_dirs,
                                          const std::vector<std::string>& sequence_dirs) {
  std::vector<PatchSource> sources;
  for (const std::string& dir : image_dirs) {
    if (!fs::is_directory(dir)) throw FileError(DescribeProblem(dir, "", "image folder not found"));
    for (const auto& entry : fs::directory_iterator(dir)) {
      if (entry.is_regular_file() && IsImageFile(entry.path())) {
        sources.push_back({entry.path().stem().string(), entry.path().string(), false});
      }
    }
  }
  for (const std::string& dir : sequence_dirs) {
    if (!fs::is_directory(dir)) throw FileError(DescribeProblem(dir, "", "sequence folder not found"));
    if (IsSequence(dir)) {
      sources.push_back({fs::path(dir).lexically_normal().filename().string(), dir, true});
      if (sources.back().name.empty()) sources.back().name = fs::path(dir).parent_path().filename().string();
      continue;
    }
    for (const auto& entry : fs::directory_iterator(dir)) {
      if (entry.is_directory() && IsSequence(entry.path())) {
        sources.push_back({entry.path().filename().string(), entry.path().string(), true});
      }
    }
  }
  std::sort(sources.begin(), sources.end(),
            [](const PatchSource& a, const PatchSource& b) { return a.path < b.path; });
  std::set<std::string> names;
  for (const PatchSource& s : sources) {
    if (!names.insert(s.name).second) {
      throw DatasetError(DescribeProblem(s.path, "", "source name '" + s.name + "' appears twice"));
    }
  }
  if (sources.empty()) throw DatasetError("no images or sequences found in the given folders");
  return sources;
}

BuiltDatasets BuildPatchDatasets(const std::vector<PatchSource>& sources,
                                 const DatasetBuildOptions& options,
                                 const BuildProgress& progress) {
  std::string why;
  if (!options.Check(&why)) throw SettingsError(DescribeProblem("", "options", why));
  const std::vector<bool> val = ChooseValidation(sources, options);
  std::vector<cv::Mat> photos(sources.size());
  std::vector<Task> tasks;
  for (size_t s = 0; s < sources.size(); ++s) {
    if (!sources[s].is_sequence) photos[s] = ReadGray(sources[s].path);
    const int scenes = sources[s].is_sequence ? 1 : options.scenes_per_image;
    for (int c = 0; c < scenes; ++c) tasks.push_back({static_cast<int>(s), c});
  }
  std::vector<TaskResult> results(tasks.size());
  std::atomic<int> next{0};
  std::mutex mutex;
  int done = 0;
  std::string error;
  auto worker = [&]() {
    for (int t = next++; t < static_cast<int>(tasks.size()); t = next++) {
      try {
        results[t] = RunTask(tasks[t], t, sources, photos, options);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(mutex);
        if (error.empty()) error = e.what();
        next = static_cast<int>(tasks.size());
        return;
      }
      std::lock_guard<std::mutex> lock(mutex);
      ++done;
      if (progress) progress(done, static_cast<int>(tasks.size()), results[t].description);
    }
  };
  std::vector<std::thread> pool;
  for (int i = 0; i < options.threads; ++i) pool.emplace_back(worker);
  for (std::thread& thread : pool) thread.join();
  if (!error.empty()) throw DatasetError(error);

  BuiltDatasets built;
  for (size_t s = 0; s < sources.size(); ++s) {
    built.sources.push_back({sources[s].name, static_cast<bool>(val[s]), 0, 0, 0});
    built.train.sources.push_back(sources[s].name);
    built.val.sources.push_back(sources[s].name);
  }
  for (size_t t = 0; t < tasks.size(); ++t) {
    const int s = tasks[t].source;
    PatchDataset& target = val[s] ? built.val : built.train;
    Append(results[t].points, s, &target);
    SourceSummary& summary = built.sources[s];
    ++summary.scenes;
    summary.points += static_cast<int>(results[t].points.size());
    for (const MinedPoint& p : results[t].points) summary.patches += int(p.observations.size());
    results[t] = TaskResult();  // free the patches as we go
  }
  return built;
}

}  // namespace dfslam
