// The whole LoopDetector::process() per OS1-64 scan (projection, ORB, HBST or bag-of-words query
// with the exclusion window, verification of the top 5, insertion) against databases of 1k and
// 10k keyframes, in memory and in a SQLite database directory, with the median and p95 of each
// stage as counters (milliseconds). The vocabulary is trained on the database scans' features.
//
// Scans: simulated OS1-64 revolutions along the default town route (ilc simulate's world).
// Database: the features of 200 scans of the route, each keyframe a copy of one of them with
// 10 % of its descriptor bits flipped (a deterministic RNG), so that the tree holds 1k / 10k
// distinct, realistically distributed ORB descriptors without rendering 10k scans.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "intensity_loop_closure/detector/descriptor_matcher.h"
#include "intensity_loop_closure/detector/loop_detector.h"
#include "intensity_loop_closure/image/panorama_builder.h"
#include "intensity_loop_closure/index/bow/vocabulary_training.h"
#include "intensity_loop_closure/sim/lidar_simulator.h"
#include "intensity_loop_closure/sim/sim_sequence.h"
#include "test_data.h"

namespace {
using namespace ilc;

LoopDetectorConfig benchConfig() {
  LoopDetectorConfig c;
  c.projection = test::sensorPreset("os1_64");
  c.features = FeatureConfig::paperPreset(ExtractorType::kOrb);
  c.features.vertical_upsample = 2;
  return c;
}

struct Scans {
  std::vector<SimScan> queries;     // rendered scans that are processed in the loop
  std::vector<Features> keyframes;  // features of the scans the database is made of
};

const Scans& scans() {
  static const Scans s = [] {
    Scans out;
    SequenceConfig config;
    SequenceSimulator sim(config);
    const LoopDetectorConfig dc = benchConfig();
    const PanoramaBuilder builder(dc.projection);
    const std::unique_ptr<FeatureExtractor> extractor = createFeatureExtractor(dc.features);
    const std::size_t n = sim.scanCount();
    for (std::size_t i = 0; i < 200; ++i) {
      SimScan scan;
      sim.render(i * n / 200, scan);
      out.keyframes.push_back(extractor->extract(builder.build(scan.view())));
    }
    for (std::size_t i = 0; i < 40; ++i) {
      SimScan scan;
      sim.render((i * n / 40 + n / 80) % n, scan);  // between the keyframes' places
      out.queries.push_back(std::move(scan));
    }
    return out;
  }();
  return s;
}

Features perturbed(const Features& f, std::mt19937& rng) {
  Features out = f;
  out.descriptors = f.descriptors.clone();
  std::bernoulli_distribution flip(0.10);
  for (int r = 0; r < out.descriptors.rows; ++r) {
    uint8_t* row = out.descriptors.ptr(r);
    for (int b = 0; b < out.descriptors.cols * 8; ++b) {
      if (flip(rng)) row[b / 8] = static_cast<uint8_t>(row[b / 8] ^ (1U << (b % 8)));
    }
  }
  return out;
}

std::string tempDir() {
  std::string pattern = "/tmp/ilc_bench_detector_XXXXXX";
  if (::mkdtemp(pattern.data()) == nullptr) std::abort();
  return pattern;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
  return v[i];
}

/// A vocabulary (k = 10, L = 5, the default training) of the database scans' descriptors, in a
/// file for LoopDetectorConfig::vocabulary_path (made once per process).
const std::string& vocabularyFile() {
  static const struct Vocabulary {
    std::string dir = tempDir();
    std::string file = dir + "/vocabulary.bin";
    Vocabulary() {
      std::vector<cv::Mat> images;
      for (const Features& f : scans().keyframes) images.push_back(f.descriptors);
      trainVocabulary(images, VocabularyTrainingConfig{}).save(file);
    }
    ~Vocabulary() {
      const std::string cmd = "rm -rf '" + dir + "'";
      if (std::system(cmd.c_str()) != 0) std::fprintf(stderr, "cannot remove %s\n", dir.c_str());
    }
  } vocabulary;
  return vocabulary.file;
}

void processAt(benchmark::State& state, bool on_disk) {
  const auto keyframes = static_cast<std::size_t>(state.range(0));
  const bool bow = state.range(1) == 1;
  const Scans& s = scans();
  LoopDetectorConfig config = benchConfig();
  if (bow) {
    config.index = IndexType::kBow;
    config.vocabulary_path = vocabularyFile();
  }
  std::string dir;
  if (on_disk) {
    dir = tempDir();
    config.database_dir = dir;
    // Periodic snapshots (default every 500 keyframes) run in the background; the copy of the
    // tree they start with is part of process(). snapshot_ms: a synchronous one at the end.
  }
  auto detector = std::make_unique<LoopDetector>(config);
  std::mt19937 rng(7);
  for (std::size_t i = 0; i < keyframes; ++i) {
    detector->processFeatures(perturbed(s.keyframes[i % s.keyframes.size()], rng),
                              static_cast<double>(i));
  }
  std::vector<double> total, projection, extraction, query, verification, insertion;
  std::size_t k = 0;
  std::size_t closures = 0;
  for (auto _ : state) {
    const SimScan& scan = s.queries[k % s.queries.size()];
    const DetectionResult r = detector->process(scan.view(), 1e6 + static_cast<double>(k));
    total.push_back(r.timings.total_ms);
    projection.push_back(r.timings.projection_ms);
    extraction.push_back(r.timings.extraction_ms);
    query.push_back(r.timings.query_ms);
    verification.push_back(r.timings.verification_ms);
    insertion.push_back(r.timings.insertion_ms);
    closures += r.loop_closures.size();
    ++k;
  }
  state.counters["median_ms"] = percentile(total, 0.5);
  state.counters["p95_ms"] = percentile(total, 0.95);
  state.counters["projection_ms"] = percentile(projection, 0.5);
  state.counters["extraction_ms"] = percentile(extraction, 0.5);
  state.counters["query_ms"] = percentile(query, 0.5);
  state.counters["verification_ms"] = percentile(verification, 0.5);
  state.counters["insertion_ms"] = percentile(insertion, 0.5);
  state.counters["closures_per_scan"] =
      static_cast<double>(closures) / static_cast<double>(std::max<std::size_t>(k, 1));
  state.counters["descriptors"] = static_cast<double>(detector->status().index_entries);
  if (on_disk) {
    const auto t0 = std::chrono::steady_clock::now();
    detector->saveSnapshot();
    state.counters["snapshot_ms"] =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    detector.reset();
    const auto t1 = std::chrono::steady_clock::now();
    LoopDetectorConfig reopen = config;
    LoopDetector reopened(reopen);
    state.counters["reopen_ms"] =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
    const std::string cmd = "rm -rf '" + dir + "'";
    if (std::system(cmd.c_str()) != 0) state.SkipWithError("cannot remove the database");
  }
}

void BM_ProcessInMemory(benchmark::State& state) { processAt(state, false); }
void BM_ProcessWithDatabase(benchmark::State& state) { processAt(state, true); }

// Arguments: keyframes, index (0: HBST, 1: bag of words).
BENCHMARK(BM_ProcessInMemory)
    ->ArgsProduct({{1000, 10000}, {0, 1}})
    ->Iterations(200)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ProcessWithDatabase)
    ->ArgsProduct({{1000, 10000}, {0, 1}})
    ->Iterations(200)
    ->Unit(benchmark::kMillisecond);

}  // namespace

// The descriptor pairs of verification (matchDescriptors, the default matcher: both directions,
// ratio 0.95, 64 bits per 256), once per candidate: ORB descriptors of neighbouring scans of
// the route (about 300 a side), and the same with 500 random 32-byte rows a side, the bird's-eye
// view's budget.
void BM_MatchDescriptors(benchmark::State& state) {
  const MatcherConfig config;
  std::vector<std::pair<cv::Mat, cv::Mat>> pairs;
  if (state.range(0) == 0) {
    const Scans& s = scans();
    for (std::size_t i = 0; i + 1 < s.keyframes.size(); ++i) {
      pairs.emplace_back(s.keyframes[i].descriptors, s.keyframes[i + 1].descriptors);
    }
  } else {
    cv::RNG rng(5);
    for (int i = 0; i < 16; ++i) {
      cv::Mat a(static_cast<int>(state.range(0)), 32, CV_8UC1), b(a.size(), CV_8UC1);
      rng.fill(a, cv::RNG::UNIFORM, 0, 256);
      rng.fill(b, cv::RNG::UNIFORM, 0, 256);
      pairs.emplace_back(a, b);
    }
  }
  std::size_t k = 0, found = 0, rows = 0;
  for (auto _ : state) {
    const auto& p = pairs[k++ % pairs.size()];
    found += matchDescriptors(p.first, p.second, config).size();
    rows += static_cast<std::size_t>(p.first.rows);
  }
  state.counters["rows"] = static_cast<double>(rows) / static_cast<double>(k);
  state.counters["pairs"] = static_cast<double>(found) / static_cast<double>(k);
}
BENCHMARK(BM_MatchDescriptors)->Arg(0)->Arg(500)->Unit(benchmark::kMicrosecond);

// The keypoint-overlap check of an accepted fit (geometric_verifier.h): every keypoint of the
// query against every keypoint of the match, 300 a side (ORB's budget), as the detector runs it
// once per accepted candidate. Points like a LiDAR's keypoints, 2-40 m around the sensor.
void BM_KeypointOverlap(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> az(-M_PI, M_PI), r(2.0, 40.0), h(-1.8, 6.0);
  std::vector<Eigen::Vector3d> q, m;
  for (std::size_t i = 0; i < n; ++i) {
    const double a = az(rng), d = r(rng);
    q.emplace_back(d * std::cos(a), d * std::sin(a), h(rng));
    m.push_back(q.back() + Eigen::Vector3d(0.3, -0.2, 0.0));
  }
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(0.3, -0.2, 0.0);
  for (auto _ : state) benchmark::DoNotOptimize(keypointOverlap(t, q, m, 1.0));
}
BENCHMARK(BM_KeypointOverlap)->Arg(300)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
