#include "intensity_loop_closure/index/hbst/hbst_index.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <new>
#include <random>
#include <string>
#include <vector>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "intensity_loop_closure/common/binary_io.h"
#include "intensity_loop_closure/features/feature_extractor.h"
#include "intensity_loop_closure/image/panorama_builder.h"
#include "test_data.h"

// Global allocation counter, to check that a query allocates nothing once its buffers have grown.
// Not under AddressSanitizer, which owns operator new itself.
#if defined(__SANITIZE_ADDRESS__)
#define ILC_HBST_COUNT_ALLOCATIONS 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define ILC_HBST_COUNT_ALLOCATIONS 0
#endif
#endif
#ifndef ILC_HBST_COUNT_ALLOCATIONS
#define ILC_HBST_COUNT_ALLOCATIONS 1
#endif
namespace {
std::atomic<long> g_allocations{0};
std::atomic<bool> g_count_allocations{false};
}  // namespace

#if ILC_HBST_COUNT_ALLOCATIONS
// Out of line so that the compiler does not pair the malloc/free inside with new/delete.
__attribute__((noinline)) void* operator new(std::size_t size) {
  if (g_count_allocations.load(std::memory_order_relaxed)) {
    g_allocations.fetch_add(1, std::memory_order_relaxed);
  }
  void* p = std::malloc(size > 0 ? size : 1);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
__attribute__((noinline)) void operator delete(void* p) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#endif

namespace ilc {
namespace {

using Bytes = std::vector<uint8_t>;

/// Descriptors of one image: count rows of `bytes` bytes.
struct DescriptorSet {
  std::size_t bytes = 0;
  std::vector<uint8_t> data;
  std::size_t count() const { return bytes == 0 ? 0 : data.size() / bytes; }
  const uint8_t* row(std::size_t i) const { return data.data() + i * bytes; }
};

DescriptorSet randomSet(std::size_t count, std::size_t bytes, std::mt19937& rng) {
  DescriptorSet s;
  s.bytes = bytes;
  s.data.resize(count * bytes);
  std::uniform_int_distribution<int> byte(0, 255);
  for (auto& b : s.data) {
    b = static_cast<uint8_t>(byte(rng));
  }
  return s;
}

/// Flips @p flips distinct random bits of a descriptor.
void flipBits(uint8_t* d, std::size_t bytes, int flips, std::mt19937& rng) {
  std::uniform_int_distribution<std::size_t> pick(0, bytes * 8 - 1);
  std::vector<std::size_t> done;
  while (static_cast<int>(done.size()) < flips) {
    const std::size_t bit = pick(rng);
    if (std::find(done.begin(), done.end(), bit) != done.end()) continue;
    done.push_back(bit);
    d[bit / 8] = static_cast<uint8_t>(d[bit / 8] ^ (1U << (bit % 8)));
  }
}

uint32_t hamming(const uint8_t* a, const uint8_t* b, std::size_t bytes) {
  uint32_t d = 0;
  for (std::size_t i = 0; i < bytes; ++i) {
    d += static_cast<uint32_t>(__builtin_popcount(static_cast<unsigned>(a[i] ^ b[i])));
  }
  return d;
}

/// A 64-bit descriptor (8 bytes) with the given bits set.
std::vector<uint8_t> bits64(std::initializer_list<int> set_bits) {
  std::vector<uint8_t> d(8, 0);
  for (int b : set_bits) {
    d[static_cast<std::size_t>(b / 8)] |= static_cast<uint8_t>(1U << (b % 8));
  }
  return d;
}

void addOne(HbstIndex& index, uint64_t image, const std::vector<uint8_t>& d, uint32_t payload) {
  index.add(image, d.data(), 1, d.size(), &payload);
}

/// The expected query result by exhaustive search, with the index's documented rules.
struct BruteDb {
  struct Entry {
    uint64_t image;
    uint32_t payload;
    std::vector<uint8_t> bits;
  };
  std::vector<Entry> entries;  // insertion order
  void add(uint64_t image, const DescriptorSet& s) {
    for (std::size_t i = 0; i < s.count(); ++i) {
      entries.push_back(
          {image, static_cast<uint32_t>(i), std::vector<uint8_t>(s.row(i), s.row(i) + s.bytes)});
    }
  }
  void match(const DescriptorSet& q, uint32_t tau, uint64_t end, HbstQueryResult& out) const {
    out.images.clear();
    out.matches.clear();
    out.query_count = q.count();
    std::map<uint64_t, std::map<uint32_t, HbstMatch>> best;  // image -> query -> nearest
    for (std::size_t i = 0; i < q.count(); ++i) {
      for (const auto& e : entries) {
        if (e.image >= end) continue;
        const uint32_t d = hamming(q.row(i), e.bits.data(), q.bytes);
        if (d > tau) continue;
        auto& per_image = best[e.image];
        const auto it = per_image.find(static_cast<uint32_t>(i));
        if (it == per_image.end() || d < it->second.distance) {
          per_image[static_cast<uint32_t>(i)] =
              HbstMatch{e.image, static_cast<uint32_t>(i), e.payload, d};
        }
      }
    }
    for (const auto& [image, per_query] : best) {
      HbstImageScore s;
      s.image_id = image;
      s.first_match = out.matches.size();
      s.matched_count = static_cast<uint32_t>(per_query.size());
      s.score = static_cast<double>(s.matched_count) / static_cast<double>(q.count());
      for (const auto& kv : per_query) out.matches.push_back(kv.second);
      out.images.push_back(s);
    }
    std::stable_sort(out.images.begin(), out.images.end(),
                     [](const HbstImageScore& a, const HbstImageScore& b) {
                       return a.matched_count > b.matched_count;
                     });
  }
};

void expectSameResult(const HbstQueryResult& a, const HbstQueryResult& b) {
  ASSERT_EQ(a.query_count, b.query_count);
  ASSERT_EQ(a.images.size(), b.images.size());
  for (std::size_t i = 0; i < a.images.size(); ++i) {
    EXPECT_EQ(a.images[i].image_id, b.images[i].image_id) << "rank " << i;
    EXPECT_EQ(a.images[i].matched_count, b.images[i].matched_count) << "rank " << i;
    EXPECT_DOUBLE_EQ(a.images[i].score, b.images[i].score) << "rank " << i;
    EXPECT_EQ(a.images[i].first_match, b.images[i].first_match) << "rank " << i;
  }
  ASSERT_EQ(a.matches.size(), b.matches.size());
  for (std::size_t i = 0; i < a.matches.size(); ++i) {
    EXPECT_EQ(a.matches[i].image_id, b.matches[i].image_id) << "pair " << i;
    EXPECT_EQ(a.matches[i].query_index, b.matches[i].query_index) << "pair " << i;
    EXPECT_EQ(a.matches[i].payload, b.matches[i].payload) << "pair " << i;
    EXPECT_EQ(a.matches[i].distance, b.matches[i].distance) << "pair " << i;
  }
}

/// A database of @p images images whose descriptors are noisy copies of a few "places", so
/// that queries have real matches; and queries made the same way.
struct Scene {
  std::vector<DescriptorSet> places;
  DescriptorSet view(std::size_t place, int max_flips, std::mt19937& rng) const {
    DescriptorSet s = places[place];
    std::uniform_int_distribution<int> flips(0, max_flips);
    for (std::size_t i = 0; i < s.count(); ++i) {
      flipBits(s.data.data() + i * s.bytes, s.bytes, flips(rng), rng);
    }
    return s;
  }
};

Scene makeScene(std::size_t places, std::size_t per_place, std::size_t bytes, std::mt19937& rng) {
  Scene scene;
  for (std::size_t p = 0; p < places; ++p) scene.places.push_back(randomSet(per_place, bytes, rng));
  return scene;
}

/// A file in a new folder of the temporary folder; the folders go when the tests end.
std::string tempPath(const std::string& name) {
  struct Folders {
    std::vector<std::string> paths;
    ~Folders() {
      std::error_code ignored;
      for (const std::string& p : paths) std::filesystem::remove_all(p, ignored);
    }
  };
  static Folders folders;
  std::string dir = ::testing::TempDir() + "hbst_XXXXXX";
  if (::mkdtemp(dir.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
  folders.paths.push_back(dir);
  return dir + "/" + name;
}

/// Checks the tree invariants: every stored descriptor lies in the leaf its bits lead to, no
/// bit is used twice on a path, and the leaf sizes add up.
void expectConsistentTree(const HbstIndex& index) {
  std::size_t total = 0;
  struct Item {
    std::size_t node;
    std::vector<uint32_t> path;
  };
  std::vector<Item> stack{{0, {}}};
  while (!stack.empty()) {
    Item item = stack.back();
    stack.pop_back();
    const HbstNodeInfo n = index.node(item.node);
    if (n.leaf) {
      total += n.leaf_size;
      continue;
    }
    EXPECT_EQ(std::count(item.path.begin(), item.path.end(), n.split_bit), 0)
        << "bit " << n.split_bit << " reused on a path";
    EXPECT_LT(n.split_bit, index.descriptorBits());
    EXPECT_EQ(n.right, n.left + 1);
    item.path.push_back(n.split_bit);
    stack.push_back({n.left, item.path});
    stack.push_back({n.right, item.path});
  }
  EXPECT_EQ(total, index.descriptorCount());
}

// ---------------------------------------------------------------------------------------------
// Configuration and input checks

TEST(HbstConfig, DefaultsAreThePapersAndValid) {
  const HbstConfig c;
  EXPECT_EQ(c.max_leaf_size, 50U);
  EXPECT_DOUBLE_EQ(c.max_imbalance, 0.1);
  EXPECT_EQ(c.match_distance, 25U);
  EXPECT_TRUE(c.validate().empty());
}

TEST(HbstConfig, ValidateNamesEachBadParameter) {
  HbstConfig c;
  c.max_leaf_size = 0;
  c.max_imbalance = 0.7;
  c.split_retry_growth = -1.0;
  const auto problems = c.validate();
  ASSERT_EQ(problems.size(), 3U);
  EXPECT_NE(problems[0].find("max_leaf_size"), std::string::npos);
  EXPECT_NE(problems[1].find("max_imbalance"), std::string::npos);
  EXPECT_NE(problems[2].find("split_retry_growth"), std::string::npos);
  HbstConfig nan;
  nan.max_imbalance = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(nan.validate().size(), 1U);
  EXPECT_THROW(HbstIndex(256, c), std::invalid_argument);
}

TEST(HbstIndex, RejectsBadWidthsAndInputs) {
  EXPECT_THROW(HbstIndex(0), std::invalid_argument);
  EXPECT_THROW(HbstIndex(12), std::invalid_argument);
  EXPECT_THROW(HbstIndex(HbstIndex::kMaxDescriptorBits + 8), std::invalid_argument);
  HbstIndex index(256);
  std::vector<uint8_t> d(64, 0);
  EXPECT_THROW(index.add(0, d.data(), 1, 64), std::invalid_argument);
  EXPECT_THROW(index.add(0, nullptr, 1, 32), std::invalid_argument);
  EXPECT_THROW(index.add(HbstIndex::kMaxImageId + 1, d.data(), 1, 32), std::invalid_argument);
  EXPECT_THROW(index.add(0, cv::Mat(2, 64, CV_8UC1, cv::Scalar(0))), std::invalid_argument);
  EXPECT_THROW(index.add(0, cv::Mat(2, 32, CV_32FC1, cv::Scalar(0))), std::invalid_argument);
  HbstQueryResult r;
  EXPECT_THROW(index.match(d.data(), 1, 16, HbstIndex::kAllImages, r), std::invalid_argument);
  EXPECT_EQ(index.descriptorCount(), 0U);
  // An empty query or insertion is not an error: nothing happens.
  index.add(3, cv::Mat());
  index.matchAndAdd(4, cv::Mat(), HbstIndex::kAllImages, r);
  EXPECT_EQ(r.query_count, 0U);
  EXPECT_TRUE(r.images.empty());
  EXPECT_EQ(index.descriptorCount(), 0U);
}

// ---------------------------------------------------------------------------------------------
// Split rule on hand-made descriptor sets

TEST(HbstSplit, ChoosesTheBitClosestToHalfAndSplitsOnlyAboveMaxLeafSize) {
  HbstConfig config;
  config.max_leaf_size = 10;
  HbstIndex index(64, config);
  // 11 descriptors: bit 3 set in 4 (|0.5-p| = 0.136), bit 40 in 5 (0.045), bit 60 in 8 (0.227),
  // bit 7 in all (0.5).
  for (int i = 0; i < 11; ++i) {
    std::vector<int> set{7};
    if (i < 4) set.push_back(3);
    if (i >= 6) set.push_back(40);
    if (i >= 3) set.push_back(60);
    std::vector<uint8_t> d(8, 0);
    for (int b : set) d[static_cast<std::size_t>(b / 8)] |= static_cast<uint8_t>(1U << (b % 8));
    addOne(index, 1, d, static_cast<uint32_t>(i));
    if (i < 10) {
      EXPECT_EQ(index.nodeCount(), 1U) << "split at " << i + 1 << " descriptors";
    }
  }
  ASSERT_EQ(index.nodeCount(), 3U);
  const HbstNodeInfo root = index.node(0);
  EXPECT_FALSE(root.leaf);
  EXPECT_EQ(root.split_bit, 40U);
  EXPECT_EQ(index.node(root.left).leaf_size, 6U);   // bit 40 cleared
  EXPECT_EQ(index.node(root.right).leaf_size, 5U);  // bit 40 set
  expectConsistentTree(index);
}

TEST(HbstSplit, EqualImbalanceTakesTheLowestBit) {
  HbstConfig config;
  config.max_leaf_size = 10;
  HbstIndex index(64, config);
  // Bit 9 set in 6 of 11 and bit 5 in 5 of 11: both |2c - n| = 1.
  for (int i = 0; i < 11; ++i) {
    std::vector<uint8_t> d(8, 0);
    if (i < 6) d[1] |= 1U << 1;   // bit 9
    if (i >= 6) d[0] |= 1U << 5;  // bit 5
    addOne(index, 1, d, static_cast<uint32_t>(i));
  }
  ASSERT_EQ(index.nodeCount(), 3U);
  EXPECT_EQ(index.node(0).split_bit, 5U);
}

TEST(HbstSplit, ImbalanceMustBeStrictlyBelowMaxImbalance) {
  // N_max 49: the 50th descriptor triggers the attempt; bit 0 is set in `set` of the 50.
  const auto build = [](int set, double max_imbalance) {
    HbstConfig config;
    config.max_leaf_size = 49;
    config.max_imbalance = max_imbalance;
    HbstIndex index(64, config);
    for (int i = 0; i < 50; ++i) {
      addOne(index, 0, i < set ? bits64({0}) : bits64({}), static_cast<uint32_t>(i));
    }
    return index;
  };
  EXPECT_EQ(build(30, 0.1).nodeCount(), 1U);   // |0.5 - 0.6| = 0.1, not below 0.1
  EXPECT_EQ(build(20, 0.1).nodeCount(), 1U);   // 0.4, same on the other side
  EXPECT_EQ(build(29, 0.1).nodeCount(), 3U);   // 0.08
  EXPECT_EQ(build(30, 0.11).nodeCount(), 3U);  // 0.1 < 0.11
  const HbstIndex split = build(29, 0.1);
  EXPECT_EQ(split.node(1).leaf_size, 21U);
  EXPECT_EQ(split.node(2).leaf_size, 29U);
}

TEST(HbstSplit, NoSplitBelowOrAtMaxLeafSize) {
  HbstConfig config;
  config.max_leaf_size = 50;
  HbstIndex index(256, config);
  std::mt19937 rng(1);
  const DescriptorSet s = randomSet(50, 32, rng);
  index.add(0, s.data.data(), 50, 32);
  EXPECT_EQ(index.nodeCount(), 1U);
  const DescriptorSet t = randomSet(1, 32, rng);
  index.add(1, t.data.data(), 1, 32);
  EXPECT_EQ(index.nodeCount(), 3U);
}

TEST(HbstSplit, FailedSplitIsRetriedAfterTheLeafGrows) {
  // 50 descriptors with bit 0 set in 40 (imbalance 0.3), then descriptors with bit 0 cleared:
  // with n descriptors |0.5 - 40/n| < 0.1 first holds at n = 67.
  const auto splitSize = [](double growth) {
    HbstConfig config;
    config.max_leaf_size = 49;
    config.split_retry_growth = growth;
    HbstIndex index(64, config);
    for (int i = 0; i < 200; ++i) {
      addOne(index, 0, i < 40 ? bits64({0}) : bits64({}), static_cast<uint32_t>(i));
      if (index.nodeCount() > 1) return i + 1;
    }
    return -1;
  };
  EXPECT_EQ(splitSize(0.0), 67);  // the paper: try on every insertion
  // Attempts at 50 (fails, next at 50 + 12), 62 (fails, next at 62 + 15), 77.
  EXPECT_EQ(splitSize(0.25), 77);
}

TEST(HbstSplit, IdenticalDescriptorsNeverSplit) {
  HbstIndex index(256);
  std::vector<uint8_t> d(32, 0xA5);
  for (uint32_t i = 0; i < 500; ++i) index.add(i, d.data(), 1, 32);
  EXPECT_EQ(index.nodeCount(), 1U);
  HbstQueryResult r;
  index.match(d.data(), 1, 32, HbstIndex::kAllImages, r);
  EXPECT_EQ(r.images.size(), 500U);
  EXPECT_EQ(r.comparisons, 500U);
}

/// Routes 64-bit descriptors through the tree by its split bits and checks that every leaf
/// holding more than N_max of them has no unused bit with imbalance below δ_max, i.e. that no
/// leaf which could split was left unsplit.
void expectOversizedLeavesCannotSplit(const HbstIndex& index,
                                      const std::vector<std::vector<uint8_t>>& descriptors) {
  const auto bit = [](const std::vector<uint8_t>& d, uint32_t b) {
    return ((static_cast<unsigned>(d[b / 8]) >> (b % 8)) & 1U) != 0;
  };
  std::map<std::size_t, std::vector<std::size_t>> leaves;
  std::map<std::size_t, std::vector<uint32_t>> paths;
  for (std::size_t i = 0; i < descriptors.size(); ++i) {
    std::size_t n = 0;
    std::vector<uint32_t> path;
    for (HbstNodeInfo info = index.node(n); !info.leaf; info = index.node(n)) {
      path.push_back(info.split_bit);
      n = bit(descriptors[i], info.split_bit) ? info.right : info.left;
    }
    leaves[n].push_back(i);
    paths[n] = path;
  }
  for (const auto& [node, members] : leaves) {
    EXPECT_EQ(index.node(node).leaf_size, members.size());
    if (members.size() <= index.config().max_leaf_size) continue;
    for (uint32_t b = 0; b < index.descriptorBits(); ++b) {
      if (std::count(paths[node].begin(), paths[node].end(), b) > 0) continue;
      std::size_t set = 0;
      for (const std::size_t i : members) set += bit(descriptors[i], b) ? 1U : 0U;
      const double p = static_cast<double>(set) / static_cast<double>(members.size());
      EXPECT_GE(std::abs(0.5 - p), index.config().max_imbalance)
          << "leaf " << node << " of " << members.size() << " could split on bit " << b;
    }
  }
}

TEST(HbstSplit, SplitChildrenAboveMaxLeafSizeSplitAgainAtOnce) {
  // N_max 4, δ 0.2, growth 3: 5 identical zero descriptors fail to split and the next attempt
  // waits until 20; descriptors 6..20 carry the values 1..15 in bits 0..3. The 20th insertion
  // splits the root, and its children, recursively, until every leaf of more than 4 descriptors
  // has no bit to split on.
  HbstConfig config;
  config.max_leaf_size = 4;
  config.max_imbalance = 0.2;
  config.split_retry_growth = 3.0;
  HbstIndex index(64, config);
  std::vector<std::vector<uint8_t>> all;
  for (int i = 0; i < 20; ++i) {
    std::vector<uint8_t> d(8, 0);
    if (i >= 5) d[0] = static_cast<uint8_t>(i - 4);
    addOne(index, 0, d, static_cast<uint32_t>(i));
    all.push_back(d);
    if (i < 19) {
      ASSERT_EQ(index.nodeCount(), 1U) << "early split at " << i + 1;
    }
  }
  EXPECT_GE(index.nodeCount(), 7U);  // at least three splits in one insertion
  const HbstTreeStats s = index.stats();
  EXPECT_EQ(s.descriptors, 20U);
  EXPECT_GT(s.max_leaf_size, config.max_leaf_size);  // the zeros cannot be separated
  expectOversizedLeavesCannotSplit(index, all);
  expectConsistentTree(index);
}

TEST(HbstSplit, RandomDescriptorsGiveBoundedLeavesAndATreeOfLogDepth) {
  HbstIndex index(256);
  std::mt19937 rng(7);
  for (uint32_t image = 0; image < 100; ++image) {
    const DescriptorSet s = randomSet(300, 32, rng);
    index.add(image, s.data.data(), s.count(), 32);
  }
  const HbstTreeStats s = index.stats();
  EXPECT_EQ(s.descriptors, 30000U);
  EXPECT_LE(s.max_leaf_size, 50U);
  // Balanced splits of ~51 into ~25 + 26: about 30000 / 37 leaves, depth about log2 of that.
  EXPECT_GT(s.leaves, 30000U / 50U);
  EXPECT_LT(s.leaves, 30000U / 20U);
  EXPECT_LT(s.max_depth, 16U);
  expectConsistentTree(index);
}

// ---------------------------------------------------------------------------------------------
// Queries

class HbstBruteForce : public ::testing::TestWithParam<std::size_t> {};

TEST_P(HbstBruteForce, UnsplitTreeEqualsExhaustiveSearch) {
  const std::size_t bits = GetParam();
  const std::size_t bytes = bits / 8;
  HbstConfig config;
  config.max_leaf_size = 100000;  // never split: one leaf, so the tree sees everything
  config.match_distance = static_cast<uint32_t>(bits / 10);
  HbstIndex index(bits, config);
  BruteDb brute;
  std::mt19937 rng(static_cast<unsigned>(bits));
  const Scene scene = makeScene(6, 40, bytes, rng);
  const int flips = static_cast<int>(bits / 8);
  for (uint64_t image = 0; image < 24; ++image) {
    const DescriptorSet s = scene.view(image % 6, flips, rng);
    index.add(image, s.data.data(), s.count(), bytes);
    brute.add(image, s);
  }
  ASSERT_EQ(index.nodeCount(), 1U);
  HbstQueryResult got;
  HbstQueryResult want;
  for (std::size_t place = 0; place < 6; ++place) {
    const DescriptorSet q = scene.view(place, flips, rng);
    for (const uint64_t end : {HbstIndex::kAllImages, uint64_t{13}, uint64_t{0}}) {
      index.match(q.data.data(), q.count(), bytes, end, got);
      brute.match(q, config.match_distance, end, want);
      expectSameResult(got, want);
      if (end == HbstIndex::kAllImages) {
        // Views of the same place should rank first: the test is not vacuous.
        ASSERT_FALSE(got.images.empty());
        EXPECT_EQ(got.images.front().image_id % 6, place);
        EXPECT_GT(got.matches.size(), 30U);  // measured 35..76
      }
      if (end == 0) {
        EXPECT_TRUE(got.images.empty());
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Widths, HbstBruteForce, ::testing::Values(64, 256, 488, 512));

TEST(HbstQuery, ExactDescriptorsAreAlwaysFoundInASplitTree) {
  // A stored descriptor descends to the leaf that holds it, so self-queries find it at distance
  // 0 however deep the tree is.
  HbstIndex index(512);
  std::mt19937 rng(3);
  std::vector<DescriptorSet> images;
  for (uint32_t image = 0; image < 60; ++image) {
    images.push_back(randomSet(300, 64, rng));
    index.add(image, images.back().data.data(), 300, 64);
  }
  ASSERT_GT(index.nodeCount(), 500U);
  HbstQueryResult r;
  for (const uint32_t image : {0U, 31U, 59U}) {
    index.match(images[image].data.data(), 300, 64, HbstIndex::kAllImages, r);
    ASSERT_FALSE(r.images.empty());
    EXPECT_EQ(r.images.front().image_id, image);
    EXPECT_EQ(r.images.front().matched_count, 300U);
    EXPECT_DOUBLE_EQ(r.images.front().score, 1.0);
    for (std::size_t k = 0; k < 300; ++k) {
      const HbstMatch& m = r.matches[r.images.front().first_match + k];
      EXPECT_EQ(m.query_index, k);
      EXPECT_EQ(m.payload, k);
      EXPECT_EQ(m.distance, 0U);
    }
    // Random 512-bit descriptors are ~256 bits apart: no other image matches.
    EXPECT_EQ(r.images.size(), 1U);
  }
}

TEST(HbstQuery, RepeatedQueriesAllocateNothing) {
  if (!ILC_HBST_COUNT_ALLOCATIONS) {
    GTEST_SKIP() << "allocations are not counted under AddressSanitizer";
  }
  HbstIndex index(256);
  std::mt19937 rng(37);
  const Scene scene = makeScene(10, 300, 32, rng);
  for (uint64_t image = 0; image < 200; ++image) {
    const DescriptorSet s = scene.view(image % 10, 8, rng);
    index.add(image, s.data.data(), s.count(), 32);
  }
  std::vector<DescriptorSet> queries;
  for (std::size_t place = 0; place < 10; ++place) queries.push_back(scene.view(place, 8, rng));
  HbstQueryResult r;
  for (const auto& q : queries) index.match(q.data.data(), q.count(), 32, 150, r);  // warm-up
  std::size_t pairs = 0;
  g_allocations = 0;
  g_count_allocations = true;
  for (int round = 0; round < 3; ++round) {
    for (const auto& q : queries) {
      index.match(q.data.data(), q.count(), 32, 150, r);
      pairs += r.matches.size();
    }
  }
  g_count_allocations = false;
  EXPECT_EQ(g_allocations.load(), 0);
  EXPECT_GT(pairs, 10000U);  // the queries did match (15 images of each place)
}

TEST(HbstQuery, ImageIdEndIsExclusive) {
  HbstIndex index(256);
  std::mt19937 rng(5);
  const DescriptorSet s = randomSet(20, 32, rng);
  for (uint64_t image = 0; image < 5; ++image) index.add(image, s.data.data(), 20, 32);
  HbstQueryResult r;
  index.match(s.data.data(), 20, 32, 3, r);
  ASSERT_EQ(r.images.size(), 3U);  // images 0, 1, 2
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(r.images[i].image_id, i);  // equal scores: ascending ids
    EXPECT_DOUBLE_EQ(r.images[i].score, 1.0);
  }
}

TEST(HbstQuery, PayloadsAndCvMatInputAreKept) {
  HbstIndex index(256);
  std::mt19937 rng(9);
  const DescriptorSet s = randomSet(10, 32, rng);
  std::vector<uint32_t> payloads(10);
  for (uint32_t i = 0; i < 10; ++i) payloads[i] = 1000 + i;
  index.add(42, s.data.data(), 10, 32, payloads.data());
  // A non-continuous matrix (a column range of a wider one) of the first 4 descriptors.
  cv::Mat wide(4, 40, CV_8UC1, cv::Scalar(0));
  for (int r = 0; r < 4; ++r) {
    std::memcpy(wide.ptr(r) + 3, s.row(static_cast<std::size_t>(r)), 32);
  }
  const cv::Mat query = wide.colRange(3, 35);
  ASSERT_FALSE(query.isContinuous());
  const HbstQueryResult r = index.match(query);
  ASSERT_EQ(r.images.size(), 1U);
  EXPECT_EQ(r.images[0].image_id, 42U);
  EXPECT_EQ(r.images[0].matched_count, 4U);
  EXPECT_DOUBLE_EQ(r.images[0].score, 1.0);
  for (uint32_t k = 0; k < 4; ++k) EXPECT_EQ(r.matches[k].payload, 1000 + k);
}

TEST(HbstQuery, MatchAndAddEqualsMatchThenAdd) {
  HbstIndex a(256);
  HbstIndex b(256);
  std::mt19937 rng(11);
  const Scene scene = makeScene(20, 300, 32, rng);
  HbstQueryResult ra;
  HbstQueryResult rb;
  std::size_t matched_images = 0;
  for (uint64_t image = 0; image < 200; ++image) {
    const DescriptorSet s = scene.view(image % 20, 12, rng);
    const uint64_t end = image >= 30 ? image - 30 : 0;
    a.matchAndAdd(image, s.data.data(), s.count(), 32, end, ra);
    b.match(s.data.data(), s.count(), 32, end, rb);
    b.add(image, s.data.data(), s.count(), 32);
    expectSameResult(ra, rb);
    matched_images += ra.images.empty() ? 0U : 1U;
  }
  EXPECT_GT(matched_images, 150U);
  EXPECT_EQ(a.serialise(), b.serialise());
  expectConsistentTree(a);
}

TEST(HbstQuery, NearestPerImageAndTiesKeepTheFirstInserted) {
  HbstConfig config;
  config.max_leaf_size = 1000;
  HbstIndex index(64, config);
  addOne(index, 1, bits64({1, 2, 3}), 10);  // distance 3 from the query
  addOne(index, 1, bits64({1}), 11);        // 1
  addOne(index, 1, bits64({2}), 12);        // 1, inserted later
  addOne(index, 2, bits64({1, 2}), 20);     // 2
  const auto q = bits64({});
  HbstQueryResult r;
  index.match(q.data(), 1, 8, HbstIndex::kAllImages, r);
  ASSERT_EQ(r.images.size(), 2U);
  ASSERT_EQ(r.matches.size(), 2U);
  EXPECT_EQ(r.matches[r.images[0].first_match].payload, 11U);
  EXPECT_EQ(r.matches[r.images[0].first_match].distance, 1U);
  EXPECT_EQ(r.images[0].image_id, 1U);
  EXPECT_EQ(r.matches[r.images[1].first_match].payload, 20U);
}

// ---------------------------------------------------------------------------------------------
// Serialisation

HbstIndex buildSample(std::mt19937& rng, const Scene& scene, std::size_t images) {
  HbstConfig config;
  config.max_leaf_size = 40;
  config.match_distance = 30;
  HbstIndex index(256, config);
  for (uint64_t image = 0; image < images; ++image) {
    const DescriptorSet s = scene.view(image % scene.places.size(), 10, rng);
    index.add(image, s.data.data(), s.count(), 32);
  }
  return index;
}

TEST(HbstSerialise, SaveLoadRoundTripGivesIdenticalQueries) {
  std::mt19937 rng(13);
  const Scene scene = makeScene(10, 300, 32, rng);
  HbstIndex original = buildSample(rng, scene, 100);
  ASSERT_GT(original.nodeCount(), 100U);
  const std::string path = tempPath("tree.hbst");
  original.save(path);
  HbstIndex loaded = HbstIndex::load(path);
  EXPECT_EQ(loaded.config(), original.config());
  EXPECT_EQ(loaded.descriptorBits(), 256U);
  EXPECT_EQ(loaded.descriptorCount(), 30000U);
  EXPECT_EQ(loaded.nodeCount(), original.nodeCount());
  EXPECT_EQ(loaded.stats().max_depth, original.stats().max_depth);
  HbstQueryResult ra;
  HbstQueryResult rb;
  for (std::size_t place = 0; place < 10; ++place) {
    const DescriptorSet q = scene.view(place, 10, rng);
    original.match(q.data.data(), q.count(), 32, 80, ra);
    loaded.match(q.data.data(), q.count(), 32, 80, rb);
    ASSERT_FALSE(ra.images.empty());
    expectSameResult(ra, rb);
  }
  // Both keep growing the same way (split retry state included).
  for (uint64_t image = 100; image < 120; ++image) {
    const DescriptorSet s = scene.view(image % 10, 10, rng);
    original.matchAndAdd(image, s.data.data(), s.count(), 32, image, ra);
    loaded.matchAndAdd(image, s.data.data(), s.count(), 32, image, rb);
    expectSameResult(ra, rb);
  }
  EXPECT_EQ(original.serialise(), loaded.serialise());
  // No temporary file is left behind by the atomic write.
  std::ifstream tmp(path + ".tmp." + std::to_string(::getpid()));
  EXPECT_FALSE(tmp.good());
}

TEST(HbstSerialise, TruncatedFilesAreRejected) {
  std::mt19937 rng(17);
  const Scene scene = makeScene(4, 100, 32, rng);
  const HbstIndex index = buildSample(rng, scene, 20);
  const Bytes bytes = index.serialise();
  const std::string path = tempPath("cut.hbst");
  writeFileAtomic(path, bytes);  // the whole file loads: the cuts below fail for being cut
  ASSERT_EQ(HbstIndex::load(path).descriptorCount(), index.descriptorCount());
  for (const std::size_t keep :
       {std::size_t{0}, std::size_t{7}, std::size_t{23}, bytes.size() / 2, bytes.size() - 1}) {
    writeFileAtomic(path, Bytes(bytes.begin(), bytes.begin() + static_cast<long>(keep)));
    EXPECT_THROW(HbstIndex::load(path), FormatError) << "kept " << keep << " bytes";
  }
  EXPECT_THROW(HbstIndex::load(path + ".missing"), IoError);
}

TEST(HbstSerialise, CorruptedFilesAreRejected) {
  std::mt19937 rng(19);
  const Scene scene = makeScene(4, 100, 32, rng);
  const HbstIndex index = buildSample(rng, scene, 20);
  const Bytes bytes = index.serialise();
  // Every single-bit flip in a sample of positions is caught by the checksum or the header, in
  // memory (deserialise) and from a file (load, which streams).
  const std::string path = tempPath("flipped.hbst");
  std::size_t tried = 0;
  for (std::size_t pos = 0; pos < bytes.size(); pos += bytes.size() / 97 + 1) {
    Bytes bad = bytes;
    bad[pos] ^= 0x10;
    EXPECT_THROW(HbstIndex::deserialise(bad), FormatError) << "flip at " << pos;
    std::ofstream(path, std::ios::binary | std::ios::trunc)
        .write(reinterpret_cast<const char*>(bad.data()), static_cast<std::streamsize>(bad.size()));
    EXPECT_THROW(HbstIndex::load(path), FormatError) << "flip at " << pos << " (file)";
    ++tried;
  }
  EXPECT_GE(tried, 97U);
  // The intact file loads.
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(bytes.data()),
             static_cast<std::streamsize>(bytes.size()));
  EXPECT_EQ(HbstIndex::load(path).descriptorCount(), index.descriptorCount());
}

TEST(HbstSerialise, InconsistentPayloadsWithAValidChecksumAreRejected) {
  std::mt19937 rng(23);
  const Scene scene = makeScene(4, 100, 32, rng);
  const HbstIndex index = buildSample(rng, scene, 20);
  const Bytes file = index.serialise();
  const Bytes payload(file.begin() + 20, file.end() - 4);  // envelope: 20-byte header, CRC
  const auto withPatch = [&](std::size_t offset, const void* value, std::size_t size) {
    Bytes p = payload;
    std::memcpy(p.data() + offset, value, size);
    return makeEnvelope("ILCHBST1", 1, p);
  };
  // Payload layout (version 1): bits u32 @0, N_max u64 @4, δ f64 @12, τ u32 @20, retry f64 @24,
  // descriptor count u64 @32, node count u64 @40, nodes (u32 value, u32 child) from @48.
  const uint32_t bad_bits = 12;
  EXPECT_THROW(HbstIndex::deserialise(withPatch(0, &bad_bits, 4)), FormatError);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(HbstIndex::deserialise(withPatch(12, &nan, 8)), FormatError);
  const uint64_t wrong_count = index.descriptorCount() + 1;
  EXPECT_THROW(HbstIndex::deserialise(withPatch(32, &wrong_count, 8)), FormatError);
  const uint64_t huge = uint64_t{1} << 40;
  EXPECT_THROW(HbstIndex::deserialise(withPatch(40, &huge, 8)), FormatError);
  const uint32_t self = 0;  // root's child pointing at itself: a cycle
  EXPECT_THROW(HbstIndex::deserialise(withPatch(52, &self, 4)), FormatError);
  const uint32_t bad_split_bit = 256;
  EXPECT_THROW(HbstIndex::deserialise(withPatch(48, &bad_split_bit, 4)), FormatError);
  EXPECT_THROW(HbstIndex::deserialise(makeEnvelope("ILCHBST1", 2, payload)), FormatError);
  EXPECT_THROW(HbstIndex::deserialise(makeEnvelope("ILCBOW01", 1, payload)), FormatError);
  EXPECT_NO_THROW(HbstIndex::deserialise(makeEnvelope("ILCHBST1", 1, payload)));
}

TEST(HbstSerialise, RandomPayloadDamageNeverCrashes) {
  // Byte damage behind a recomputed checksum: loading either fails with FormatError or gives a
  // tree that answers queries (no crash, no endless descent; the sanitizer build checks bounds).
  std::mt19937 rng(29);
  const Scene scene = makeScene(2, 60, 8, rng);
  HbstConfig config;
  config.max_leaf_size = 8;
  HbstIndex index(64, config);
  for (uint64_t image = 0; image < 6; ++image) {
    const DescriptorSet s = scene.view(image % 2, 4, rng);
    index.add(image, s.data.data(), s.count(), 8);
  }
  const Bytes file = index.serialise();
  const Bytes payload(file.begin() + 20, file.end() - 4);
  std::uniform_int_distribution<std::size_t> pos(0, payload.size() - 1);
  std::uniform_int_distribution<int> byte(0, 255);
  int rejected = 0;
  int accepted = 0;
  HbstQueryResult r;
  for (int trial = 0; trial < 3000; ++trial) {
    Bytes p = payload;
    const int damage = 1 + trial % 3;
    for (int k = 0; k < damage; ++k) p[pos(rng)] = static_cast<uint8_t>(byte(rng));
    try {
      HbstIndex loaded = HbstIndex::deserialise(makeEnvelope("ILCHBST1", 1, p));
      const DescriptorSet q = scene.view(static_cast<std::size_t>(trial % 2), 4, rng);
      loaded.matchAndAdd(99, q.data.data(), q.count(), 8, HbstIndex::kAllImages, r);
      ++accepted;
    } catch (const FormatError&) {
      ++rejected;
    }
  }
  // Most damage lands in descriptor bits, which are legal values; some must be caught.
  EXPECT_GT(rejected, 100);
  EXPECT_GT(accepted, 100);
}

// ---------------------------------------------------------------------------------------------
// Memory

TEST(HbstMemory, BytesPerStored256BitDescriptorStayUnder48) {
  HbstIndex index(256);
  std::mt19937 rng(31);
  const Scene scene = makeScene(50, 300, 32, rng);
  for (uint64_t image = 0; image < 1000; ++image) {
    const DescriptorSet s = scene.view(image % 50, 8, rng);
    index.add(image, s.data.data(), s.count(), 32);
  }
  const double per =
      static_cast<double>(index.memoryUsage()) / static_cast<double>(index.descriptorCount());
  std::printf("memory: %.2f bytes per descriptor (%zu descriptors, %zu leaves)\n", per,
              index.descriptorCount(), index.leafCount());
  EXPECT_GE(per, 40.0);  // 32 bytes of bits + 8 of tag is the floor
  EXPECT_LE(per, 48.0);
}

// ---------------------------------------------------------------------------------------------
// Real descriptors from KITTI panoramas, by the package's own extractors

/// The paper's extractor settings (Table I) as the detector uses them on KITTI: ORB on the
/// panorama stretched to 128 rows (config/loop_closure.yaml, FeatureConfig::vertical_upsample).
FeatureConfig kittiFeatureConfig(ExtractorType type) {
  FeatureConfig c = FeatureConfig::paperPreset(type);
  if (type == ExtractorType::kOrb) c.vertical_upsample = 2;
  return c;
}

const FeatureExtractor& kittiExtractor(ExtractorType type) {
  static const auto orb = createFeatureExtractor(kittiFeatureConfig(ExtractorType::kOrb));
  static const auto brisk = createFeatureExtractor(kittiFeatureConfig(ExtractorType::kBrisk));
  return type == ExtractorType::kOrb ? *orb : *brisk;
}

Panorama kittiPanorama(int frame) {
  const PointBuffer scan = test::loadKittiScan(frame);
  return PanoramaBuilder(test::sensorPreset("hdl64e")).build(scan.view());
}

/// An image of a panorama and its validity mask, as FeatureExtractor::extract takes them.
struct View {
  cv::Mat intensity;
  cv::Mat mask;
};

cv::Mat rollColumns(const cv::Mat& image, int shift) {
  if (shift <= 0) return image.clone();
  cv::Mat out;
  cv::hconcat(image.colRange(shift, image.cols), image.colRange(0, shift), out);
  return out;
}

/// The panorama turned by @p shift columns (a yaw rotation of the sensor) with Gaussian noise
/// of @p sigma grey levels: a different image of the same place.
View augment(const Panorama& panorama, int shift, double sigma, unsigned seed) {
  View v;
  v.mask = rollColumns(panorama.mask, shift);
  const cv::Mat turned = rollColumns(panorama.intensity, shift);
  cv::Mat noise(turned.size(), CV_16SC1);
  cv::theRNG().state = seed;
  cv::randn(noise, 0.0, sigma);
  cv::Mat wide;
  turned.convertTo(wide, CV_16SC1);
  wide += noise;
  wide.convertTo(v.intensity, CV_8UC1);  // saturating
  return v;
}

cv::Mat describe(ExtractorType type, const View& view) {
  return kittiExtractor(type).extract(view.intensity, view.mask).descriptors;
}

cv::Mat describe(ExtractorType type, const Panorama& panorama) {
  return kittiExtractor(type).extract(panorama).descriptors;
}

bool bitOf(const uint8_t* d, uint32_t bit) {
  return ((static_cast<unsigned>(d[bit / 8]) >> (bit % 8U)) & 1U) != 0U;
}

/// The leaf a descriptor reaches by the tree's split bits.
std::size_t leafOf(const HbstIndex& index, const uint8_t* d) {
  std::size_t n = 0;
  for (HbstNodeInfo info = index.node(n); !info.leaf; info = index.node(n)) {
    n = bitOf(d, info.split_bit) ? info.right : info.left;
  }
  return n;
}

/// How completely the tree answers queries, against exhaustive search over every stored
/// descriptor, by two definitions:
/// - nearest-neighbour recall (this package's measure): of the query descriptors whose true
///   nearest neighbour (cv::BFMatcher, NORM_HAMMING) lies within τ (distance <= τ, the index's
///   rule), the fraction for which the tree returns a descriptor at that distance;
/// - mean completeness (the HBST paper's, Schlegel & Grisetti RA-L 2018, as the authors'
///   srrg_bench completeness tools compute it in getMeanRelativeNumberOfMatches): per query
///   descriptor, the matches within τ (distance < τ, srrg_hbst's rule) in the leaf it reaches
///   over the matches within τ among all stored descriptors, a query without any such match
///   counting 1; averaged over all queries. Also reported averaged over the queries with at
///   least one match only.
struct Completeness {
  std::size_t queries = 0;
  std::size_t with_neighbour = 0;  // true NN at <= τ
  std::size_t nn_found = 0;
  std::size_t with_match = 0;  // at least one stored descriptor at < τ
  double ratio_sum = 0.0;      // Σ over those of found / feasible
  double nnRecall() const {
    return with_neighbour == 0
               ? 0.0
               : static_cast<double>(nn_found) / static_cast<double>(with_neighbour);
  }
  double paperCompleteness() const {
    return (ratio_sum + static_cast<double>(queries - with_match)) / static_cast<double>(queries);
  }
  double matchedCompleteness() const {
    return with_match == 0 ? 0.0 : ratio_sum / static_cast<double>(with_match);
  }
};

/// srrg_hbst's tree (BinaryTree::add, BinaryNode::spawnLeafs with SplitEven), written again here
/// as an independent reference: an image's descriptors are first routed to their leaves, then
/// every leaf they reached tries once to split -- when it holds at least N_max descriptors -- on
/// the unused bit whose set fraction p is closest to 0.5, if |0.5 - p| < δ_max; new children try
/// in turn.
class ReferenceTree {
 public:
  ReferenceTree(std::size_t bits, std::size_t max_leaf_size, double max_imbalance)
      : bits_(bits), max_leaf_size_(max_leaf_size), max_imbalance_(max_imbalance) {}
  void add(const cv::Mat& all, int first_row, int rows) {
    std::vector<std::size_t> touched;
    for (int r = first_row; r < first_row + rows; ++r) {
      const std::size_t n = leafOf(all.ptr(r));
      nodes_[n].rows.push_back(r);
      touched.push_back(n);
    }
    std::sort(touched.begin(), touched.end());
    touched.erase(std::unique(touched.begin(), touched.end()), touched.end());
    for (const std::size_t n : touched) spawn(n, all);
  }
  std::size_t leafOf(const uint8_t* d) const {
    std::size_t n = 0;
    while (nodes_[n].bit >= 0) {
      n = bitOf(d, static_cast<uint32_t>(nodes_[n].bit)) ? nodes_[n].right : nodes_[n].left;
    }
    return n;
  }
  const std::vector<int>& rows(std::size_t leaf) const { return nodes_[leaf].rows; }
  std::size_t leaves() const {
    return static_cast<std::size_t>(
        std::count_if(nodes_.begin(), nodes_.end(), [](const Node& n) { return n.bit < 0; }));
  }

 private:
  struct Node {
    int bit = -1;
    std::size_t left = 0, right = 0;
    std::vector<int> rows;
    std::vector<uint32_t> used;
  };
  void spawn(std::size_t n, const cv::Mat& all) {
    const std::size_t count = nodes_[n].rows.size();
    if (count < max_leaf_size_) return;
    int best = -1;
    double partitioning = max_imbalance_;
    for (uint32_t b = 0; b < bits_; ++b) {
      const auto& used = nodes_[n].used;
      if (std::find(used.begin(), used.end(), b) != used.end()) continue;
      std::size_t set = 0;
      for (const int r : nodes_[n].rows) set += bitOf(all.ptr(r), b) ? 1U : 0U;
      const double p = std::fabs(0.5 - static_cast<double>(set) / static_cast<double>(count));
      if (p < partitioning) {
        partitioning = p;
        best = static_cast<int>(b);
        if (p == 0.0) break;
      }
    }
    if (best < 0) return;
    Node zeros;
    Node ones;
    zeros.used = nodes_[n].used;
    zeros.used.push_back(static_cast<uint32_t>(best));
    ones.used = zeros.used;
    for (const int r : nodes_[n].rows) {
      (bitOf(all.ptr(r), static_cast<uint32_t>(best)) ? ones : zeros).rows.push_back(r);
    }
    nodes_[n].rows.clear();
    nodes_[n].bit = best;
    nodes_[n].left = nodes_.size();
    nodes_[n].right = nodes_.size() + 1;
    nodes_.push_back(std::move(zeros));
    nodes_.push_back(std::move(ones));
    const std::size_t right = nodes_[n].right;
    const std::size_t left = nodes_[n].left;
    spawn(right, all);
    spawn(left, all);
  }
  std::size_t bits_;
  std::size_t max_leaf_size_;
  double max_imbalance_;
  std::vector<Node> nodes_{Node{}};
};

/// Completeness of a tree given by the stored rows of the leaf each query reaches; @p tree_best
/// (optional): the nearest distance the index returned per query descriptor (UINT32_MAX: none),
/// which must agree with the leaf contents.
template <typename LeafRows>
void measureCompleteness(const cv::Mat& all, uint32_t tau, const cv::Mat& q, LeafRows leafRows,
                         const std::vector<uint32_t>* tree_best, Completeness& c) {
  std::vector<cv::DMatch> nearest;
  cv::BFMatcher(cv::NORM_HAMMING).match(q, all, nearest);
  for (const cv::DMatch& nn : nearest) {
    const auto i = static_cast<std::size_t>(nn.queryIdx);
    const auto distance = static_cast<uint32_t>(nn.distance);
    cv::Mat d;
    cv::batchDistance(q.row(nn.queryIdx), all, d, CV_32S, cv::noArray(), cv::NORM_HAMMING);
    const std::vector<int>& leaf = leafRows(q.ptr(nn.queryIdx));
    uint32_t leaf_best = UINT32_MAX;
    std::size_t found = 0;
    for (const int k : leaf) {
      const auto dk = static_cast<uint32_t>(d.at<int>(0, k));
      leaf_best = std::min(leaf_best, dk);
      found += dk < tau ? 1U : 0U;
    }
    if (tree_best != nullptr) {
      EXPECT_EQ((*tree_best)[i], leaf_best <= tau ? leaf_best : UINT32_MAX) << "query " << i;
    }
    ++c.queries;
    if (distance <= tau) {
      ++c.with_neighbour;
      c.nn_found += leaf_best == distance ? 1U : 0U;
    }
    std::size_t feasible = 0;
    for (int k = 0; k < d.cols; ++k)
      feasible += static_cast<uint32_t>(d.at<int>(0, k)) < tau ? 1U : 0U;
    if (feasible == 0) continue;
    ++c.with_match;
    c.ratio_sum += static_cast<double>(found) / static_cast<double>(feasible);
  }
}

/// Both measures for the package's index (its query results, and the leaves its stored
/// descriptors lie in) and for the reference tree built from the same images.
struct TreePair {
  const HbstIndex& index;
  const ReferenceTree& reference;
  const cv::Mat& all;
  std::map<std::size_t, std::vector<int>> index_leaves;  // leaf node -> rows of `all`
  TreePair(const HbstIndex& i, const ReferenceTree& r, const cv::Mat& a)
      : index(i), reference(r), all(a) {
    for (int row = 0; row < all.rows; ++row)
      index_leaves[leafOf(index, all.ptr(row))].push_back(row);
  }
  void measure(const cv::Mat& q, Completeness& ours, Completeness& theirs) const {
    HbstQueryResult r;
    index.match(q, HbstIndex::kAllImages, r);
    std::vector<uint32_t> best(static_cast<std::size_t>(q.rows), UINT32_MAX);
    for (const HbstMatch& m : r.matches)
      best[m.query_index] = std::min(best[m.query_index], m.distance);
    static const std::vector<int> kNone;
    const uint32_t tau = index.config().match_distance;
    measureCompleteness(
        all, tau, q,
        [&](const uint8_t* d) -> const std::vector<int>& {
          const auto it = index_leaves.find(leafOf(index, d));
          return it == index_leaves.end() ? kNone : it->second;
        },
        &best, ours);
    measureCompleteness(
        all, tau, q,
        [&](const uint8_t* d) -> const std::vector<int>& {
          return reference.rows(reference.leafOf(d));
        },
        nullptr, theirs);
  }
};

void printCompleteness(const char* what, const Completeness& c) {
  std::printf(
      "  %s: %zu query descriptors; NN within tau %zu, NN recall %.3f; with a match below tau "
      "%zu, mean completeness %.3f (paper's definition), %.3f over matched queries\n",
      what, c.queries, c.with_neighbour, c.nnRecall(), c.with_match, c.paperCompleteness(),
      c.matchedCompleteness());
}

TEST(HbstRealOrb, CompletenessAgainstExhaustiveSearchOnKittiPanoramas) {
  ILC_SHARED_DATA_OR_SKIP(data_dir);
  (void)data_dir;
  HbstIndex index(256);
  std::vector<cv::Mat> database;
  // Database: frames 0, 2, 4, 15, each as 25 images turned by 40-column steps with noise of
  // 3 grey levels (100 images, ~30k descriptors).
  for (const int frame : {0, 2, 4, 15}) {
    const Panorama panorama = kittiPanorama(frame);
    for (int k = 0; k < 25; ++k) {
      const cv::Mat d =
          describe(ExtractorType::kOrb,
                   augment(panorama, 40 * k, 3.0, static_cast<unsigned>(frame * 100 + k + 1)));
      ASSERT_GT(d.rows, 200);
      index.add(database.size(), d);
      database.push_back(d);
    }
  }
  cv::Mat all;
  cv::vconcat(database, all);
  ReferenceTree reference(256, index.config().max_leaf_size, index.config().max_imbalance);
  int first = 0;
  for (const cv::Mat& d : database) {
    reference.add(all, first, d.rows);
    first += d.rows;
  }
  const TreePair trees(index, reference, all);
  // Queries: (a) the real scans in between (frames 1, 3, 5), unaltered; (b) the database frames
  // turned by columns not in the database (20 + 160 k) with fresh noise.
  Completeness real, real_ref;
  for (const int frame : {1, 3, 5}) {
    trees.measure(describe(ExtractorType::kOrb, kittiPanorama(frame)), real, real_ref);
  }
  Completeness augmented, augmented_ref;
  for (const int frame : {0, 2, 4, 15}) {
    const Panorama panorama = kittiPanorama(frame);
    for (int k = 0; k < 4; ++k) {
      trees.measure(
          describe(ExtractorType::kOrb, augment(panorama, 20 + 160 * k, 3.0,
                                                static_cast<unsigned>(frame * 100 + k + 77))),
          augmented, augmented_ref);
    }
  }
  const HbstTreeStats s = index.stats();
  std::printf("own ORB: %zu stored, %zu leaves (reference tree %zu), depth max %zu mean %.1f\n",
              s.descriptors, s.leaves, reference.leaves(), s.max_depth, s.mean_depth);
  printCompleteness("real scans          ", real);
  printCompleteness("real scans, srrg    ", real_ref);
  printCompleteness("augmented           ", augmented);
  printCompleteness("augmented, srrg     ", augmented_ref);
  // Both cases reach the stage measured: queries with true neighbours within τ.
  ASSERT_GT(real.with_neighbour, 40U);         // measured 76 of 861 (68 below τ)
  ASSERT_GT(augmented.with_neighbour, 1000U);  // measured 4576 of 4612
  // Goal: the reference implementation's 0.49 at τ = 25 (Schlegel & Grisetti, HBST, RA-L 2018;
  // srrg_hbst), by the paper's definition of mean completeness.
  EXPECT_GE(real.paperCompleteness(), 0.49);       // measured 0.940
  EXPECT_GE(augmented.paperCompleteness(), 0.49);  // measured 0.686
  // On the augmented views the goal also holds with only the queries that have a match.
  EXPECT_GE(augmented.matchedCompleteness(), 0.49);  // measured 0.683
  EXPECT_GE(augmented.nnRecall(), 0.49);             // measured 0.885
  // Not on the real scans: NN recall 0.303 (23 of 76), 0.245 over the 68 matched queries; the
  // paper's 0.940 is mostly the 793 queries without any match, which count 1. srrg_hbst's own
  // split rule on the same descriptors gives the same (0.303, 0.238), so the gap is HBST's
  // single-path descent, not this implementation: a match is lost when any of the ~10 split bits
  // on the path differs, and real scan-to-scan neighbours differ in many bits (measured mean
  // 17.4 for those found, 19.9 for those missed). Bound from that reference: no worse than it by
  // one standard error of the 76 real queries (0.05), and, on the 4576 augmented ones, by 0.03
  // (our leaves split on the insertion that overfills them, srrg_hbst's once per image: measured
  // differences <= 0.017).
  EXPECT_GE(real.nnRecall(), real_ref.nnRecall() - 0.05);  // measured 0.303 vs 0.303
  EXPECT_GE(real.matchedCompleteness(), real_ref.matchedCompleteness() - 0.05);  // 0.245, 0.238
  EXPECT_GE(augmented.nnRecall(), augmented_ref.nnRecall() - 0.03);  // measured 0.885 vs 0.889
  EXPECT_GE(augmented.matchedCompleteness(),
            augmented_ref.matchedCompleteness() - 0.03);  // measured 0.683 vs 0.700
}

/// Database: each KITTI frame as 3 images (turned by 0, 300, 600 columns, noise 3); queries: each
/// frame turned by 150 columns with fresh noise. The best image must be one of the query's scan
/// (ground truth), and its score must keep the completeness goal against exhaustive search.
void expectViewsRetrieveTheirScan(ExtractorType type, std::size_t bits,
                                  const std::vector<int>& frames) {
  HbstIndex index(bits);
  std::vector<Panorama> panoramas;
  std::vector<cv::Mat> stored;  // per image id
  for (std::size_t f = 0; f < frames.size(); ++f) {
    panoramas.push_back(kittiPanorama(frames[f]));
    for (int k = 0; k < 3; ++k) {
      const cv::Mat d =
          describe(type, augment(panoramas[f], 300 * k, 3.0,
                                 static_cast<unsigned>(f * 10) + static_cast<unsigned>(k)));
      ASSERT_EQ(static_cast<std::size_t>(d.cols) * 8, bits);
      index.add(f * 3 + static_cast<uint64_t>(k), d);
      stored.push_back(d);
    }
  }
  HbstQueryResult r;
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const cv::Mat q =
        describe(type, augment(panoramas[f], 150, 3.0, static_cast<unsigned>(1000 + f)));
    index.match(q, HbstIndex::kAllImages, r);
    ASSERT_FALSE(r.images.empty());
    const HbstImageScore& best = r.images.front();
    EXPECT_EQ(best.image_id / 3, f) << "frame " << frames[f];
    double other = 0.0;  // best score of an image of another scan
    for (const auto& s : r.images) {
      if (s.image_id / 3 != f) {
        other = s.score;
        break;
      }
    }
    // The same image's score by exhaustive search: query descriptors with a descriptor of that
    // image within τ.
    std::vector<cv::DMatch> nearest;
    cv::BFMatcher(cv::NORM_HAMMING).match(q, stored[best.image_id], nearest);
    const auto exhaustive =
        static_cast<double>(std::count_if(nearest.begin(), nearest.end(),
                                          [&](const cv::DMatch& m) {
                                            return m.distance <= static_cast<float>(
                                                                     index.config().match_distance);
                                          })) /
        static_cast<double>(q.rows);
    std::printf(
        "  %zu bits, frame %d: best image %llu, score %.3f of exhaustive %.3f (other scans' best "
        "%.3f)\n",
        bits, frames[f], static_cast<unsigned long long>(best.image_id), best.score, exhaustive,
        other);
    // The tree finds a subset of the exhaustive matches, and (goal, as above) at least 0.49 of
    // them. Measured: ORB 0.675-0.732 of 0.829-0.911, BRISK 0.413-0.470 of 0.520-0.604.
    EXPECT_LE(best.score, exhaustive);
    EXPECT_GE(best.score, 0.49 * exhaustive);
  }
}

TEST(HbstRealOrb, AugmentedViewsRetrieveTheirOwnScan) {
  ILC_SHARED_DATA_OR_SKIP(data_dir);
  (void)data_dir;
  expectViewsRetrieveTheirScan(ExtractorType::kOrb, 256, {0, 1, 2, 3, 4, 5, 15});
}

TEST(HbstRealBrisk, AugmentedViewsRetrieveTheirOwnScanWith512BitDescriptors) {
  ILC_SHARED_DATA_OR_SKIP(data_dir);
  (void)data_dir;
  expectViewsRetrieveTheirScan(ExtractorType::kBrisk, 512, {0, 3, 15});
}

}  // namespace
}  // namespace ilc
