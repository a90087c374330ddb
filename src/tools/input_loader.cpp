#include "input_loader.h"

#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "bag_io.h"
#include "intensity_loop_closure/io/kitti_reader.h"
#include "intensity_loop_closure/io/pcd_reader.h"
#include "intensity_loop_closure/sim/synthetic_scan.h"

namespace ilc {
namespace tools {
namespace {

bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string baseName(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

}  // namespace

std::string guessSensor(const PointBuffer& points) {
  const int beams =
      points.ring.empty() ? 0 : *std::max_element(points.ring.begin(), points.ring.end()) + 1;
  // velodyne_pointcloud's organised cloud: one row per firing, a column per beam.
  const bool firing_major = points.height > 1 && beams > 0 &&
                            static_cast<int>(points.width) == beams &&
                            static_cast<int>(points.height) != beams;
  if (points.height > 1 && !firing_major) {
    return "os1-" + std::to_string(points.height);
  }
  if (beams > 0) {
    if (beams <= 16) return "vlp16";
    if (beams <= 32) return "vlp32c";
    if (beams <= 64) return "hdl64e";
    return "vls128";
  }
  return "hdl64e";
}

namespace {

/// loadScan() with the preset already loaded (nullptr: guessed from the cloud).
LoadedScan loadScanWith(const InputSpec& spec, const SensorPreset* preset) {
  LoadedScan scan;
  // The preset decides which fields to read, so an explicit one comes first.
  DecodeOptions options;
  if (preset) {
    scan.preset = *preset;
    options = scan.preset.cloud;
  }
  if (spec.path == kSyntheticInput) {
    scan.points = makeSyntheticStreetScan();
    scan.frame_id = "os_sensor";
    scan.source = "synthetic street (OS1-64)";
  } else if (endsWith(spec.path, ".bag")) {
    BagScan cloud = readBagScan(spec.path, spec.index, spec.topic, options);
    scan.points = std::move(cloud.points);
    scan.stamp = cloud.stamp;
    scan.frame_id = cloud.frame_id;
    scan.source = baseName(spec.path) + ":" + cloud.topic + "#" + std::to_string(cloud.index);
  } else if (endsWith(spec.path, ".bin")) {
    scan.points = readKittiBin(spec.path);
    scan.source = baseName(spec.path);
  } else if (endsWith(spec.path, ".pcd")) {
    scan.points = readPcd(spec.path, options);
    scan.source = baseName(spec.path);
  } else {
    throw std::runtime_error("input '" + spec.path + "' is not a .bag, .bin (KITTI) or .pcd file");
  }
  if (!preset) scan.preset = loadSensorPreset(guessSensor(scan.points));
  return scan;
}

}  // namespace

LoadedScan loadScan(const InputSpec& spec) {
  if (spec.sensor.empty()) return loadScanWith(spec, nullptr);
  const SensorPreset preset = loadSensorPreset(spec.sensor);
  return loadScanWith(spec, &preset);
}

void addInputOptions(CLI::App* command, InputSpec& spec) {
  command
      ->add_option("input", spec.path,
                   "Scan: .bag (ROS 1), .bin (KITTI), .pcd, or 'synthetic' (built-in street scan)")
      ->required();
  command->add_option("--topic", spec.topic, "Bag topic (default: the bag's PointCloud2 topic)");
  command->add_option("--index", spec.index, "Which cloud of the bag topic, from 0")
      ->default_val(0);
  command->add_option("--sensor", spec.sensor,
                      "Sensor preset (config/sensors: os1-64, vlp16, hdl64e, ...) or a YAML file; "
                      "default: guessed from the cloud");
}

namespace {

bool isDirectory(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

/// The .bin scans of a KITTI sequence folder (the folder itself or its velodyne/), sorted.
std::vector<std::string> kittiScanFiles(const std::string& path) {
  std::string dir = path;
  if (isDirectory(dir + "/velodyne")) dir += "/velodyne";
  std::vector<std::string> files;
  if (DIR* d = ::opendir(dir.c_str())) {
    while (const dirent* e = ::readdir(d)) {
      const std::string name = e->d_name;
      if (endsWith(name, ".bin")) files.push_back(dir + "/" + name);
    }
    ::closedir(d);
  }
  if (files.empty()) throw std::runtime_error("folder '" + path + "' holds no KITTI .bin scans");
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace

void forEachScan(const std::string& path, const std::string& topic, const std::string& sensor,
                 std::size_t max_scans,
                 const std::function<void(LoadedScan&, std::size_t)>& visit) {
  if (sensor.empty()) {
    forEachScan(path, topic, nullptr, 0, max_scans, visit);
  } else {
    const SensorPreset preset = loadSensorPreset(sensor);
    forEachScan(path, topic, &preset, 0, max_scans, visit);
  }
}

void forEachScan(const std::string& path, const std::string& topic, const SensorPreset* preset,
                 std::size_t first, std::size_t max_scans,
                 const std::function<void(LoadedScan&, std::size_t)>& visit) {
  const std::size_t limit = max_scans == 0 ? std::numeric_limits<std::size_t>::max() : max_scans;
  if (endsWith(path, ".bag")) {
    const DecodeOptions options = preset ? preset->cloud : DecodeOptions{};
    std::size_t n = 0;
    // One pass, one message at a time: a long bag never has to fit in memory.
    forEachBagScan(path, topic, options, first, limit, [&](BagScan& cloud) {
      LoadedScan scan;
      scan.points = std::move(cloud.points);
      scan.preset = preset ? *preset : loadSensorPreset(guessSensor(scan.points));
      scan.stamp = cloud.stamp;
      scan.frame_id = cloud.frame_id;
      scan.source = baseName(path) + ":" + cloud.topic + "#" + std::to_string(cloud.index);
      visit(scan, first + n++);
    });
    return;
  }
  InputSpec spec;
  spec.topic = topic;
  if (isDirectory(path)) {
    const std::vector<std::string> files = kittiScanFiles(path);
    for (std::size_t i = first; i < files.size() && i - first < limit; ++i) {
      spec.path = files[i];
      LoadedScan scan = loadScanWith(spec, preset);
      visit(scan, i);
    }
    return;
  }
  if (first > 0) return;
  spec.path = path;
  LoadedScan scan = loadScanWith(spec, preset);
  visit(scan, 0);
}

std::size_t countScans(const std::string& path, const std::string& topic) {
  if (endsWith(path, ".bag")) return countBagScans(path, topic);
  if (isDirectory(path)) return kittiScanFiles(path).size();
  return 1;
}

namespace {
double nowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

Progress::Progress(std::string label, bool enabled)
    : label_(std::move(label)),
      enabled_(enabled),
      terminal_(::isatty(::fileno(stderr)) != 0),
      start_(nowSeconds()) {}

void Progress::update(double fraction, const std::string& detail) {
  if (!enabled_) return;
  const double now = nowSeconds();
  // A terminal gets one line rewritten a few times a second; a log file a line every 10 s.
  const double interval = terminal_ ? 0.25 : 10.0;
  if (fraction < 1.0 && last_ >= 0.0 && now - last_ < interval) return;
  if (fraction >= 1.0 && finished_) return;
  finished_ = fraction >= 1.0;
  last_ = now;
  const double elapsed = now - start_;
  std::fprintf(stderr, "%s%s: %5.1f %%%s%s, %.0f s elapsed", terminal_ ? "\r" : "", label_.c_str(),
               100.0 * fraction, detail.empty() ? "" : ", ", detail.c_str(), elapsed);
  if (fraction > 0.02 && fraction < 1.0) {
    std::fprintf(stderr, ", about %.0f s left", elapsed * (1.0 - fraction) / fraction);
  }
  std::fprintf(stderr, terminal_ ? "                 " : "\n");
  std::fflush(stderr);
}

void Progress::finish() {
  if (!enabled_) return;
  update(1.0);
  if (terminal_) std::fprintf(stderr, "\n");
}

bool isBagPath(const std::string& path) { return endsWith(path, ".bag"); }

}  // namespace tools
}  // namespace ilc
