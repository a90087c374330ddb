#pragma once
/// @file input_loader.h
/// @brief Loading one scan for the command-line tools: ROS bags (.bag), KITTI scans (.bin) and
/// PCD files (.pcd), and choosing the sensor preset that fits it.

#include <cstddef>
#include <functional>
#include <string>

#include <CLI/CLI.hpp>

#include "intensity_loop_closure/image/point_buffer.h"
#include "intensity_loop_closure/io/config_yaml.h"

namespace ilc {
namespace tools {

/// @brief The input name of the built-in synthetic street scan (an OS1-64-like organised cloud).
constexpr const char* kSyntheticInput = "synthetic";

/// @brief Where to read a scan from.
struct InputSpec {
  std::string path;       ///< .bag, .bin or .pcd
  std::string topic;      ///< bags: PointCloud2 topic ("" = the bag's only / first one)
  std::size_t index = 0;  ///< bags: which cloud of the topic (0-based)
  std::string sensor;     ///< preset name or YAML path; "" = guess from the cloud
};

/// @brief A loaded scan and the configuration it will be projected with.
struct LoadedScan {
  PointBuffer points;
  SensorPreset preset;
  double stamp = 0.0;  ///< seconds (bags; 0 otherwise)
  std::string frame_id;
  std::string source;  ///< human-readable origin, e.g. "os2_128_street.bag:/os_cloud_node/points#0"
};

/// @brief The preset name that fits a cloud: organised clouds -> Ouster "osN-<rows>" (OS1 for
/// the field of view), ring clouds -> Velodyne by beam count (16 vlp16, 32 vlp32c, 64 hdl64e,
/// 128 vls128; also velodyne_pointcloud's organised cloud, a row per firing and a column per
/// beam), xyz only -> hdl64e (KITTI).
std::string guessSensor(const PointBuffer& points);

/// @brief Loads the scan. Throws std::runtime_error (or a subclass) with a clear message.
LoadedScan loadScan(const InputSpec& spec);

/// @brief Adds the positional INPUT and --topic, --index, --sensor to a subcommand.
void addInputOptions(CLI::App* command, InputSpec& spec);

/// @brief Every scan of a training or evaluation input, in order: all PointCloud2 messages of a
/// bag (on @p topic, or its only/first one), every velodyne/*.bin of a KITTI sequence folder
/// (the folder itself or its velodyne/ subfolder), or a single scan file. @p visit gets the
/// scan and its position; @p max_scans bounds the count (0 = all).
void forEachScan(const std::string& path, const std::string& topic, const std::string& sensor,
                 std::size_t max_scans, const std::function<void(LoadedScan&, std::size_t)>& visit);

/// @brief Same with a loaded @p preset (nullptr: guessed from each cloud), starting at scan
/// @p first (0-based; the position given to @p visit counts from the input's first scan).
void forEachScan(const std::string& path, const std::string& topic, const SensorPreset* preset,
                 std::size_t first, std::size_t max_scans,
                 const std::function<void(LoadedScan&, std::size_t)>& visit);

/// @brief How many scans forEachScan() would visit without a limit (bags: from the bag's index,
/// reading no message).
std::size_t countScans(const std::string& path, const std::string& topic);

/// @brief Whether @p path is read as a ROS bag (its name ends in ".bag").
bool isBagPath(const std::string& path);

/// @brief Prints "label: x %, detail, elapsed, about N s left" on stderr: on a terminal one line
/// rewritten at most four times a second, into a file or pipe one line every 10 s; and the
/// final line when finished.
class Progress {
 public:
  Progress(std::string label, bool enabled);
  void update(double fraction, const std::string& detail = "");
  void finish();

 private:
  std::string label_;
  bool enabled_;
  bool terminal_;
  double start_;
  double last_ = -1.0;
  bool finished_ = false;
};

}  // namespace tools
}  // namespace ilc
