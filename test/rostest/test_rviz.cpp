// rviz with the package's configuration under Xvfb while the revisit bags play into the nodelet:
// rviz starts, subscribes to panorama, matches and loop_markers (as `rostopic info` would list
// it), and renders them; the screenshot is checked and kept ($ILC_RVIZ_SCREENSHOT, else the
// test's temporary folder). Skipped when rviz, xvfb-run or import are not installed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <ros/ros.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "intensity_loop_closure/LoopClosureArray.h"
#include "revisit_bags.h"
#include "rostest_support.h"

namespace ilc {
namespace test {
namespace {

TEST(Rviz, SubscribesAndRendersWhileABagPlays) {
  for (const char* program : {"rviz", "xvfb-run", "import"}) {
    if (!onPath(program)) {
      GTEST_SKIP() << program << " is not installed (scripts/setup.sh --gui installs rviz, xvfb, "
                   << "xauth and imagemagick); the rviz test is skipped";
    }
  }
  ros::NodeHandle pnh("~");
  std::string config;
  ASSERT_TRUE(pnh.getParam("rviz_config", config));
  const ScopedTempDir tmp("rviz");
  const std::string& dir = tmp.path();
  const char* keep = std::getenv("ILC_RVIZ_SCREENSHOT");
  const std::string shot = keep != nullptr ? keep : dir + "/rviz.png";
  const std::string trigger = dir + "/take_screenshot";
  const std::string script = dir + "/rviz.sh";
  {
    // rviz in the background, the screenshot when the test asks for it, from inside Xvfb.
    std::ofstream s(script);
    s << "rviz -d '" << config << "' __name:=rviz_under_test &\n"
      << "pid=$!\n"
      << "while [ ! -f '" << trigger << "' ]; do sleep 0.2; done\n"
      << "import -window root '" << shot << "'\n"
      << "kill -INT $pid; wait $pid\n";
  }
  const RevisitBags bags = writeRevisitBags(dir);
  ChildProcess rviz({"xvfb-run", "-a", "-s", "-screen 0 1280x1024x24", "bash", script},
                    dir + "/rviz.log");
  for (const char* topic : {"/panorama", "/matches", "/loop_markers", "/path"}) {
    EXPECT_TRUE(waitForSubscriber(topic, "rviz", 90.0))
        << "rviz did not subscribe to " << topic << "\n"
        << rviz.output();
  }
  ASSERT_TRUE(rviz.running()) << rviz.output();
  ros::NodeHandle nh;
  Collector<intensity_loop_closure::LoopClosureArray> results(nh, "/loop_closures");
  ASSERT_TRUE(waitForSubscriber("/points", "/lc_manager", 60.0));
  const std::string remap = bags.topic + ":=/points";
  ASSERT_TRUE(playBag(bags.first.path, {remap}));
  ASSERT_TRUE(playBag(bags.second.path, {remap}));
  const std::size_t n = bags.first.stamps.size() + bags.second.stamps.size();
  ASSERT_TRUE(spinUntil([&] { return results.size() >= n; }, 120.0));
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
  // The backend's path is drawn in the 3D view (the upper right of the window): pixels of its
  // colour (config/loop_closure.rviz: RGB 0 230 0), which no marker of session 1 or loop edge
  // comes near (session 1 is blue, loop edges red).
  const cv::Mat view = img(cv::Rect(img.cols * 2 / 7, img.rows / 16, img.cols * 5 / 7 - 10,
                                    img.rows * 7 / 16));
  int drawn = 0;  // green well above red and blue: the line, also where it is blended
  for (int r = 0; r < view.rows; ++r) {
    for (int c = 0; c < view.cols; ++c) {
      const cv::Vec3b& p = view.at<cv::Vec3b>(r, c);  // BGR
      if (p[1] >= 120 && p[1] - std::max(p[0], p[2]) >= 80) ++drawn;
    }
  }
  std::printf("rviz screenshot: %d pixels of the path's colour\n", drawn);
  EXPECT_GT(drawn, 20);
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
