#pragma once
/// @file hbst_index.h
/// @brief HBST, the Hamming-distance embedding binary search tree for binary descriptors
/// (Schlegel & Grisetti, "HBST: A Hamming Distance Embedding Binary Search Tree for Feature-Based
/// Visual Place Recognition", RA-L 2018), grown incrementally, queried per image.
///
/// Bit numbering: bit k of a descriptor is bit (k % 8) of byte (k / 8), least significant first,
/// i.e. bit (k % 64) of the little-endian 64-bit word k / 64 (OpenCV's CV_8UC1 rows as they are).

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace ilc {

struct HbstKernels;

namespace detail {

/// @brief An array grown in fixed blocks of 2^kBlockBits elements: appending never moves the
/// elements already stored, so a growing tree has no latency spike from reallocating (and
/// first-touching) one large array; indexing costs one extra, cached, load.
template <typename T, std::size_t kBlockBits>
class ChunkedArray {
 public:
  static constexpr std::size_t kBlockSize = std::size_t{1} << kBlockBits;

  T& operator[](std::size_t i) { return blocks_[i >> kBlockBits][i & (kBlockSize - 1)]; }
  const T& operator[](std::size_t i) const {
    return blocks_[i >> kBlockBits][i & (kBlockSize - 1)];
  }
  std::size_t size() const { return size_; }
  void push_back(T value) {
    if (size_ == blocks_.size() * kBlockSize) {
      blocks_.push_back(std::make_unique<T[]>(kBlockSize));
    }
    (*this)[size_++] = std::move(value);
  }
  /// @brief Resizes to @p n elements, each new one value-initialised.
  void resize(std::size_t n) {
    while (blocks_.size() * kBlockSize < n) {
      blocks_.push_back(std::make_unique<T[]>(kBlockSize));
    }
    for (std::size_t i = n; i < size_; ++i) {
      (*this)[i] = T{};
    }
    size_ = n;
    blocks_.resize((n + kBlockSize - 1) / kBlockSize);
  }
  void clear() {
    blocks_.clear();
    size_ = 0;
  }
  /// @brief Bytes allocated: the blocks and the block table.
  std::size_t memoryBytes() const {
    return blocks_.size() * kBlockSize * sizeof(T) + blocks_.capacity() * sizeof(blocks_[0]);
  }

 private:
  std::vector<std::unique_ptr<T[]>> blocks_;
  std::size_t size_ = 0;
};

}  // namespace detail

/// @brief Parameters of the tree and of matching (Schlegel & Grisetti 2018: N_max, δ_max, τ).
struct HbstConfig {
  /// N_max (descriptors): a leaf holding more than this many descriptors tries to split.
  std::size_t max_leaf_size = 50;
  /// δ_max (fraction, 0..0.5): a leaf splits on bit k only if |0.5 - p_k| < δ_max, p_k being the
  /// fraction of its descriptors with bit k set.
  double max_imbalance = 0.1;
  /// τ (bits): a database descriptor matches a query descriptor at Hamming distance <= τ.
  uint32_t match_distance = 25;
  /// After a failed split, the leaf tries again once it has grown by this fraction of its size
  /// (at least one descriptor). 0 retries on every insertion as the paper does; the default bounds
  /// the cost of leaves that cannot split (e.g. many identical descriptors) to O(bits / 0.25) per
  /// insertion instead of O(leaf size * bits).
  double split_retry_growth = 0.25;

  /// @brief Every problem of this configuration, empty when it is valid.
  std::vector<std::string> validate() const;
  bool operator==(const HbstConfig& other) const;
  bool operator!=(const HbstConfig& other) const { return !(*this == other); }
};

/// @brief One matched descriptor pair, for geometric verification.
struct HbstMatch {
  uint64_t image_id = 0;     ///< database image
  uint32_t query_index = 0;  ///< row of the query descriptor
  uint32_t payload = 0;      ///< payload of the database descriptor (its keypoint index)
  uint32_t distance = 0;     ///< Hamming distance, bits
};

/// @brief The score of one database image that matched: the HBST paper's image score, matched
/// query descriptors over query descriptors.
struct HbstImageScore {
  uint64_t image_id = 0;
  /// Query descriptors with at least one match in this image.
  uint32_t matched_count = 0;
  /// matched_count / number of query descriptors, 0..1.
  double score = 0.0;
  /// This image's pairs are HbstQueryResult::matches[first_match, first_match + matched_count).
  std::size_t first_match = 0;
};

/// @brief What a query returns. Reuse one object across queries: its buffers keep their capacity,
/// so a query allocates nothing once they have grown.
class HbstQueryResult {
 public:
  /// Only images with at least one match, best score first (ties: smaller image id first).
  std::vector<HbstImageScore> images;
  /// For each (query descriptor, database image) with a match, the nearest database descriptor
  /// of that image (ties: the one inserted first). Grouped by image in ascending image id, and by
  /// query index within an image.
  std::vector<HbstMatch> matches;
  /// Number of query descriptors (the denominator of the scores).
  std::size_t query_count = 0;
  /// Leaf descriptors compared in total (Hamming distances computed), a cost measure.
  std::size_t comparisons = 0;

 private:
  friend class HbstIndex;
  friend struct HbstKernels;

  struct RawMatch {
    uint32_t query_index;
    uint32_t image_id;
    uint32_t payload;
    uint32_t distance;
  };
  std::vector<uint64_t> packed_;      // query descriptors as words
  std::vector<uint32_t> leaf_nodes_;  // the leaf each query descriptor reached
  std::vector<RawMatch> raw_;         // all pairs within τ
  std::vector<uint64_t> keys_;        // (image id << 32 | raw index), for grouping
};

/// @brief Shape of one node, for inspection.
struct HbstNodeInfo {
  bool leaf = true;
  uint32_t split_bit = 0;  ///< internal nodes: bit tested (cleared: left, set: right)
  uint32_t left = 0;       ///< internal nodes: index of the left child (right child is left + 1)
  uint32_t right = 0;
  std::size_t leaf_size = 0;  ///< leaves: descriptors held
};

/// @brief Summary figures of the tree.
struct HbstTreeStats {
  std::size_t descriptors = 0;
  std::size_t leaves = 0;
  std::size_t max_depth = 0;      ///< edges from the root to the deepest leaf
  double mean_depth = 0.0;        ///< mean over descriptors of their leaf's depth
  std::size_t max_leaf_size = 0;  ///< descriptors in the largest leaf
};

/// @brief An HBST over descriptors of a fixed width, each tagged with the id of its image and a
/// payload (keypoint index).
///
/// Leaves split incrementally as descriptors arrive (never a rebuild): among the bits not yet
/// used on the path from the root, the one whose fraction of set bits is closest to 0.5 (ties:
/// lowest bit index) splits the leaf if its imbalance is below δ_max; cleared go left, set go
/// right. A query descriptor descends by the split bits to a single leaf and matches the
/// descriptors there within τ (so a true nearest neighbour in another leaf is missed: the paper's
/// trade of recall for speed). Queries descend in groups of 16 descriptors, one level at a time,
/// so that the cache misses of a large tree overlap. Hamming distances use popcount64()
/// (descriptor_distance.h); the matching loop is compiled with and without POPCNT and the loader
/// picks the one the CPU runs (ILC_POPCNT_CLONES, see hardwarePopcount()).
///
/// Memory: each descriptor is stored once, as its bytes rounded up to 8 plus 8 bytes (uint32 image
/// id, uint32 payload), in one contiguous array per leaf that grows by an eighth at a time; a leaf
/// costs 32 bytes, its nodes 24, its heap block about 16. Measured with memoryUsage() on 256-bit
/// descriptors: 43.6-44.5 bytes per descriptor (40 of data, about 2.5 of growth slack, 1.5 of
/// tree). Image ids are limited to kMaxImageId.
///
/// match() is const and may run concurrently with other match() calls (each with its own
/// HbstQueryResult); add() and matchAndAdd() need exclusive access. Movable, not copyable.
class HbstIndex {
 public:
  /// @brief image_id_end that lets every image take part in a query.
  static constexpr uint64_t kAllImages = UINT64_MAX;
  /// @brief The largest image id the index stores (ids are kept as uint32).
  static constexpr uint64_t kMaxImageId = UINT32_MAX;
  /// @brief The widest descriptor accepted, bits.
  static constexpr std::size_t kMaxDescriptorBits = 8192;

  /// @brief An empty tree for descriptors of @p descriptor_bits bits (a multiple of 8, at most
  /// kMaxDescriptorBits; ORB 256, BRISK 512). Throws std::invalid_argument on a bad width or
  /// config.
  explicit HbstIndex(std::size_t descriptor_bits, const HbstConfig& config = HbstConfig{});

  /// @brief Inserts @p count descriptors of image @p image_id.
  /// @param data count rows of bytes_per_descriptor bytes, contiguous.
  /// @param bytes_per_descriptor must equal descriptorBytes().
  /// @param payloads one per descriptor, or nullptr for the row indices 0..count-1.
  /// Throws std::invalid_argument on a wrong width, a null pointer or image_id > kMaxImageId.
  void add(uint64_t image_id, const uint8_t* data, std::size_t count,
           std::size_t bytes_per_descriptor, const uint32_t* payloads = nullptr);
  /// @brief Same, one descriptor per row of a CV_8UC1 matrix of descriptorBytes() columns.
  void add(uint64_t image_id, const cv::Mat& descriptors);

  /// @brief Scores the database images against @p count query descriptors.
  /// @param image_id_end exclusive bound: only database images with id < image_id_end take part
  /// (kAllImages: all; 0: none). Excluding the most recent images this way costs nothing.
  /// An empty query gives an empty result.
  void match(const uint8_t* data, std::size_t count, std::size_t bytes_per_descriptor,
             uint64_t image_id_end, HbstQueryResult& result) const;
  /// @brief Same with a CV_8UC1 matrix, one descriptor per row.
  void match(const cv::Mat& descriptors, uint64_t image_id_end, HbstQueryResult& result) const;
  /// @brief Convenience form returning a fresh result (allocates).
  HbstQueryResult match(const cv::Mat& descriptors, uint64_t image_id_end = kAllImages) const;

  /// @brief match() then add() of the same descriptors in one pass (online loop closing): the
  /// leaves found by the query are where insertion resumes, so each descriptor descends once.
  void matchAndAdd(uint64_t image_id, const uint8_t* data, std::size_t count,
                   std::size_t bytes_per_descriptor, uint64_t image_id_end, HbstQueryResult& result,
                   const uint32_t* payloads = nullptr);
  /// @brief Same with a CV_8UC1 matrix; payloads are the row indices.
  void matchAndAdd(uint64_t image_id, const cv::Mat& descriptors, uint64_t image_id_end,
                   HbstQueryResult& result);

  /// @brief Saves the whole tree atomically ("ILCHBST1" envelope: magic, version, payload with the
  /// parameters, descriptor width, nodes and leaves, CRC-32). Throws IoError.
  void save(const std::string& path) const;
  /// @brief Loads a tree saved by save(), reading each leaf array straight into place. Throws
  /// FormatError on a truncated, corrupted or inconsistent file, IoError when it cannot be read.
  static HbstIndex load(const std::string& path);
  /// @brief The envelope bytes save() writes: sealPayload(payload()).
  std::vector<uint8_t> serialise() const;
  /// @brief The tree's bytes without the envelope (one pass over the tree; the envelope's copy
  /// and checksum can then be made elsewhere, e.g. on a snapshot writer's thread).
  std::vector<uint8_t> payload() const;
  /// @brief The envelope around @p payload (of payload()): the bytes serialise() returns.
  static std::vector<uint8_t> sealPayload(const std::vector<uint8_t>& payload);
  /// @brief The tree held in envelope bytes; @p what names them in errors.
  static HbstIndex deserialise(const std::vector<uint8_t>& bytes,
                               const std::string& what = "HBST index");
  /// @brief The same from @p size bytes at @p bytes (e.g. a part of a larger buffer, no copy).
  static HbstIndex deserialise(const uint8_t* bytes, std::size_t size, const std::string& what);

  /// @brief Removes every descriptor (keeps the width and the configuration).
  void clear();

  std::size_t descriptorBits() const { return bits_; }
  std::size_t descriptorBytes() const { return bits_ / 8; }
  std::size_t descriptorCount() const { return descriptor_count_; }
  std::size_t leafCount() const { return leaves_.size(); }
  std::size_t nodeCount() const { return nodes_.size(); }
  const HbstConfig& config() const { return config_; }
  /// @brief Node @p index (0 is the root). Throws std::out_of_range.
  HbstNodeInfo node(std::size_t index) const;
  HbstTreeStats stats() const;
  /// @brief Bytes held by the index: the capacity of every container it owns plus an estimated
  /// 16 bytes of allocator overhead per leaf array (glibc's chunk header and rounding).
  std::size_t memoryUsage() const;

 private:
  struct Node {
    uint32_t value;  // internal: split bit; leaf: index into leaves_
    uint32_t child;  // internal: left child (right is child + 1); leaf: kLeafMark
  };
  struct Leaf {
    std::vector<uint64_t> records;  // per descriptor: words_ words, then (image id << 32 | payload)
    uint32_t retry_at = 0;          // size from which the next split attempt is made
  };
  static constexpr uint32_t kLeafMark = UINT32_MAX;
  using MatchKernel = void (*)(const HbstIndex& index, uint64_t image_id_end,
                               HbstQueryResult& result);

  template <typename Source>
  static HbstIndex fromSource(Source& in);  // Source: a checked envelope payload in memory
  void packInto(const uint8_t* data, std::size_t count, std::size_t stride,
                std::vector<uint64_t>& out) const;
  void checkInput(const uint8_t* data, std::size_t count, std::size_t bytes) const;
  void checkMat(const cv::Mat& descriptors) const;
  static void checkImageId(uint64_t image_id);
  static std::size_t matRows(const cv::Mat& descriptors);
  void insertAll(uint64_t image_id, std::size_t count, const uint64_t* packed,
                 const uint32_t* start_nodes, const uint32_t* payloads);
  void runQuery(uint64_t image_id_end, HbstQueryResult& result) const;
  void insertPacked(uint32_t start_node, const uint64_t* words, uint64_t tag);
  void splitFrom(uint32_t node_index);
  bool trySplit(uint32_t node_index);
  void selectKernel();

  friend struct HbstKernels;

  std::size_t bits_;
  std::size_t words_;   // 64-bit words per descriptor
  std::size_t stride_;  // words per stored record (words_ + 1)
  HbstConfig config_;
  detail::ChunkedArray<Node, 13> nodes_;
  detail::ChunkedArray<uint32_t, 14> parents_;  // parent node of each node (root: itself)
  detail::ChunkedArray<Leaf, 12> leaves_;
  std::size_t descriptor_count_ = 0;
  MatchKernel kernel_ = nullptr;

  // Scratch reused between insertions and splits.
  std::vector<uint64_t> add_packed_;
  std::vector<uint32_t> add_leaves_;
  std::vector<uint32_t> bit_counts_;
  std::vector<uint64_t> bit_planes_;
  std::vector<uint64_t> used_bits_;
  std::vector<uint32_t> split_stack_;
};

}  // namespace ilc
