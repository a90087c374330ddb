#include "intensity_loop_closure/ros/lio_sam_bridge.h"

#include <cmath>

#include "intensity_loop_closure/common/config_problems.h"

namespace ilc {

std::vector<std::string> LioSamBridgeConfig::validate() const {
  std::vector<std::string> p;
  if (!(min_time_difference >= 0.0 && min_time_difference <= 1e6))
    p.push_back(describeProblem("min_time_difference", min_time_difference, "0 to 1e6 seconds"));
  if (!(min_interval >= 0.0 && min_interval <= 3600.0))
    p.push_back(describeProblem("min_interval", min_interval, "0 to 3600 seconds"));
  return p;
}

LioSamBridge::LioSamBridge(const LioSamBridgeConfig& config) : config_(config) {
  throwIfProblems(config_.validate(), "LIO-SAM bridge");
}

std::optional<std::array<double, 2>> LioSamBridge::offer(double query_stamp, double match_stamp,
                                                         bool verified) {
  if (config_.verified_only && !verified) {
    ++counts_.unverified;
    return std::nullopt;
  }
  if (!(std::fabs(query_stamp - match_stamp) >= config_.min_time_difference)) {
    ++counts_.too_close_in_time;
    return std::nullopt;
  }
  if (last_sent_) {
    if (query_stamp < *last_sent_) {
      ++counts_.out_of_order;
      last_sent_.reset();
    } else if (query_stamp - *last_sent_ < config_.min_interval) {
      ++counts_.rate_limited;
      return std::nullopt;
    }
  }
  last_sent_ = query_stamp;
  ++counts_.sent;
  return std::array<double, 2>{query_stamp, match_stamp};
}

}  // namespace ilc
