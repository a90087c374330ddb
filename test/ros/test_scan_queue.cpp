// The hand-over between the subscriber callback and the worker: bounded, never blocking the
// producer, dropping (and counting) the oldest when full, and waking the worker on close.
#include <gtest/gtest.h>

#include <chrono>
#include <future>
#include <memory>
#include <thread>

#include "intensity_loop_closure/ros/scan_queue.h"

namespace ilc {
namespace {

TEST(ScanQueue, KeepsTheNewestWhenFull) {
  ScanQueue<int> q(3);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(q.push(i), 0U);
  EXPECT_EQ(q.push(3), 1U);
  EXPECT_EQ(q.push(4), 1U);
  EXPECT_EQ(q.size(), 3U);
  EXPECT_EQ(q.dropped(), 2U);
  int v = -1;
  for (int expected : {2, 3, 4}) {
    ASSERT_TRUE(q.pop(v));
    EXPECT_EQ(v, expected);
  }
  EXPECT_EQ(q.size(), 0U);
}

TEST(ScanQueue, CapacityIsAtLeastOne) {
  ScanQueue<int> q(0);
  EXPECT_EQ(q.capacity(), 1U);
  q.push(1);
  q.push(2);
  int v = 0;
  ASSERT_TRUE(q.pop(v));
  EXPECT_EQ(v, 2);
  EXPECT_EQ(q.dropped(), 1U);
}

TEST(ScanQueue, PushNeverWaitsForABusyConsumer) {
  ScanQueue<std::shared_ptr<int>> q(2);
  // No consumer at all: 1000 pushes return at once and keep the last two.
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < 1000; ++i) q.push(std::make_shared<int>(i));
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
  EXPECT_EQ(q.dropped(), 998U);
  std::shared_ptr<int> v;
  ASSERT_TRUE(q.pop(v));
  EXPECT_EQ(*v, 998);
}

TEST(ScanQueue, PopWaitsForAnItemAndCloseWakesIt) {
  ScanQueue<int> q(2);
  auto consumer = std::async(std::launch::async, [&q] {
    int v = 0;
    const bool got = q.pop(v);
    return got ? v : -1;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  q.push(7);
  EXPECT_EQ(consumer.get(), 7);

  auto blocked = std::async(std::launch::async, [&q] {
    int v = 0;
    return q.pop(v);
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  q.close();
  ASSERT_EQ(blocked.wait_for(std::chrono::seconds(5)), std::future_status::ready);
  EXPECT_FALSE(blocked.get());
  EXPECT_EQ(q.push(1), 1U);  // after close: dropped and counted
  int v = 0;
  EXPECT_FALSE(q.pop(v));
}

TEST(ScanQueue, CloseDiscardsWaitingItemsUnlessDrained) {
  ScanQueue<int> dropping(4);
  dropping.push(1);
  dropping.push(2);
  EXPECT_EQ(dropping.close(), 0U);
  int v = 0;
  EXPECT_FALSE(dropping.pop(v));
  // process_all: the consumer gets every accepted item, in order, then false.
  ScanQueue<int> draining(4);
  draining.push(1);
  draining.push(2);
  draining.push(3);
  EXPECT_EQ(draining.close(true), 3U);
  EXPECT_EQ(draining.push(4), 1U);  // nothing is accepted after close
  for (int expected : {1, 2, 3}) {
    ASSERT_TRUE(draining.pop(v));
    EXPECT_EQ(v, expected);
  }
  EXPECT_FALSE(draining.pop(v));
}

}  // namespace
}  // namespace ilc
