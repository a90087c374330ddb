#include "intensity_loop_closure/ros/nodelet_options.h"

#include <cmath>

#include "intensity_loop_closure/common/config_problems.h"
#include "intensity_loop_closure/common/enum_names.h"

namespace ilc {
namespace {

constexpr EnumName<QueuePolicy> kQueuePolicyNames[] = {
    {"drop_oldest", QueuePolicy::kDropOldest},
    {"process_all", QueuePolicy::kProcessAll},
};

constexpr int kDefaultQueueDropOldest = 2;
constexpr int kDefaultQueueProcessAll = 1000;

/// Reads @p key as T when present and removes it; a value of the wrong type is an error naming
/// the parameter, its value and the type wanted.
template <typename T>
bool take(YAML::Node& params, const std::string& key, const char* type, T& out) {
  const YAML::Node v = params[key];
  if (!v) return false;
  try {
    out = v.as<T>();
  } catch (const YAML::Exception&) {
    throw ConfigError(describeProblem(key, YAML::Dump(v), type));
  }
  params.remove(key);
  return true;
}

}  // namespace

QueuePolicy parseQueuePolicy(const std::string& text) {
  return parseEnum(text, "queue_policy", kQueuePolicyNames);
}

std::string toString(QueuePolicy policy) { return enumName(policy, kQueuePolicyNames); }

const std::vector<std::string>& nodeletOptionNames() {
  static const std::vector<std::string> names = {
      "queue_size",       "queue_policy",    "fixed_frame",      "tf_timeout",
      "publish_panorama", "publish_matches", "publish_markers",  "match_image_cache_mb",
      "status_window",    "marker_period",   "publish_local_map"};
  return names;
}

std::vector<std::string> NodeletOptions::validate() const {
  std::vector<std::string> p;
  if (queue_size < 1 || queue_size > 100000) {
    p.push_back(describeProblem("queue_size", queue_size, "an integer from 1 to 100000"));
  }
  if (!(tf_timeout >= 0.0 && tf_timeout <= 10.0)) {
    p.push_back(describeProblem("tf_timeout", tf_timeout, "0 to 10 seconds"));
  }
  if (!(match_image_cache_mb >= 0.0 && match_image_cache_mb <= 65536.0)) {
    p.push_back(describeProblem("match_image_cache_mb", match_image_cache_mb, "0 to 65536 MB"));
  }
  if (status_window < 1 || status_window > 100000) {
    p.push_back(describeProblem("status_window", status_window, "an integer from 1 to 100000"));
  }
  if (!(marker_period >= 0.0 && marker_period <= 3600.0)) {
    p.push_back(describeProblem("marker_period", marker_period, "0 to 3600 seconds"));
  }
  if (!fixed_frame.empty() && fixed_frame.front() == '/') {
    p.push_back(describeProblem("fixed_frame", fixed_frame,
                                "a tf2 frame id without a leading '/', or \"\" for none"));
  }
  return p;
}

NodeletSettings nodeletSettingsFromYaml(const YAML::Node& params, const std::string& what) {
  YAML::Node rest =
      params && !params.IsNull() ? YAML::Clone(params) : YAML::Node(YAML::NodeType::Map);
  if (!rest.IsMap()) throw ConfigError(what + ": the parameters must be a map");
  // What the nodelet's dynamic_reconfigure server wrote there in an earlier run: the values in
  // use then, not configuration (a restart starts from the files).
  rest.remove(kReconfigureNamespace);
  NodeletSettings s;
  NodeletOptions& o = s.options;
  try {
    std::string policy;
    if (take(rest, "queue_policy", "drop_oldest or process_all", policy)) {
      try {
        o.queue_policy = parseQueuePolicy(policy);
      } catch (const std::invalid_argument&) {
        throw ConfigError(describeProblem("queue_policy", policy, "drop_oldest, process_all"));
      }
    }
    o.queue_size = o.queue_policy == QueuePolicy::kProcessAll ? kDefaultQueueProcessAll
                                                              : kDefaultQueueDropOldest;
    take(rest, "queue_size", "an integer from 1 to 100000", o.queue_size);
    take(rest, "fixed_frame", "a tf2 frame id, or \"\" for none", o.fixed_frame);
    take(rest, "tf_timeout", "0 to 10 seconds", o.tf_timeout);
    take(rest, "publish_panorama", "true or false", o.publish_panorama);
    take(rest, "publish_matches", "true or false", o.publish_matches);
    take(rest, "publish_markers", "true or false", o.publish_markers);
    take(rest, "publish_local_map", "true or false", o.publish_local_map);
    take(rest, "match_image_cache_mb", "0 to 65536 MB", o.match_image_cache_mb);
    take(rest, "status_window", "an integer from 1 to 100000", o.status_window);
    take(rest, "marker_period", "0 to 3600 seconds", o.marker_period);
  } catch (const ConfigError& e) {
    throw ConfigError(what + ": " + e.what());
  }
  const std::vector<std::string> problems = o.validate();
  if (!problems.empty()) {
    std::string text = what + ": invalid nodelet parameters:";
    for (const auto& problem : problems) text += "\n  " + problem;
    throw ConfigError(text);
  }
  try {
    s.detector = detectorSettingsFromYaml(rest, what);
  } catch (const ConfigError& e) {
    std::string text = e.what();
    if (text.find("unknown key") != std::string::npos) {
      std::string names;
      for (const auto& n : nodeletOptionNames()) names += (names.empty() ? "" : ", ") + n;
      text += "\n  (the nodelet's own parameters: " + names + ")";
    }
    throw ConfigError(text);
  }
  return s;
}

}  // namespace ilc
