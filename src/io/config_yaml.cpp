#include "intensity_loop_closure/io/config_yaml.h"

#include <dirent.h>
#include <sys/stat.h>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <set>

namespace ilc {
namespace {

bool isFile(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

bool isDir(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

/// Reads a scalar of type T at key, naming the key on a type error.
template <typename T>
void readKey(const YAML::Node& node, const std::string& prefix, const std::string& key, T& out) {
  const YAML::Node v = node[key];
  if (!v) return;
  try {
    out = v.as<T>();
  } catch (const YAML::Exception&) {
    throw ConfigError(prefix + key + " = '" + YAML::Dump(v) + "' has the wrong type");
  }
}

template <typename Enum>
void readEnum(const YAML::Node& node, const std::string& prefix, const std::string& key,
              Enum (*parse)(const std::string&), Enum& out) {
  std::string text;
  readKey(node, prefix, key, text);
  if (text.empty()) return;
  try {
    out = parse(text);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(prefix + key + ": " + e.what());
  }
}

/// One YAML map and the keys read from it. Each key is named once, where it is read; when the
/// section has been read (readSection()), every key of the map that no read named is rejected,
/// with the allowed ones listed.
class Section {
 public:
  Section(YAML::Node node, std::string prefix)
      : node_(std::move(node)), prefix_(std::move(prefix)) {
    if (!node_.IsMap()) {
      throw ConfigError(prefix_.empty() ? "configuration must be a map"
                                        : prefix_.substr(0, prefix_.size() - 1) + " must be a map");
    }
  }

  /// Reads a scalar at @p key when present.
  template <typename T>
  void read(const std::string& key, T& out) {
    known_.insert(key);
    readKey(node_, prefix_, key, out);
  }
  /// Reads an enumeration's name at @p key when present.
  template <typename Enum>
  void readEnum(const std::string& key, Enum (*parse)(const std::string&), Enum& out) {
    known_.insert(key);
    ilc::readEnum(node_, prefix_, key, parse, out);
  }
  /// Whether @p key is present (and allowed).
  bool has(const std::string& key) {
    known_.insert(key);
    return static_cast<bool>(node_[key]);
  }
  /// The node at @p key (allowed; read by someone else), null when absent.
  YAML::Node node(const std::string& key) {
    known_.insert(key);
    return node_[key];
  }
  /// Reads the map at @p key, when present, with @p body (a readSection() of its own).
  template <typename Body>
  void section(const std::string& key, Body body);

  /// Throws for the first key of the map that no read named.
  void rejectUnknownKeys() const {
    for (const auto& kv : node_) {
      const std::string key = kv.first.as<std::string>();
      if (known_.count(key) == 0) {
        std::string allowed;
        for (const auto& k : known_) allowed += (allowed.empty() ? "" : ", ") + k;
        throw ConfigError("unknown key '" + prefix_ + key + "' (allowed: " + allowed + ")");
      }
    }
  }

 private:
  YAML::Node node_;
  std::string prefix_;
  std::set<std::string> known_;
};

/// Reads the map @p node (keys named "<prefix>key" in messages) with @p body, then rejects the
/// keys @p body did not read.
template <typename Body>
void readSection(const YAML::Node& node, const std::string& prefix, Body body) {
  Section section(node, prefix);
  body(section);
  section.rejectUnknownKeys();
}

template <typename Body>
void Section::section(const std::string& key, Body body) {
  if (const YAML::Node n = node(key)) readSection(n, prefix_ + key + ".", body);
}

/// The preset's beam table, checked against its projection, or the uniform one.
std::vector<double> beamElevations(const SensorPreset& preset) {
  const ProjectionConfig& p = preset.projection;
  const std::vector<double>& table = preset.beam_elevation_deg;
  if (table.empty()) {
    std::vector<double> uniform;
    for (int r = 0; r < p.height; ++r) {
      uniform.push_back(p.height == 1 ? p.fov_up_deg
                                      : p.fov_up_deg - static_cast<double>(r) *
                                                           (p.fov_up_deg + p.fov_down_deg) /
                                                           static_cast<double>(p.height - 1));
    }
    return uniform;
  }
  if (table.size() != static_cast<std::size_t>(p.height)) {
    throw ConfigError("beams.elevation_deg has " + std::to_string(table.size()) +
                      " beams for projection.height " + std::to_string(p.height));
  }
  for (std::size_t r = 0; r < table.size(); ++r) {
    if (!std::isfinite(table[r]) || std::abs(table[r]) > 90.0 ||
        (r > 0 && !(table[r] < table[r - 1]))) {
      throw ConfigError("beams.elevation_deg[" + std::to_string(r) +
                        "] = " + std::to_string(table[r]) +
                        ": degrees in [-90, 90], decreasing from row 0 (the top beam)");
    }
  }
  return table;
}

std::string presetFileName(std::string name) {
  std::replace(name.begin(), name.end(), '-', '_');
  return name;
}

}  // namespace

ProjectionConfig projectionConfigFromYaml(const YAML::Node& node, ProjectionConfig base) {
  readSection(node, "projection.", [&](Section& in) {
    in.readEnum("mode", &parseProjectionMode, base.mode);
    in.read("width", base.width);
    in.read("height", base.height);
    in.read("fov_up_deg", base.fov_up_deg);
    in.read("fov_down_deg", base.fov_down_deg);
    in.readEnum("ring_order", &parseRingOrder, base.ring_order);
    in.read("azimuth_offset_deg", base.azimuth_offset_deg);
    in.read("beam_origin_z", base.beam_origin_z);
    in.read("min_range", base.min_range);
    in.read("max_range", base.max_range);
    in.read("fill_empty_rows", base.fill_empty_rows);
    in.read("empty_row_ratio", base.empty_row_ratio);
    in.read("fill_isolated_pixels", base.fill_isolated_pixels);
    in.read("fill_max_range_ratio", base.fill_max_range_ratio);
    in.section("intensity", [&](Section& is) {
      IntensityConfig& c = base.intensity;
      is.readEnum("mapping", &parseIntensityMapping, c.mapping);
      is.read("scale", c.scale);
      is.read("offset", c.offset);
      is.read("low_percentile", c.low_percentile);
      is.read("high_percentile", c.high_percentile);
      is.read("gamma", c.gamma);
      is.read("clahe_clip_limit", c.clahe_clip_limit);
      is.read("clahe_tiles_x", c.clahe_tiles_x);
      is.read("clahe_tiles_y", c.clahe_tiles_y);
    });
  });
  const auto problems = base.validate();
  if (!problems.empty()) {
    std::string text = "invalid projection configuration:";
    for (const auto& problem : problems) text += "\n  projection." + problem;
    throw ConfigError(text);
  }
  return base;
}

LocalMapConfig localMapConfigFromYaml(const YAML::Node& node, LocalMapConfig base) {
  readSection(node, "local_map.", [&](Section& in) {
    in.read("enabled", base.enabled);
    in.read("scans", base.scans);
    in.read("distance", base.distance);
    in.read("min_spacing", base.min_spacing);
    in.read("min_rotation_deg", base.min_rotation_deg);
    in.read("rows", base.rows);
    in.read("range_ratio", base.range_ratio);
    in.read("fill_gap_rows", base.fill_gap_rows);
    in.read("max_gap", base.max_gap);
    in.read("max_jump", base.max_jump);
    in.read("max_points", base.max_points);
  });
  const auto problems = base.validate();
  if (!problems.empty()) {
    std::string text = "invalid local map configuration:";
    for (const auto& problem : problems) text += "\n  " + problem;
    throw ConfigError(text);
  }
  return base;
}

DecodeOptions decodeOptionsFromYaml(const YAML::Node& node, DecodeOptions base) {
  readSection(node, "cloud.", [&](Section& in) {
    in.read("intensity_field", base.intensity_field);
    in.read("ring_field", base.ring_field);
    in.read("use_ring", base.use_ring);
    in.read("require_intensity", base.require_intensity);
    in.read("time_field", base.time_field);
  });
  if (base.intensity_field.empty()) throw ConfigError("cloud.intensity_field must not be empty");
  if (base.time_field.empty())
    throw ConfigError("cloud.time_field must not be empty (\"auto\", \"none\" or a field name)");
  return base;
}

std::string configDir() {
  if (const char* env = std::getenv("ILC_CONFIG_DIR")) {
    if (!isDir(env)) {
      throw ConfigError(std::string("ILC_CONFIG_DIR = '") + env + "' is not a directory");
    }
    return env;
  }
#ifdef ILC_SOURCE_CONFIG_DIR
  if (isDir(ILC_SOURCE_CONFIG_DIR)) return ILC_SOURCE_CONFIG_DIR;
#endif
#ifdef ILC_INSTALL_CONFIG_DIR
  if (isDir(ILC_INSTALL_CONFIG_DIR)) return ILC_INSTALL_CONFIG_DIR;
#endif
  throw ConfigError("cannot find the package's config folder; set ILC_CONFIG_DIR");
}

std::vector<std::string> listSensorPresets() {
  std::vector<std::string> names;
  const std::string dir = configDir() + "/sensors";
  if (DIR* d = ::opendir(dir.c_str())) {
    while (const dirent* e = ::readdir(d)) {
      std::string file = e->d_name;
      if (file.size() > 5 && file.compare(file.size() - 5, 5, ".yaml") == 0) {
        std::string name = file.substr(0, file.size() - 5);
        std::replace(name.begin(), name.end(), '_', '-');
        names.push_back(name);
      }
    }
    ::closedir(d);
  }
  std::sort(names.begin(), names.end());
  return names;
}

SensorPreset loadSensorPreset(const std::string& name_or_path) {
  std::string path = name_or_path;
  if (!isFile(path)) {
    path = configDir() + "/sensors/" + presetFileName(name_or_path) + ".yaml";
    if (!isFile(path)) {
      std::string known;
      for (const auto& n : listSensorPresets()) known += (known.empty() ? "" : ", ") + n;
      throw ConfigError("unknown sensor '" + name_or_path + "' (presets: " + known + ")");
    }
  }
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw ConfigError("cannot parse '" + path + "': " + e.what());
  }
  try {
    SensorPreset preset;
    readSection(root, "", [&](Section& in) {
      in.read("sensor", preset.name);
      in.read("description", preset.description);
      if (const YAML::Node n = in.node("projection"))
        preset.projection = projectionConfigFromYaml(n);
      if (const YAML::Node n = in.node("cloud")) preset.cloud = decodeOptionsFromYaml(n);
      if (const YAML::Node n = in.node("local_map")) preset.local_map = localMapConfigFromYaml(n);
      in.section("beams", [&](Section& b) { b.read("elevation_deg", preset.beam_elevation_deg); });
    });
    preset.beam_elevation_deg = beamElevations(preset);
    return preset;
  } catch (const ConfigError& e) {
    throw ConfigError("'" + path + "': " + e.what());
  }
}

namespace {

/// A relative path in a file is relative to that file's folder.
std::string resolvePath(const std::string& path, const std::string& base_dir) {
  if (path.empty() || path[0] == '/' || base_dir.empty()) return path;
  return base_dir + "/" + path;
}

FeatureConfig featureConfigFromYaml(const YAML::Node& node, const std::string& base_dir) {
  ExtractorType type = ExtractorType::kOrb;
  FeatureConfig c;
  std::string model;
  readSection(node, "features.", [&](Section& in) {
    in.readEnum("extractor", &parseExtractorType, type);
    c = FeatureConfig::paperPreset(type);
    if (in.has("detector")) {
      KeypointDetector detector = c.brisk.detector;
      in.readEnum("detector", &parseKeypointDetector, detector);
      c.brisk.detector = detector;
      c.surf.detector = detector;
    }
    in.read("vertical_upsample", c.vertical_upsample);
    in.read("seam_padding", c.seam_padding);
    in.read("max_invalid_fraction", c.max_invalid_fraction);
    in.read("model", model);
    in.section("fast", [&](Section& n) {
      n.read("threshold", c.fast.threshold);
      n.read("nonmax_suppression", c.fast.nonmax_suppression);
    });
    in.section("orb", [&](Section& n) {
      n.read("features", c.orb.features);
      n.read("scale_factor", c.orb.scale_factor);
      n.read("levels", c.orb.levels);
      n.read("edge_threshold", c.orb.edge_threshold);
      n.read("patch_size", c.orb.patch_size);
      n.read("harris_score", c.orb.harris_score);
      n.readEnum("pyramid", &parseOrbPyramid, c.orb.pyramid);
    });
    in.section("brisk", [&](Section& n) {
      n.read("threshold", c.brisk.threshold);
      n.read("octaves", c.brisk.octaves);
      n.read("pattern_scale", c.brisk.pattern_scale);
      n.read("max_features", c.brisk.max_features);
      n.readEnum("implementation", &parseBriskImplementation, c.brisk.implementation);
    });
    in.section("surf", [&](Section& n) {
      n.read("hessian_threshold", c.surf.hessian_threshold);
      n.read("octaves", c.surf.octaves);
      n.read("octave_layers", c.surf.octave_layers);
      n.read("upright", c.surf.upright);
      n.read("fast_filter_size", c.surf.fast_filter_size);
      n.read("max_features", c.surf.max_features);
    });
    in.section("learned", [&](Section& n) {
      n.read("min_probability", c.learned.min_probability);
      n.read("max_features", c.learned.max_features);
      n.read("nms_radius", c.learned.nms_radius);
      n.read("border", c.learned.border);
      n.read("input_multiple", c.learned.input_multiple);
      n.read("cell_size", c.learned.cell_size);
      n.read("align_columns", c.learned.align_columns);
      n.read("sparse_head", c.learned.sparse_head);
    });
  });
  if (type == ExtractorType::kLearned) {
    if (model.empty()) {
      const char* dir = std::getenv("ILC_MODELS_DIR");
      if (dir == nullptr) {
        throw ConfigError(
            "features.model is not set and ILC_MODELS_DIR is not set: the learned extractor "
            "needs an ONNX model");
      }
      c.learned.model_path = std::string(dir) + "/alike_t/alike_t.onnx";
    } else {
      c.learned.model_path = resolvePath(model, base_dir);
    }
    if (!isFile(c.learned.model_path)) {
      throw ConfigError("features.model = '" + c.learned.model_path + "' is not a file");
    }
  }
  return c;
}

}  // namespace

DetectorSettings detectorSettingsFromYaml(const YAML::Node& node, const std::string& what,
                                          const std::string& base_dir) {
  try {
    DetectorSettings s;
    if (!node || node.IsNull()) {
      s.preset = loadSensorPreset("os1-64");
      s.detector.projection = s.preset.projection;
      return s;
    }
    LoopDetectorConfig& d = s.detector;
    readSection(node, "", [&](Section& in) {
      std::string sensor = "os1-64";
      in.read("sensor", sensor);
      s.sensor_given = static_cast<bool>(node["sensor"]);
      s.preset = loadSensorPreset(
          resolvePath(sensor, isFile(resolvePath(sensor, base_dir)) ? base_dir : std::string()));
      if (const YAML::Node n = in.node("projection")) {
        s.preset.projection = projectionConfigFromYaml(n, s.preset.projection);
      }
      if (const YAML::Node n = in.node("cloud")) {
        s.preset.cloud = decodeOptionsFromYaml(n, s.preset.cloud);
      }
      if (const YAML::Node n = in.node("local_map")) {
        s.preset.local_map = localMapConfigFromYaml(n, s.preset.local_map);
      }
      d.projection = s.preset.projection;
      if (const YAML::Node n = in.node("features")) d.features = featureConfigFromYaml(n, base_dir);
      in.readEnum("index", &parseIndexType, d.index);
      in.section("hbst", [&](Section& n) {
        n.read("max_leaf_size", d.hbst.max_leaf_size);
        n.read("max_imbalance", d.hbst.max_imbalance);
        n.read("match_distance", d.hbst.match_distance);
        n.read("split_retry_growth", d.hbst.split_retry_growth);
      });
      in.read("vocabulary", d.vocabulary_path);
      d.vocabulary_path = resolvePath(d.vocabulary_path, base_dir);
      in.read("bow_normalise", d.bow_normalise);
      in.read("exclusion_window", d.exclusion_window);
      in.read("exclusion_seconds", d.exclusion_seconds);
      in.read("exclusion_distance", d.exclusion_distance);
      in.section("keyframe", [&](Section& n) {
        n.read("min_distance", d.keyframe.min_distance);
        n.read("min_rotation_deg", d.keyframe.min_rotation_deg);
        n.read("max_interval", d.keyframe.max_interval);
        n.read("query_all", d.keyframe.query_all);
        n.read("max_closures", d.keyframe.max_closures);
      });
      in.read("top_k", d.top_k);
      in.read("max_closures_per_scan", d.max_closures_per_scan);
      in.readEnum("closure_order", &parseClosureOrder, d.closure_order);
      in.read("nearest_min_inlier_ratio", d.nearest_min_inlier_ratio);
      in.section("place", [&](Section& n) {
        n.read("radius", d.place.radius);
        n.read("keyframes", d.place.keyframes);
        n.read("min_interval", d.place.min_interval);
      });
      in.read("retarget_radius", d.retarget_radius);
      in.read("max_closure_distance", d.max_closure_distance);
      in.section("odometry_check", [&](Section& n) {
        n.read("max_drift", d.odometry_check.max_drift);
        n.read("min_error", d.odometry_check.min_error);
      });
      in.read("min_score", d.min_score);
      in.read("verification", d.verification);
      in.section("matcher", [&](Section& n) {
        n.read("ratio", d.matcher.ratio);
        n.read("max_hamming", d.matcher.max_hamming);
        n.read("max_l2", d.matcher.max_l2);
        n.read("mutual", d.matcher.mutual);
        n.readEnum("directions", &parseMatchDirections, d.matcher.directions);
      });
      in.section("verifier", [&](Section& n) {
        VerifierConfig& v = d.verifier;
        n.read("max_iterations", v.max_iterations);
        n.read("confidence", v.confidence);
        n.read("inlier_distance", v.inlier_distance);
        n.read("min_inliers", v.min_inliers);
        n.read("min_inlier_ratio", v.min_inlier_ratio);
        n.read("max_rotation_sd", v.max_rotation_sd);
        n.read("max_near_fraction", v.max_near_fraction);
        n.read("near_range", v.near_range);
        n.read("min_azimuth_span", v.min_azimuth_span);
        n.read("min_line_spread", v.min_line_spread);
        n.read("min_height_spread", v.min_height_spread);
        n.read("min_keypoint_overlap", v.min_keypoint_overlap);
        n.read("min_panorama_overlap", v.min_panorama_overlap);
        n.read("overlap_distance", v.overlap_distance);
        n.read("covariance_scale", v.covariance_scale);
        n.read("min_translation_sd", v.min_translation_sd);
        n.read("min_rotation_sd", v.min_rotation_sd);
        n.read("translation_sd_per_m", v.translation_sd_per_m);
        n.read("rotation_sd_per_m", v.rotation_sd_per_m);
        n.read("min_sample_spread", v.min_sample_spread);
        n.read("refine_iterations", v.refine_iterations);
        n.read("seed", v.seed);
      });
      in.section("icp", [&](Section& n) {
        IcpConfig& c = d.icp;
        n.read("enabled", c.enabled);
        n.read("voxel_size", c.voxel_size);
        n.read("max_correspondence_distance", c.max_correspondence_distance);
        n.read("max_iterations", c.max_iterations);
        n.read("max_fitness", c.max_fitness);
        n.read("max_correction", c.max_correction);
        n.read("reject_on_failure", c.reject_on_failure);
      });
      in.section("bev", [&](Section& n) {
        BevConfig& b = d.bev;
        n.read("enabled", b.enabled);
        n.read("cell_size", b.cell_size);
        n.read("range", b.range);
        n.read("min_height", b.min_height);
        n.read("max_height", b.max_height);
        n.read("ground_intensity", b.ground_intensity);
        n.read("ground_range", b.ground_range);
        n.read("max_features", b.max_features);
        n.read("fast_threshold", b.fast_threshold);
        n.read("levels", b.levels);
        n.read("top_k", b.top_k);
        n.read("inlier_distance", b.inlier_distance);
        n.read("min_inliers", b.min_inliers);
        n.read("min_accept_inliers", b.min_accept_inliers);
        n.read("min_spread", b.min_spread);
        n.read("guided_radius", b.guided_radius);
        n.read("planar_translation_sd", b.planar_translation_sd);
        n.read("planar_rotation_sd", b.planar_rotation_sd);
        n.read("planar_translation_sd_per_m", b.planar_translation_sd_per_m);
        n.read("planar_rotation_sd_per_m", b.planar_rotation_sd_per_m);
      });
      in.section("deskew", [&](Section& n) {
        DeskewConfig& c = d.deskew;
        n.read("enabled", c.enabled);
        n.read("azimuth_times", c.azimuth_times);
        n.read("clockwise", c.clockwise);
        n.read("start_azimuth_deg", c.start_azimuth_deg);
        n.read("stamp_azimuth_deg", c.stamp_azimuth_deg);
        n.read("sweep_period", c.sweep_period);
        n.read("max_speed", c.max_speed);
        n.read("max_turn_rate_deg", c.max_turn_rate_deg);
      });
      in.read("database_dir", d.database_dir);
      in.read("read_only", d.read_only);
      in.read("snapshot_interval", d.snapshot_interval);
      in.read("memory_fallback_keyframes", d.memory_fallback_keyframes);
      in.read("database_retry_max_interval", d.database_retry_max_interval);
    });
    const std::vector<std::string> problems = d.validate();
    if (!problems.empty()) {
      std::string text = "invalid loop detector configuration:";
      for (const auto& problem : problems) text += "\n  " + problem;
      throw ConfigError(text);
    }
    return s;
  } catch (const ConfigError& e) {
    throw ConfigError(what + ": " + e.what());
  }
}

DetectorConfigFile readDetectorConfigFile(const std::string& path_in) {
  DetectorConfigFile f;
  f.path = path_in.empty() ? configDir() + "/loop_closure.yaml" : path_in;
  if (!isFile(f.path)) throw ConfigError("configuration file '" + f.path + "' does not exist");
  try {
    f.root = YAML::LoadFile(f.path);
  } catch (const YAML::Exception& e) {
    throw ConfigError("cannot parse '" + f.path + "': " + e.what());
  }
  const auto slash = f.path.find_last_of('/');
  f.dir = slash == std::string::npos ? "." : slash == 0 ? "/" : f.path.substr(0, slash);
  return f;
}

DetectorSettings loadDetectorSettings(const std::string& path) {
  const DetectorConfigFile f = readDetectorConfigFile(path);
  return detectorSettingsFromYaml(f.root, "'" + f.path + "'", f.dir);
}

}  // namespace ilc
