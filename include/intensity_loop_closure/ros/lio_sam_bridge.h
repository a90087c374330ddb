#pragma once
/// @file lio_sam_bridge.h
/// @brief Which loop closures go to LIO-SAM (and the systems built on its code: LVI-SAM, liorf),
/// which take external loop closures as `std_msgs/Float64MultiArray [query_stamp, match_stamp]`
/// on `lio_loop/loop_closure_detection`. LIO-SAM looks up the keyframes nearest those stamps and
/// registers them itself (ICP); it skips a pair less than `historyKeyframeSearchTimeDiff` (30 s)
/// apart, and takes one external pair per loop-closure cycle (`loopClosureFrequency`, 1 Hz), so
/// the pairs it would skip are not sent and at most one is sent per `min_interval` of scan time.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace ilc {

/// @brief The bridge's rules (`~min_time_difference`, `~min_interval`, `~verified_only`).
struct LioSamBridgeConfig {
  double min_time_difference = 30.0;  ///< seconds between the two keyframes at least (LIO-SAM's
                                      ///< historyKeyframeSearchTimeDiff)
  double min_interval = 1.0;  ///< seconds of query stamps between two pairs sent (LIO-SAM takes
                              ///< one per cycle of its loop-closure thread, 1 Hz by default)
  bool verified_only = true;  ///< only closures that passed geometric verification

  /// @brief Problems with the values, each naming the parameter; empty when valid.
  std::vector<std::string> validate() const;
};

/// @brief What happened to the closures offered.
struct LioSamBridgeCounts {
  uint64_t sent = 0;
  uint64_t too_close_in_time = 0;  ///< the keyframes less than min_time_difference apart
  uint64_t rate_limited = 0;       ///< within min_interval of the last pair sent
  uint64_t unverified = 0;         ///< not verified (with verified_only)
  uint64_t out_of_order = 0;       ///< a query stamp before the last pair's (e.g. a bag restarted)
};

class LioSamBridge {
 public:
  /// @brief Throws std::invalid_argument for an invalid configuration.
  explicit LioSamBridge(const LioSamBridgeConfig& config);

  /// @brief The [query stamp, match stamp] pair to send for this closure, or nullopt (counted).
  /// Closures are offered in the order they were published (best first within a scan). A
  /// query stamp earlier than the last pair's restarts the interval (counted as out_of_order).
  std::optional<std::array<double, 2>> offer(double query_stamp, double match_stamp, bool verified);

  const LioSamBridgeCounts& counts() const { return counts_; }
  const LioSamBridgeConfig& config() const { return config_; }

 private:
  LioSamBridgeConfig config_;
  LioSamBridgeCounts counts_;
  std::optional<double> last_sent_;
};

}  // namespace ilc
