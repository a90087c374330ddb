#pragma once
/// @file vocabulary_training.h
/// @brief Training of a vocabulary tree by hierarchical k-means (Nister & Stewenius, CVPR 2006;
/// as used by DBoW2, Galvez-Lopez & Tardos, T-RO 2012, Sec. IV): the training descriptors are
/// clustered into k groups with k-means++ seeding, each group again into k, down to L levels;
/// the leaves are the words, weighted by their inverse document frequency ln(N / n_i).

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "intensity_loop_closure/index/bow/bow_vocabulary.h"

namespace ilc {

/// @brief Settings of vocabulary training. The defaults are the paper's (k = 10, L = 5).
struct VocabularyTrainingConfig {
  int branching = 10;       ///< k: children per node, 2..1024
  int levels = 5;           ///< L: depth of the tree, 1..16; at most k^L words
  int max_iterations = 30;  ///< Lloyd iterations per node at most (DBoW2 runs to convergence;
                            ///< the cap bounds the time of the large top-level clusterings)
  int seeding_trials = 0;   ///< k-means++ candidates per seed (KMeansConfig::seeding_trials)
  /// A node below the root is split into k children only when it holds at least this many
  /// training descriptors (5 per child at k = 10); smaller ones are words. 2 is DBoW2's rule
  /// (split whatever holds two or more), which on a small training set makes words of one or
  /// two descriptors. Top-1 place retrieval of FAST-ORB-BoW on the default simulated drive with
  /// vocabularies of 300-scan training drives (3 drives x 3 k-means seeds): 2 gives 205.7 of
  /// 404 (62k words), 10 gives 210.6, 20 218.0, 50 220.4 (8.4k words), 100 226.2, 200 230.8 (1.2k
  /// words); 3000 scans of two drives give 99k words with 2, 52k with 50. Fewer words mean
  /// longer posting lists, so queries of a large database cost more (doc/evaluation.md).
  std::size_t min_split = 50;
  uint64_t seed = 1;  ///< the result is identical for identical inputs and seed
  /// Cluster at most this many descriptors, drawn uniformly at random without replacement
  /// (0 = all). The IDF weights always use every descriptor of every image.
  std::size_t max_descriptors = 0;

  /// @brief Problems with the values, one message each naming the parameter; empty when valid.
  std::vector<std::string> validate() const;
};

/// @brief Called during training with the fraction of the work done, 0..1 (non-decreasing,
/// about 1000 calls at most, the last with exactly 1). Roughly proportional to time, so a caller
/// can estimate the time left. An exception thrown from it aborts the training.
using TrainingProgress = std::function<void(double fraction_done)>;

/// @brief Trains a vocabulary on the descriptors of training images, one matrix per image (all
/// CV_8UC1 with the same columns, or all CV_32FC1; images without rows are allowed and count in
/// N). Throws std::invalid_argument for an invalid config, mixed formats, or no descriptors.
BowVocabulary trainVocabulary(const std::vector<cv::Mat>& image_descriptors,
                              const VocabularyTrainingConfig& config = {},
                              const TrainingProgress& progress = {});

/// @brief IDF weights ln(N / n_i) of the words of @p vocabulary over a corpus: N images, n_i the
/// number of images in which word i occurs (weight 0 when it occurs in none).
std::vector<float> idfWeights(const BowVocabulary& vocabulary,
                              const std::vector<cv::Mat>& image_descriptors);

}  // namespace ilc
