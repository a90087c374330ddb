// rviz with the package's configuration under Xvfb while the revisit bags play into the nodelet,
// all in one namespace (the config's topics are relative): rviz starts, subscribes to the
// namespace's panorama, matches, loop_markers, path and odometry_path (as
// `rostopic info` would list it), and renders them; the screenshot is checked and kept
// ($ILC_RVIZ_SCREENSHOT, else the test's temporary folder). Skipped when rviz, xvfb-run or
// import are not installed, unless ILC_REQUIRE_GUI is set.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <ros/ros.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "intensity_loop_closure/LoopClosureArray.h"
#include "revisit_bags.h"
#include "rostest_support.h"

namespace ilc {
namespace test {
namespace {

TEST(Rviz, SubscribesAndRendersWhileABagPlays) {
  // CI sets ILC_REQUIRE_GUI (after scripts/setup.sh --gui): there a missing program fails.
  const bool required = std::getenv("ILC_REQUIRE_GUI") != nullptr;
  for (const char* program : {"rviz", "xvfb-run", "import"}) {
    if (!onPath(program)) {
      if (required) FAIL() << program << " is not installed and ILC_REQUIRE_GUI is set";
      GTEST_SKIP() << program << " is not installed (scripts/setup.sh --gui installs rviz, xvfb, "
                   << "xauth and imagemagick); the rviz test is skipped";
    }
  }
  ros::NodeHandle pnh("~");
  std::string config, ns;
  ASSERT_TRUE(pnh.getParam("rviz_config", config));
  ASSERT_TRUE(pnh.getParam("ns", ns));  // of the nodelet, the backend and rviz
  const std::string prefix = "/" + ns;
  const ScopedTempDir tmp("rviz");
  const std::string& dir = tmp.path();
  const char* keep = std::getenv("ILC_RVIZ_SCREENSHOT");
  const std::string shot = keep != nullptr ? keep : dir + "/rviz.png";
  const std::string trigger = dir + "/take_screenshot";
  const std::string script = dir + "/rviz.sh";
  {
    // rviz in the background, the screenshot when the test asks for it, from inside Xvfb.
    std::ofstream s(script);
    s << "rviz -d '" << config << "' __name:=rviz_under_test __ns:=" << ns << " &\n"
      << "pid=$!\n"
      << "while [ ! -f '" << trigger << "' ]; do sleep 0.2; done\n"
      << "import -window root '" << shot << "'\n"
      << "kill -INT $pid; wait $pid\n";
  }
  const RevisitBags bags = writeRevisitBags(dir);
  ChildProcess rviz({"xvfb-run", "-a", "-s", "-screen 0 1280x1024x24", "bash", script},
                    dir + "/rviz.log");
  for (const char* topic : {"/panorama", "/matches", "/loop_markers", "/path", "/odometry_path"}) {
    EXPECT_TRUE(waitForSubscriber(prefix + topic, "rviz", 90.0))
        << "rviz did not subscribe to " << topic << "\n"
        << rviz.output();
  }
  ASSERT_TRUE(rviz.running()) << rviz.output();
  ros::NodeHandle nh;
  Collector<intensity_loop_closure::LoopClosureArray> results(nh, prefix + "/loop_closures");
  ASSERT_TRUE(waitForSubscriber(prefix + "/points", "/lc_manager", 60.0));
  const std::string remap = bags.topic + ":=" + prefix + "/points";
  ASSERT_TRUE(playBag(bags.first.path, {remap}));
  ASSERT_TRUE(playBag(bags.second.path, {remap}));
  const std::size_t n = bags.first.stamps.size() + bags.second.stamps.size();
  ASSERT_TRUE(spinUntil([&] { return results.size() >= n; }, 120.0));
  std::size_t closures = 0;
  for (const auto& m : results.messages()) closures += m->closures.size();
  spinUntil([] { return false; }, 3.0);  // rviz draws the last messages
  std::ofstream(trigger).put('\n');
  ASSERT_TRUE(spinUntil([&] { return !rviz.running(); }, 60.0)) << rviz.output();
  ASSERT_TRUE(std::filesystem::exists(shot)) << rviz.output();
  const cv::Mat img = cv::imread(shot, cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 1280);
  EXPECT_EQ(img.rows, 1024);
  // Not a blank screen: rviz's window with the images and markers has many distinct values.
  cv::Scalar mean, stddev;
  cv::meanStdDev(img, mean, stddev);
  EXPECT_GT(stddev[0] + stddev[1] + stddev[2], 30.0);
  // The panes of config/loop_closure.rviz at 1280 x 1024: the 3D view upper right, the matches
  // image across the middle, the panorama at the bottom.
  const cv::Mat view =
      img(cv::Rect(img.cols * 2 / 7, img.rows / 16, img.cols * 5 / 7 - 10, img.rows * 7 / 16));
  const cv::Mat matches = img(cv::Rect(0, img.rows * 53 / 100, img.cols, img.rows * 27 / 100));
  const cv::Mat panorama = img(cv::Rect(0, img.rows * 86 / 100, img.cols, img.rows * 10 / 100));
  // Pixels of @p view whose BGR value @p is accepts.
  const auto count = [](const cv::Mat& pane, const auto& is) {
    int n = 0;
    for (int r = 0; r < pane.rows; ++r) {
      for (int c = 0; c < pane.cols; ++c) n += is(pane.at<cv::Vec3b>(r, c)) ? 1 : 0;
    }
    return n;
  };
  // 3D view, each in the colour config/loop_closure.rviz or loop_markers.cpp gives it, all far
  // from the grid (160 160 164) and the background (48): the backend's path (0 230 0, green well
  // above red and blue, also where blended), the odometry path under it (255 255 255, wider),
  // session 1's keyframes (0.2 0.6 1.0: blue) and, when closures were published, the loop
  // edges (1.0 0.1 0.1: red).
  const int green = count(
      view, [](const cv::Vec3b& p) { return p[1] >= 120 && p[1] - std::max(p[0], p[2]) >= 80; });
  const int white =
      count(view, [](const cv::Vec3b& p) { return p[0] >= 235 && p[1] >= 235 && p[2] >= 235; });
  const int blue = count(view, [](const cv::Vec3b& p) {
    return p[0] >= 200 && p[2] <= 110 && p[1] >= 100 && p[1] <= 200;
  });
  const int red =
      count(view, [](const cv::Vec3b& p) { return p[2] >= 200 && p[1] <= 80 && p[0] <= 80; });
  // The images: not uniform (a uniform pane has a standard deviation below 1 grey level), and
  // the matches image has its coloured match lines (saturated pixels, which a grey panorama
  // never has).
  const auto greySd = [](const cv::Mat& pane) {
    cv::Mat grey;
    cv::cvtColor(pane, grey, cv::COLOR_BGR2GRAY);
    cv::Scalar m, sd;
    cv::meanStdDev(grey, m, sd);
    return sd[0];
  };
  const int lines = count(matches, [](const cv::Vec3b& p) {
    return std::max({p[0], p[1], p[2]}) - std::min({p[0], p[1], p[2]}) >= 100;
  });
  std::printf(
      "rviz screenshot: 3D view: %d path, %d odometry, %d keyframe, %d loop-edge pixels "
      "(%zu closures published); matches pane sd %.1f, %d line pixels; panorama pane sd "
      "%.1f\n",
      green, white, blue, red, closures, greySd(matches), lines, greySd(panorama));
  EXPECT_GT(green, 20);
  EXPECT_GT(white, 20);
  EXPECT_GT(blue, 20);
  if (closures > 0) {
    EXPECT_GT(red, 0);
  }
  EXPECT_GT(greySd(matches), 10.0);
  EXPECT_GT(lines, 100);
  EXPECT_GT(greySd(panorama), 10.0);
  std::printf("rviz screenshot: %s\n", shot.c_str());
}

}  // namespace
}  // namespace test
}  // namespace ilc

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_rviz");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
