#pragma once
/// @file bow_vector.h
/// @brief The bag-of-words vector of an image, its direct index, and the L1 similarity score of
/// DBoW2 (Galvez-Lopez & Tardos, T-RO 2012, Eq. 2).

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace ilc {

/// @brief Index of a word (a leaf of the vocabulary tree), 0..wordCount()-1.
using WordId = uint32_t;
/// @brief Index of a node of the vocabulary tree (0 is the root).
using NodeId = uint32_t;

/// @brief One word of an image with its TF-IDF weight.
struct BowEntry {
  WordId word = 0;
  float weight = 0.0F;  ///< > 0; the weights of a vector sum to 1

  /// @brief Exact equality (same word, bit-identical weight).
  bool operator==(const BowEntry& other) const {
    return word == other.word && weight == other.weight;
  }
  bool operator!=(const BowEntry& other) const { return !(*this == other); }
};

/// @brief Sparse bag-of-words vector: entries sorted by word, each word once, weights > 0 and
/// L1-normalised (summing to 1). Empty for an image without (weighted) words.
using BowVector = std::vector<BowEntry>;

/// @brief L1 score of two bag-of-words vectors, s = 1 - 1/2 |v/|v| - w/|w||_1 in [0, 1]
/// (T-RO 2012, Eq. 2), computed over the shared words only: for L1-normalised vectors,
/// |v - w|_1 = 2 + sum over shared words of (|v_i - w_i| - |v_i| - |w_i|).
/// 1 for identical vectors, 0 when no word is shared or either vector is empty.
double l1Score(const BowVector& a, const BowVector& b);

/// @brief One shared word's term of l1Score() before its factor -1/2, |v - w| - |v| - |w|
/// (= -2 min(v, w) for positive weights; 0 when either is 0). Every evaluation of the score
/// (l1Score(), BowDatabase::query()) sums these in word order, so that they agree bit for bit.
inline double l1Term(double v, double w) { return std::fabs(v - w) - std::fabs(v) - std::fabs(w); }

/// @brief "" when @p bow is sorted, without repeated words, has words < @p word_count and
/// finite positive weights; otherwise the first problem found.
std::string bowVectorProblem(const BowVector& bow, std::size_t word_count);

/// @brief Direct index of an image: for each vocabulary node at a chosen level that the image's
/// features pass through, the indices (rows of the descriptor matrix) of those features.
/// Features whose word lies above that level are listed under the word's own node. Stored flat:
/// the features of nodes[i] are features[offsets[i] .. offsets[i+1]).
struct FeatureVector {
  std::vector<NodeId> nodes;       ///< ascending, distinct
  std::vector<uint32_t> offsets;   ///< nodes.size() + 1 entries, offsets[0] = 0
  std::vector<uint32_t> features;  ///< ascending within each node

  /// @brief A range of feature indices.
  struct Range {
    const uint32_t* first = nullptr;
    const uint32_t* last = nullptr;
    const uint32_t* begin() const { return first; }
    const uint32_t* end() const { return last; }
    std::size_t size() const { return static_cast<std::size_t>(last - first); }
    bool empty() const { return first == last; }
  };

  /// @brief Number of nodes.
  std::size_t size() const { return nodes.size(); }
  bool empty() const { return nodes.empty(); }
  /// @brief Features under nodes[i].
  Range featuresAt(std::size_t i) const {
    return {features.data() + offsets[i], features.data() + offsets[i + 1]};
  }
  /// @brief Features under @p node; empty when the image has none there.
  Range featuresOf(NodeId node) const;
  void clear() {
    nodes.clear();
    offsets.clear();
    features.clear();
  }
};

}  // namespace ilc
