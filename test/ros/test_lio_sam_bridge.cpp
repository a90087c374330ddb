// Which closures the LIO-SAM bridge sends: verified ones, whose keyframes are at least
// min_time_difference apart, at most one per min_interval of query stamps.
#include <gtest/gtest.h>

#include <stdexcept>

#include "intensity_loop_closure/ros/lio_sam_bridge.h"

namespace ilc {
namespace {

TEST(LioSamBridge, SendsVerifiedClosuresFarApartInTimeAtMostOncePerInterval) {
  LioSamBridge bridge(LioSamBridgeConfig{});  // 30 s apart, one per 1 s, verified only
  // A closure 40 s back: sent as [query, match].
  const auto first = bridge.offer(100.0, 60.0, true);
  ASSERT_TRUE(first.has_value());
  EXPECT_DOUBLE_EQ((*first)[0], 100.0);
  EXPECT_DOUBLE_EQ((*first)[1], 60.0);
  // The next scans within 1 s: rate limited; the one at 1 s is sent again.
  EXPECT_FALSE(bridge.offer(100.1, 60.1, true));
  EXPECT_FALSE(bridge.offer(100.9, 60.9, true));
  EXPECT_TRUE(bridge.offer(101.0, 61.0, true));
  // LIO-SAM skips pairs less than 30 s apart; unverified closures are not sent.
  EXPECT_FALSE(bridge.offer(150.0, 125.0, true));
  EXPECT_FALSE(bridge.offer(150.0, 100.0, false));
  // A bag played again: its stamps start over, and so does the interval.
  EXPECT_TRUE(bridge.offer(100.2, 60.0, true));
  const LioSamBridgeCounts& n = bridge.counts();
  EXPECT_EQ(n.sent, 3U);
  EXPECT_EQ(n.rate_limited, 2U);
  EXPECT_EQ(n.too_close_in_time, 1U);
  EXPECT_EQ(n.unverified, 1U);
  EXPECT_EQ(n.out_of_order, 1U);
}

TEST(LioSamBridge, AllOfThemWithTheLimitsOffAndBadLimitsRejected) {
  LioSamBridgeConfig c;
  c.min_time_difference = 0.0;
  c.min_interval = 0.0;
  c.verified_only = false;
  LioSamBridge bridge(c);
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(bridge.offer(10.0 + 0.1 * i, 9.0, i % 2 == 0));
  EXPECT_EQ(bridge.counts().sent, 5U);
  c.min_interval = -1.0;
  EXPECT_THROW(LioSamBridge{c}, std::invalid_argument);
}

}  // namespace
}  // namespace ilc
