#include "intensity_loop_closure/index/hbst/hbst_index.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>
#include <utility>

#include "intensity_loop_closure/common/binary_io.h"
#include "intensity_loop_closure/common/descriptor_distance.h"

namespace ilc {
namespace {

constexpr char kMagic[9] = "ILCHBST1";
constexpr uint32_t kVersion = 1;
constexpr std::size_t kAllocatorOverhead = 16;  // bytes per heap block, glibc estimate
// A leaf array grows by an eighth: children of a split start exactly sized and grow a few
// records at a time, so the slack stays near 6 % instead of the 25-50 % of doubling.
constexpr std::size_t kGrowthDivisor = 8;
constexpr std::size_t kMinGrowth = 2;

void throwIfInvalid(const HbstConfig& config) {
  const auto problems = config.validate();
  if (!problems.empty()) {
    std::string text = "invalid HbstConfig:";
    for (const auto& p : problems) {
      text += " " + p + ";";
    }
    throw std::invalid_argument(text);
  }
}

}  // namespace

std::vector<std::string> HbstConfig::validate() const {
  std::vector<std::string> problems;
  if (max_leaf_size < 1 || max_leaf_size > (std::size_t{1} << 24)) {
    problems.push_back("max_leaf_size must be in [1, 16777216] descriptors (got " +
                       std::to_string(max_leaf_size) + ")");
  }
  if (!(max_imbalance > 0.0 && max_imbalance <= 0.5)) {
    problems.push_back("max_imbalance must be in (0, 0.5] (got " + std::to_string(max_imbalance) +
                       ")");
  }
  if (!(split_retry_growth >= 0.0 && split_retry_growth <= 16.0)) {
    problems.push_back("split_retry_growth must be in [0, 16] (got " +
                       std::to_string(split_retry_growth) + ")");
  }
  return problems;
}

bool HbstConfig::operator==(const HbstConfig& other) const {
  return max_leaf_size == other.max_leaf_size && max_imbalance == other.max_imbalance &&
         match_distance == other.match_distance && split_retry_growth == other.split_retry_growth;
}

// Access to the private layout for the matching kernels, which are free functions so that each
// can carry its own target attribute.
struct HbstKernels {
  using Node = HbstIndex::Node;
  using Nodes = decltype(HbstIndex::nodes_);

  static ILC_ALWAYS_INLINE uint32_t descend(const Nodes& nodes, uint32_t n, const uint64_t* words) {
    while (nodes[n].child != HbstIndex::kLeafMark) {
      const uint32_t bit = nodes[n].value;
      n = nodes[n].child + static_cast<uint32_t>((words[bit >> 6U] >> (bit & 63U)) & 1U);
    }
    return n;
  }

  template <std::size_t W>
  static ILC_ALWAYS_INLINE uint32_t distance(const uint64_t* a, const uint64_t* b,
                                             std::size_t words) {
    uint32_t d = 0;
    if constexpr (W > 0) {
      for (std::size_t k = 0; k < W; ++k) {
        d += popcount64(a[k] ^ b[k]);
      }
    } else {
      for (std::size_t k = 0; k < words; ++k) {
        d += popcount64(a[k] ^ b[k]);
      }
    }
    return d;
  }

  static constexpr std::size_t kLanes = 16;

  // Descends @p lanes descriptors together, one level at a time for the whole group: the node
  // loads of different descriptors are independent, so their cache misses overlap instead of
  // queueing up one descent after the other (the tree of a large database is far bigger than
  // the caches).
  static ILC_ALWAYS_INLINE void descendLanes(const Nodes& nodes, const uint64_t* packed,
                                             std::size_t words, std::size_t lanes, uint32_t* cur) {
    for (std::size_t l = 0; l < lanes; ++l) {
      cur[l] = 0;
    }
    for (bool moving = true; moving;) {
      moving = false;
      for (std::size_t l = 0; l < lanes; ++l) {
        const Node node = nodes[cur[l]];
        if (node.child != HbstIndex::kLeafMark) {
          const uint64_t* q = packed + l * words;
          cur[l] =
              node.child + static_cast<uint32_t>((q[node.value >> 6U] >> (node.value & 63U)) & 1U);
          moving = true;
        }
      }
    }
  }

  // The leaf each of @p count packed descriptors reaches, in groups of kLanes.
  static void descendAll(const Nodes& nodes, const uint64_t* packed, std::size_t words,
                         std::size_t count, uint32_t* out) {
    for (std::size_t base = 0; base < count; base += kLanes) {
      descendLanes(nodes, packed + base * words, words, std::min(kLanes, count - base), out + base);
    }
  }

  // W: words per descriptor known at compile time (0: runtime).
  template <std::size_t W>
  static ILC_ALWAYS_INLINE void matchAll(const HbstIndex& index, uint64_t image_id_end,
                                         HbstQueryResult& r) {
    // Query descriptors go down in groups of kLanes (see descendLanes); their leaf arrays are
    // then prefetched together before they are scanned.
    const std::size_t words = W > 0 ? W : index.words_;
    const std::size_t stride = words + 1;
    const Nodes& nodes = index.nodes_;
    const uint32_t tau = index.config_.match_distance;
    const std::size_t count = r.query_count;
    const uint64_t* packed = r.packed_.data();
    r.leaf_nodes_.resize(count);
    std::size_t comparisons = 0;
    for (std::size_t base = 0; base < count; base += kLanes) {
      const std::size_t lanes = std::min(kLanes, count - base);
      uint32_t* cur = r.leaf_nodes_.data() + base;
      descendLanes(nodes, packed + base * words, words, lanes, cur);
      const HbstIndex::Leaf* leaf[kLanes];
      for (std::size_t l = 0; l < lanes; ++l) {
        leaf[l] = &index.leaves_[nodes[cur[l]].value];
        __builtin_prefetch(leaf[l]);
      }
      for (std::size_t l = 0; l < lanes; ++l) {
        const auto* first = reinterpret_cast<const char*>(leaf[l]->records.data());
        __builtin_prefetch(first);
        __builtin_prefetch(first + 64);
      }
      for (std::size_t l = 0; l < lanes; ++l) {
        const std::size_t i = base + l;
        const uint64_t* q = packed + i * words;
        const std::vector<uint64_t>& records = leaf[l]->records;
        const std::size_t m = records.size() / stride;
        const uint64_t* rec = records.data();
        comparisons += m;
        for (std::size_t j = 0; j < m; ++j, rec += stride) {
          const uint32_t d = distance<W>(q, rec, words);
          if (d <= tau) {
            // The image bound is tested only on pairs within τ, so excluding recent images
            // adds no work to the scan.
            const uint64_t tag = rec[words];
            const auto image = static_cast<uint32_t>(tag >> 32U);
            if (image < image_id_end) {
              r.raw_.push_back(
                  {static_cast<uint32_t>(i), image, static_cast<uint32_t>(tag & 0xFFFFFFFFU), d});
            }
          }
        }
      }
    }
    r.comparisons = comparisons;
  }
};

namespace {

// The matching loop for 256-bit (ORB), 512-bit (BRISK) and other descriptors, each compiled
// with and without POPCNT (ILC_POPCNT_CLONES, as every Hamming loop of the package).
ILC_POPCNT_CLONES void match256(const HbstIndex& index, uint64_t image_id_end,
                                HbstQueryResult& result) {
  HbstKernels::matchAll<4>(index, image_id_end, result);
}
ILC_POPCNT_CLONES void match512(const HbstIndex& index, uint64_t image_id_end,
                                HbstQueryResult& result) {
  HbstKernels::matchAll<8>(index, image_id_end, result);
}
ILC_POPCNT_CLONES void matchAnyWidth(const HbstIndex& index, uint64_t image_id_end,
                                     HbstQueryResult& result) {
  HbstKernels::matchAll<0>(index, image_id_end, result);
}

}  // namespace

HbstIndex::HbstIndex(std::size_t descriptor_bits, const HbstConfig& config)
    : bits_(descriptor_bits),
      words_((descriptor_bits + 63) / 64),
      stride_(words_ + 1),
      config_(config) {
  if (descriptor_bits == 0 || descriptor_bits % 8 != 0 || descriptor_bits > kMaxDescriptorBits) {
    throw std::invalid_argument("HbstIndex: descriptor_bits must be a multiple of 8 in [8, " +
                                std::to_string(kMaxDescriptorBits) + "] (got " +
                                std::to_string(descriptor_bits) + ")");
  }
  throwIfInvalid(config_);
  clear();
  selectKernel();
}

void HbstIndex::selectKernel() {
  kernel_ = words_ == 4 ? &match256 : words_ == 8 ? &match512 : &matchAnyWidth;
}

void HbstIndex::clear() {
  nodes_.clear();
  nodes_.push_back(Node{0, kLeafMark});
  parents_.clear();
  parents_.push_back(0);
  leaves_.clear();
  leaves_.push_back(Leaf{});
  descriptor_count_ = 0;
}

void HbstIndex::checkInput(const uint8_t* data, std::size_t count, std::size_t bytes) const {
  if (bytes != descriptorBytes()) {
    throw std::invalid_argument("HbstIndex: descriptors of " + std::to_string(bytes) +
                                " bytes given to an index of " + std::to_string(descriptorBytes()) +
                                "-byte descriptors");
  }
  if (count > 0 && data == nullptr) {
    throw std::invalid_argument("HbstIndex: null descriptor data");
  }
  if (count > UINT32_MAX) {
    throw std::invalid_argument("HbstIndex: more than 2^32-1 descriptors in one image");
  }
}

void HbstIndex::checkMat(const cv::Mat& descriptors) const {
  if (descriptors.empty()) {
    return;
  }
  if (descriptors.type() != CV_8UC1 || descriptors.dims != 2 ||
      static_cast<std::size_t>(descriptors.cols) != descriptorBytes()) {
    throw std::invalid_argument("HbstIndex: descriptors must be a CV_8UC1 matrix of " +
                                std::to_string(descriptorBytes()) + " columns (got type " +
                                std::to_string(descriptors.type()) + ", " +
                                std::to_string(descriptors.cols) + " columns)");
  }
}

std::size_t HbstIndex::matRows(const cv::Mat& descriptors) {
  return descriptors.empty() ? 0 : static_cast<std::size_t>(descriptors.rows);
}

void HbstIndex::packInto(const uint8_t* data, std::size_t count, std::size_t stride,
                         std::vector<uint64_t>& out) const {
  out.resize(count * words_);
  const std::size_t bytes = descriptorBytes();
  const std::size_t full = bytes / 8;
  for (std::size_t r = 0; r < count; ++r) {
    const uint8_t* row = data + r * stride;
    uint64_t* dst = out.data() + r * words_;
    for (std::size_t w = 0; w < full; ++w) {
      // Explicit little-endian assembly: the bit numbering is the same on every host, and
      // compilers turn this into one load on little-endian ones.
      const uint8_t* b = row + 8 * w;
      dst[w] = static_cast<uint64_t>(b[0]) | (static_cast<uint64_t>(b[1]) << 8U) |
               (static_cast<uint64_t>(b[2]) << 16U) | (static_cast<uint64_t>(b[3]) << 24U) |
               (static_cast<uint64_t>(b[4]) << 32U) | (static_cast<uint64_t>(b[5]) << 40U) |
               (static_cast<uint64_t>(b[6]) << 48U) | (static_cast<uint64_t>(b[7]) << 56U);
    }
    if (full < words_) {
      uint64_t v = 0;
      for (std::size_t b = 8 * full; b < bytes; ++b) {
        v |= static_cast<uint64_t>(row[b]) << (8U * (b - 8 * full));
      }
      dst[full] = v;
    }
  }
}

void HbstIndex::checkImageId(uint64_t image_id) {
  if (image_id > kMaxImageId) {
    throw std::invalid_argument("HbstIndex: image id " + std::to_string(image_id) +
                                " exceeds the limit " + std::to_string(kMaxImageId));
  }
}

void HbstIndex::add(uint64_t image_id, const uint8_t* data, std::size_t count,
                    std::size_t bytes_per_descriptor, const uint32_t* payloads) {
  checkInput(data, count, bytes_per_descriptor);
  checkImageId(image_id);
  packInto(data, count, bytes_per_descriptor, add_packed_);
  add_leaves_.resize(count);
  HbstKernels::descendAll(nodes_, add_packed_.data(), words_, count, add_leaves_.data());
  insertAll(image_id, count, add_packed_.data(), add_leaves_.data(), payloads);
}

void HbstIndex::add(uint64_t image_id, const cv::Mat& descriptors) {
  checkMat(descriptors);
  checkImageId(image_id);
  const std::size_t count = matRows(descriptors);
  packInto(descriptors.data, count, count > 0 ? descriptors.step[0] : 0, add_packed_);
  add_leaves_.resize(count);
  HbstKernels::descendAll(nodes_, add_packed_.data(), words_, count, add_leaves_.data());
  insertAll(image_id, count, add_packed_.data(), add_leaves_.data(), nullptr);
}

void HbstIndex::insertAll(uint64_t image_id, std::size_t count, const uint64_t* packed,
                          const uint32_t* start_nodes, const uint32_t* payloads) {
  for (std::size_t i = 0; i < count; ++i) {
    const uint64_t payload = payloads != nullptr ? payloads[i] : static_cast<uint64_t>(i);
    // Descent resumes at the leaf found beforehand for this descriptor; a split made by an
    // earlier descriptor of the same image turns that leaf into an inner node, and descent
    // simply continues from there.
    insertPacked(start_nodes[i], packed + i * words_, (image_id << 32U) | payload);
  }
}

void HbstIndex::runQuery(uint64_t image_id_end, HbstQueryResult& result) const {
  result.raw_.clear();
  result.images.clear();
  result.matches.clear();
  result.comparisons = 0;
  if (result.query_count == 0) {
    result.leaf_nodes_.clear();
    return;
  }
  kernel_(*this, image_id_end, result);

  // Group the pairs by image with one sort of 64-bit keys; the raw index in the low half keeps
  // query order (and leaf order, i.e. insertion order, for ties) within an image.
  const auto& raw = result.raw_;
  if (raw.size() > UINT32_MAX) {
    throw std::length_error("HbstIndex: more than 2^32 matched pairs in one query");
  }
  auto& keys = result.keys_;
  keys.resize(raw.size());
  for (std::size_t i = 0; i < raw.size(); ++i) {
    keys[i] = (static_cast<uint64_t>(raw[i].image_id) << 32U) | i;
  }
  std::sort(keys.begin(), keys.end());
  const double inv_count = 1.0 / static_cast<double>(result.query_count);
  std::size_t k = 0;
  while (k < keys.size()) {
    const auto image = static_cast<uint32_t>(keys[k] >> 32U);
    HbstImageScore score;
    score.image_id = image;
    score.first_match = result.matches.size();
    for (; k < keys.size() && static_cast<uint32_t>(keys[k] >> 32U) == image; ++k) {
      const auto& m = raw[static_cast<std::size_t>(keys[k] & 0xFFFFFFFFU)];
      if (result.matches.size() > score.first_match &&
          result.matches.back().query_index == m.query_index) {
        if (m.distance < result.matches.back().distance) {
          result.matches.back().payload = m.payload;
          result.matches.back().distance = m.distance;
        }
        continue;
      }
      result.matches.push_back(HbstMatch{image, m.query_index, m.payload, m.distance});
    }
    score.matched_count = static_cast<uint32_t>(result.matches.size() - score.first_match);
    score.score = static_cast<double>(score.matched_count) * inv_count;
    result.images.push_back(score);
  }
  std::sort(result.images.begin(), result.images.end(),
            [](const HbstImageScore& a, const HbstImageScore& b) {
              return a.matched_count != b.matched_count ? a.matched_count > b.matched_count
                                                        : a.image_id < b.image_id;
            });
}

void HbstIndex::match(const uint8_t* data, std::size_t count, std::size_t bytes_per_descriptor,
                      uint64_t image_id_end, HbstQueryResult& result) const {
  checkInput(data, count, bytes_per_descriptor);
  packInto(data, count, bytes_per_descriptor, result.packed_);
  result.query_count = count;
  runQuery(image_id_end, result);
}

void HbstIndex::match(const cv::Mat& descriptors, uint64_t image_id_end,
                      HbstQueryResult& result) const {
  checkMat(descriptors);
  const std::size_t count = matRows(descriptors);
  packInto(descriptors.data, count, count > 0 ? descriptors.step[0] : 0, result.packed_);
  result.query_count = count;
  runQuery(image_id_end, result);
}

HbstQueryResult HbstIndex::match(const cv::Mat& descriptors, uint64_t image_id_end) const {
  HbstQueryResult result;
  match(descriptors, image_id_end, result);
  return result;
}

void HbstIndex::matchAndAdd(uint64_t image_id, const uint8_t* data, std::size_t count,
                            std::size_t bytes_per_descriptor, uint64_t image_id_end,
                            HbstQueryResult& result, const uint32_t* payloads) {
  checkInput(data, count, bytes_per_descriptor);
  checkImageId(image_id);
  packInto(data, count, bytes_per_descriptor, result.packed_);
  result.query_count = count;
  runQuery(image_id_end, result);
  insertAll(image_id, count, result.packed_.data(), result.leaf_nodes_.data(), payloads);
}

void HbstIndex::matchAndAdd(uint64_t image_id, const cv::Mat& descriptors, uint64_t image_id_end,
                            HbstQueryResult& result) {
  checkMat(descriptors);
  checkImageId(image_id);
  const std::size_t count = matRows(descriptors);
  packInto(descriptors.data, count, count > 0 ? descriptors.step[0] : 0, result.packed_);
  result.query_count = count;
  runQuery(image_id_end, result);
  insertAll(image_id, count, result.packed_.data(), result.leaf_nodes_.data(), nullptr);
}

void HbstIndex::insertPacked(uint32_t start_node, const uint64_t* words, uint64_t tag) {
  const uint32_t n = HbstKernels::descend(nodes_, start_node, words);
  Leaf& leaf = leaves_[nodes_[n].value];
  std::vector<uint64_t>& records = leaf.records;
  if (records.size() + stride_ > records.capacity()) {
    const std::size_t count = records.size() / stride_;
    records.reserve((count + std::max(kMinGrowth, count / kGrowthDivisor)) * stride_);
  }
  records.insert(records.end(), words, words + words_);
  records.push_back(tag);
  ++descriptor_count_;
  const std::size_t size = records.size() / stride_;
  if (size > config_.max_leaf_size && size >= leaf.retry_at) {
    splitFrom(n);
  }
}

void HbstIndex::splitFrom(uint32_t node_index) {
  // A split child can itself exceed N_max (a leaf that grew while it could not split), so keep
  // splitting until every new leaf fits or cannot split.
  split_stack_.assign(1, node_index);
  while (!split_stack_.empty()) {
    const uint32_t n = split_stack_.back();
    split_stack_.pop_back();
    if (!trySplit(n)) {
      continue;
    }
    for (uint32_t c = nodes_[n].child; c <= nodes_[n].child + 1; ++c) {
      const Leaf& leaf = leaves_[nodes_[c].value];
      if (leaf.records.size() / stride_ > config_.max_leaf_size) {
        split_stack_.push_back(c);
      }
    }
  }
}

bool HbstIndex::trySplit(uint32_t node_index) {
  const uint32_t leaf_index = nodes_[node_index].value;
  const std::size_t count = leaves_[leaf_index].records.size() / stride_;

  used_bits_.assign(words_, 0);
  for (uint32_t n = node_index; n != 0;) {
    n = parents_[n];
    const uint32_t bit = nodes_[n].value;
    used_bits_[bit >> 6U] |= uint64_t{1} << (bit & 63U);
  }
  // Count the set records of all bits at once with bit-sliced counters: plane k holds bit k of
  // every bit position's count, and adding a record is a ripple-carry add of its words, which
  // usually stops after a plane or two; a few times faster than visiting every set bit.
  std::size_t planes = 1;
  while ((std::size_t{1} << planes) <= count) {
    ++planes;
  }
  bit_planes_.assign(planes * words_, 0);
  {
    const uint64_t* rec = leaves_[leaf_index].records.data();
    for (std::size_t j = 0; j < count; ++j, rec += stride_) {
      for (std::size_t w = 0; w < words_; ++w) {
        uint64_t carry = rec[w];
        for (std::size_t k = 0; carry != 0; ++k) {
          uint64_t& plane = bit_planes_[k * words_ + w];
          const uint64_t next = plane & carry;
          plane ^= carry;
          carry = next;
        }
      }
    }
  }
  bit_counts_.assign(words_ * 64, 0);
  for (std::size_t bit = 0; bit < bits_; ++bit) {
    uint32_t c = 0;
    for (std::size_t k = 0; k < planes; ++k) {
      c |= static_cast<uint32_t>((bit_planes_[k * words_ + (bit >> 6U)] >> (bit & 63U)) & 1U) << k;
    }
    bit_counts_[bit] = c;
  }
  // |0.5 - p| = |2c - n| / 2n: compare the integer |2c - n| to pick the bit (ties: lowest index)
  // and compute the imbalance once, so that the threshold test is exact at p = 0.5 +- δ.
  std::size_t best_bit = bits_;
  std::size_t best_diff = SIZE_MAX;
  for (std::size_t bit = 0; bit < bits_; ++bit) {
    if ((used_bits_[bit >> 6U] >> (bit & 63U)) & 1U) {
      continue;
    }
    const std::size_t twice = 2 * static_cast<std::size_t>(bit_counts_[bit]);
    const std::size_t diff = twice > count ? twice - count : count - twice;
    if (diff < best_diff) {
      best_diff = diff;
      best_bit = bit;
    }
  }
  const bool splits =
      best_bit < bits_ &&
      static_cast<double>(best_diff) / (2.0 * static_cast<double>(count)) < config_.max_imbalance;
  if (!splits) {
    const double grow = std::floor(static_cast<double>(count) * config_.split_retry_growth);
    const double next = static_cast<double>(count) + std::max(1.0, grow);
    leaves_[leaf_index].retry_at =
        next >= static_cast<double>(UINT32_MAX) ? UINT32_MAX : static_cast<uint32_t>(next);
    return false;
  }
  if (nodes_.size() > static_cast<std::size_t>(UINT32_MAX) - 3) {
    throw std::length_error("HbstIndex: node count limit reached");
  }

  const std::size_t set_count = bit_counts_[best_bit];
  std::vector<uint64_t> left;
  std::vector<uint64_t> right;
  left.reserve((count - set_count) * stride_);
  right.reserve(set_count * stride_);
  {
    const std::vector<uint64_t>& records = leaves_[leaf_index].records;
    const std::size_t w = best_bit >> 6U;
    const std::size_t shift = best_bit & 63U;
    for (std::size_t j = 0; j < count; ++j) {
      const auto first = records.begin() + static_cast<std::ptrdiff_t>(j * stride_);
      std::vector<uint64_t>& side =
          ((first[static_cast<std::ptrdiff_t>(w)] >> shift) & 1U) ? right : left;
      side.insert(side.end(), first, first + static_cast<std::ptrdiff_t>(stride_));
    }
  }
  const auto right_leaf = static_cast<uint32_t>(leaves_.size());
  const auto child = static_cast<uint32_t>(nodes_.size());
  leaves_[leaf_index].records = std::move(left);
  leaves_[leaf_index].retry_at = 0;
  leaves_.push_back(Leaf{std::move(right), 0});
  nodes_[node_index] = Node{static_cast<uint32_t>(best_bit), child};
  nodes_.push_back(Node{leaf_index, kLeafMark});
  nodes_.push_back(Node{right_leaf, kLeafMark});
  parents_.push_back(node_index);
  parents_.push_back(node_index);
  return true;
}

HbstNodeInfo HbstIndex::node(std::size_t index) const {
  if (index >= nodes_.size()) {
    throw std::out_of_range("HbstIndex::node: index " + std::to_string(index) + " of " +
                            std::to_string(nodes_.size()));
  }
  HbstNodeInfo info;
  const Node& n = nodes_[index];
  info.leaf = n.child == kLeafMark;
  if (info.leaf) {
    info.leaf_size = leaves_[n.value].records.size() / stride_;
  } else {
    info.split_bit = n.value;
    info.left = n.child;
    info.right = n.child + 1;
  }
  return info;
}

HbstTreeStats HbstIndex::stats() const {
  HbstTreeStats s;
  s.descriptors = descriptor_count_;
  s.leaves = leaves_.size();
  // Children always come after their parent, so one forward pass gives every depth.
  std::vector<uint32_t> depth(nodes_.size(), 0);
  double depth_sum = 0.0;
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    if (i > 0) {
      depth[i] = depth[parents_[i]] + 1;
    }
    if (nodes_[i].child == kLeafMark) {
      const std::size_t size = leaves_[nodes_[i].value].records.size() / stride_;
      s.max_depth = std::max<std::size_t>(s.max_depth, depth[i]);
      s.max_leaf_size = std::max(s.max_leaf_size, size);
      depth_sum += static_cast<double>(depth[i]) * static_cast<double>(size);
    }
  }
  s.mean_depth = descriptor_count_ > 0 ? depth_sum / static_cast<double>(descriptor_count_) : 0.0;
  return s;
}

std::size_t HbstIndex::memoryUsage() const {
  std::size_t bytes = nodes_.memoryBytes() + parents_.memoryBytes() + leaves_.memoryBytes();
  for (std::size_t l = 0; l < leaves_.size(); ++l) {
    const Leaf& leaf = leaves_[l];
    if (leaf.records.capacity() > 0) {
      bytes += leaf.records.capacity() * sizeof(uint64_t) + kAllocatorOverhead;
    }
  }
  bytes +=
      (add_packed_.capacity() + used_bits_.capacity() + bit_planes_.capacity()) * sizeof(uint64_t) +
      (bit_counts_.capacity() + split_stack_.capacity() + add_leaves_.capacity()) *
          sizeof(uint32_t);
  return bytes;
}

std::vector<uint8_t> HbstIndex::payload() const {
  BinaryWriter out;
  out.reserve(64 + nodes_.size() * sizeof(Node) + leaves_.size() * 8 +
              descriptor_count_ * stride_ * sizeof(uint64_t));
  out.put<uint32_t>(static_cast<uint32_t>(bits_));
  out.put<uint64_t>(config_.max_leaf_size);
  out.put<double>(config_.max_imbalance);
  out.put<uint32_t>(config_.match_distance);
  out.put<double>(config_.split_retry_growth);
  out.put<uint64_t>(descriptor_count_);
  out.put<uint64_t>(nodes_.size());
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    out.put<Node>(nodes_[i]);
  }
  out.put<uint64_t>(leaves_.size());
  for (std::size_t l = 0; l < leaves_.size(); ++l) {
    out.put<uint32_t>(static_cast<uint32_t>(leaves_[l].records.size() / stride_));
  }
  for (std::size_t l = 0; l < leaves_.size(); ++l) {
    out.put<uint32_t>(leaves_[l].retry_at);
  }
  for (std::size_t l = 0; l < leaves_.size(); ++l) {
    const std::vector<uint64_t>& records = leaves_[l].records;
    out.putBytes(records.data(), records.size() * sizeof(uint64_t));
  }
  return out.release();
}

std::vector<uint8_t> HbstIndex::sealPayload(const std::vector<uint8_t>& payload) {
  return makeEnvelope(kMagic, kVersion, payload);
}

std::vector<uint8_t> HbstIndex::serialise() const { return sealPayload(payload()); }

void HbstIndex::save(const std::string& path) const {
  saveEnvelope(path, kMagic, kVersion, payload());
}

namespace {

// A checked envelope payload in memory (a mapped file, or bytes given to deserialise): leaf
// arrays are copied from it straight into their final place.
class MemoryPayload {
 public:
  MemoryPayload(const EnvelopeView& view, const std::string& what)
      : reader_(view.payload, view.size, what), what_(what) {}
  template <typename T>
  T get() {
    return reader_.get<T>();
  }
  void getBytes(void* out, std::size_t size) { reader_.getBytes(out, size); }
  std::size_t remaining() const { return reader_.remaining(); }
  [[noreturn]] void fail(const std::string& message) const { reader_.fail(message); }
  void finish() const {
    if (reader_.remaining() != 0) {
      fail(std::to_string(reader_.remaining()) + " unexpected bytes at the end of the payload");
    }
  }
  const std::string& what() const { return what_; }

 private:
  BinaryReader reader_;
  std::string what_;
};

}  // namespace

HbstIndex HbstIndex::load(const std::string& path) {
  const MappedFile file(path);
  const std::string what = "'" + path + "'";
  MemoryPayload in(viewEnvelope(file.data(), file.size(), kMagic, kVersion, what), what);
  return fromSource(in);
}

HbstIndex HbstIndex::deserialise(const std::vector<uint8_t>& bytes, const std::string& what) {
  return deserialise(bytes.data(), bytes.size(), what);
}

HbstIndex HbstIndex::deserialise(const uint8_t* bytes, std::size_t size, const std::string& what) {
  MemoryPayload in(viewEnvelope(bytes, size, kMagic, kVersion, what), what);
  return fromSource(in);
}

template <typename Source>
HbstIndex HbstIndex::fromSource(Source& in) {
  const auto bits = in.template get<uint32_t>();
  if (bits == 0 || bits % 8 != 0 || bits > kMaxDescriptorBits) {
    in.fail("descriptor width " + std::to_string(bits) + " bits is not supported");
  }
  HbstConfig config;
  config.max_leaf_size = static_cast<std::size_t>(in.template get<uint64_t>());
  config.max_imbalance = in.template get<double>();
  config.match_distance = in.template get<uint32_t>();
  config.split_retry_growth = in.template get<double>();
  const auto problems = config.validate();
  if (!problems.empty()) {
    in.fail("invalid parameters: " + problems.front());
  }
  HbstIndex index(bits, config);
  const auto descriptor_count = in.template get<uint64_t>();

  const auto node_count = in.template get<uint64_t>();
  if (node_count == 0 || node_count > in.remaining() / sizeof(Node) ||
      node_count > static_cast<uint64_t>(UINT32_MAX) - 2) {
    in.fail("node count " + std::to_string(node_count) + " does not fit");
  }
  const auto nodes = static_cast<std::size_t>(node_count);
  index.nodes_.resize(nodes);
  {
    // Nodes come in slices of one block, straight into the chunked array.
    using Nodes = decltype(index.nodes_);
    for (std::size_t first = 0; first < nodes; first += Nodes::kBlockSize) {
      const std::size_t n = std::min(Nodes::kBlockSize, nodes - first);
      in.getBytes(&index.nodes_[first], n * sizeof(Node));
    }
  }
  const auto leaf_count = in.template get<uint64_t>();
  if (leaf_count == 0 || leaf_count > in.remaining() / (2 * sizeof(uint32_t))) {
    in.fail("leaf count " + std::to_string(leaf_count) + " does not fit");
  }
  const auto leaves = static_cast<std::size_t>(leaf_count);

  // Structure: children come after their parent, every node but the root has exactly one
  // parent, every leaf array belongs to exactly one leaf node. Hence a tree, reachable from
  // the root, on which descent terminates; a crafted file cannot make a query loop or overrun.
  index.parents_.resize(nodes);
  for (std::size_t i = 1; i < nodes; ++i) {
    index.parents_[i] = UINT32_MAX;
  }
  index.parents_[0] = 0;
  std::vector<uint8_t> leaf_seen(leaves, 0);
  std::size_t leaf_nodes = 0;
  for (std::size_t i = 0; i < nodes; ++i) {
    const Node& n = index.nodes_[i];
    if (n.child == kLeafMark) {
      if (n.value >= leaves || leaf_seen[n.value] != 0) {
        in.fail("node " + std::to_string(i) + " names a missing or shared leaf");
      }
      leaf_seen[n.value] = 1;
      ++leaf_nodes;
      continue;
    }
    if (n.value >= bits || n.child <= i || static_cast<std::size_t>(n.child) + 1 >= nodes) {
      in.fail("inner node " + std::to_string(i) + " is malformed");
    }
    for (uint32_t c = n.child; c <= n.child + 1; ++c) {
      if (index.parents_[c] != UINT32_MAX) {
        in.fail("node " + std::to_string(c) + " has two parents");
      }
      index.parents_[c] = static_cast<uint32_t>(i);
    }
  }
  for (std::size_t i = 1; i < nodes; ++i) {
    if (index.parents_[i] == UINT32_MAX) {
      in.fail("node " + std::to_string(i) + " is unreachable");
    }
  }
  if (leaf_nodes != leaves) {
    in.fail("tree has " + std::to_string(leaf_nodes) + " leaves, file lists " +
            std::to_string(leaves));
  }

  std::vector<uint32_t> sizes(leaves);
  in.getBytes(sizes.data(), leaves * sizeof(uint32_t));
  std::vector<uint32_t> retries(leaves);
  in.getBytes(retries.data(), leaves * sizeof(uint32_t));
  const std::size_t record_bytes = index.stride_ * sizeof(uint64_t);
  uint64_t total = 0;
  for (const uint32_t size : sizes) {
    total += size;
  }
  if (total != descriptor_count || total > in.remaining() / record_bytes ||
      total * record_bytes != in.remaining()) {
    in.fail("leaf sizes (" + std::to_string(total) + " descriptors) do not match the header (" +
            std::to_string(descriptor_count) + ") and the " + std::to_string(in.remaining()) +
            " bytes left");
  }
  index.leaves_.resize(leaves);
  for (std::size_t l = 0; l < leaves; ++l) {
    Leaf& leaf = index.leaves_[l];
    leaf.retry_at = retries[l];
    leaf.records.resize(static_cast<std::size_t>(sizes[l]) * index.stride_);
    in.getBytes(leaf.records.data(), leaf.records.size() * sizeof(uint64_t));
  }
  in.finish();
  index.descriptor_count_ = static_cast<std::size_t>(total);
  return index;
}

}  // namespace ilc
