#include "intensity_loop_closure/index/bow/bow_database.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>
#include <utility>

#include "intensity_loop_closure/common/binary_io.h"

namespace ilc {
namespace {

std::string hex32(uint32_t value) {
  static const char* const kDigits = "0123456789abcdef";
  std::string out = "0x00000000";
  for (int i = 0; i < 8; ++i) {
    out[static_cast<std::size_t>(9 - i)] = kDigits[(value >> (4 * i)) & 0xFU];
  }
  return out;
}

}  // namespace

std::vector<std::string> BowQueryOptions::validate() const {
  std::vector<std::string> problems;
  if (!std::isfinite(min_score)) {
    problems.push_back("min_score = " + std::to_string(min_score) + " must be finite");
  }
  if (previous_image_id < -1) {
    problems.push_back("previous_image_id = " + std::to_string(previous_image_id) +
                       " must be -1 (the last image) or an image id");
  }
  if (!std::isfinite(min_previous_score) || min_previous_score < 0.0) {
    problems.push_back("min_previous_score = " + std::to_string(min_previous_score) +
                       " must be finite and >= 0");
  }
  return problems;
}

BowDatabase::BowDatabase(std::shared_ptr<const BowVocabulary> vocabulary)
    : vocabulary_(std::move(vocabulary)) {
  if (!vocabulary_ || vocabulary_->empty()) {
    throw std::invalid_argument("BowDatabase: needs a non-empty vocabulary");
  }
  index_.resize(vocabulary_->wordCount());
}

void BowDatabase::addUnchecked(BowVector bow) {
  const auto id = static_cast<ImageId>(images_.size());
  for (const BowEntry& e : bow) {
    index_[e.word].push_back({id, e.weight});
  }
  postings_ += bow.size();
  images_.push_back(std::move(bow));
}

ImageId BowDatabase::add(const BowVector& bow) {
  const std::string problem = bowVectorProblem(bow, vocabulary_->wordCount());
  if (!problem.empty()) {
    throw std::invalid_argument("BowDatabase::add: " + problem);
  }
  if (images_.size() >= std::numeric_limits<ImageId>::max()) {
    throw std::length_error("BowDatabase::add: the database is full");
  }
  const auto id = static_cast<ImageId>(images_.size());
  addUnchecked(bow);
  return id;
}

ImageId BowDatabase::add(const cv::Mat& descriptors) {
  return add(vocabulary_->transform(descriptors));
}

double BowDatabase::score(const BowVector& bow, ImageId image) const {
  return l1Score(bow, images_.at(image));
}

template <typename Sum, typename Term>
void BowDatabase::accumulate(const BowVector& bow, std::size_t last, Sum* sums, Term term) const {
  // Only images in a posting list of a query word are visited (the inverted file of T-RO 2012,
  // Sec. V); lists are in id order, so the images <= last are a prefix of each list.
  for (std::size_t k = 0; k < bow.size(); ++k) {
    // On a large database the start of each list is a cache miss, and so is the list itself
    // when read faster than the hardware prefetcher follows: the list two words ahead, the first
    // postings of the next one and the postings 160 ahead are asked for in advance.
    if (k + 2 < bow.size()) {
      __builtin_prefetch(&index_[bow[k + 2].word]);
    }
    if (k + 1 < bow.size()) {
      const std::vector<Posting>& next = index_[bow[k + 1].word];
      __builtin_prefetch(next.data());
      __builtin_prefetch(next.data() + 8);
    }
    const float vi = bow[k].weight;
    const std::vector<Posting>& list = index_[bow[k].word];
    if (list.empty()) {
      continue;
    }
    const Posting* const first = list.data();
    const Posting* end = first + list.size();
    if (list.back().image > last) {
      // Usually only the newest images are excluded and the cut is near the end of the list.
      for (int step = 0; step < 16 && end != first && (end - 1)->image > last; ++step) {
        --end;
      }
      if (end != first && (end - 1)->image > last) {
        end = std::upper_bound(first, end, static_cast<ImageId>(last),
                               [](ImageId image, const Posting& p) { return image < p.image; });
      }
    }
    for (const Posting* posting = first; posting != end; ++posting) {
      __builtin_prefetch(posting + 160);
      sums[posting->image] += term(vi, posting->weight);
    }
  }
}

std::vector<BowQueryResult> BowDatabase::query(const cv::Mat& descriptors,
                                               const BowQueryOptions& options) const {
  return query(vocabulary_->transform(descriptors), options);
}

std::vector<BowQueryResult> BowDatabase::query(const BowVector& bow,
                                               const BowQueryOptions& options) const {
  const auto problems = options.validate();
  if (!problems.empty()) {
    std::string message = "BowDatabase::query: invalid options:";
    for (const auto& p : problems) {
      message += " " + p + ";";
    }
    throw std::invalid_argument(message);
  }
  const std::string problem = bowVectorProblem(bow, vocabulary_->wordCount());
  if (!problem.empty()) {
    throw std::invalid_argument("BowDatabase::query: " + problem);
  }
  std::vector<BowQueryResult> results;
  if (images_.empty()) {
    return results;
  }
  double normaliser = 1.0;
  if (options.normalise_by_previous) {
    const auto previous = options.previous_image_id < 0
                              ? images_.size() - 1
                              : static_cast<std::size_t>(options.previous_image_id);
    if (previous >= images_.size()) {
      throw std::out_of_range("BowDatabase::query: previous_image_id " + std::to_string(previous) +
                              " is not in the database (" + std::to_string(images_.size()) +
                              " images)");
    }
    normaliser = l1Score(bow, images_[previous]);
    if (!(normaliser >= options.min_previous_score) || normaliser <= 0.0) {
      return results;
    }
  }
  if (options.max_image_id < 0) {
    return results;
  }
  const std::size_t last = std::min(
      images_.size() - 1, static_cast<std::size_t>(std::min<int64_t>(
                              options.max_image_id, static_cast<int64_t>(images_.size()))));

  const auto better = [](const BowQueryResult& a, const BowQueryResult& b) {
    return a.score > b.score || (a.score == b.score && a.image < b.image);
  };
  // Relative error bound of a float sum of at most bow.size() positive terms (recursive
  // summation: (n - 1) u / (1 - (n - 1) u) of the exact sum, u = 2^-24), plus that of the double
  // reference, with a margin.
  const double delta = 1.01 * static_cast<double>(bow.size()) * (0x1p-24 + 0x1p-53);
  if (options.max_results == 0 || delta > 1e-3) {
    // Every image is asked for (or a query of over 16k words, beyond the bound's use): exact
    // double sums for all of them.
    thread_local std::vector<double> sums;
    sums.assign(last + 1, 0.0);
    accumulate(bow, last, sums.data(), [](double vi, float wi) { return l1Term(vi, wi); });
    for (std::size_t image = 0; image <= last; ++image) {
      if (sums[image] < 0.0) {  // each shared word adds -2 min(v_i, w_i) < 0
        const double raw = -0.5 * sums[image];
        const double score = raw / normaliser;
        if (score >= options.min_score) {
          results.push_back({static_cast<ImageId>(image), score, raw});
        }
      }
    }
    std::sort(results.begin(), results.end(), better);
    return results;
  }

  // The best max_results: the shared words' sums of min(v_i, w_i) (= the L1 score, Eq. 2) are
  // accumulated in float, half the memory of double that the scattered additions touch, which
  // sets the cost on a large database. Only images whose float sum is within the rounding bound
  // of the max_results-th best can be among the best; they are scored again exactly, in
  // double and in the word order of l1Score(), so the result is the same as an all-double
  // evaluation, scores to the last bit.
  thread_local std::vector<float> sums;
  sums.assign(last + 1, 0.0F);
  accumulate(bow, last, sums.data(), [](float vi, float wi) { return std::min(vi, wi); });
  const std::size_t keep = options.max_results;
  // Images with exact sum S and float sum F: F (1 - delta) <= S <= F (1 + delta), so only those
  // with F >= (1 - 3 delta) times the keep-th largest F can be among the best. One pass keeps
  // the keep largest sums in a min-heap and collects every image at or above the gate the heap
  // gives so far (it only rises); the final gate sorts them out.
  const auto gate_of = [delta](float kth) {
    const double gate = static_cast<double>(kth) * (1.0 - 3.0 * delta);
    auto g = static_cast<float>(gate);
    return static_cast<double>(g) > gate ? std::nextafter(g, 0.0F) : g;
  };
  std::vector<float> best;  // min-heap of the keep largest sums
  best.reserve(keep);
  std::vector<ImageId> candidates;
  float gate = std::numeric_limits<float>::denorm_min();
  const float* const sum = sums.data();
  for (std::size_t image = 0; image <= last; ++image) {
    const float f = sum[image];
    if (f < gate) {
      continue;
    }
    candidates.push_back(static_cast<ImageId>(image));
    if (best.size() < keep) {
      best.push_back(f);
      std::push_heap(best.begin(), best.end(), std::greater<>());
    } else if (f > best.front()) {
      std::pop_heap(best.begin(), best.end(), std::greater<>());
      best.back() = f;
      std::push_heap(best.begin(), best.end(), std::greater<>());
    } else {
      continue;
    }
    if (best.size() == keep) {
      gate = std::max(gate, gate_of(best.front()));
    }
  }
  if (candidates.empty()) {
    return results;
  }
  // The exact score of a candidate walks its vector against the query's weights by word (0 for
  // words not in the query, whose term is then exactly 0): the sum of l1Score() without the
  // merge's branches.
  thread_local std::vector<float> query_weight;
  if (query_weight.size() < vocabulary_->wordCount()) {
    query_weight.assign(vocabulary_->wordCount(), 0.0F);
  }
  struct QueryWeights {  // set for the query's words, and 0 again however the scope is left
    std::vector<float>& weight;
    const BowVector& bow;
    QueryWeights(std::vector<float>& w, const BowVector& b) : weight(w), bow(b) {
      for (const BowEntry& e : bow) weight[e.word] = e.weight;
    }
    ~QueryWeights() {
      for (const BowEntry& e : bow) weight[e.word] = 0.0F;
    }
    QueryWeights(const QueryWeights&) = delete;
    QueryWeights& operator=(const QueryWeights&) = delete;
  } const set(query_weight, bow);
  const auto exact = [&](const BowVector& image) {
    double total = 0.0;
    for (const BowEntry& e : image) total += l1Term(query_weight[e.word], e.weight);
    return -0.5 * total;
  };
  for (const ImageId image : candidates) {
    if (sum[image] >= gate) {
      const double raw = exact(images_[image]);
      const double score = raw / normaliser;
      if (score >= options.min_score) {
        results.push_back({image, score, raw});
      }
    }
  }
  if (results.size() > keep) {
    const auto middle = results.begin() + static_cast<std::ptrdiff_t>(keep);
    std::partial_sort(results.begin(), middle, results.end(), better);
    results.erase(middle, results.end());
  } else {
    std::sort(results.begin(), results.end(), better);
  }
  return results;
}

void BowDatabase::clear() {
  for (auto& list : index_) {
    list.clear();
  }
  images_.clear();
  postings_ = 0;
}

std::vector<uint8_t> BowDatabase::toBytes() const {
  BinaryWriter out;
  out.reserve(64 + 8 * images_.size() + 8 * postings_);
  out.put<uint32_t>(vocabulary_->checksum());
  out.put<uint64_t>(vocabulary_->wordCount());
  out.put<uint8_t>(static_cast<uint8_t>(vocabulary_->format().kind));
  out.put<uint32_t>(static_cast<uint32_t>(vocabulary_->format().size));
  std::vector<uint64_t> offsets;
  offsets.reserve(images_.size() + 1);
  std::vector<uint32_t> words;
  std::vector<float> weights;
  words.reserve(postings_);
  weights.reserve(postings_);
  offsets.push_back(0);
  for (const BowVector& bow : images_) {
    for (const BowEntry& e : bow) {
      words.push_back(e.word);
      weights.push_back(e.weight);
    }
    offsets.push_back(words.size());
  }
  out.putVector(offsets);
  out.putVector(words);
  out.putVector(weights);
  return makeEnvelope(kMagic, kVersion, out.buffer());
}

void BowDatabase::save(const std::string& path) const { writeFileAtomic(path, toBytes()); }

BowDatabase BowDatabase::load(const std::string& path,
                              std::shared_ptr<const BowVocabulary> vocabulary) {
  return fromBytes(readFile(path), "'" + path + "'", std::move(vocabulary));
}

BowDatabase BowDatabase::fromBytes(const std::vector<uint8_t>& bytes, const std::string& what,
                                   std::shared_ptr<const BowVocabulary> vocabulary) {
  return fromBytes(bytes.data(), bytes.size(), what, std::move(vocabulary));
}

BowDatabase BowDatabase::fromBytes(const uint8_t* bytes, std::size_t length,
                                   const std::string& what,
                                   std::shared_ptr<const BowVocabulary> vocabulary) {
  BowDatabase db(std::move(vocabulary));
  const EnvelopeView payload = viewEnvelope(bytes, length, kMagic, kVersion, what);
  BinaryReader in(payload.payload, payload.size, what);
  const auto checksum = in.get<uint32_t>();
  const auto word_count = in.get<uint64_t>();
  const auto kind = in.get<uint8_t>();
  const auto size = in.get<uint32_t>();
  const BowVocabulary& v = *db.vocabulary_;
  if (checksum != v.checksum() || word_count != v.wordCount() ||
      kind != static_cast<uint8_t>(v.format().kind) ||
      size != static_cast<uint32_t>(v.format().size)) {
    DescriptorFormat stored;
    stored.kind = static_cast<DescriptorKind>(kind);
    stored.size = static_cast<int>(size);
    throw FormatError(what + ": the database was built with another vocabulary (checksum " +
                      hex32(checksum) + ", " + std::to_string(word_count) + " words, " +
                      (kind <= 1 ? stored.toString() : "unknown descriptors") +
                      "); the vocabulary given has checksum " + hex32(v.checksum()) + ", " +
                      std::to_string(v.wordCount()) + " words, " + v.format().toString());
  }
  constexpr std::size_t kAny = std::numeric_limits<std::size_t>::max();
  const auto offsets = in.getVector<uint64_t>(kAny);
  const auto words = in.getVector<uint32_t>(kAny);
  const auto weights = in.getVector<float>(kAny);
  if (in.remaining() != 0) {
    in.fail(std::to_string(in.remaining()) + " unexpected bytes after the images");
  }
  if (offsets.empty() || offsets.front() != 0 || offsets.back() != words.size() ||
      weights.size() != words.size()) {
    throw FormatError(what + ": inconsistent image table (" + std::to_string(offsets.size()) +
                      " offsets, " + std::to_string(words.size()) + " words, " +
                      std::to_string(weights.size()) + " weights)");
  }
  const std::size_t images = offsets.size() - 1;
  if (images >= std::numeric_limits<ImageId>::max()) {
    throw FormatError(what + ": too many images");
  }
  db.images_.reserve(images);
  for (std::size_t i = 0; i < images; ++i) {
    if (offsets[i + 1] < offsets[i] || offsets[i + 1] > words.size()) {
      throw FormatError(what + ": image " + std::to_string(i) + " has a bad offset");
    }
    BowVector bow;
    bow.reserve(static_cast<std::size_t>(offsets[i + 1] - offsets[i]));
    for (auto e = static_cast<std::size_t>(offsets[i]); e < offsets[i + 1]; ++e) {
      bow.push_back({words[e], weights[e]});
    }
    const std::string problem = bowVectorProblem(bow, v.wordCount());
    if (!problem.empty()) {
      throw FormatError(what + ": image " + std::to_string(i) + ": " + problem);
    }
    db.addUnchecked(std::move(bow));
  }
  return db;
}

}  // namespace ilc
