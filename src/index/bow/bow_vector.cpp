#include "intensity_loop_closure/index/bow/bow_vector.h"

#include <algorithm>
#include <cmath>

namespace ilc {

double l1Score(const BowVector& a, const BowVector& b) {
  // Merge of the two sorted lists; only shared words change the sum (the DBoW2 form), which is
  // also what the inverted index of the database evaluates.
  double sum = 0.0;
  auto i = a.begin();
  auto j = b.begin();
  while (i != a.end() && j != b.end()) {
    if (i->word < j->word) {
      ++i;
    } else if (j->word < i->word) {
      ++j;
    } else {
      sum += l1Term(i->weight, j->weight);
      ++i;
      ++j;
    }
  }
  return -0.5 * sum;
}

std::string bowVectorProblem(const BowVector& bow, std::size_t word_count) {
  for (std::size_t i = 0; i < bow.size(); ++i) {
    const BowEntry& e = bow[i];
    if (e.word >= word_count) {
      return "entry " + std::to_string(i) + " has word " + std::to_string(e.word) +
             " but the vocabulary has " + std::to_string(word_count) + " words";
    }
    if (i > 0 && bow[i - 1].word >= e.word) {
      return "entries are not sorted by word with each word once (entry " + std::to_string(i) +
             ", word " + std::to_string(e.word) + ")";
    }
    if (!std::isfinite(e.weight) || !(e.weight > 0.0F)) {
      return "entry " + std::to_string(i) + " has weight " + std::to_string(e.weight) +
             " (must be finite and > 0)";
    }
  }
  return "";
}

FeatureVector::Range FeatureVector::featuresOf(NodeId node) const {
  const auto it = std::lower_bound(nodes.begin(), nodes.end(), node);
  if (it == nodes.end() || *it != node) {
    return {};
  }
  return featuresAt(static_cast<std::size_t>(it - nodes.begin()));
}

}  // namespace ilc
