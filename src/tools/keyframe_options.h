#pragma once
/// @file keyframe_options.h
/// @brief Command-line options of the keyframe policy and the exclusion window (shared by
/// `ilc evaluate` and `ilc detect`), and of the flow of closures: each overrides the
/// configuration's value when given.

#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "intensity_loop_closure/detector/detector_config.h"

namespace ilc {
namespace tools {

/// @brief What the options set (nullopt: the configuration's).
struct KeyframeOptions {
  std::optional<double> min_distance;
  std::optional<double> min_rotation_deg;
  std::optional<double> max_interval;
  bool every_scan = false;
  std::optional<int> max_closures;
  std::optional<double> exclusion_seconds;
  std::optional<double> exclusion_distance;
  std::optional<std::string> closure_order;
  std::optional<double> place_radius;
  std::optional<double> place_interval;
  std::optional<double> retarget_radius;
  std::optional<double> max_closure_distance;
};

/// @brief Adds --keyframe-distance, --keyframe-rotation, --keyframe-interval, --every-scan,
/// --closures-per-keyframe, --exclusion-seconds, --exclusion-distance, --closure-order,
/// --place-radius, --place-interval, --retarget-radius and --max-closure-distance.
void addKeyframeOptions(CLI::App* command, KeyframeOptions& options);

/// @brief @p config with the options applied (--every-scan turns every criterion off).
void applyKeyframeOptions(const KeyframeOptions& options, LoopDetectorConfig& config);

}  // namespace tools
}  // namespace ilc
