#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "command.h"
#include "intensity_loop_closure/common/binary_io.h"
#include "intensity_loop_closure/index/bow/bow_vocabulary.h"
#include "intensity_loop_closure/index/bow/orbslam_vocabulary.h"
#include "intensity_loop_closure/index/bow/vocabulary_training.h"

namespace ilc {
namespace {

std::string tempDir() { return test::makeTempDir("ilc_bow_vocabulary") + "/"; }

void writeText(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

// Random 32-byte centres and noisy copies of them (each bit flipped with probability flip).
class BinarySource {
 public:
  BinarySource(int centres, uint32_t seed) : rng_(seed), centres_(centres, 32, CV_8UC1) {
    for (int c = 0; c < centres; ++c) {
      for (int j = 0; j < 32; ++j) {
        centres_.at<uint8_t>(c, j) = static_cast<uint8_t>(rng_() & 0xFFU);
      }
    }
  }
  cv::Mat copies(const std::vector<int>& which, double flip) {
    std::bernoulli_distribution flip_bit(flip);
    cv::Mat out(static_cast<int>(which.size()), 32, CV_8UC1);
    for (int r = 0; r < out.rows; ++r) {
      for (int j = 0; j < 32; ++j) {
        unsigned byte = centres_.at<uint8_t>(which[static_cast<std::size_t>(r)], j);
        for (unsigned b = 0; b < 8; ++b) {
          if (flip_bit(rng_)) {
            byte ^= 1U << b;
          }
        }
        out.at<uint8_t>(r, j) = static_cast<uint8_t>(byte);
      }
    }
    return out;
  }
  cv::Mat centre(int c) const { return centres_.row(c).clone(); }
  std::mt19937& rng() { return rng_; }

 private:
  std::mt19937 rng_;
  cv::Mat centres_;
};

std::vector<int> repeat(int value, int times) {
  return std::vector<int>(static_cast<std::size_t>(times), value);
}

std::vector<int> concat(std::vector<int> a, const std::vector<int>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// A corpus of 200 images over 60 clustered "visual words".
std::vector<cv::Mat> clusteredCorpus(BinarySource& source, int images, int per_image) {
  std::vector<cv::Mat> corpus;
  std::uniform_int_distribution<int> pick(0, 59);
  for (int i = 0; i < images; ++i) {
    std::vector<int> which;
    for (int f = 0; f < per_image; ++f) {
      which.push_back(pick(source.rng()));
    }
    corpus.push_back(source.copies(which, 0.05));
  }
  return corpus;
}

double sumOf(const BowVector& bow) {
  double s = 0.0;
  for (const auto& e : bow) {
    s += e.weight;
  }
  return s;
}

template <typename F>
std::string formatErrorOf(F&& f) {
  try {
    f();
  } catch (const FormatError& e) {
    return e.what();
  }
  return "(no FormatError)";
}

// ---------------------------------------------------------------------------------------------

TEST(BowVocabulary, IdfWeightsOnAHandMadeCorpus) {
  // Four well separated words A, B, C, D in four images: A in 3 of them, B, C and D in one each.
  BinarySource source(4, 1);
  const std::vector<cv::Mat> corpus = {
      source.copies(concat(repeat(0, 10), repeat(1, 5)), 0.03),  // A A ... B B ...
      source.copies(concat(repeat(0, 4), repeat(2, 8)), 0.03),   // A ... C ...
      source.copies(repeat(0, 6), 0.03),                         // A ...
      source.copies(repeat(3, 9), 0.03),                         // D ...
  };
  VocabularyTrainingConfig config;
  config.branching = 4;
  config.levels = 1;
  const BowVocabulary v = trainVocabulary(corpus, config);
  ASSERT_EQ(v.wordCount(), 4U);
  EXPECT_EQ(v.trainingImages(), 4U);
  std::vector<WordId> word(4);
  for (int c = 0; c < 4; ++c) {
    word[static_cast<std::size_t>(c)] = v.quantise(source.centre(c))[0];
  }
  EXPECT_NEAR(v.weight(word[0]), std::log(4.0 / 3.0), 1e-6);
  EXPECT_NEAR(v.weight(word[1]), std::log(4.0), 1e-6);
  EXPECT_NEAR(v.weight(word[2]), std::log(4.0), 1e-6);
  EXPECT_NEAR(v.weight(word[3]), std::log(4.0), 1e-6);

  // TF-IDF: an image with two A and one B weighs A 2 ln(4/3) and B ln 4, then L1-normalised.
  cv::Mat image;
  cv::vconcat(std::vector<cv::Mat>{source.centre(0), source.centre(0), source.centre(1)}, image);
  const BowVector bow = v.transform(image);
  ASSERT_EQ(bow.size(), 2U);
  const double a = 2 * std::log(4.0 / 3.0);
  const double b = std::log(4.0);
  const bool a_first = word[0] < word[1];
  EXPECT_NEAR(bow[a_first ? 0 : 1].weight, a / (a + b), 1e-6);
  EXPECT_NEAR(bow[a_first ? 1 : 0].weight, b / (a + b), 1e-6);

  // idfWeights() gives the same on the training corpus, and a word present in every image of a
  // corpus weighs 0 and drops out of the vectors.
  EXPECT_EQ(idfWeights(v, corpus), v.tree().weights);
  const std::vector<cv::Mat> all_have_a = {source.copies({0, 1}, 0.0), source.copies({0}, 0.0)};
  const std::vector<float> w = idfWeights(v, all_have_a);
  EXPECT_EQ(w[word[0]], 0.0F);
  EXPECT_NEAR(w[word[1]], std::log(2.0), 1e-6);
  EXPECT_EQ(w[word[2]], 0.0F);  // in no image
}

TEST(BowVocabulary, TreeShapeAndTransformInvariants) {
  BinarySource source(60, 2);
  const std::vector<cv::Mat> corpus = clusteredCorpus(source, 200, 50);
  VocabularyTrainingConfig config;
  config.branching = 4;
  config.levels = 3;
  const BowVocabulary v = trainVocabulary(corpus, config);
  std::printf("k=4 L=3 on 10000 descriptors: %zu words, %zu nodes\n", v.wordCount(), v.nodeCount());
  EXPECT_LE(v.wordCount(), 64U);
  // 60 clusters fill most of the 64 leaves (measured 58: an uneven split at the top can leave
  // a subtree more clusters than leaves).
  EXPECT_GE(v.wordCount(), 52U);
  for (WordId w = 0; w < v.wordCount(); ++w) {
    EXPECT_LE(v.nodeDepth(v.wordNode(w)), 3);
    EXPECT_GE(v.nodeDepth(v.wordNode(w)), 1);
  }
  const VocabularyTree& t = v.tree();
  for (std::size_t i = 0; i < t.nodeCount(); ++i) {
    EXPECT_LE(t.child_count[i], 4U);
  }
  for (const cv::Mat& image : corpus) {
    const BowVector bow = v.transform(image);
    ASSERT_FALSE(bow.empty());
    EXPECT_EQ(bowVectorProblem(bow, v.wordCount()), "");
    EXPECT_NEAR(sumOf(bow), 1.0, 1e-5);
  }
  // Every copy of a cluster centre ends in the centre's word for nearly all rows (flip 5 %).
  int same = 0;
  int total = 0;
  for (int c = 0; c < 60; ++c) {
    const WordId w = v.quantise(source.centre(c))[0];
    for (const WordId q : v.quantise(source.copies(repeat(c, 20), 0.05))) {
      same += q == w ? 1 : 0;
      ++total;
    }
  }
  std::printf("copies in their centre's word: %d / %d\n", same, total);
  // Measured 1198/1200 (a cluster split over two sibling leaves sends a few copies to each).
  EXPECT_GE(same, total * 97 / 100);
  EXPECT_EQ(v.transform(cv::Mat()).size(), 0U);
  EXPECT_EQ(v.transform(cv::Mat(0, 32, CV_8UC1)).size(), 0U);
}

TEST(BowVocabulary, DirectIndexGroupsFeaturesByTheirAncestorAtTheLevel) {
  BinarySource source(60, 3);
  const std::vector<cv::Mat> corpus = clusteredCorpus(source, 100, 40);
  VocabularyTrainingConfig config;
  config.branching = 4;
  config.levels = 3;
  const BowVocabulary v = trainVocabulary(corpus, config);
  const VocabularyTree& t = v.tree();
  std::vector<NodeId> parent(t.nodeCount(), 0);
  for (std::size_t i = 0; i < t.nodeCount(); ++i) {
    for (uint32_t c = 0; c < t.child_count[i]; ++c) {
      parent[t.first_child[i] + c] = static_cast<NodeId>(i);
    }
  }
  const cv::Mat image = corpus[7];
  const std::vector<WordId> words = v.quantise(image);
  for (int level = 0; level <= 3; ++level) {
    BowVector bow;
    FeatureVector fv;
    v.transform(image, level, &bow, &fv);
    EXPECT_EQ(bow, v.transform(image)) << "level " << level;
    ASSERT_EQ(fv.offsets.size(), fv.nodes.size() + 1);
    ASSERT_EQ(fv.features.size(), static_cast<std::size_t>(image.rows));
    std::vector<int> listed(static_cast<std::size_t>(image.rows), 0);
    for (std::size_t i = 0; i < fv.size(); ++i) {
      if (i > 0) {
        EXPECT_LT(fv.nodes[i - 1], fv.nodes[i]);
      }
      for (const uint32_t f : fv.featuresAt(i)) {
        ++listed[f];
        // Walk up from the feature's word to the level (or stay, if the word is above it).
        NodeId n = v.wordNode(words[f]);
        while (v.nodeDepth(n) > level) {
          n = parent[n];
        }
        EXPECT_EQ(n, fv.nodes[i]);
      }
      EXPECT_EQ(fv.featuresOf(fv.nodes[i]).size(), fv.featuresAt(i).size());
    }
    for (int count : listed) {
      EXPECT_EQ(count, 1);
    }
    if (level == 0) {
      EXPECT_EQ(fv.nodes, std::vector<NodeId>{0});
    }
  }
  EXPECT_TRUE(FeatureVector().featuresOf(3).empty());
  BowVector bow;
  FeatureVector fv;
  EXPECT_THROW(v.transform(image, 4, &bow, &fv), std::invalid_argument);
  EXPECT_THROW(v.transform(image, -1, &bow, &fv), std::invalid_argument);
}

/// min_split: a node below the root is split only when at least that many training descriptors
/// reach it. Random descriptors, k-means run to convergence (so that descending the finished
/// tree puts each training descriptor where the clustering did): every internal node below the
/// root is reached by at least min_split of them, every word above the last level by fewer.
TEST(BowVocabulary, NodesAreSplitOnlyWithMinSplitDescriptors) {
  BinarySource source(2000, 31);
  std::vector<int> all(2000);
  for (int i = 0; i < 2000; ++i) all[static_cast<std::size_t>(i)] = i;
  std::vector<cv::Mat> corpus;
  const cv::Mat rows = source.copies(all, 0.0);  // 2000 random distinct rows
  for (int i = 0; i < 20; ++i) corpus.push_back(rows.rowRange(i * 100, (i + 1) * 100).clone());
  VocabularyTrainingConfig config;  // k = 10, L = 5
  config.max_iterations = 1000;
  std::size_t words_dbow2 = 0;
  for (const std::size_t min_split : {std::size_t{2}, std::size_t{50}, std::size_t{2001}}) {
    config.min_split = min_split;
    const BowVocabulary v = trainVocabulary(corpus, config);
    const VocabularyTree& t = v.tree();
    std::vector<uint32_t> parent(t.nodeCount(), 0);
    for (uint32_t n = 0; n < t.nodeCount(); ++n) {
      for (uint32_t c = 0; c < t.child_count[n]; ++c) parent[t.first_child[n] + c] = n;
    }
    std::vector<std::size_t> reached(t.nodeCount(), 0);
    for (const WordId w : v.quantise(rows)) {
      for (uint32_t n = v.wordNode(w); n != 0; n = parent[n]) ++reached[n];
    }
    for (uint32_t n = 1; n < t.nodeCount(); ++n) {
      if (t.child_count[n] > 0) {
        EXPECT_GE(reached[n], min_split) << "internal node " << n << ", min_split " << min_split;
      } else if (v.nodeDepth(n) < config.levels) {
        EXPECT_LT(reached[n], min_split) << "word node " << n << ", min_split " << min_split;
      }
    }
    std::cout << "[ vocabulary ] min_split " << min_split << ": " << v.wordCount() << " words\n";
    if (min_split == 2) {
      words_dbow2 = v.wordCount();
      // DBoW2's rule: a word per training descriptor, but for clusters the last level still
      // holds several of.
      EXPECT_GT(words_dbow2, 1800U);
    } else if (min_split == 50) {
      EXPECT_LT(v.wordCount(), words_dbow2 / 4);
    } else {
      EXPECT_EQ(v.wordCount(), 10U);  // the root's k children, none split further
    }
  }
}

TEST(BowVocabulary, DeterministicForASeed) {
  BinarySource source(60, 4);
  const std::vector<cv::Mat> corpus = clusteredCorpus(source, 100, 40);
  VocabularyTrainingConfig config;
  config.branching = 5;
  config.levels = 2;
  config.seed = 9;
  const BowVocabulary a = trainVocabulary(corpus, config);
  const BowVocabulary b = trainVocabulary(corpus, config);
  EXPECT_EQ(a.checksum(), b.checksum());
  EXPECT_EQ(a.toBytes(), b.toBytes());
  config.seed = 10;
  EXPECT_NE(trainVocabulary(corpus, config).checksum(), a.checksum());
}

TEST(BowVocabulary, ProgressIsMonotoneAndEndsAtOne) {
  BinarySource source(60, 5);
  const std::vector<cv::Mat> corpus = clusteredCorpus(source, 100, 40);
  std::vector<double> calls;
  VocabularyTrainingConfig config;
  config.branching = 4;
  config.levels = 3;
  trainVocabulary(corpus, config, [&](double f) { calls.push_back(f); });
  ASSERT_GE(calls.size(), 3U);
  EXPECT_EQ(calls.front(), 0.0);
  EXPECT_EQ(calls.back(), 1.0);
  EXPECT_LE(calls.size(), 1002U);
  for (std::size_t i = 1; i < calls.size(); ++i) {
    EXPECT_GE(calls[i], calls[i - 1]);
  }
  // An exception from the callback aborts the training.
  EXPECT_THROW(trainVocabulary(corpus, config,
                               [](double f) {
                                 if (f > 0.5) {
                                   throw std::runtime_error("cancelled");
                                 }
                               }),
               std::runtime_error);
}

TEST(BowVocabulary, SubsamplingClustersFewerRowsButWeightsWithAll) {
  BinarySource source(60, 6);
  const std::vector<cv::Mat> corpus = clusteredCorpus(source, 100, 40);
  VocabularyTrainingConfig config;
  config.branching = 4;
  config.levels = 2;
  config.max_descriptors = 500;
  const BowVocabulary v = trainVocabulary(corpus, config);
  EXPECT_EQ(v.trainingImages(), 100U);
  EXPECT_EQ(idfWeights(v, corpus), v.tree().weights);
}

TEST(BowVocabulary, FloatDescriptorsUseEuclideanDistance) {
  std::mt19937 rng(8);
  std::uniform_real_distribution<float> uniform(-1.0F, 1.0F);
  std::normal_distribution<float> noise(0.0F, 0.02F);
  cv::Mat centres(16, 64, CV_32FC1);
  for (int r = 0; r < 16; ++r) {
    for (int j = 0; j < 64; ++j) {
      centres.at<float>(r, j) = uniform(rng);
    }
  }
  std::vector<cv::Mat> corpus;
  for (int i = 0; i < 40; ++i) {
    cv::Mat image(30, 64, CV_32FC1);
    for (int r = 0; r < 30; ++r) {
      const int c = static_cast<int>(rng() % 16);
      for (int j = 0; j < 64; ++j) {
        image.at<float>(r, j) = centres.at<float>(c, j) + noise(rng);
      }
    }
    corpus.push_back(image);
  }
  VocabularyTrainingConfig config;
  config.branching = 4;
  config.levels = 3;
  const BowVocabulary v = trainVocabulary(corpus, config);
  EXPECT_EQ(v.format().kind, DescriptorKind::kFloat);
  EXPECT_EQ(v.format().size, 64);
  std::printf("float k=4 L=3 on 16 clusters: %zu words\n", v.wordCount());
  std::set<WordId> distinct;
  for (int c = 0; c < 16; ++c) {
    distinct.insert(v.quantise(centres.row(c))[0]);
  }
  EXPECT_EQ(distinct.size(), 16U);
  const std::string dir = tempDir();
  v.save(dir + "float.voc");
  const BowVocabulary back = BowVocabulary::load(dir + "float.voc");
  EXPECT_EQ(back.checksum(), v.checksum());
  EXPECT_EQ(back.transform(corpus[3]), v.transform(corpus[3]));
  EXPECT_THROW(orbSlamVocabularyText(v), std::invalid_argument);
  // Binary rows into a float vocabulary: a clear error.
  try {
    v.transform(cv::Mat(3, 32, CV_8UC1, cv::Scalar(0)));
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("expected float 64 values"), std::string::npos)
        << e.what();
  }
}

TEST(BowVocabulary, DescriptorMismatchesAreClearErrors) {
  BinarySource source(60, 7);
  VocabularyTrainingConfig config;
  config.branching = 4;
  config.levels = 2;
  const BowVocabulary v = trainVocabulary(clusteredCorpus(source, 20, 20), config);
  try {
    v.transform(cv::Mat(3, 64, CV_8UC1, cv::Scalar(0)));
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()),
              "BowVocabulary: descriptors are binary 64 bytes, expected binary 32 bytes");
  }
  EXPECT_THROW(v.transform(cv::Mat(3, 32, CV_32FC1, cv::Scalar(0))), std::invalid_argument);
  EXPECT_THROW(v.transform(cv::Mat(3, 32, CV_8UC3, cv::Scalar(0))), std::invalid_argument);
  EXPECT_THROW(BowVocabulary().transform(cv::Mat(3, 32, CV_8UC1)), std::logic_error);

  // Training: mixed formats, nothing to train on, bad configuration.
  EXPECT_THROW(
      trainVocabulary(
          {cv::Mat(3, 32, CV_8UC1, cv::Scalar(1)), cv::Mat(3, 16, CV_8UC1, cv::Scalar(1))}, config),
      std::invalid_argument);
  EXPECT_THROW(trainVocabulary({cv::Mat(), cv::Mat()}, config), std::invalid_argument);
  config.branching = 1;
  EXPECT_EQ(config.validate().size(), 1U);
  EXPECT_THROW(trainVocabulary({cv::Mat(3, 32, CV_8UC1, cv::Scalar(1))}, config),
               std::invalid_argument);
}

TEST(BowVocabulary, NonContinuousRowsAreAccepted) {
  BinarySource source(60, 8);
  const std::vector<cv::Mat> corpus = clusteredCorpus(source, 30, 20);
  VocabularyTrainingConfig config;
  config.branching = 4;
  config.levels = 2;
  const BowVocabulary v = trainVocabulary(corpus, config);
  cv::Mat wide(20, 40, CV_8UC1, cv::Scalar(0));
  corpus[0].copyTo(wide.colRange(4, 36));
  const cv::Mat view = wide.colRange(4, 36);
  ASSERT_FALSE(view.isContinuous());
  EXPECT_EQ(v.transform(view), v.transform(corpus[0]));
}

TEST(BowVocabulary, BinaryFileRoundTripAndCorruption) {
  BinarySource source(60, 9);
  const std::vector<cv::Mat> corpus = clusteredCorpus(source, 100, 40);
  VocabularyTrainingConfig config;
  config.branching = 5;
  config.levels = 3;
  const BowVocabulary v = trainVocabulary(corpus, config);
  const std::string dir = tempDir();
  const std::string path = dir + "v.voc";
  v.save(path);
  const BowVocabulary back = BowVocabulary::load(path);
  EXPECT_EQ(back.checksum(), v.checksum());
  EXPECT_EQ(back.wordCount(), v.wordCount());
  EXPECT_EQ(back.trainingImages(), 100U);
  EXPECT_EQ(back.tree().binary_descriptors, v.tree().binary_descriptors);
  EXPECT_EQ(back.tree().weights, v.tree().weights);
  for (const cv::Mat& image : corpus) {
    EXPECT_EQ(back.transform(image), v.transform(image));
  }
  EXPECT_EQ(openVocabulary(path).checksum(), v.checksum());

  std::vector<uint8_t> bytes = readFile(path);
  std::vector<uint8_t> flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x10U;
  EXPECT_NE(formatErrorOf([&] { BowVocabulary::fromBytes(flipped, "f"); }).find("checksum"),
            std::string::npos);
  std::vector<uint8_t> truncated(bytes.begin(), bytes.end() - 9);
  EXPECT_THROW(BowVocabulary::fromBytes(truncated, "t"), FormatError);
  std::vector<uint8_t> other = bytes;
  other[3] = 'X';
  EXPECT_NE(formatErrorOf([&] { BowVocabulary::fromBytes(other, "m"); }).find("magic"),
            std::string::npos);
  EXPECT_THROW(BowVocabulary::load(dir + "missing.voc"), IoError);
  EXPECT_THROW(BowVocabulary().save(dir + "empty.voc"), std::logic_error);
}

TEST(BowVocabulary, FromTreeRejectsBrokenTrees) {
  VocabularyTree t;
  t.format.size = 1;
  t.branching = 2;
  t.levels = 2;
  // root -> {1, 2}; 1 -> {3, 4}; leaves 2, 3, 4.
  t.first_child = {1, 3, 0, 0, 0};
  t.child_count = {2, 2, 0, 0, 0};
  t.node_word = {VocabularyTree::kNoWord, VocabularyTree::kNoWord, 0, 1, 2};
  t.binary_descriptors = {0, 0x0F, 0xF0, 0x03, 0x0C};
  t.weights = {1.0F, 2.0F, 3.0F};
  const BowVocabulary ok = BowVocabulary::fromTree(t);
  EXPECT_EQ(ok.wordCount(), 3U);
  EXPECT_EQ(ok.nodeDepth(4), 2);

  auto broken = [&](auto change) {
    VocabularyTree b = t;
    change(b);
    return formatErrorOf([&] { BowVocabulary::fromTree(b); });
  };
  EXPECT_NE(broken([](VocabularyTree& b) { b.first_child[1] = 2; }).find("breadth-first"),
            std::string::npos);
  EXPECT_NE(broken([](VocabularyTree& b) { b.node_word[4] = 0; }).find("word 0 belongs"),
            std::string::npos);
  EXPECT_NE(broken([](VocabularyTree& b) { b.levels = 1; }).find("has children"),
            std::string::npos);
  EXPECT_NE(broken([](VocabularyTree& b) { b.weights[1] = -1.0F; }).find("weight"),
            std::string::npos);
  EXPECT_NE(broken([](VocabularyTree& b) { b.binary_descriptors.pop_back(); }).find("descriptor"),
            std::string::npos);
  EXPECT_NE(broken([](VocabularyTree& b) { b.child_count[0] = 3; }).find("more than k"),
            std::string::npos);
  EXPECT_NE(broken([](VocabularyTree& b) { b.weights.push_back(1.0F); }).find("leaves"),
            std::string::npos);
}

// ---- ORB-SLAM text format -------------------------------------------------------------------

// k = 2, L = 2, 4-byte descriptors. Nodes in file order (depth-first, as DBoW2 writes them):
// 1 (internal, under the root) with leaves 2 and 3, then leaf 4 under the root.
// Words are numbered in the order of their leaves: node 2 -> 0, node 3 -> 1, node 4 -> 2.
const char* const kSmallText =
    "2 2 0 0\n"
    "0 0 0 0 0 0 0\n"
    "1 1 0 0 0 15 1.5\n"
    "1 1 240 0 0 0 0.75\n"
    "0 1 255 255 255 255 0.25\n";

cv::Mat row4(int a, int b, int c, int d) { return (cv::Mat_<uint8_t>(1, 4) << a, b, c, d); }

TEST(OrbSlamVocabulary, ImportsASmallHandWrittenVocabulary) {
  const std::string dir = tempDir();
  writeText(dir + "small.txt", kSmallText);
  const BowVocabulary v = importOrbSlamVocabulary(dir + "small.txt");
  EXPECT_EQ(v.branching(), 2);
  EXPECT_EQ(v.levels(), 2);
  EXPECT_EQ(v.nodeCount(), 5U);
  EXPECT_EQ(v.wordCount(), 3U);
  EXPECT_EQ(v.format(), (DescriptorFormat{DescriptorKind::kBinary, 4}));
  EXPECT_FLOAT_EQ(v.weight(0), 1.5F);
  EXPECT_FLOAT_EQ(v.weight(1), 0.75F);
  EXPECT_FLOAT_EQ(v.weight(2), 0.25F);
  EXPECT_EQ(v.nodeDepth(v.wordNode(0)), 2);
  EXPECT_EQ(v.nodeDepth(v.wordNode(2)), 1);
  // 0,0,0,7: 3 bits from node 1, 29 from node 4; then 1 bit from node 2, 7 from node 3.
  EXPECT_EQ(v.quantise(row4(0, 0, 0, 7)), std::vector<WordId>{0});
  EXPECT_EQ(v.quantise(row4(224, 0, 0, 0)), std::vector<WordId>{1});
  EXPECT_EQ(v.quantise(row4(255, 255, 255, 250)), std::vector<WordId>{2});
  // TF-IDF of one feature in word 0 and two in word 2: 1.5 and 2 x 0.25.
  cv::Mat image;
  cv::vconcat(
      std::vector<cv::Mat>{row4(0, 0, 0, 7), row4(255, 255, 255, 250), row4(255, 255, 255, 255)},
      image);
  const BowVector bow = v.transform(image);
  ASSERT_EQ(bow.size(), 2U);
  EXPECT_EQ(bow[0].word, 0U);
  EXPECT_NEAR(bow[0].weight, 0.75, 1e-6);
  EXPECT_EQ(bow[1].word, 2U);
  EXPECT_NEAR(bow[1].weight, 0.25, 1e-6);
  // The same file through openVocabulary, and CRLF line ends with blank lines.
  EXPECT_EQ(openVocabulary(dir + "small.txt").checksum(), v.checksum());
  std::string crlf;
  for (const char* p = kSmallText; *p != '\0'; ++p) {
    crlf += *p == '\n' ? std::string("\r\n") : std::string(1, *p);
  }
  crlf += "\r\n\n";
  EXPECT_EQ(parseOrbSlamVocabulary(crlf.data(), crlf.size(), "crlf").checksum(), v.checksum());
}

TEST(OrbSlamVocabulary, MalformedFilesNameTheLine) {
  auto error = [](const std::string& text) {
    return formatErrorOf([&] { parseOrbSlamVocabulary(text.data(), text.size(), "voc.txt"); });
  };
  auto expect_has = [](const std::string& message, const std::string& part) {
    EXPECT_NE(message.find(part), std::string::npos) << message;
  };
  expect_has(error(""), "voc.txt: empty file");
  expect_has(error("2 2 0\n"), "voc.txt line 1: expected the header");
  expect_has(error("2 2 1 0\n0 1 1 2 3 4 1\n"), "line 1: scoring type 1 is not supported");
  expect_has(error("2 2 0 2\n0 1 1 2 3 4 1\n"), "line 1: weighting type 2 is not supported");
  expect_has(error("1 2 0 0\n0 1 1 2 3 4 1\n"), "line 1: k = 1");
  expect_has(error("2 x 0 0\n"), "line 1: L 'x' is not an integer");
  expect_has(error("2 2 0 0\n"), "no node lines");
  expect_has(error("2 2 0 0\n0 1 1 2 3 4 1\n0 1 1 2 3 1\n"),
             "line 3: expected 7 fields (parent, is_leaf, 4 descriptor bytes, weight), found 6");
  expect_has(error("2 2 0 0\n0 1 1 2 256 4 1\n"), "line 2: descriptor byte 2 = 256");
  expect_has(error("2 2 0 0\n0 1 1 2 -3 4 1\n"), "line 2: descriptor byte 2 = -3");
  expect_has(error("2 2 0 0\n\n0 0 1 2 3 4 0\n5 1 1 2 3 4 1\n"),
             "line 4: node 2 has parent 5, which is not an earlier node");
  expect_has(error("2 2 0 0\n0 1 1 2 3 4 1\n1 1 1 2 3 4 1\n"),
             "line 3: node 2 has parent 1, which is a leaf (line 2)");
  expect_has(error("2 1 0 0\n0 0 1 2 3 4 0\n1 1 1 2 3 4 1\n"),
             "line 3: node 2 is deeper than L = 1");
  expect_has(error("2 2 0 0\n0 1 1 2 3 4 1\n0 1 1 2 3 4 1\n0 1 1 2 3 4 1\n"),
             "line 4: node 0 gets more than k = 2 children");
  expect_has(error("2 2 0 0\n0 1 1 2 3 4 abc\n"), "line 2: weight 'abc' is not a finite number");
  expect_has(error("2 2 0 0\n0 1 1 2 3 4 -1\n"), "line 2: weight");
  expect_has(error("2 2 0 0\n0 2 1 2 3 4 1\n"), "line 2: is_leaf must be 0 or 1");
  expect_has(error("2 2 0 0\n0 1 1 2 3 4 1\n0 0 1 2 3 4 0\n"),
             "line 3: node 2 is not a leaf but has no children");
  expect_has(error("2 2 0 0\n0 1 1 2 3 4 1 7\n0 1 1 2 3 4 1\n"), "line 3: expected 8 fields");
  EXPECT_THROW(importOrbSlamVocabulary("/nonexistent/ORBvoc.txt"), IoError);
}

TEST(OrbSlamVocabulary, ExportThenImportGivesTheSameVocabulary) {
  BinarySource source(60, 10);
  const std::vector<cv::Mat> corpus = clusteredCorpus(source, 100, 40);
  VocabularyTrainingConfig config;
  config.branching = 4;
  config.levels = 3;
  const BowVocabulary v = trainVocabulary(corpus, config);
  const std::string dir = tempDir();
  exportOrbSlamVocabulary(v, dir + "v.txt");
  const BowVocabulary back = importOrbSlamVocabulary(dir + "v.txt");
  EXPECT_EQ(back.checksum(), v.checksum());
  EXPECT_EQ(back.tree().weights, v.tree().weights);
  EXPECT_EQ(back.tree().binary_descriptors, v.tree().binary_descriptors);
  for (const cv::Mat& image : corpus) {
    EXPECT_EQ(back.transform(image), v.transform(image));
  }
  // The text starts with the header and has one line per node except the root.
  const std::string text = orbSlamVocabularyText(v);
  EXPECT_EQ(text.rfind("4 3 0 0\n", 0), 0U);
  EXPECT_EQ(static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')), v.nodeCount());
}

}  // namespace
}  // namespace ilc
