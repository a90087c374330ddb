#include "keyframe_options.h"

namespace ilc {
namespace tools {

void addKeyframeOptions(CLI::App* command, KeyframeOptions& options) {
  command
      ->add_option("--keyframe-distance", options.min_distance,
                   "Metres a scan with a pose must move from the last keyframe to become one "
                   "(0 = off; default: the configuration's keyframe.min_distance)")
      ->check(CLI::NonNegativeNumber);
  command
      ->add_option("--keyframe-rotation", options.min_rotation_deg,
                   "Degrees a scan with a pose must turn from the last keyframe to become one "
                   "(0 = off; default: keyframe.min_rotation_deg)")
      ->check(CLI::NonNegativeNumber);
  command
      ->add_option("--keyframe-interval", options.max_interval,
                   "Seconds after which a scan without a pose becomes a keyframe (0 = every "
                   "scan; default: keyframe.max_interval)")
      ->check(CLI::NonNegativeNumber);
  command->add_flag("--every-scan", options.every_scan,
                    "Keep every scan as a keyframe (the paper's protocol; the policy off)");
  command
      ->add_option("--closures-per-keyframe", options.max_closures,
                   "At most this many closures per keyframe, its own and those of the scans "
                   "after it (0 = no limit; default: keyframe.max_closures)")
      ->check(CLI::NonNegativeNumber);
  command
      ->add_option("--exclusion-seconds", options.exclusion_seconds,
                   "Seconds of the recent past that are no loop, besides the exclusion window's "
                   "scans (0 = off; default: the configuration's)")
      ->check(CLI::NonNegativeNumber);
  command
      ->add_option("--exclusion-distance", options.exclusion_distance,
                   "Metres of recent travel that are no loop, by the poses the scans come with "
                   "(0 = off; default: the configuration's)")
      ->check(CLI::NonNegativeNumber);
  command
      ->add_option("--closure-order", options.closure_order,
                   "Which accepted closure of a scan comes first: inliers (most) or nearest "
                   "(shortest verified translation; default: closure_order)")
      ->check(CLI::IsMember({"inliers", "nearest"}));
  command
      ->add_option("--place-radius", options.place_radius,
                   "Metres within which match keyframes of one session are one place: one "
                   "closure per place and scan (0 = off; default: place.radius)")
      ->check(CLI::NonNegativeNumber);
  command
      ->add_option("--place-interval", options.place_interval,
                   "Seconds between two closures to one place (0 = off; default: "
                   "place.min_interval)")
      ->check(CLI::NonNegativeNumber);
  command
      ->add_option("--retarget-radius", options.retarget_radius,
                   "Metres: a closure goes to the keyframe nearest the scan among its match's "
                   "neighbours this close to it (0 = off; default: retarget_radius)")
      ->check(CLI::NonNegativeNumber);
  command
      ->add_option("--max-closure-distance", options.max_closure_distance,
                   "Metres: closures longer than this (after retargeting) are not returned (0 = "
                   "off; default: max_closure_distance)")
      ->check(CLI::NonNegativeNumber);
}

void applyKeyframeOptions(const KeyframeOptions& options, LoopDetectorConfig& config) {
  KeyframeConfig& k = config.keyframe;
  if (options.min_distance) k.min_distance = *options.min_distance;
  if (options.min_rotation_deg) k.min_rotation_deg = *options.min_rotation_deg;
  if (options.max_interval) k.max_interval = *options.max_interval;
  if (options.every_scan) k.min_distance = k.min_rotation_deg = k.max_interval = 0.0;
  if (options.max_closures) k.max_closures = *options.max_closures;
  if (options.exclusion_seconds) config.exclusion_seconds = *options.exclusion_seconds;
  if (options.exclusion_distance) config.exclusion_distance = *options.exclusion_distance;
  if (options.closure_order) config.closure_order = parseClosureOrder(*options.closure_order);
  if (options.place_radius) config.place.radius = *options.place_radius;
  if (options.place_interval) config.place.min_interval = *options.place_interval;
  if (options.retarget_radius) config.retarget_radius = *options.retarget_radius;
  if (options.max_closure_distance) config.max_closure_distance = *options.max_closure_distance;
}

}  // namespace tools
}  // namespace ilc
