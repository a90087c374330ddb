#include "intensity_loop_closure/index/bow/vocabulary_training.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "intensity_loop_closure/index/bow/kmeans.h"

namespace ilc {
namespace {

constexpr double kClusteringShare = 0.95;  // of the progress; the IDF pass is the rest

/// Forwards progress at most every 0.1 %, always the final 1.
class ProgressReporter {
 public:
  explicit ProgressReporter(const TrainingProgress& callback) : callback_(callback) {}
  void report(double fraction) {
    if (!callback_) {
      return;
    }
    fraction = std::min(1.0, std::max(last_, fraction));
    if (fraction >= 1.0 ? last_ < 1.0 : fraction >= last_ + 1e-3 || !started_) {
      started_ = true;
      last_ = fraction;
      callback_(fraction);
    }
  }

 private:
  const TrainingProgress& callback_;
  double last_ = 0.0;
  bool started_ = false;
};

DescriptorFormat commonFormat(const std::vector<cv::Mat>& images, std::size_t* total) {
  DescriptorFormat format;
  std::size_t first = images.size();
  *total = 0;
  for (std::size_t i = 0; i < images.size(); ++i) {
    if (images[i].rows == 0) {
      continue;
    }
    DescriptorFormat f;
    try {
      f = descriptorFormatOf(images[i]);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("trainVocabulary: image " + std::to_string(i) + ": " + e.what());
    }
    if (first == images.size()) {
      format = f;
      first = i;
    } else if (f != format) {
      throw std::invalid_argument("trainVocabulary: image " + std::to_string(i) + " has " +
                                  f.toString() + " descriptors, image " + std::to_string(first) +
                                  " has " + format.toString());
    }
    *total += static_cast<std::size_t>(images[i].rows);
  }
  if (*total == 0) {
    throw std::invalid_argument("trainVocabulary: no descriptors in " +
                                std::to_string(images.size()) + " images");
  }
  return format;
}

// All training rows (or a uniform random subset of them) in one contiguous matrix.
cv::Mat gatherRows(const std::vector<cv::Mat>& images, const DescriptorFormat& format,
                   std::size_t total, std::size_t max_rows, KMeansRng& rng) {
  std::vector<uint8_t> keep;
  std::size_t m = total;
  if (max_rows > 0 && max_rows < total) {
    // Partial Fisher-Yates over the global row indices: a uniform subset of max_rows rows.
    std::vector<uint32_t> order(total);
    for (std::size_t i = 0; i < total; ++i) {
      order[i] = static_cast<uint32_t>(i);
    }
    for (std::size_t i = 0; i < max_rows; ++i) {
      const std::size_t j = i + static_cast<std::size_t>(rng() % (total - i));
      std::swap(order[i], order[j]);
    }
    keep.assign(total, 0);
    for (std::size_t i = 0; i < max_rows; ++i) {
      keep[order[i]] = 1;
    }
    m = max_rows;
  }
  const std::size_t row_bytes = format.rowBytes();
  cv::Mat rows(static_cast<int>(m), format.size, format.cvType());
  std::size_t global = 0;
  std::size_t out = 0;
  for (const cv::Mat& image : images) {
    for (int r = 0; r < image.rows; ++r, ++global) {
      if (keep.empty() || keep[global] != 0) {
        std::memcpy(rows.data + out * row_bytes, image.ptr(r), row_bytes);
        ++out;
      }
    }
  }
  return rows;
}

std::vector<float> idfWithProgress(const BowVocabulary& vocabulary,
                                   const std::vector<cv::Mat>& images, ProgressReporter* reporter,
                                   double start) {
  const std::size_t words = vocabulary.wordCount();
  std::vector<uint32_t> documents(words, 0);
  std::vector<uint32_t> last_image(words, std::numeric_limits<uint32_t>::max());
  for (std::size_t i = 0; i < images.size(); ++i) {
    for (const WordId w : vocabulary.quantise(images[i])) {
      if (last_image[w] != i) {
        last_image[w] = static_cast<uint32_t>(i);
        ++documents[w];
      }
    }
    if (reporter != nullptr) {
      reporter->report(start + (1.0 - start) * static_cast<double>(i + 1) /
                                   static_cast<double>(images.size()));
    }
  }
  std::vector<float> weights(words, 0.0F);
  const double n = static_cast<double>(images.size());
  for (std::size_t w = 0; w < words; ++w) {
    if (documents[w] > 0) {
      weights[w] = static_cast<float>(std::log(n / static_cast<double>(documents[w])));
    }
  }
  return weights;
}

}  // namespace

std::vector<std::string> VocabularyTrainingConfig::validate() const {
  std::vector<std::string> problems;
  if (branching < 2 || branching > KMeansConfig::kMaxK) {
    problems.push_back("branching = " + std::to_string(branching) + " is outside 2.." +
                       std::to_string(KMeansConfig::kMaxK));
  }
  if (levels < 1 || levels > 16) {
    problems.push_back("levels = " + std::to_string(levels) + " is outside 1..16");
  }
  if (max_iterations < 0) {
    problems.push_back("max_iterations = " + std::to_string(max_iterations) + " must be >= 0");
  }
  if (seeding_trials < 0 || seeding_trials > 100) {
    problems.push_back("seeding_trials = " + std::to_string(seeding_trials) + " is outside 0..100");
  }
  if (min_split < 2) {
    problems.push_back("min_split = " + std::to_string(min_split) + " must be >= 2");
  }
  return problems;
}

std::vector<float> idfWeights(const BowVocabulary& vocabulary,
                              const std::vector<cv::Mat>& image_descriptors) {
  return idfWithProgress(vocabulary, image_descriptors, nullptr, 0.0);
}

BowVocabulary trainVocabulary(const std::vector<cv::Mat>& image_descriptors,
                              const VocabularyTrainingConfig& config,
                              const TrainingProgress& progress) {
  const auto problems = config.validate();
  if (!problems.empty()) {
    std::string message = "trainVocabulary: invalid configuration:";
    for (const auto& p : problems) {
      message += " " + p + ";";
    }
    throw std::invalid_argument(message);
  }
  std::size_t total = 0;
  const DescriptorFormat format = commonFormat(image_descriptors, &total);
  ProgressReporter reporter(progress);
  reporter.report(0.0);

  KMeansRng rng(config.seed);
  cv::Mat rows = gatherRows(image_descriptors, format, total, config.max_descriptors, rng);
  cv::Mat scratch(rows.rows, rows.cols, rows.type());
  const auto m = static_cast<std::size_t>(rows.rows);
  const std::size_t row_bytes = format.rowBytes();
  const auto levels = static_cast<std::size_t>(config.levels);

  VocabularyTree tree;
  tree.format = format;
  tree.branching = config.branching;
  tree.levels = config.levels;
  tree.training_images = image_descriptors.size();
  auto add_node = [&tree, &format](const uint8_t* descriptor) {
    tree.first_child.push_back(0);
    tree.child_count.push_back(0);
    tree.node_word.push_back(VocabularyTree::kNoWord);
    if (format.kind == DescriptorKind::kBinary) {
      tree.binary_descriptors.insert(tree.binary_descriptors.end(), descriptor,
                                     descriptor + format.rowBytes());
    } else {
      const auto* values = reinterpret_cast<const float*>(descriptor);
      tree.float_descriptors.insert(tree.float_descriptors.end(), values, values + format.size);
    }
    return static_cast<uint32_t>(tree.first_child.size() - 1);
  };
  const std::vector<uint8_t> zeros(row_bytes, 0);
  add_node(zeros.data());

  // Breadth-first: each node owns a contiguous block of the rows, which its clustering splits
  // into consecutive blocks, one per child; processing nodes first-in first-out numbers them
  // breadth-first as VocabularyTree requires, and words come out in node order.
  struct Task {
    uint32_t node;
    std::size_t begin;
    std::size_t end;
    std::size_t depth;
  };
  std::vector<Task> tasks{{0, 0, m, 0}};
  KMeansConfig kmeans_config;
  kmeans_config.k = config.branching;
  kmeans_config.max_iterations = config.max_iterations;
  kmeans_config.seeding_trials = config.seeding_trials;
  uint32_t words = 0;
  double done = 0.0;  // rows x levels processed, of m x L
  const double work = static_cast<double>(m) * static_cast<double>(levels);
  for (std::size_t head = 0; head < tasks.size(); ++head) {
    const Task task = tasks[head];
    const std::size_t count = task.end - task.begin;
    bool leaf = task.depth >= levels || (count < config.min_split && task.depth > 0);
    if (!leaf) {
      DescriptorRows view;
      view.data = rows.data + task.begin * row_bytes;
      view.rows = count;
      view.format = format;
      const KMeansResult clusters = kmeans(view, kmeans_config, rng);
      const auto children = static_cast<std::size_t>(clusters.centres.rows);
      if (children <= 1 && task.depth > 0) {
        leaf = true;  // all rows identical: splitting cannot separate them
      } else {
        std::vector<std::size_t> offsets(children + 1, 0);
        for (std::size_t c = 0; c < children; ++c) {
          offsets[c + 1] = offsets[c] + clusters.sizes[c];
        }
        std::vector<std::size_t> cursor(offsets.begin(), offsets.end() - 1);
        for (std::size_t i = 0; i < count; ++i) {
          std::memcpy(scratch.data + (task.begin + cursor[clusters.assignment[i]]++) * row_bytes,
                      view.row(i), row_bytes);
        }
        std::memcpy(rows.data + task.begin * row_bytes, scratch.data + task.begin * row_bytes,
                    count * row_bytes);
        const auto first = static_cast<uint32_t>(tree.first_child.size());
        tree.first_child[task.node] = first;
        tree.child_count[task.node] = static_cast<uint32_t>(children);
        for (std::size_t c = 0; c < children; ++c) {
          const uint32_t child = add_node(clusters.centres.ptr(static_cast<int>(c)));
          tasks.push_back(
              {child, task.begin + offsets[c], task.begin + offsets[c + 1], task.depth + 1});
        }
        done += static_cast<double>(count);
      }
    }
    if (leaf) {
      tree.node_word[task.node] = words++;
      done += static_cast<double>(count) * static_cast<double>(levels - task.depth);
    }
    reporter.report(kClusteringShare * done / work);
  }
  tasks.clear();
  tasks.shrink_to_fit();
  rows.release();
  scratch.release();

  tree.weights.assign(words, 0.0F);
  const BowVocabulary unweighted = BowVocabulary::fromTree(std::move(tree));
  VocabularyTree weighted = unweighted.tree();
  // IDF from the words the finished tree gives the training images, i.e. what queries will see.
  weighted.weights = idfWithProgress(unweighted, image_descriptors, &reporter, kClusteringShare);
  BowVocabulary vocabulary = BowVocabulary::fromTree(std::move(weighted));
  reporter.report(1.0);
  return vocabulary;
}

}  // namespace ilc
