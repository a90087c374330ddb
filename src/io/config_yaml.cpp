#include "intensity_loop_closure/io/config_yaml.h"

#include <dirent.h>
#include <sys/stat.h>
#include <algorithm>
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

void rejectUnknownKeys(const YAML::Node& node, const std::string& prefix,
                       const std::set<std::string>& known) {
  if (!node.IsMap()) {
    throw ConfigError(prefix.empty() ? "configuration must be a map"
                                     : prefix.substr(0, prefix.size() - 1) + " must be a map");
  }
  for (const auto& kv : node) {
    const std::string key = kv.first.as<std::string>();
    if (known.count(key) == 0) {
      std::string allowed;
      for (const auto& k : known) allowed += (allowed.empty() ? "" : ", ") + k;
      throw ConfigError("unknown key '" + prefix + key + "' (allowed: " + allowed + ")");
    }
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

std::string presetFileName(std::string name) {
  std::replace(name.begin(), name.end(), '-', '_');
  return name;
}

}  // namespace

ProjectionConfig projectionConfigFromYaml(const YAML::Node& node, ProjectionConfig base) {
  const std::string p = "projection.";
  rejectUnknownKeys(
      node, p,
      {"mode", "width", "height", "fov_up_deg", "fov_down_deg", "ring_order", "azimuth_offset_deg",
       "beam_origin_z", "min_range", "max_range", "fill_empty_rows", "empty_row_ratio",
       "fill_isolated_pixels", "fill_max_range_ratio", "intensity"});
  readEnum(node, p, "mode", &parseProjectionMode, base.mode);
  readKey(node, p, "width", base.width);
  readKey(node, p, "height", base.height);
  readKey(node, p, "fov_up_deg", base.fov_up_deg);
  readKey(node, p, "fov_down_deg", base.fov_down_deg);
  readEnum(node, p, "ring_order", &parseRingOrder, base.ring_order);
  readKey(node, p, "azimuth_offset_deg", base.azimuth_offset_deg);
  readKey(node, p, "beam_origin_z", base.beam_origin_z);
  readKey(node, p, "min_range", base.min_range);
  readKey(node, p, "max_range", base.max_range);
  readKey(node, p, "fill_empty_rows", base.fill_empty_rows);
  readKey(node, p, "empty_row_ratio", base.empty_row_ratio);
  readKey(node, p, "fill_isolated_pixels", base.fill_isolated_pixels);
  readKey(node, p, "fill_max_range_ratio", base.fill_max_range_ratio);
  if (const YAML::Node in = node["intensity"]) {
    const std::string q = p + "intensity.";
    rejectUnknownKeys(in, q,
                      {"mapping", "scale", "offset", "low_percentile", "high_percentile", "gamma",
                       "clahe_clip_limit", "clahe_tiles_x", "clahe_tiles_y"});
    IntensityConfig& c = base.intensity;
    readEnum(in, q, "mapping", &parseIntensityMapping, c.mapping);
    readKey(in, q, "scale", c.scale);
    readKey(in, q, "offset", c.offset);
    readKey(in, q, "low_percentile", c.low_percentile);
    readKey(in, q, "high_percentile", c.high_percentile);
    readKey(in, q, "gamma", c.gamma);
    readKey(in, q, "clahe_clip_limit", c.clahe_clip_limit);
    readKey(in, q, "clahe_tiles_x", c.clahe_tiles_x);
    readKey(in, q, "clahe_tiles_y", c.clahe_tiles_y);
  }
  const auto problems = base.validate();
  if (!problems.empty()) {
    std::string text = "invalid projection configuration:";
    for (const auto& problem : problems) text += "\n  projection." + problem;
    throw ConfigError(text);
  }
  return base;
}

DecodeOptions decodeOptionsFromYaml(const YAML::Node& node, DecodeOptions base) {
  const std::string p = "cloud.";
  rejectUnknownKeys(node, p, {"intensity_field", "ring_field", "use_ring", "require_intensity"});
  readKey(node, p, "intensity_field", base.intensity_field);
  readKey(node, p, "ring_field", base.ring_field);
  readKey(node, p, "use_ring", base.use_ring);
  readKey(node, p, "require_intensity", base.require_intensity);
  if (base.intensity_field.empty()) throw ConfigError("cloud.intensity_field must not be empty");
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
    rejectUnknownKeys(root, "", {"sensor", "description", "projection", "cloud"});
    SensorPreset preset;
    readKey(root, "", "sensor", preset.name);
    readKey(root, "", "description", preset.description);
    if (root["projection"]) preset.projection = projectionConfigFromYaml(root["projection"]);
    if (root["cloud"]) preset.cloud = decodeOptionsFromYaml(root["cloud"]);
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
  const std::string p = "features.";
  rejectUnknownKeys(node, p,
                    {"extractor", "detector", "model", "vertical_upsample", "seam_padding",
                     "max_invalid_fraction", "fast", "orb", "brisk", "surf", "learned"});
  ExtractorType type = ExtractorType::kOrb;
  readEnum(node, p, "extractor", &parseExtractorType, type);
  FeatureConfig c = FeatureConfig::paperPreset(type);
  KeypointDetector detector = c.brisk.detector;
  if (node["detector"]) {
    readEnum(node, p, "detector", &parseKeypointDetector, detector);
    c.brisk.detector = detector;
    c.surf.detector = detector;
  }
  readKey(node, p, "vertical_upsample", c.vertical_upsample);
  readKey(node, p, "seam_padding", c.seam_padding);
  readKey(node, p, "max_invalid_fraction", c.max_invalid_fraction);
  if (const YAML::Node n = node["fast"]) {
    const std::string q = p + "fast.";
    rejectUnknownKeys(n, q, {"threshold", "nonmax_suppression"});
    readKey(n, q, "threshold", c.fast.threshold);
    readKey(n, q, "nonmax_suppression", c.fast.nonmax_suppression);
  }
  if (const YAML::Node n = node["orb"]) {
    const std::string q = p + "orb.";
    rejectUnknownKeys(n, q,
                      {"features", "scale_factor", "levels", "edge_threshold", "patch_size",
                       "harris_score", "pyramid"});
    readKey(n, q, "features", c.orb.features);
    readKey(n, q, "scale_factor", c.orb.scale_factor);
    readKey(n, q, "levels", c.orb.levels);
    readKey(n, q, "edge_threshold", c.orb.edge_threshold);
    readKey(n, q, "patch_size", c.orb.patch_size);
    readKey(n, q, "harris_score", c.orb.harris_score);
    readEnum(n, q, "pyramid", &parseOrbPyramid, c.orb.pyramid);
  }
  if (const YAML::Node n = node["brisk"]) {
    const std::string q = p + "brisk.";
    rejectUnknownKeys(n, q,
                      {"threshold", "octaves", "pattern_scale", "max_features", "implementation"});
    readKey(n, q, "threshold", c.brisk.threshold);
    readKey(n, q, "octaves", c.brisk.octaves);
    readKey(n, q, "pattern_scale", c.brisk.pattern_scale);
    readKey(n, q, "max_features", c.brisk.max_features);
    readEnum(n, q, "implementation", &parseBriskImplementation, c.brisk.implementation);
  }
  if (const YAML::Node n = node["surf"]) {
    const std::string q = p + "surf.";
    rejectUnknownKeys(n, q,
                      {"hessian_threshold", "octaves", "octave_layers", "upright",
                       "fast_filter_size", "max_features"});
    readKey(n, q, "hessian_threshold", c.surf.hessian_threshold);
    readKey(n, q, "octaves", c.surf.octaves);
    readKey(n, q, "octave_layers", c.surf.octave_layers);
    readKey(n, q, "upright", c.surf.upright);
    readKey(n, q, "fast_filter_size", c.surf.fast_filter_size);
    readKey(n, q, "max_features", c.surf.max_features);
  }
  if (const YAML::Node n = node["learned"]) {
    const std::string q = p + "learned.";
    rejectUnknownKeys(n, q,
                      {"min_probability", "max_features", "nms_radius", "border", "input_multiple",
                       "cell_size", "align_columns", "sparse_head"});
    readKey(n, q, "min_probability", c.learned.min_probability);
    readKey(n, q, "max_features", c.learned.max_features);
    readKey(n, q, "nms_radius", c.learned.nms_radius);
    readKey(n, q, "border", c.learned.border);
    readKey(n, q, "input_multiple", c.learned.input_multiple);
    readKey(n, q, "cell_size", c.learned.cell_size);
    readKey(n, q, "align_columns", c.learned.align_columns);
    readKey(n, q, "sparse_head", c.learned.sparse_head);
  }
  std::string model;
  readKey(node, p, "model", model);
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
    rejectUnknownKeys(
        node, "",
        {"sensor", "projection", "cloud", "features", "index", "hbst", "vocabulary",
         "bow_normalise", "exclusion_window", "top_k", "min_score", "verification", "matcher",
         "verifier", "icp", "database_dir", "read_only", "snapshot_interval"});
    std::string sensor = "os1-64";
    readKey(node, "", "sensor", sensor);
    s.sensor_given = static_cast<bool>(node["sensor"]);
    s.preset = loadSensorPreset(
        resolvePath(sensor, isFile(resolvePath(sensor, base_dir)) ? base_dir : std::string()));
    if (node["projection"]) {
      s.preset.projection = projectionConfigFromYaml(node["projection"], s.preset.projection);
    }
    if (node["cloud"]) s.preset.cloud = decodeOptionsFromYaml(node["cloud"], s.preset.cloud);
    LoopDetectorConfig& d = s.detector;
    d.projection = s.preset.projection;
    if (node["features"]) d.features = featureConfigFromYaml(node["features"], base_dir);
    readEnum(node, "", "index", &parseIndexType, d.index);
    if (const YAML::Node n = node["hbst"]) {
      rejectUnknownKeys(n, "hbst.",
                        {"max_leaf_size", "max_imbalance", "match_distance", "split_retry_growth"});
      readKey(n, "hbst.", "max_leaf_size", d.hbst.max_leaf_size);
      readKey(n, "hbst.", "max_imbalance", d.hbst.max_imbalance);
      readKey(n, "hbst.", "match_distance", d.hbst.match_distance);
      readKey(n, "hbst.", "split_retry_growth", d.hbst.split_retry_growth);
    }
    readKey(node, "", "vocabulary", d.vocabulary_path);
    d.vocabulary_path = resolvePath(d.vocabulary_path, base_dir);
    readKey(node, "", "bow_normalise", d.bow_normalise);
    readKey(node, "", "exclusion_window", d.exclusion_window);
    readKey(node, "", "top_k", d.top_k);
    readKey(node, "", "min_score", d.min_score);
    readKey(node, "", "verification", d.verification);
    if (const YAML::Node n = node["matcher"]) {
      rejectUnknownKeys(n, "matcher.", {"ratio", "max_hamming", "max_l2", "mutual", "directions"});
      readKey(n, "matcher.", "ratio", d.matcher.ratio);
      readKey(n, "matcher.", "max_hamming", d.matcher.max_hamming);
      readKey(n, "matcher.", "max_l2", d.matcher.max_l2);
      readKey(n, "matcher.", "mutual", d.matcher.mutual);
      readEnum(n, "matcher.", "directions", &parseMatchDirections, d.matcher.directions);
    }
    if (const YAML::Node n = node["verifier"]) {
      rejectUnknownKeys(
          n, "verifier.",
          {"max_iterations", "confidence", "inlier_distance", "min_inliers", "min_inlier_ratio",
           "max_rotation_sd", "max_near_fraction", "near_range", "min_azimuth_span",
           "min_line_spread", "min_height_spread", "min_keypoint_overlap", "overlap_distance",
           "covariance_scale", "min_translation_sd", "min_rotation_sd", "min_sample_spread",
           "refine_iterations", "seed"});
      VerifierConfig& v = d.verifier;
      readKey(n, "verifier.", "max_iterations", v.max_iterations);
      readKey(n, "verifier.", "confidence", v.confidence);
      readKey(n, "verifier.", "inlier_distance", v.inlier_distance);
      readKey(n, "verifier.", "min_inliers", v.min_inliers);
      readKey(n, "verifier.", "min_inlier_ratio", v.min_inlier_ratio);
      readKey(n, "verifier.", "max_rotation_sd", v.max_rotation_sd);
      readKey(n, "verifier.", "max_near_fraction", v.max_near_fraction);
      readKey(n, "verifier.", "near_range", v.near_range);
      readKey(n, "verifier.", "min_azimuth_span", v.min_azimuth_span);
      readKey(n, "verifier.", "min_line_spread", v.min_line_spread);
      readKey(n, "verifier.", "min_height_spread", v.min_height_spread);
      readKey(n, "verifier.", "min_keypoint_overlap", v.min_keypoint_overlap);
      readKey(n, "verifier.", "overlap_distance", v.overlap_distance);
      readKey(n, "verifier.", "covariance_scale", v.covariance_scale);
      readKey(n, "verifier.", "min_translation_sd", v.min_translation_sd);
      readKey(n, "verifier.", "min_rotation_sd", v.min_rotation_sd);
      readKey(n, "verifier.", "min_sample_spread", v.min_sample_spread);
      readKey(n, "verifier.", "refine_iterations", v.refine_iterations);
      readKey(n, "verifier.", "seed", v.seed);
    }
    if (const YAML::Node n = node["icp"]) {
      const std::string q = "icp.";
      rejectUnknownKeys(n, q,
                        {"enabled", "voxel_size", "max_correspondence_distance", "max_iterations",
                         "max_fitness", "max_correction", "reject_on_failure"});
      IcpConfig& c = d.icp;
      readKey(n, q, "enabled", c.enabled);
      readKey(n, q, "voxel_size", c.voxel_size);
      readKey(n, q, "max_correspondence_distance", c.max_correspondence_distance);
      readKey(n, q, "max_iterations", c.max_iterations);
      readKey(n, q, "max_fitness", c.max_fitness);
      readKey(n, q, "max_correction", c.max_correction);
      readKey(n, q, "reject_on_failure", c.reject_on_failure);
    }
    readKey(node, "", "database_dir", d.database_dir);
    readKey(node, "", "read_only", d.read_only);
    readKey(node, "", "snapshot_interval", d.snapshot_interval);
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
