// Keyframe panoramas for the matches image: lossless, within the byte budget, oldest dropped.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "intensity_loop_closure/ros/panorama_cache.h"

namespace ilc {
namespace {

cv::Mat noise(int seed) {
  cv::Mat m(64, 1024, CV_8UC1);
  cv::RNG rng(static_cast<uint64>(seed));
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  return m;
}

TEST(PanoramaCache, ReturnsTheSameImage) {
  PanoramaCache cache(16U << 20);
  const cv::Mat a = noise(1);
  cache.put(5, a);
  const cv::Mat b = cache.get(5);
  ASSERT_EQ(b.type(), CV_8UC1);
  ASSERT_EQ(b.size(), a.size());
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_TRUE(cache.get(6).empty());
  EXPECT_GT(cache.bytes(), 0U);
}

TEST(PanoramaCache, DropsTheOldestBeyondTheBudget) {
  // Noise does not compress: each entry takes about 64 KiB.
  PanoramaCache cache(3 * 70 * 1024);
  for (uint64_t id = 0; id < 10; ++id) cache.put(id, noise(static_cast<int>(id)));
  EXPECT_LE(cache.bytes(), cache.budget());
  EXPECT_EQ(cache.size(), 3U);
  for (uint64_t id = 0; id < 7; ++id) EXPECT_FALSE(cache.contains(id)) << id;
  for (uint64_t id = 7; id < 10; ++id) EXPECT_TRUE(cache.contains(id)) << id;
}

TEST(PanoramaCache, ReplacingAnIdKeepsTheAccountRight) {
  PanoramaCache cache(1U << 20);
  cache.put(1, noise(1));
  const std::size_t one = cache.bytes();
  cache.put(1, noise(2));
  EXPECT_EQ(cache.size(), 1U);
  EXPECT_NEAR(static_cast<double>(cache.bytes()), static_cast<double>(one),
              0.05 * static_cast<double>(one));
  EXPECT_EQ(cv::norm(cache.get(1), noise(2), cv::NORM_INF), 0.0);
}

TEST(PanoramaCache, ZeroBudgetKeepsNothingAndWrongTypesThrow) {
  PanoramaCache none(0);
  none.put(1, noise(1));
  EXPECT_EQ(none.size(), 0U);
  PanoramaCache cache(1U << 20);
  EXPECT_THROW(cache.put(1, cv::Mat(4, 4, CV_32FC1, cv::Scalar(0))), std::invalid_argument);
}

}  // namespace
}  // namespace ilc
