// Bag of words (issue 5): vocabulary training (k = 10, L = 5, 3000 images of ORB descriptors),
// transform of one image of 300 ORB descriptors, database query at 1k, 10k and 100k images, and
// loading a 100k-word and a 1M-word vocabulary from the binary format versus the ORB-SLAM text
// import.
//
// Descriptors: real ORB descriptors of KITTI panoramas from ../shared/data. Only 7 scans are
// available, so the 3000 training images are augmented views of them (yaw shift, horizontal
// stretch, a row of pitch, gain, offset, noise; upright, mirrored and upside down), which is
// more redundant than 3000 distinct scans. Database images are 300 descriptors drawn from that
// pool with 1/16 of their bits flipped, so their words follow the real word frequencies.
// The load benchmarks use full synthetic trees (random descriptors) of 10^5 and 10^6 words.
#include <benchmark/benchmark.h>

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "intensity_loop_closure/common/binary_io.h"
#include "intensity_loop_closure/image/panorama_builder.h"
#include "intensity_loop_closure/index/bow/bow_database.h"
#include "intensity_loop_closure/index/bow/orbslam_vocabulary.h"
#include "intensity_loop_closure/index/bow/vocabulary_training.h"
#include "test_data.h"

namespace {

using namespace ilc;  // NOLINT(google-build-using-namespace): benchmark file

cv::Mat augment(const cv::Mat& panorama, std::mt19937& rng) {
  std::uniform_int_distribution<int> shift(0, panorama.cols - 1);
  std::uniform_real_distribution<double> stretch(0.92, 1.08);
  std::uniform_int_distribution<int> pitch(-1, 1);
  std::uniform_real_distribution<double> gain(0.75, 1.25);
  std::uniform_real_distribution<double> offset(-20.0, 20.0);
  cv::Mat shifted = panorama.clone();
  const int s = shift(rng);
  if (s > 0) {
    cv::hconcat(panorama.colRange(s, panorama.cols), panorama.colRange(0, s), shifted);
  }
  cv::Mat wide;
  cv::resize(shifted, wide, cv::Size(), stretch(rng), 1.0, cv::INTER_LINEAR);
  cv::Mat out(panorama.size(), CV_8UC1);
  for (int c = 0; c < panorama.cols; ++c) {
    wide.col(c % wide.cols).copyTo(out.col(c));
  }
  const int dy = pitch(rng);
  if (dy != 0) {
    const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, 0, 0, 1, dy);
    cv::warpAffine(out, out, m, out.size(), cv::INTER_NEAREST, cv::BORDER_REPLICATE);
  }
  cv::Mat noisy;
  out.convertTo(noisy, CV_32F, gain(rng), offset(rng));
  cv::Mat noise(out.size(), CV_32F);
  cv::randn(noise, 0.0, 8.0);
  noisy += noise;
  noisy.convertTo(out, CV_8U);
  return out;
}

cv::Mat orbDescriptors(const cv::Mat& image) {
  static const cv::Ptr<cv::ORB> orb =
      cv::ORB::create(300, 1.2F, 8, 15, 0, 2, cv::ORB::HARRIS_SCORE, 31, 20);
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  orb->detectAndCompute(image, cv::noArray(), keypoints, descriptors);
  return descriptors;
}

/// Augmented ORB images of the 7 KITTI scans (cached: built once per process).
const std::vector<cv::Mat>& trainingImages() {
  static const std::vector<cv::Mat> images = [] {
    if (test::sharedDataDir().empty()) {
      throw std::runtime_error("shared data not found (set ILC_DATA_DIR)");
    }
    const auto start = std::chrono::steady_clock::now();
    const PanoramaBuilder builder(test::sensorPreset("hdl64e"));
    std::vector<cv::Mat> panoramas;
    for (int frame : {0, 1, 2, 3, 4, 5, 15}) {
      const cv::Mat p = builder.build(test::loadKittiScan(frame).view()).intensity;
      for (int code : {2, 1, 0, -1}) {  // 2: as it is
        cv::Mat q = p.clone();
        if (code != 2) {
          cv::flip(p, q, code);
        }
        panoramas.push_back(q);
      }
    }
    cv::theRNG().state = 4242;
    std::mt19937 rng(1);
    std::vector<cv::Mat> out;
    std::size_t rows = 0;
    for (int i = 0; i < 3000; ++i) {
      out.push_back(
          orbDescriptors(augment(panoramas[static_cast<std::size_t>(i) % panoramas.size()], rng)));
      rows += static_cast<std::size_t>(out.back().rows);
    }
    std::fprintf(stderr,
                 "[setup] 3000 training images, %zu ORB descriptors (%.1f per image), %.1f s\n",
                 rows, static_cast<double>(rows) / 3000.0,
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    return out;
  }();
  return images;
}

const BowVocabulary& trainedVocabulary() {
  static const BowVocabulary v = trainVocabulary(trainingImages(), VocabularyTrainingConfig{});
  return v;
}

/// 300 descriptors drawn from the training pool, each bit flipped with probability 1/16.
cv::Mat syntheticImage(std::mt19937_64& rng, int rows = 300) {
  static const cv::Mat pool = [] {
    cv::Mat all;
    cv::vconcat(trainingImages(), all);
    return all;
  }();
  cv::Mat out(rows, 32, CV_8UC1);
  for (int r = 0; r < rows; ++r) {
    pool.row(static_cast<int>(rng() % static_cast<uint64_t>(pool.rows))).copyTo(out.row(r));
    auto* d = out.ptr<uint8_t>(r);
    for (int w = 0; w < 4; ++w) {
      const uint64_t mask = rng() & rng() & rng() & rng();  // each bit set with p = 1/16
      uint64_t word = 0;
      std::memcpy(&word, d + 8 * w, 8);
      word ^= mask;
      std::memcpy(d + 8 * w, &word, 8);
    }
  }
  return out;
}

void BM_TrainK10L5(benchmark::State& state) {
  const std::vector<cv::Mat>& images = trainingImages();
  std::size_t rows = 0;
  for (const auto& m : images) {
    rows += static_cast<std::size_t>(m.rows);
  }
  std::size_t words = 0;
  for (auto _ : state) {
    const BowVocabulary v = trainVocabulary(images, VocabularyTrainingConfig{});
    words = v.wordCount();
    benchmark::DoNotOptimize(words);
  }
  state.counters["images"] = static_cast<double>(images.size());
  state.counters["descriptors"] = static_cast<double>(rows);
  state.counters["words"] = static_cast<double>(words);
}
BENCHMARK(BM_TrainK10L5)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

void BM_Transform300Orb(benchmark::State& state) {
  const BowVocabulary& v = trainedVocabulary();
  const int level = static_cast<int>(state.range(0));  // < 0: no direct index
  std::mt19937_64 rng(5);
  std::vector<cv::Mat> images;
  for (int i = 0; i < 64; ++i) {
    images.push_back(syntheticImage(rng));
  }
  std::size_t i = 0;
  BowVector bow;
  FeatureVector fv;
  for (auto _ : state) {
    v.transform(images[i++ % images.size()], level, &bow, level >= 0 ? &fv : nullptr);
    benchmark::DoNotOptimize(bow.data());
  }
  state.counters["words"] = static_cast<double>(v.wordCount());
}
BENCHMARK(BM_Transform300Orb)->Arg(-1)->Arg(2)->Unit(benchmark::kMillisecond);

void BM_Query(benchmark::State& state) {
  const auto images = static_cast<std::size_t>(state.range(0));
  static std::shared_ptr<const BowVocabulary> vocabulary =
      std::make_shared<const BowVocabulary>(trainedVocabulary());
  static std::unique_ptr<BowDatabase> db;
  static std::mt19937_64 rng(9);
  if (!db) {
    db = std::make_unique<BowDatabase>(vocabulary);
  }
  // Grows the one database across the Args (1k, 10k, 100k) instead of rebuilding it.
  while (db->size() < images) {
    db->add(vocabulary->transform(syntheticImage(rng)));
  }
  std::vector<BowVector> queries;
  for (int i = 0; i < 32; ++i) {
    queries.push_back(vocabulary->transform(syntheticImage(rng)));
  }
  std::size_t i = 0;
  std::size_t returned = 0;
  for (auto _ : state) {
    const auto results = db->query(queries[i++ % queries.size()]);
    returned += results.size();
    benchmark::DoNotOptimize(results.data());
  }
  // Postings a query visits: the summed lengths of its words' posting lists.
  std::vector<std::size_t> frequency(vocabulary->wordCount(), 0);
  for (ImageId image = 0; image < db->size(); ++image) {
    for (const BowEntry& e : db->bowVector(image)) {
      ++frequency[e.word];
    }
  }
  double visited = 0.0;
  for (const BowVector& q : queries) {
    for (const BowEntry& e : q) {
      visited += static_cast<double>(frequency[e.word]);
    }
  }
  state.counters["images"] = static_cast<double>(db->size());
  state.counters["postings"] = static_cast<double>(db->postingCount());
  state.counters["visited"] = visited / static_cast<double>(queries.size());
}
BENCHMARK(BM_Query)->Arg(1000)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);

/// A full tree with k = 10 and L levels, random descriptors and weights.
BowVocabulary fullTree(int levels) {
  VocabularyTree t;
  t.format = {DescriptorKind::kBinary, 32};
  t.branching = 10;
  t.levels = levels;
  std::size_t nodes = 1;
  std::size_t level_size = 1;
  for (int l = 0; l < levels; ++l) {
    level_size *= 10;
    nodes += level_size;
  }
  const std::size_t internal = nodes - level_size;
  t.first_child.assign(nodes, 0);
  t.child_count.assign(nodes, 0);
  t.node_word.assign(nodes, VocabularyTree::kNoWord);
  for (std::size_t i = 0; i < internal; ++i) {
    t.first_child[i] = static_cast<uint32_t>(1 + 10 * i);
    t.child_count[i] = 10;
  }
  for (std::size_t i = internal; i < nodes; ++i) {
    t.node_word[i] = static_cast<uint32_t>(i - internal);
  }
  std::mt19937 rng(3);
  t.binary_descriptors.resize(nodes * 32);
  for (auto& b : t.binary_descriptors) {
    b = static_cast<uint8_t>(rng() & 0xFFU);
  }
  std::fill(t.binary_descriptors.begin(), t.binary_descriptors.begin() + 32, 0);
  std::uniform_real_distribution<float> w(0.0F, 8.0F);
  t.weights.resize(level_size);
  for (auto& x : t.weights) {
    x = w(rng);
  }
  return BowVocabulary::fromTree(std::move(t));
}

std::string benchDir() {
  static const std::string dir = [] {
    char pattern[] = "/tmp/bench_bow_XXXXXX";
    const char* d = ::mkdtemp(pattern);
    if (d == nullptr) {
      throw std::runtime_error("mkdtemp failed");
    }
    return std::string(d) + "/";
  }();
  return dir;
}

/// Writes the binary and text files of a full tree once; returns their base path.
std::string vocabularyFiles(int levels) {
  const std::string base = benchDir() + "full_L" + std::to_string(levels);
  if (::access((base + ".voc").c_str(), F_OK) != 0) {
    const BowVocabulary v = fullTree(levels);
    v.save(base + ".voc");
    exportOrbSlamVocabulary(v, base + ".txt");
  }
  return base;
}

void reportFile(benchmark::State& state, const std::string& path, const BowVocabulary& v) {
  state.counters["words"] = static_cast<double>(v.wordCount());
  state.counters["MiB"] = static_cast<double>(readFile(path).size()) / (1024.0 * 1024.0);
}

void BM_LoadBinary(benchmark::State& state) {
  const std::string path = vocabularyFiles(static_cast<int>(state.range(0))) + ".voc";
  BowVocabulary v;
  for (auto _ : state) {
    v = BowVocabulary::load(path);
    benchmark::DoNotOptimize(v.wordCount());
  }
  reportFile(state, path, v);
}
BENCHMARK(BM_LoadBinary)->Arg(5)->Arg(6)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ImportText(benchmark::State& state) {
  const std::string path = vocabularyFiles(static_cast<int>(state.range(0))) + ".txt";
  BowVocabulary v;
  for (auto _ : state) {
    v = importOrbSlamVocabulary(path);
    benchmark::DoNotOptimize(v.wordCount());
  }
  reportFile(state, path, v);
}
BENCHMARK(BM_ImportText)->Arg(5)->Arg(6)->Unit(benchmark::kMillisecond)->UseRealTime();

void removeBenchFiles() {
  for (int levels : {5, 6}) {
    const std::string base = benchDir() + "full_L" + std::to_string(levels);
    ::unlink((base + ".voc").c_str());
    ::unlink((base + ".txt").c_str());
  }
  ::rmdir(benchDir().c_str());
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) {
    return 1;
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  removeBenchFiles();  // up to 190 MB of vocabulary files
  return 0;
}
