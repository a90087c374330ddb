#include <gtest/gtest.h>

#include "intensity_loop_closure/ros/timing_window.h"

namespace ilc {
namespace {

TEST(TimingWindow, EmptyIsZero) {
  TimingWindow w(10);
  EXPECT_EQ(w.size(), 0U);
  EXPECT_EQ(w.median(), 0.0);
  EXPECT_EQ(w.percentile(0.95), 0.0);
  EXPECT_EQ(w.max(), 0.0);
}

TEST(TimingWindow, MedianAndNearestRankPercentile) {
  TimingWindow w(100);
  for (int i = 100; i >= 1; --i) w.add(i);  // 1..100, added out of order
  EXPECT_DOUBLE_EQ(w.median(), 50.5);
  EXPECT_DOUBLE_EQ(w.percentile(0.95), 95.0);
  EXPECT_DOUBLE_EQ(w.percentile(1.0), 100.0);
  EXPECT_DOUBLE_EQ(w.percentile(0.0), 1.0);
  EXPECT_DOUBLE_EQ(w.max(), 100.0);
  TimingWindow odd(5);
  for (double v : {3.0, 1.0, 2.0}) odd.add(v);
  EXPECT_DOUBLE_EQ(odd.median(), 2.0);
  EXPECT_DOUBLE_EQ(odd.percentile(0.95), 3.0);
}

TEST(TimingWindow, KeepsOnlyTheMostRecentSamples) {
  TimingWindow w(4);
  for (double v : {100.0, 100.0, 100.0, 1.0, 2.0, 3.0, 4.0}) w.add(v);
  EXPECT_EQ(w.size(), 4U);
  EXPECT_DOUBLE_EQ(w.max(), 4.0);
  EXPECT_DOUBLE_EQ(w.median(), 2.5);
}

}  // namespace
}  // namespace ilc
