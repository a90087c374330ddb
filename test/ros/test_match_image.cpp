// The matches image: query panel over match panel, rows scaled for short panoramas, one line per
// inlier pair from the query keypoint to the match keypoint.
#include <gtest/gtest.h>

#include <cmath>

#include <opencv2/core.hpp>

#include "intensity_loop_closure/ros/match_image.h"

namespace ilc {
namespace {

TEST(MatchImage, LayoutScalesShortPanoramas) {
  EXPECT_EQ(matchImageLayout(16).row_scale, 8);
  EXPECT_EQ(matchImageLayout(32).row_scale, 4);
  EXPECT_EQ(matchImageLayout(64).row_scale, 2);
  EXPECT_EQ(matchImageLayout(128).row_scale, 1);
  const MatchImageLayout l = matchImageLayout(64);
  EXPECT_EQ(l.match_top, l.query_top + 128 + l.gap);
  // Pixel centres: row 0 of a x2 panel covers image rows top and top + 1.
  EXPECT_FLOAT_EQ(toImagePoint({10.0f, 0.0f}, l, 100).y, 100.5f);
  EXPECT_FLOAT_EQ(toImagePoint({10.0f, 3.0f}, l, 100).x, 10.0f);
}

TEST(MatchImage, DrawsPanelsAndInlierLines) {
  const cv::Mat query(64, 1024, CV_8UC1, cv::Scalar(0));
  const cv::Mat match(64, 1024, CV_8UC1, cv::Scalar(200));
  MatchImageInput in;
  in.query = query;
  in.match = match;
  in.query_pixels = {{100.0f, 10.0f}, {500.0f, 20.0f}};
  in.match_pixels = {{120.0f, 12.0f}, {900.0f, 40.0f}};
  in.pairs = {{0, 0}, {5, 1}};  // the second pair is out of range: skipped
  in.caption = "query 7 <-> match 2";
  const cv::Mat img = drawLoopMatches(in);
  const MatchImageLayout l = matchImageLayout(64);
  ASSERT_EQ(img.type(), CV_8UC3);
  EXPECT_EQ(img.cols, 1024);
  EXPECT_EQ(img.rows, l.match_top + 128);
  // The match panel is grey 200 away from the drawing, the query panel black.
  EXPECT_EQ(img.at<cv::Vec3b>(l.match_top + 120, 700), cv::Vec3b(200, 200, 200));
  EXPECT_EQ(img.at<cv::Vec3b>(l.query_top + 100, 800), cv::Vec3b(0, 0, 0));
  // The line of pair (0, 0) passes the midpoint of its two ends.
  const cv::Point2f a = toImagePoint(in.query_pixels[0], l, l.query_top);
  const cv::Point2f b = toImagePoint(in.match_pixels[0], l, l.match_top);
  const cv::Point mid(static_cast<int>(std::lround(0.5f * (a.x + b.x))),
                      static_cast<int>(std::lround(0.5f * (a.y + b.y))));
  int coloured = 0;
  for (int dx = -1; dx <= 1; ++dx) {
    const cv::Vec3b p = img.at<cv::Vec3b>(mid.y, mid.x + dx);
    coloured += (p[1] > 100 && p[0] < 100) ? 1 : 0;  // the first palette colour is green
  }
  EXPECT_GT(coloured, 0);
  // Nothing is drawn towards the skipped pair's match keypoint.
  const cv::Point2f far = toImagePoint(in.match_pixels[1], l, l.match_top);
  EXPECT_EQ(img.at<cv::Vec3b>(static_cast<int>(far.y), static_cast<int>(far.x)),
            cv::Vec3b(200, 200, 200));
}

TEST(MatchImage, MissingMatchPanoramaIsADarkPanel) {
  MatchImageInput in;
  in.query = cv::Mat(16, 1024, CV_8UC1, cv::Scalar(255));
  const cv::Mat img = drawLoopMatches(in);
  const MatchImageLayout l = matchImageLayout(16);
  EXPECT_EQ(img.rows, l.match_top + 128);
  EXPECT_EQ(img.at<cv::Vec3b>(l.query_top + 64, 500), cv::Vec3b(255, 255, 255));
  EXPECT_EQ(img.at<cv::Vec3b>(l.match_top + 20, 900), cv::Vec3b(40, 40, 40));
}

TEST(MatchImage, RejectsBadInput) {
  MatchImageInput in;
  EXPECT_THROW(drawLoopMatches(in), std::invalid_argument);
  in.query = cv::Mat(16, 1024, CV_8UC1, cv::Scalar(0));
  in.match = cv::Mat(16, 512, CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(drawLoopMatches(in), std::invalid_argument);
}

}  // namespace
}  // namespace ilc
