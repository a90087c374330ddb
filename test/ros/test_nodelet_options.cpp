// The nodelet's parameters: ROS-only keys read, validated and removed; the rest handed to the
// detector's YAML reader, with errors that name the parameter, its value and what is allowed.
#include <gtest/gtest.h>

#include <string>

#include "intensity_loop_closure/ros/nodelet_options.h"

namespace ilc {
namespace {

std::string errorOf(const std::string& yaml) {
  try {
    nodeletSettingsFromYaml(YAML::Load(yaml), "parameter namespace /lc");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(NodeletOptions, DefaultsWithoutParameters) {
  const NodeletSettings s = nodeletSettingsFromYaml(YAML::Node(), "parameter namespace /lc");
  EXPECT_EQ(s.options.queue_policy, QueuePolicy::kDropOldest);
  EXPECT_EQ(s.options.queue_size, 2);
  EXPECT_EQ(s.options.fixed_frame, "");
  EXPECT_TRUE(s.options.publish_panorama);
  EXPECT_TRUE(s.options.validate().empty());
  EXPECT_EQ(s.detector.detector.exclusion_window, LoopDetectorConfig().exclusion_window);
}

TEST(NodeletOptions, ReadsRosOnlyKeysAndPassesTheRestToTheDetector) {
  const NodeletSettings s = nodeletSettingsFromYaml(
      YAML::Load("{queue_policy: process_all, fixed_frame: odom, tf_timeout: 0.5, "
                 "publish_matches: false, status_window: 50, marker_period: 1.0, "
                 "match_image_cache_mb: 8.0, sensor: vlp16, exclusion_window: 15, top_k: 3}"),
      "test");
  EXPECT_EQ(s.options.queue_policy, QueuePolicy::kProcessAll);
  EXPECT_EQ(s.options.queue_size, 1000);  // the process_all default
  EXPECT_EQ(s.options.fixed_frame, "odom");
  EXPECT_DOUBLE_EQ(s.options.tf_timeout, 0.5);
  EXPECT_FALSE(s.options.publish_matches);
  EXPECT_EQ(s.options.status_window, 50);
  EXPECT_DOUBLE_EQ(s.options.marker_period, 1.0);
  EXPECT_DOUBLE_EQ(s.options.match_image_cache_mb, 8.0);
  EXPECT_EQ(s.detector.detector.exclusion_window, 15);
  EXPECT_EQ(s.detector.detector.top_k, 3);
  EXPECT_EQ(s.detector.preset.name, "vlp16");
  EXPECT_EQ(s.detector.detector.projection.height, 16);
}

TEST(NodeletOptions, WhatDynamicReconfigureLeftIsNotConfiguration) {
  // The values an earlier run's dynamic_reconfigure server wrote under ~reconfigure: a restart
  // starts from the files, and the keys are not refused as unknown.
  const NodeletSettings s = nodeletSettingsFromYaml(
      YAML::Load("{top_k: 3, reconfigure: {top_k: 9, min_inliers: 40, publish_panorama: false}}"),
      "test");
  EXPECT_EQ(s.detector.detector.top_k, 3);
  EXPECT_EQ(s.detector.detector.verifier.min_inliers, LoopDetectorConfig().verifier.min_inliers);
  EXPECT_TRUE(s.options.publish_panorama);
}

TEST(NodeletOptions, ExplicitQueueSizeWins) {
  EXPECT_EQ(nodeletSettingsFromYaml(YAML::Load("{queue_policy: process_all, queue_size: 7}"), "t")
                .options.queue_size,
            7);
  EXPECT_EQ(nodeletSettingsFromYaml(YAML::Load("{queue_size: 1}"), "t").options.queue_size, 1);
}

TEST(NodeletOptions, ErrorsNameParameterValueAndAllowedValues) {
  std::string e = errorOf("{queue_policy: fifo}");
  EXPECT_NE(e.find("parameter namespace /lc"), std::string::npos) << e;
  EXPECT_NE(e.find("queue_policy = fifo is not allowed (drop_oldest, process_all)"),
            std::string::npos)
      << e;
  e = errorOf("{queue_size: 0}");
  EXPECT_NE(e.find("queue_size = 0 is not allowed (an integer from 1 to 100000)"),
            std::string::npos)
      << e;
  e = errorOf("{queue_size: many}");
  EXPECT_NE(e.find("queue_size = many is not allowed"), std::string::npos) << e;
  e = errorOf("{tf_timeout: -1.0}");
  EXPECT_NE(e.find("tf_timeout = -1 is not allowed (0 to 10 seconds)"), std::string::npos) << e;
  e = errorOf("{publish_panorama: maybe}");
  EXPECT_NE(e.find("publish_panorama = maybe is not allowed (true or false)"), std::string::npos)
      << e;
  e = errorOf("{fixed_frame: /odom}");
  EXPECT_NE(e.find("fixed_frame = /odom is not allowed"), std::string::npos) << e;
  e = errorOf("{status_window: 0}");
  EXPECT_NE(e.find("status_window = 0"), std::string::npos) << e;
}

TEST(NodeletOptions, DetectorErrorsComeFromTheSharedReader) {
  // An unknown key: the loader names it; the nodelet adds its own parameters to the list.
  std::string e = errorOf("{queue_sise: 3}");
  EXPECT_NE(e.find("queue_sise"), std::string::npos) << e;
  EXPECT_NE(e.find("queue_size, queue_policy"), std::string::npos) << e;
  // A bad value of a detector key: named with its value.
  e = errorOf("{index: kdtree}");
  EXPECT_NE(e.find("index"), std::string::npos) << e;
  EXPECT_NE(e.find("kdtree"), std::string::npos) << e;
  EXPECT_NE(e.find("hbst"), std::string::npos) << e;
  e = errorOf("{sensor: hdl32}");
  EXPECT_NE(e.find("hdl32"), std::string::npos) << e;
  e = errorOf("{top_k: 0}");
  EXPECT_NE(e.find("top_k"), std::string::npos) << e;
}

TEST(NodeletOptions, QueuePolicyNames) {
  EXPECT_EQ(parseQueuePolicy("drop_oldest"), QueuePolicy::kDropOldest);
  EXPECT_EQ(parseQueuePolicy("process_all"), QueuePolicy::kProcessAll);
  EXPECT_EQ(toString(QueuePolicy::kProcessAll), "process_all");
  EXPECT_THROW(parseQueuePolicy("lifo"), std::invalid_argument);
}

}  // namespace
}  // namespace ilc
