#pragma once
/// @file config_yaml.h
/// @brief Reading configuration structs from YAML (the files in config/), with errors that name
/// the key, its value and what is allowed. Unknown keys are errors (they are usually typos).

#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "intensity_loop_closure/detector/loop_detector.h"
#include "intensity_loop_closure/image/cloud_decoder.h"
#include "intensity_loop_closure/image/local_map.h"
#include "intensity_loop_closure/image/projection_config.h"

namespace ilc {

/// @brief A configuration file or value that cannot be used.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// @brief Overlays the keys of a `projection:` map onto @p base. Throws ConfigError.
ProjectionConfig projectionConfigFromYaml(const YAML::Node& node, ProjectionConfig base = {});
/// @brief Overlays the keys of a `local_map:` map onto @p base. Throws ConfigError.
LocalMapConfig localMapConfigFromYaml(const YAML::Node& node, LocalMapConfig base = {});
/// @brief Overlays the keys of a `cloud:` map (intensity_field, ring_field, use_ring).
DecodeOptions decodeOptionsFromYaml(const YAML::Node& node, DecodeOptions base = {});

/// @brief The folder of the package's config files: $ILC_CONFIG_DIR, else the source tree's
/// config/ compiled in, else the installed share folder.
std::string configDir();

/// @brief A sensor preset: config/sensors/<name>.yaml (dashes in @p name become underscores,
/// so "os1-64" finds os1_64.yaml), or a path to a YAML file. Throws ConfigError, listing the
/// available presets when the name is unknown.
struct SensorPreset {
  std::string name;         ///< e.g. "os1-64"
  std::string description;  ///< one line
  ProjectionConfig projection;
  DecodeOptions cloud;
  /// Beam elevations, degrees, row 0 = top, one per projection row: the preset's `beams:
  /// elevation_deg` table, else spread uniformly from fov_up_deg to -fov_down_deg.
  std::vector<double> beam_elevation_deg;
  /// Keyframe images from several scans (`local_map:`): on in the vlp16 preset.
  LocalMapConfig local_map;
};
SensorPreset loadSensorPreset(const std::string& name_or_path);
/// @brief Names of the presets in config/sensors, sorted.
std::vector<std::string> listSensorPresets();

/// @brief A detector configuration file (config/loop_closure.yaml documents every key): the
/// sensor preset it names and the detector configuration built on that preset's projection.
struct DetectorSettings {
  SensorPreset preset;          ///< from `sensor:` (default os1-64) with `projection:`/`cloud:`
  LoopDetectorConfig detector;  ///< projection = preset.projection
  bool sensor_given = false;    ///< the configuration named the sensor (else os1-64 was assumed)
};
/// @brief Reads @p node (a map with the keys of config/loop_closure.yaml, all optional) over the
/// defaults; @p what names the source in errors. Throws ConfigError naming the key, its value
/// and the allowed values (also for values LoopDetectorConfig::validate() rejects). Relative
/// paths (sensor file, vocabulary, model) are taken relative to @p base_dir when it is given.
DetectorSettings detectorSettingsFromYaml(const YAML::Node& node, const std::string& what,
                                          const std::string& base_dir = "");
/// @brief A detector configuration file as read: its path, its folder (for relative paths) and
/// its YAML, before the keys are interpreted.
struct DetectorConfigFile {
  std::string path;
  std::string dir;
  YAML::Node root;
};
/// @brief Reads @p path ("" = the package's config/loop_closure.yaml). Throws ConfigError when it
/// does not exist or does not parse.
DetectorConfigFile readDetectorConfigFile(const std::string& path);
/// @brief detectorSettingsFromYaml() of readDetectorConfigFile(@p path).
DetectorSettings loadDetectorSettings(const std::string& path);

}  // namespace ilc
