#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "command.h"
#include "intensity_loop_closure/common/binary_io.h"
#include "intensity_loop_closure/features/feature_extractor.h"
#include "intensity_loop_closure/image/panorama_builder.h"
#include "intensity_loop_closure/index/bow/bow_database.h"
#include "intensity_loop_closure/index/bow/vocabulary_training.h"
#include "test_data.h"

namespace ilc {
namespace {

std::string tempDir() { return test::makeTempDir("ilc_bow_database") + "/"; }

// A one-level vocabulary of `words` words with unit weights: enough to test the database on
// hand-made vectors.
std::shared_ptr<const BowVocabulary> flatVocabulary(uint32_t words, uint8_t salt = 0) {
  VocabularyTree t;
  t.format = {DescriptorKind::kBinary, 4};
  t.branching = static_cast<int>(words);
  t.levels = 1;
  t.first_child.assign(words + 1, 0);
  t.child_count.assign(words + 1, 0);
  t.first_child[0] = 1;
  t.child_count[0] = words;
  t.node_word.push_back(VocabularyTree::kNoWord);
  t.binary_descriptors.assign(4, 0);
  for (uint32_t w = 0; w < words; ++w) {
    t.node_word.push_back(w);
    t.binary_descriptors.push_back(static_cast<uint8_t>(w & 0xFFU));
    t.binary_descriptors.push_back(static_cast<uint8_t>((w >> 8U) & 0xFFU));
    t.binary_descriptors.push_back(salt);
    t.binary_descriptors.push_back(0);
  }
  t.weights.assign(words, 1.0F);
  return std::make_shared<const BowVocabulary>(BowVocabulary::fromTree(std::move(t)));
}

BowVector bowOf(std::vector<std::pair<WordId, double>> entries) {
  double sum = 0.0;
  for (const auto& e : entries) {
    sum += e.second;
  }
  std::sort(entries.begin(), entries.end());
  BowVector bow;
  for (const auto& e : entries) {
    bow.push_back({e.first, static_cast<float>(e.second / sum)});
  }
  return bow;
}

// A random vector: `count` distinct words of `words`, Zipf-like so that some are common.
BowVector randomBow(std::mt19937& rng, uint32_t words, int count) {
  std::vector<std::pair<WordId, double>> entries;
  std::vector<uint8_t> used(words, 0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  while (static_cast<int>(entries.size()) < count) {
    const auto w = static_cast<WordId>(std::pow(u(rng), 3.0) * words) % words;
    if (used[w] == 0) {
      used[w] = 1;
      entries.emplace_back(w, 0.1 + u(rng));
    }
  }
  return bowOf(entries);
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

TEST(BowScore, IdenticalIsOneDisjointIsZero) {
  const BowVector v = bowOf({{1, 2.0}, {4, 1.0}, {9, 0.5}});
  const BowVector u = bowOf({{2, 1.0}, {5, 3.0}});
  EXPECT_NEAR(l1Score(v, v), 1.0, 1e-6);
  EXPECT_EQ(l1Score(v, u), 0.0);
  EXPECT_EQ(l1Score(v, BowVector{}), 0.0);

  BowDatabase db(flatVocabulary(16));
  EXPECT_EQ(db.add(v), 0U);
  EXPECT_EQ(db.add(u), 1U);
  const auto results = db.query(v);
  // The disjoint image shares no word: it is never visited, so not returned at all.
  ASSERT_EQ(results.size(), 1U);
  EXPECT_EQ(results[0].image, 0U);
  EXPECT_NEAR(results[0].score, 1.0, 1e-6);
  EXPECT_EQ(results[0].score, results[0].raw_score);
  EXPECT_NEAR(db.score(v, 0), 1.0, 1e-6);
}

TEST(BowScore, PartialOverlapMatchesTheDefinition) {
  // v = (0.5, 0.5, 0), w = (0, 0.25, 0.75): |v - w|_1 = 0.5 + 0.25 + 0.75 = 1.5, s = 0.25.
  const BowVector v = bowOf({{0, 0.5}, {1, 0.5}});
  const BowVector w = bowOf({{1, 0.25}, {2, 0.75}});
  EXPECT_NEAR(l1Score(v, w), 0.25, 1e-7);
  EXPECT_NEAR(l1Score(w, v), 0.25, 1e-7);
  BowDatabase db(flatVocabulary(3));
  db.add(w);
  EXPECT_NEAR(db.query(v)[0].score, 0.25, 1e-7);
}

TEST(BowDatabase, RanksFiltersAndExcludesRecentImages) {
  BowDatabase db(flatVocabulary(10));
  const BowVector q = bowOf({{0, 1.0}, {1, 1.0}, {2, 1.0}, {3, 1.0}});
  db.add(bowOf({{0, 1.0}}));                      // 0: s = 0.25
  db.add(bowOf({{0, 1.0}, {1, 1.0}}));            // 1: s = 0.5
  db.add(bowOf({{5, 1.0}}));                      // 2: no shared word
  db.add(bowOf({{0, 1.0}, {1, 1.0}, {2, 1.0}}));  // 3: s = 0.75
  db.add(bowOf({{1, 1.0}, {0, 1.0}}));            // 4: s = 0.5, ties with 1
  auto r = db.query(q);
  ASSERT_EQ(r.size(), 4U);
  EXPECT_EQ(r[0].image, 3U);
  EXPECT_NEAR(r[0].score, 0.75, 1e-6);
  EXPECT_EQ(r[1].image, 1U);  // ties: lower id first
  EXPECT_EQ(r[2].image, 4U);
  EXPECT_EQ(r[3].image, 0U);

  BowQueryOptions options;
  options.max_results = 2;
  r = db.query(q, options);
  ASSERT_EQ(r.size(), 2U);
  EXPECT_EQ(r[1].image, 1U);

  options.max_results = 0;
  options.min_score = 0.4;
  EXPECT_EQ(db.query(q, options).size(), 3U);

  options.min_score = 0.0;
  options.max_image_id = 2;  // images 3 and 4 are too recent
  r = db.query(q, options);
  ASSERT_EQ(r.size(), 2U);
  EXPECT_EQ(r[0].image, 1U);
  EXPECT_EQ(r[1].image, 0U);
  options.max_image_id = -1;
  EXPECT_TRUE(db.query(q, options).empty());
  options.max_image_id = 1000;
  EXPECT_EQ(db.query(q, options).size(), 4U);
}

/// Every image that shares a word with @p q, scored by l1Score, best first (ties: lower id).
std::vector<BowQueryResult> bruteForce(const std::vector<BowVector>& images, const BowVector& q) {
  std::vector<BowQueryResult> out;
  for (std::size_t i = 0; i < images.size(); ++i) {
    bool shared = false;
    for (const BowEntry& a : q) {
      for (const BowEntry& b : images[i]) shared = shared || a.word == b.word;
    }
    if (shared) {
      const double s = l1Score(q, images[i]);
      out.push_back({static_cast<ImageId>(i), s, s});
    }
  }
  std::sort(out.begin(), out.end(), [](const BowQueryResult& a, const BowQueryResult& b) {
    return a.score > b.score || (a.score == b.score && a.image < b.image);
  });
  return out;
}

TEST(BowDatabase, QueriesOfDatabasesOfEverySizeInOneThreadAgreeWithBruteForce) {
  // query() keeps its per-image sums per thread and clears what it touched: a large database,
  // then a small one, then a refused query, then the large one again must each give the
  // exhaustive scores.
  std::mt19937 rng(3);
  const auto vocabulary = flatVocabulary(500);
  BowDatabase large(vocabulary), small(vocabulary);
  std::vector<BowVector> large_images, small_images;
  for (int i = 0; i < 400; ++i) {
    large_images.push_back(randomBow(rng, 500, 40));
    large.add(large_images.back());
  }
  for (int i = 0; i < 7; ++i) {
    small_images.push_back(randomBow(rng, 500, 40));
    small.add(small_images.back());
  }
  const auto expectSame = [](const std::vector<BowQueryResult>& got,
                             const std::vector<BowQueryResult>& want, const std::string& what) {
    ASSERT_EQ(got.size(), want.size()) << what;
    for (std::size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].image, want[i].image) << what << " rank " << i;
      EXPECT_NEAR(got[i].score, want[i].score, 1e-9) << what << " rank " << i;
    }
  };
  BowQueryOptions all;
  all.max_results = 0;  // every image with a shared word
  for (int round = 0; round < 3; ++round) {
    const BowVector q = randomBow(rng, 500, 40);
    const auto want_large = bruteForce(large_images, q);
    ASSERT_GT(want_large.size(), 50U);  // the query touches many images
    expectSame(large.query(q, all), want_large, "large, round " + std::to_string(round));
    expectSame(small.query(q, all), bruteForce(small_images, q), "small");
    BowQueryOptions bad;
    bad.normalise_by_previous = true;
    bad.previous_image_id = 7;  // not in the small database
    EXPECT_THROW(small.query(q, bad), std::out_of_range);
    expectSame(large.query(q, all), want_large, "large again");
  }
}

TEST(BowDatabase, BestResultsAreTheExhaustiveOnesToTheLastBitEvenForNearTies) {
  // With max_results set, query() ranks by float sums and scores again exactly the images
  // within the float rounding bound of the max_results-th. Near-duplicates of the query whose
  // exact scores differ by one float step of one weight (far below the float sum's resolution)
  // and exact duplicates (a tie broken by the lower id) must come out as the double brute force
  // orders them, bit for bit, at every cut, exclusion and normalisation.
  std::mt19937 rng(11);
  const auto vocabulary = flatVocabulary(500);
  BowDatabase db(vocabulary);
  std::vector<BowVector> images;
  const BowVector target = randomBow(rng, 500, 200);
  const auto add = [&](const BowVector& v) {
    images.push_back(v);
    db.add(v);
  };
  for (int i = 0; i < 400; ++i) {
    add(randomBow(rng, 500, 40));
    if (i % 4 == 1) {
      // A copy of the target with three weights moved by up to 1e-5 of their value: its L1
      // score against the query moves by about 1e-7, one step of a float sum near 1, so that
      // float sums of its 200 terms often order such copies otherwise than the exact sums.
      BowVector near = target;
      std::uniform_real_distribution<float> change(-1e-5F, 1e-5F);
      for (int j = 0; j < 3; ++j) {
        BowEntry& e = near[rng() % near.size()];
        e.weight *= 1.0F + change(rng);
      }
      add(near);
    }
    if (i % 97 == 3) {
      add(target);  // exact duplicates: equal scores, the lower id first
    }
  }
  // The query: the target with every fifth weight halved, so that the near-duplicates' min()
  // terms take their own weight in some words and the query's in others.
  BowVector q = target;
  for (std::size_t i = 0; i < q.size(); i += 5) {
    q[i].weight *= 0.5F;
  }
  const auto restricted = [&](std::size_t last) {
    return std::vector<BowVector>(images.begin(),
                                  images.begin() + static_cast<std::ptrdiff_t>(last + 1));
  };
  int near_tie_ranks = 0;
  for (const std::size_t keep : {1U, 2U, 3U, 5U, 8U, 13U, 21U, 34U, 55U}) {
    for (const int64_t max_id : {static_cast<int64_t>(images.size()), int64_t{420}, int64_t{90}}) {
      for (const bool normalise : {false, true}) {
        BowQueryOptions options;
        options.max_results = keep;
        options.max_image_id = max_id;
        options.normalise_by_previous = normalise;
        auto want = bruteForce(
            restricted(std::min<std::size_t>(images.size() - 1, static_cast<std::size_t>(max_id))),
            q);
        const double normaliser = normalise ? l1Score(q, images.back()) : 1.0;
        for (auto& r : want) {
          r.score = r.raw_score / normaliser;
        }
        if (want.size() > keep) {
          want.resize(keep);
        }
        const auto got = db.query(q, options);
        const std::string what = "keep " + std::to_string(keep) + ", max id " +
                                 std::to_string(max_id) + (normalise ? ", normalised" : "");
        ASSERT_EQ(got.size(), want.size()) << what;
        for (std::size_t i = 0; i < got.size(); ++i) {
          EXPECT_EQ(got[i].image, want[i].image) << what << " rank " << i;
          EXPECT_EQ(got[i].raw_score, want[i].raw_score) << what << " rank " << i;
          EXPECT_EQ(got[i].score, want[i].score) << what << " rank " << i;
          if (i > 0 && std::fabs(want[i].raw_score - want[i - 1].raw_score) < 1e-7) {
            ++near_tie_ranks;
          }
        }
      }
    }
  }
  // The case reached what it tests: many ranks are decided by less than the float resolution.
  std::printf("[ measure  ] %d ranks within 1e-7 of the one above\n", near_tie_ranks);
  EXPECT_GT(near_tie_ranks, 50);
  // min_score applies to the exact score, inclusively: at the first drop of the scores in the
  // best 40, the higher score and one step above the lower one keep the same images.
  BowQueryOptions options;
  options.max_results = 40;
  const auto top = db.query(q, options);
  ASSERT_EQ(top.size(), 40U);
  std::size_t drop = 0;
  while (drop + 1 < top.size() && top[drop + 1].score == top[drop].score) {
    ++drop;
  }
  ASSERT_LT(drop + 1, top.size());
  for (const double bound : {top[drop].score, std::nextafter(top[drop + 1].score, 2.0)}) {
    options.min_score = bound;
    const auto passing = static_cast<std::size_t>(
        std::count_if(top.begin(), top.end(), [&](const auto& r) { return r.score >= bound; }));
    ASSERT_GT(passing, 0U);
    ASSERT_LT(passing, top.size());
    const auto got = db.query(q, options);
    ASSERT_EQ(got.size(), passing) << bound;
    for (std::size_t i = 0; i < passing; ++i) {
      EXPECT_EQ(got[i].image, top[i].image);
    }
  }
}

TEST(BowDatabase, NormalisesByThePreviousScan) {
  BowDatabase db(flatVocabulary(10));
  const BowVector q = bowOf({{0, 1.0}, {1, 1.0}, {2, 1.0}, {3, 1.0}});
  db.add(bowOf({{0, 1.0}, {1, 1.0}}));            // 0: s = 0.5
  db.add(bowOf({{2, 1.0}}));                      // 1: s = 0.25
  db.add(bowOf({{0, 1.0}, {1, 1.0}, {2, 1.0}}));  // 2: the previous scan, s = 0.75
  BowQueryOptions options;
  options.normalise_by_previous = true;
  options.max_image_id = 1;
  auto r = db.query(q, options);
  ASSERT_EQ(r.size(), 2U);
  EXPECT_EQ(r[0].image, 0U);
  EXPECT_NEAR(r[0].raw_score, 0.5, 1e-6);
  EXPECT_NEAR(r[0].score, 0.5 / 0.75, 1e-6);
  EXPECT_NEAR(r[1].score, 0.25 / 0.75, 1e-6);
  options.min_score = 0.5;  // applies to the normalised score
  EXPECT_EQ(db.query(q, options).size(), 1U);

  options.min_score = 0.0;
  options.previous_image_id = 1;
  r = db.query(q, options);
  ASSERT_EQ(r.size(), 2U);
  EXPECT_NEAR(r[0].score, 0.5 / 0.25, 1e-6);
  // A previous scan the query does not resemble gives no trusted normalisation: no results.
  options.min_previous_score = 0.3;
  EXPECT_TRUE(db.query(q, options).empty());
  db.add(bowOf({{9, 1.0}}));  // 3: a new last image sharing nothing
  options.previous_image_id = -1;
  options.min_previous_score = 0.005;
  // Images 0 and 1 still match: the empty result below is the normalisation's rejection.
  BowQueryOptions unnormalised = options;
  unnormalised.normalise_by_previous = false;
  ASSERT_EQ(db.query(q, unnormalised).size(), 2U);
  EXPECT_TRUE(db.query(q, options).empty());
  options.previous_image_id = 4;
  EXPECT_THROW(db.query(q, options), std::out_of_range);
  options.previous_image_id = -2;
  EXPECT_THROW(db.query(q, options), std::invalid_argument);
}

TEST(BowDatabase, RejectsInvalidVectors) {
  BowDatabase db(flatVocabulary(4));
  EXPECT_THROW(db.add(BowVector{{2, 0.5F}, {1, 0.5F}}), std::invalid_argument);  // unsorted
  EXPECT_THROW(db.add(BowVector{{1, 0.5F}, {1, 0.5F}}), std::invalid_argument);  // repeated
  EXPECT_THROW(db.add(BowVector{{4, 1.0F}}), std::invalid_argument);             // no such word
  EXPECT_THROW(db.add(BowVector{{0, 0.0F}}), std::invalid_argument);             // zero weight
  EXPECT_THROW(db.add(BowVector{{0, std::nanf("")}}), std::invalid_argument);
  EXPECT_THROW(db.query(BowVector{{7, 1.0F}}), std::invalid_argument);
  EXPECT_EQ(db.size(), 0U);
  EXPECT_EQ(db.add(BowVector{}), 0U);  // an image without words is allowed
  EXPECT_EQ(db.add(BowVector{{1, 1.0F}}), 1U);
  ASSERT_EQ(db.query(BowVector{{1, 1.0F}}).size(), 1U);  // the database answers queries
  EXPECT_TRUE(db.query(BowVector{}).empty());            // but an empty one matches nothing
  EXPECT_THROW(BowDatabase(nullptr), std::invalid_argument);
  EXPECT_THROW(BowDatabase(std::make_shared<const BowVocabulary>()), std::invalid_argument);
  BowQueryOptions bad;
  bad.min_score = std::nan("");
  EXPECT_FALSE(bad.validate().empty());
}

TEST(BowDatabase, SaveLoadGivesIdenticalQueryResults) {
  const auto vocabulary = flatVocabulary(2000);
  std::mt19937 rng(3);
  BowDatabase db(vocabulary);
  for (int i = 0; i < 500; ++i) {
    db.add(randomBow(rng, 2000, 60));
  }
  const std::string dir = tempDir();
  db.save(dir + "db.bin");
  const BowDatabase back = BowDatabase::load(dir + "db.bin", vocabulary);
  EXPECT_EQ(back.size(), 500U);
  EXPECT_EQ(back.postingCount(), db.postingCount());
  BowQueryOptions options;
  options.max_results = 20;
  options.max_image_id = 400;
  for (int i = 0; i < 50; ++i) {
    const BowVector q = randomBow(rng, 2000, 60);
    const auto a = db.query(q, options);
    const auto b = back.query(q, options);
    ASSERT_EQ(a.size(), b.size());
    ASSERT_FALSE(a.empty());
    for (std::size_t j = 0; j < a.size(); ++j) {
      EXPECT_EQ(a[j].image, b[j].image);
      EXPECT_EQ(a[j].score, b[j].score);  // bit for bit
    }
  }
  EXPECT_EQ(back.toBytes(), db.toBytes());

  // Another vocabulary (same size and format, other descriptors): refused.
  const std::string message =
      formatErrorOf([&] { BowDatabase::load(dir + "db.bin", flatVocabulary(2000, 1)); });
  EXPECT_NE(message.find("built with another vocabulary"), std::string::npos) << message;
  EXPECT_NE(formatErrorOf([&] {
              BowDatabase::load(dir + "db.bin", flatVocabulary(1999));
            }).find("another vocabulary"),
            std::string::npos);
  std::vector<uint8_t> bytes = readFile(dir + "db.bin");
  bytes[bytes.size() - 100] ^= 1U;
  EXPECT_NE(
      formatErrorOf([&] { BowDatabase::fromBytes(bytes, "db", vocabulary); }).find("checksum"),
      std::string::npos);
  EXPECT_THROW(BowDatabase::load(dir + "none.bin", vocabulary), IoError);
}

TEST(BowDatabase, ClearStartsAgainAtIdZero) {
  BowDatabase db(flatVocabulary(4));
  db.add(bowOf({{0, 1.0}}));
  db.add(bowOf({{1, 1.0}}));
  ASSERT_EQ(db.query(bowOf({{0, 1.0}})).size(), 1U);  // found before the clear
  db.clear();
  EXPECT_TRUE(db.empty());
  EXPECT_EQ(db.postingCount(), 0U);
  EXPECT_TRUE(db.query(bowOf({{0, 1.0}})).empty());
  EXPECT_EQ(db.add(bowOf({{1, 1.0}})), 0U);
}

// ---- real panoramas -------------------------------------------------------------------------

/// An image of a panorama and its validity mask (PixelState), as FeatureExtractor::extract
/// takes them.
struct View {
  cv::Mat intensity;
  cv::Mat mask;
};

// A viewpoint-like change of a panorama: yaw (circular column shift), a horizontal stretch
// about a random column (moving along the road), one row of pitch, gain and offset of the
// intensity, and sensor noise. The mask follows the same geometry (nearest neighbour).
View augment(const View& panorama, std::mt19937& rng) {
  std::uniform_int_distribution<int> shift(0, panorama.intensity.cols - 1);
  std::uniform_real_distribution<double> stretch(0.92, 1.08);
  std::uniform_int_distribution<int> pitch(-1, 1);
  std::uniform_real_distribution<double> gain(0.75, 1.25);
  std::uniform_real_distribution<double> offset(-20.0, 20.0);
  const int s = shift(rng);
  const double f = stretch(rng);
  const int dy = pitch(rng);
  const auto geometry = [&](const cv::Mat& image, int interpolation) {
    cv::Mat shifted = image.clone();
    if (s > 0) {
      cv::hconcat(image.colRange(s, image.cols), image.colRange(0, s), shifted);
    }
    cv::Mat wide;
    cv::resize(shifted, wide, cv::Size(), f, 1.0, interpolation);
    cv::Mat out(image.size(), image.type(), cv::Scalar(0));
    for (int c = 0; c < image.cols; ++c) {
      wide.col(c % wide.cols).copyTo(out.col(c));
    }
    if (dy != 0) {
      const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, 0, 0, 1, dy);
      cv::warpAffine(out, out, m, out.size(), cv::INTER_NEAREST, cv::BORDER_REPLICATE);
    }
    return out;
  };
  View v;
  v.mask = geometry(panorama.mask, cv::INTER_NEAREST);
  const cv::Mat out = geometry(panorama.intensity, cv::INTER_LINEAR);
  cv::Mat noisy;
  out.convertTo(noisy, CV_32F, gain(rng), offset(rng));
  cv::Mat noise(out.size(), CV_32F);
  cv::randn(noise, 0.0, 8.0);
  noisy += noise;
  noisy.convertTo(v.intensity, CV_8U);
  return v;
}

/// The package's ORB with the paper's settings (Table I), on the panorama stretched to 128
/// rows as the detector runs it on KITTI (config/loop_closure.yaml, vertical_upsample).
cv::Mat orbDescriptors(const View& view) {
  static const auto orb = [] {
    FeatureConfig c = FeatureConfig::paperPreset(ExtractorType::kOrb);
    c.vertical_upsample = 2;
    return createFeatureExtractor(c);
  }();
  return orb->extract(view.intensity, view.mask).descriptors;
}

TEST(BowRealPanoramas, VocabularyFromKittiRetrievesTheRightScan) {
  ILC_SHARED_DATA_OR_SKIP(data);
  const PanoramaBuilder builder(test::sensorPreset("hdl64e"));
  const std::vector<int> frames = {0, 1, 2, 3, 4, 5, 15};
  std::vector<View> upright;
  for (int frame : frames) {
    const PointBuffer scan = test::loadKittiScan(frame);
    const Panorama p = builder.build(scan.view());
    upright.push_back({p.intensity, p.mask});
  }
  // Flipped panoramas look like other places to ORB (it is not mirror invariant): the
  // vocabulary is trained on mirrored and on upside-down ones only, so that no image of the
  // evaluation is used for training (the paper's Voc-Train), and the database gets the
  // vertically flipped ones as distractors.
  auto flipped = [](const View& p, int code) {
    View out;
    cv::flip(p.intensity, out.intensity, code);
    cv::flip(p.mask, out.mask, code);
    return out;
  };
  cv::theRNG().state = 12345;
  std::mt19937 rng(7);
  std::vector<cv::Mat> training;
  for (const View& p : upright) {
    for (int code : {1, -1}) {
      for (int i = 0; i < 20; ++i) {
        training.push_back(orbDescriptors(augment(flipped(p, code), rng)));
      }
    }
  }
  std::size_t descriptors = 0;
  for (const auto& d : training) {
    descriptors += static_cast<std::size_t>(d.rows);
  }
  VocabularyTrainingConfig config;  // k = 10, L = 5
  const auto vocabulary = std::make_shared<const BowVocabulary>(trainVocabulary(training, config));
  std::printf("training: %zu images, %zu ORB descriptors, %zu words\n", training.size(),
              descriptors, vocabulary->wordCount());

  // Database: one augmented view of frames 0, 2, 4 and 15 (ids 0..3), then the 7 distractors.
  const std::vector<std::size_t> in_database = {0, 2, 4, 6};  // indices into frames
  BowDatabase db(vocabulary);
  for (std::size_t s : in_database) {
    db.add(orbDescriptors(augment(upright[s], rng)));
  }
  for (const View& p : upright) {
    db.add(orbDescriptors(augment(flipped(p, 0), rng)));
  }
  // Queries: 10 new views of every scan. Frames 0, 2, 4 and 15 must find their own scan; frames
  // 1, 3 and 5, whose scans are not in the database, a neighbouring one (0.8 m away: a real
  // change of viewpoint on top of the augmentation).
  int own = 0;
  int own_total = 0;
  int neighbour = 0;
  int neighbour_total = 0;
  for (std::size_t s = 0; s < frames.size(); ++s) {
    const bool stored = std::find(in_database.begin(), in_database.end(), s) != in_database.end();
    for (int i = 0; i < 10; ++i) {
      const auto results = db.query(orbDescriptors(augment(upright[s], rng)));
      const bool found_scan = !results.empty() && results[0].image < in_database.size();
      const int found_frame = found_scan ? frames[in_database[results[0].image]] : -100;
      if (stored) {
        ++own_total;
        own += found_frame == frames[s] ? 1 : 0;
      } else {
        ++neighbour_total;
        neighbour += std::abs(found_frame - frames[s]) == 1 ? 1 : 0;
      }
    }
  }
  std::printf("top-1: own scan %d / %d, neighbouring scan %d / %d\n", own, own_total, neighbour,
              neighbour_total);
  // Goal: the scan itself is found under yaw, stretch, pitch, gain and noise. Measured 40/40
  // (also with cv::ORB before).
  EXPECT_EQ(own, own_total);
  // Reference: a random pick among the 11 images finds a neighbouring scan with probability
  // 5/33 (frames 1 and 3 have two stored neighbours, 5 has one), i.e. 4.5 of 30; 12 or more
  // happen by chance with probability 0.0009 (binomial). Measured 17/30 (14/30 with cv::ORB).
  // This is the hard part: of ~290 ORB descriptors of a scan only 35-53 have a mutual nearest
  // neighbour within 40 bits in the next scan, 0.8 m on (the HDL-64E intensity is unstable, as
  // the paper finds).
  EXPECT_GE(neighbour, 12);
}

}  // namespace
}  // namespace ilc
