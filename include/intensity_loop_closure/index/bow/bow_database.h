#pragma once
/// @file bow_database.h
/// @brief Image database of DBoW2 (Galvez-Lopez & Tardos, T-RO 2012, Sec. V): an inverted index
/// from each word to the images containing it and their weights, queried with the L1 score
/// (Eq. 2) over the images that share words with the query only, optionally normalised by the
/// score against the previous scan (Eq. 3).

#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "intensity_loop_closure/index/bow/bow_vector.h"
#include "intensity_loop_closure/index/bow/bow_vocabulary.h"

namespace ilc {

/// @brief Index of an image in the database: 0, 1, 2, ... in the order of add().
using ImageId = uint32_t;

/// @brief How a query ranks and filters the images.
struct BowQueryOptions {
  std::size_t max_results = 10;  ///< best results returned; 0 = all that pass min_score
  double min_score = 0.0;        ///< results need score >= this (the normalised one if used)
  /// Only images with id <= this take part (inclusive); negative: none. Images are indexed in
  /// id order, so the most recent ones cost nothing to exclude (paper: the last 120 scans).
  int64_t max_image_id = std::numeric_limits<int64_t>::max();
  /// Divide scores by s(v_t, v_prev), the query's score against the previous scan (Eq. 3), so
  /// that scores are comparable across places with more or less distinctive words.
  bool normalise_by_previous = false;
  int64_t previous_image_id = -1;     ///< the previous scan; -1: the most recently added image
  double min_previous_score = 0.005;  ///< below this s(v_t, v_prev) the normalisation is not
                                      ///< trusted and the query returns no results

  /// @brief Problems with the values, one message each; empty when valid.
  std::vector<std::string> validate() const;
};

/// @brief One image returned by a query.
struct BowQueryResult {
  ImageId image = 0;
  double score = 0.0;      ///< raw L1 score, or divided by s(v_t, v_prev) when normalising
  double raw_score = 0.0;  ///< L1 score in [0, 1]
};

/// @brief Inverted-file database of bag-of-words vectors for one vocabulary. Not thread-safe for
/// concurrent add() and query(); concurrent queries are safe.
class BowDatabase {
 public:
  /// @brief Magic number and version of the file format.
  static constexpr char kMagic[9] = "ILCBOWDB";
  static constexpr uint32_t kVersion = 1;

  /// @brief An empty database for @p vocabulary (throws std::invalid_argument when null or
  /// empty).
  explicit BowDatabase(std::shared_ptr<const BowVocabulary> vocabulary);

  /// @brief Adds an image's vector; returns its id (= size() before the call). Throws
  /// std::invalid_argument when it is not a valid vector of this vocabulary
  /// (see bowVectorProblem()).
  ImageId add(const BowVector& bow);
  /// @brief Transforms @p descriptors with the vocabulary and adds the result.
  ImageId add(const cv::Mat& descriptors);

  /// @brief The images sharing words with @p bow, best first (ties: lower id first), with
  /// score >= min_score, at most max_results. The score is accumulated word by word over the
  /// inverted index, s = -1/2 sum over shared words of (|v_i - w_i| - |v_i| - |w_i|), so images
  /// without a shared word are never visited. The cost is one addition per posting of the query's
  /// words; the sums are kept per thread (4 bytes per image, 8 when max_results is 0, and 4 per
  /// word) and reused. With max_results set they are floats, and the images that can be among
  /// the best by the float sums' rounding bound are scored again in double: the results are
  /// those of an all-double evaluation, bit for bit. Throws std::invalid_argument for invalid
  /// options or an invalid vector, std::out_of_range for a previous_image_id not in the
  /// database.
  std::vector<BowQueryResult> query(const BowVector& bow,
                                    const BowQueryOptions& options = {}) const;
  /// @brief Transforms @p descriptors and queries.
  std::vector<BowQueryResult> query(const cv::Mat& descriptors,
                                    const BowQueryOptions& options = {}) const;

  /// @brief L1 score of @p bow against image @p image (throws std::out_of_range).
  double score(const BowVector& bow, ImageId image) const;

  std::size_t size() const { return images_.size(); }
  bool empty() const { return images_.empty(); }
  /// @brief The vector of image @p image (throws std::out_of_range).
  const BowVector& bowVector(ImageId image) const { return images_.at(image); }
  /// @brief Entries of the inverted index (sum of the images' vector sizes).
  std::size_t postingCount() const { return postings_; }
  const BowVocabulary& vocabulary() const { return *vocabulary_; }
  const std::shared_ptr<const BowVocabulary>& vocabularyPtr() const { return vocabulary_; }
  /// @brief Removes every image; ids start at 0 again.
  void clear();

  /// @brief Writes the database atomically: the vocabulary's checksum, word count and
  /// descriptor format, then every image's vector (envelope with magic, version, CRC-32).
  /// Throws IoError.
  void save(const std::string& path) const;
  /// @brief The bytes save() writes.
  std::vector<uint8_t> toBytes() const;
  /// @brief Reads a database written by save() for @p vocabulary. Throws FormatError when the
  /// file is malformed or was built with another vocabulary (checksum, word count or descriptor
  /// format differ), IoError on I/O failure.
  static BowDatabase load(const std::string& path, std::shared_ptr<const BowVocabulary> vocabulary);
  /// @brief Same from bytes in memory; @p what names them in errors.
  static BowDatabase fromBytes(const std::vector<uint8_t>& bytes, const std::string& what,
                               std::shared_ptr<const BowVocabulary> vocabulary);
  /// @brief The same from @p length bytes at @p bytes (no copy of them).
  static BowDatabase fromBytes(const uint8_t* bytes, std::size_t length, const std::string& what,
                               std::shared_ptr<const BowVocabulary> vocabulary);

 private:
  /// One image in the posting list of a word.
  struct Posting {
    ImageId image;
    float weight;
  };

  void addUnchecked(BowVector bow);
  /// Adds term(v_i, w_i) to sums[image] for each shared word of @p bow and every image <= last.
  template <typename Sum, typename Term>
  void accumulate(const BowVector& bow, std::size_t last, Sum* sums, Term term) const;

  std::shared_ptr<const BowVocabulary> vocabulary_;
  std::vector<std::vector<Posting>> index_;  ///< per word, ascending image id
  std::vector<BowVector> images_;
  std::size_t postings_ = 0;
};

}  // namespace ilc
