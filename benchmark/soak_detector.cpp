// A soak of the detector (issue 21): an hour of a 10 Hz OS1-64 (36,000 scans) through
// LoopDetector::process() with the database on disk and every scan a keyframe (the worst case
// for memory, database and snapshots), replayed from a shorter simulated drive (each lap of it
// closes loops with the laps before). It prints, for each tenth of the run, the median, p99 and
// largest time per scan, the process's resident memory and the database's size; then the scans
// slower than 3x the median (background snapshots run every snapshot_interval keyframes), the
// memory per keyframe, the time to write the last snapshot and to reopen the database. A
// measurement, not a test: nothing here asserts.
//
//   soak_detector [--scans N] [--distinct M] [--dir DIR] [--config YAML] [--bev]
//   soak_detector --reopen DIR [--config YAML] [--bev]   (only the time to reopen DIR)
//
// Defaults: 36000 scans, 400 distinct ones (the first 40 s of the default town drive), the
// package's config/loop_closure.yaml with keyframe.min_distance 0 and the bird's-eye view off
// (the ORB + HBST configuration of the goal; --bev keeps it on), DIR a fresh temporary
// folder that is removed at the end.
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "command.h"
#include "intensity_loop_closure/common/statistics.h"
#include "intensity_loop_closure/detector/loop_detector.h"
#include "intensity_loop_closure/io/config_yaml.h"
#include "intensity_loop_closure/sim/lidar_simulator.h"
#include "intensity_loop_closure/sim/sim_sequence.h"

namespace {

using namespace ilc;
using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

/// Resident set size of this process, bytes (/proc/self/statm).
double residentBytes() {
  std::ifstream statm("/proc/self/statm");
  double pages = 0.0, resident = 0.0;
  statm >> pages >> resident;
  return resident * static_cast<double>(::sysconf(_SC_PAGESIZE));
}

double folderBytes(const std::string& dir) {
  double total = 0.0;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    if (e.is_regular_file(ec)) total += static_cast<double>(e.file_size(ec));
  }
  return total;
}

struct Options {
  std::size_t scans = 36000;
  std::size_t distinct = 400;
  std::string dir;
  std::string config;
  bool bev = false;
  bool reopen_only = false;
};

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "soak_detector: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--scans") {
      o.scans = std::stoul(next());
    } else if (a == "--distinct") {
      o.distinct = std::stoul(next());
    } else if (a == "--dir") {
      o.dir = next();
    } else if (a == "--config") {
      o.config = next();
    } else if (a == "--bev") {
      o.bev = true;
    } else if (a == "--reopen") {
      o.dir = next();
      o.reopen_only = true;
    } else {
      std::fprintf(stderr,
                   "usage: soak_detector [--scans N] [--distinct M] [--dir DIR] [--config YAML] "
                   "[--bev] | --reopen DIR [--config YAML] [--bev]\n");
      std::exit(a == "--help" || a == "-h" ? 0 : 2);
    }
  }
  if (o.scans == 0 || o.scans % 10 != 0 || o.distinct == 0) {
    std::fprintf(stderr,
                 "soak_detector: --scans must be a positive multiple of 10 (its tenths are "
                 "reported), --distinct positive\n");
    std::exit(2);
  }
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  const bool own_dir = o.dir.empty();
  const std::string dir = own_dir ? test::makeTempDir("ilc_soak") : o.dir;

  DetectorSettings settings = loadDetectorSettings(o.config);
  LoopDetectorConfig config = settings.detector;
  config.keyframe.min_distance = 0.0;  // every scan a keyframe: the worst case
  config.keyframe.min_rotation_deg = 0.0;
  config.keyframe.max_interval = 0.0;
  config.bev.enabled = o.bev;
  config.database_dir = dir;
  if (o.reopen_only) {
    // The database of an earlier soak (--dir): only the time to open it again.
    const auto t_open = Clock::now();
    LoopDetector again(config);
    std::printf("reopen: %zu keyframes in %.2f s (goal <= 1 s)\n", again.size(),
                secondsSince(t_open));
    return 0;
  }

  // The drive: the first `distinct` scans of the default town route, rendered once.
  std::printf("soak: rendering %zu scans of the default drive (%s)\n", o.distinct,
              settings.preset.name.c_str());
  SequenceConfig sc;
  sc.max_scans = o.distinct;
  SequenceSimulator sim(sc);
  std::vector<SimScan> drive(std::min(o.distinct, sim.scanCount()));
  for (std::size_t i = 0; i < drive.size(); ++i) sim.render(i, drive[i]);

  const double rss_before = residentBytes();
  std::vector<double> total_ms(o.scans), insertion_ms(o.scans);
  std::vector<double> rss(10), db_bytes(10);
  std::size_t closures = 0;
  const auto t_run = Clock::now();
  auto detector = std::make_unique<LoopDetector>(
      config, [](const std::string&) {},
      [](const std::string& line) { std::fprintf(stderr, "soak: warning: %s\n", line.c_str()); });
  for (std::size_t i = 0; i < o.scans; ++i) {
    const SimScan& scan = drive[i % drive.size()];
    const double stamp = 0.1 * static_cast<double>(i);
    const auto t = Clock::now();
    const DetectionResult r = detector->process(scan.view(), stamp);
    total_ms[i] = 1e3 * secondsSince(t);
    insertion_ms[i] = r.timings.insertion_ms;
    closures += r.loop_closures.size();
    if ((i + 1) * 10 % o.scans == 0) {
      const std::size_t tenth = (i + 1) * 10 / o.scans;
      rss[tenth - 1] = residentBytes();
      db_bytes[tenth - 1] = folderBytes(dir);
      std::fprintf(stderr, "soak: %zu / %zu scans, %.0f s\n", i + 1, o.scans, secondsSince(t_run));
    }
  }
  const DetectorStatus status = detector->status();
  // What the keyframes themselves hold (descriptors, 3D points, pixels, clouds, bird's-eye
  // descriptors); the rest of the growth is the index and the allocator.
  double feature_bytes = 0.0;
  for (std::size_t id = 0; id < detector->size(); ++id) {
    feature_bytes += static_cast<double>(detector->keyframe(id).heldBytes());
  }
  std::printf("soak: %zu scans in %.0f s, %zu keyframes, %zu closures, %zu persist failures\n",
              o.scans, secondsSince(t_run), status.keyframes, closures,
              static_cast<std::size_t>(status.persist_failures));
  // The destructor writes the last snapshot of the whole index.
  const auto t_close = Clock::now();
  detector.reset();
  const double close_s = secondsSince(t_close);

  std::printf("\n%-14s %10s %10s %10s %14s %12s %14s\n", "scans", "p50 ms", "p99 ms", "max ms",
              "insertion p50", "RSS MB", "database MB");
  for (std::size_t k = 0; k < 10; ++k) {
    const std::size_t a = k * o.scans / 10, b = (k + 1) * o.scans / 10;
    std::vector<double> seg(total_ms.begin() + static_cast<std::ptrdiff_t>(a),
                            total_ms.begin() + static_cast<std::ptrdiff_t>(b));
    std::vector<double> ins(insertion_ms.begin() + static_cast<std::ptrdiff_t>(a),
                            insertion_ms.begin() + static_cast<std::ptrdiff_t>(b));
    char range[32];
    std::snprintf(range, sizeof(range), "%zu-%zu", a, b - 1);
    std::printf("%-14s %10.2f %10.2f %10.2f %14.2f %12.0f %14.0f\n", range, quantile(seg, 0.5),
                quantile(seg, 0.99), *std::max_element(seg.begin(), seg.end()), quantile(ins, 0.5),
                rss[k] / 1e6, db_bytes[k] / 1e6);
  }
  const double median = quantile(total_ms, 0.5);
  std::size_t spikes = 0, spikes_at_snapshots = 0;
  // The scans that start a periodic snapshot: the one whose keyframe completes an interval.
  const auto interval = static_cast<std::size_t>(config.snapshot_interval);
  std::vector<double> at_snapshots, others;
  for (std::size_t i = 0; i < o.scans; ++i) {
    const bool snapshot = interval > 0 && (i + 1) % interval == 0;
    (snapshot ? at_snapshots : others).push_back(total_ms[i]);
    if (total_ms[i] > 3.0 * median) {
      ++spikes;
      spikes_at_snapshots += snapshot ? 1 : 0;
    }
  }
  const std::size_t n10 = o.scans / 10;
  const std::vector<double> first(total_ms.begin(),
                                  total_ms.begin() + static_cast<std::ptrdiff_t>(n10));
  const std::vector<double> last(total_ms.end() - static_cast<std::ptrdiff_t>(n10), total_ms.end());
  const double keyframes = static_cast<double>(o.scans);
  std::printf(
      "\nmedian %.2f ms; p99 of the last tenth / first tenth: %.2f (goal <= 1.5); scans above 3x "
      "the median: %zu of %zu (largest %.1f ms)\n",
      median, quantile(last, 0.99) / quantile(first, 0.99), spikes, o.scans,
      *std::max_element(total_ms.begin(), total_ms.end()));
  if (!at_snapshots.empty()) {
    std::printf(
        "the %zu scans that start a snapshot (every %zu keyframes): median %.1f ms, largest "
        "%.1f ms, %zu of the scans above 3x the median; the other scans: p99 %.2f ms, largest "
        "%.1f ms\n",
        at_snapshots.size(), interval, quantile(at_snapshots, 0.5),
        *std::max_element(at_snapshots.begin(), at_snapshots.end()), spikes_at_snapshots,
        quantile(others, 0.99), *std::max_element(others.begin(), others.end()));
  }
  std::printf(
      "memory: %.1f KB per keyframe (resident growth over the run; goal <= 20 KB for ORB + "
      "HBST), of which the keyframes' features %.1f KB; database %.1f KB per keyframe\n",
      (rss[9] - rss_before) / keyframes / 1e3, feature_bytes / keyframes / 1e3,
      db_bytes[9] / keyframes / 1e3);

  const auto t_open = Clock::now();
  {
    LoopDetectorConfig reopen = config;
    LoopDetector again(reopen);
    std::printf("reopen: %zu keyframes in %.2f s (goal <= 1 s); closing the run took %.2f s\n",
                again.size(), secondsSince(t_open), close_s);
    const auto t_read = Clock::now();
    LoopDetectorConfig ro = config;
    ro.read_only = true;
    LoopDetector reader(ro);
    std::printf("reopen read-only alongside: %zu keyframes in %.2f s\n", reader.size(),
                secondsSince(t_read));
  }
  if (own_dir) std::filesystem::remove_all(dir);
  return 0;
}
