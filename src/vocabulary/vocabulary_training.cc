// Training: hierarchical k-means, level by level (breadth-first, so node ids come out in file
// order), then IDF weights over the training images.
//
// Parallelism without changing the result: each node's clustering depends only on its points
// and a seed derived from its path, never on scheduling. Levels with fewer nodes than threads
// parallelise inside each clustering (over points); wider levels run whole nodes in parallel.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <numeric>
#include <utility>

#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "dfslam/util/random.h"
#include "vocabulary/kmeans.h"
#include "vocabulary/parallel.h"
#include "vocabulary/vocabulary_tree.h"

namespace dfslam::vocabulary_internal {
namespace {

struct PendingNode {
  NodeId id = 0;
  uint64_t seed = 0;
  std::vector<uint32_t> points;  // indices into the row table
};

// Serialises progress reports from worker threads and skips reports of less than 0.5%.
class ProgressReporter {
 public:
  ProgressReporter(const ProgressCallback& callback, double begin, double end)
      : callback_(callback), begin_(begin), end_(end) {}
  void Report(double fraction, const std::string& stage) {
    if (!callback_) return;
    std::lock_guard<std::mutex> lock(mutex_);
    const double value = begin_ + (end_ - begin_) * std::clamp(fraction, 0.0, 1.0);
    if (value < last_ + 0.005 && fraction < 1.0) return;
    last_ = value;
    callback_(value, stage);
  }

 private:
  const ProgressCallback& callback_;
  double begin_, end_;
  double last_ = -1.0;
  std::mutex mutex_;
};

template <class Traits>
class TreeBuilder {
 public:
  using Element = typename Traits::Element;

  TreeBuilder(const std::vector<const Element*>& rows, const VocabularyTrainingOptions& options,
              int threads, ProgressReporter* progress)
      : rows_(rows), options_(options), threads_(threads), progress_(progress) {}

  TreeContent<Traits> Build(std::vector<uint32_t> points) {
    TreeContent<Traits> tree;
    tree.branching = static_cast<uint32_t>(options_.branching);
    tree.depth = static_cast<uint32_t>(options_.depth);
    tree.training_descriptors = points.size();
    tree.seed = options_.seed;
    tree.nodes.push_back({0, kNoWord, kNoParent, 0, 0});
    tree.centres.assign(Traits::kLength, Element{});
    total_work_ = static_cast<double>(points.size()) * options_.depth;
    std::vector<PendingNode> level;
    level.push_back({0, DeriveSeed(options_.seed, 0), std::move(points)});
    for (int depth = 0; depth < options_.depth && !level.empty(); ++depth) {
      level = SplitLevel(depth, std::move(level), &tree);
    }
    for (NodeId id = 0; id < tree.nodes.size(); ++id) {
      if (tree.nodes[id].num_children != 0) continue;
      tree.nodes[id].word = static_cast<uint32_t>(tree.word_nodes.size());
      tree.word_nodes.push_back(id);
    }
    return tree;
  }

 private:
  std::vector<PendingNode> SplitLevel(int depth, std::vector<PendingNode> level,
                                      TreeContent<Traits>* tree) {
    std::vector<ClusterResult<Traits>> results(level.size());
    auto cluster = [&](size_t j, int inner_threads) {
      const PendingNode& node = level[j];
      if (node.points.size() > 1 || depth == 0) {
        KMeansOptions km;
        km.k = options_.branching;
        km.max_iterations = options_.max_iterations;
        km.seed = node.seed;
        km.num_threads = inner_threads;
        results[j] =
            ClusterPoints<Traits>(rows_.data(), node.points.data(), node.points.size(), km);
      }
      const double done = work_done_.fetch_add(node.points.size()) + node.points.size();
      progress_->Report(done / total_work_, "k-means level " + std::to_string(depth + 1));
    };
    if (level.size() < static_cast<size_t>(threads_)) {
      for (size_t j = 0; j < level.size(); ++j) cluster(j, threads_);
    } else {
      ParallelForDynamic(level.size(), threads_, [&](size_t j) { cluster(j, 1); });
    }
    std::vector<PendingNode> next;
    for (size_t j = 0; j < level.size(); ++j) {
      ClusterResult<Traits>& r = results[j];
      // A node whose points cannot be split is a word; the root always gets children.
      const int m = r.num_clusters;
      if (m < 1 || (m < 2 && depth > 0)) continue;
      NodeRecord& parent = tree->nodes[level[j].id];
      parent.first_child = static_cast<uint32_t>(tree->nodes.size());
      parent.num_children = static_cast<uint16_t>(m);
      const size_t first_pending = next.size();
      for (int c = 0; c < m; ++c) {
        const NodeId child = static_cast<NodeId>(tree->nodes.size());
        tree->nodes.push_back({0, kNoWord, level[j].id, 0, static_cast<uint16_t>(depth + 1)});
        tree->centres.insert(tree->centres.end(), r.centres.begin() + c * Traits::kLength,
                             r.centres.begin() + (c + 1) * Traits::kLength);
        next.push_back({child, DeriveSeed(level[j].seed, static_cast<uint64_t>(c) + 1), {}});
      }
      for (size_t i = 0; i < r.assignment.size(); ++i) {
        next[first_pending + r.assignment[i]].points.push_back(level[j].points[i]);
      }
      // Free as we go: a level holds every training point once.
      level[j].points = {};
      r = {};
    }
    return next;
  }

  const std::vector<const Element*>& rows_;
  const VocabularyTrainingOptions& options_;
  int threads_;
  ProgressReporter* progress_;
  double total_work_ = 1.0;
  std::atomic<size_t> work_done_{0};
};

// Indices of the descriptors to cluster: all, or a seeded uniform sample without replacement.
std::vector<uint32_t> ChooseClusterPoints(size_t total, const VocabularyTrainingOptions& options) {
  std::vector<uint32_t> points(total);
  std::iota(points.begin(), points.end(), 0u);
  const size_t cap = options.max_cluster_descriptors;
  if (cap == 0 || total <= cap) return points;
  Random random(DeriveSeed(options.seed, 0x5A3F1E));
  for (size_t i = 0; i < cap; ++i) {  // partial Fisher-Yates
    const size_t j = i + static_cast<size_t>(random.engine()() % (total - i));
    std::swap(points[i], points[j]);
  }
  points.resize(cap);
  std::sort(points.begin(), points.end());
  return points;
}

}  // namespace

template <class Traits>
VocabularyTree<Traits> VocabularyTree<Traits>::Train(const std::vector<Descriptors>& images,
                                                     const VocabularyTrainingOptions& options,
                                                     const ProgressCallback& progress) {
  std::vector<const Element*> rows;
  for (const Descriptors& image : images) {
    for (int r = 0; r < image.data.rows; ++r) rows.push_back(image.data.ptr<Element>(r));
  }
  if (rows.empty()) {
    throw InvalidArgument("vocabulary training: the " + std::to_string(images.size()) +
                          " training images gave no descriptors (all black or textureless?)");
  }
  if (rows.size() >= (size_t{1} << 32)) {
    throw InvalidArgument("vocabulary training: more than 2^32 descriptors; use a sample");
  }
  const int threads = ResolveThreads(options.num_threads);
  ProgressReporter tree_progress(progress, 0.0, 0.9);
  TreeBuilder<Traits> builder(rows, options, threads, &tree_progress);
  TreeContent<Traits> content = builder.Build(ChooseClusterPoints(rows.size(), options));
  content.training_images = images.size();
  content.descriptor_type = static_cast<uint32_t>(images.front().type);  // all of one type
  content.model_hash = options.model_hash;
  content.model_dims = static_cast<uint32_t>(options.model_dims);
  content.word_weights.assign(content.word_nodes.size(), 0.0f);
  VLOG(1) << "vocabulary: " << content.nodes.size() << " nodes, " << content.word_nodes.size()
          << " words from " << content.training_descriptors << " descriptors";

  // IDF: idf(w) = log(N / n_w), n_w = number of images in which w occurs; a word no image hits
  // (possible when clustering a sample) counts as occurring in one image.
  const VocabularyTree unweighted = FromContent(content);
  std::vector<std::vector<WordId>> image_words(images.size());
  ProgressReporter idf_progress(progress, 0.9, 1.0);
  std::atomic<size_t> images_done{0};
  ParallelForDynamic(images.size(), threads, [&](size_t i) {
    std::vector<WordId> words = unweighted.QuantizeAll(images[i].data);
    std::sort(words.begin(), words.end());
    words.erase(std::unique(words.begin(), words.end()), words.end());
    image_words[i] = std::move(words);
    idf_progress.Report(static_cast<double>(++images_done) / images.size(), "word weights");
  });
  std::vector<uint32_t> documents(content.word_nodes.size(), 0);
  for (const std::vector<WordId>& words : image_words) {
    for (WordId w : words) ++documents[w];
  }
  const double n = static_cast<double>(images.size());
  for (size_t w = 0; w < documents.size(); ++w) {
    content.word_weights[w] = static_cast<float>(std::log(n / std::max<uint32_t>(1, documents[w])));
  }
  return FromContent(content);
}

template VocabularyTree<BinaryDescriptor256> VocabularyTree<BinaryDescriptor256>::Train(
    const std::vector<Descriptors>&, const VocabularyTrainingOptions&, const ProgressCallback&);
template VocabularyTree<FloatDescriptor128> VocabularyTree<FloatDescriptor128>::Train(
    const std::vector<Descriptors>&, const VocabularyTrainingOptions&, const ProgressCallback&);

}  // namespace dfslam::vocabulary_internal
