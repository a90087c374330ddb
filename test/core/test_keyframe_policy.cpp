/// Tests of the keyframe policy (KeyframeConfig) and the exclusion window in seconds and metres
/// travelled: which scans become keyframes, that the others are still queried, that a closure
/// of such a scan is handed on to the last keyframe with the right transform and covariance
/// (checked against the true relative pose and a Monte-Carlo covariance), and that a robot
/// standing still does not close loops with itself. Real KITTI scans (../shared/data).

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "intensity_loop_closure/detector/loop_detector.h"
#include "test_data.h"

namespace ilc {
namespace {

using test::poseXYYaw;
using test::seenFrom;

double rotationDeg(const Eigen::Matrix3d& r) { return Eigen::AngleAxisd(r).angle() * 180.0 / M_PI; }

LoopDetectorConfig kittiConfig() {
  LoopDetectorConfig c;
  c.projection = test::sensorPreset("hdl64e");
  c.features = FeatureConfig::paperPreset(ExtractorType::kOrb);
  c.features.vertical_upsample = 2;
  return c;
}

/// Which of @p n scans become keyframes, given as features without keypoints (the policy looks
/// at stamps and poses only).
std::vector<bool> keyframesOf(LoopDetectorConfig config, const std::vector<double>& stamps,
                              const std::vector<std::optional<Eigen::Isometry3d>>& poses) {
  LoopDetector detector(config);
  std::vector<bool> kept;
  for (std::size_t i = 0; i < stamps.size(); ++i) {
    const DetectionResult r = detector.processFeatures(Features{}, stamps[i], poses[i]);
    EXPECT_EQ(r.inserted, r.keyframe) << "scan " << i;
    EXPECT_EQ(r.keyframe_id, detector.size() - (r.inserted ? 1 : 0)) << "scan " << i;
    kept.push_back(r.keyframe);
  }
  std::size_t non = 0;
  for (const bool k : kept) non += k ? 0 : 1;
  EXPECT_EQ(detector.status().scans, stamps.size());
  EXPECT_EQ(detector.status().non_keyframes, non);
  EXPECT_EQ(detector.size(), stamps.size() - non);
  return kept;
}

TEST(KeyframePolicy, KeepsAScanThatMovedOrTurnedEnoughOrAfterTheIntervalWithoutAPose) {
  LoopDetectorConfig config;
  config.keyframe.min_distance = 2.0;
  config.keyframe.min_rotation_deg = 10.0;
  config.keyframe.max_interval = 0.95;
  std::vector<double> stamps;
  std::vector<std::optional<Eigen::Isometry3d>> poses;
  // 0.5 m per scan: every fourth scan has moved 2 m from the last keyframe.
  for (int i = 0; i < 9; ++i) {
    stamps.push_back(0.1 * i);
    poses.push_back(poseXYYaw(0.5 * i, 0.0, 0.0));
  }
  // Standing at 4 m and turning 3 degrees per scan: 10 degrees at the fourth.
  for (int i = 1; i <= 4; ++i) {
    stamps.push_back(0.9 + 0.1 * i);
    poses.push_back(poseXYYaw(4.0, 0.0, 3.0 * i));
  }
  // No pose: a keyframe once 0.95 s have passed since the last one (1.3 s): at 2.3 s.
  for (int i = 1; i <= 12; ++i) {
    stamps.push_back(1.3 + 0.1 * i);
    poses.push_back(std::nullopt);
  }
  // A pose again, the last keyframe has none: a keyframe. Then the clock goes back: another.
  stamps.push_back(2.6);
  poses.push_back(poseXYYaw(4.0, 0.0, 12.0));
  stamps.push_back(0.0);
  poses.push_back(poseXYYaw(4.0, 0.0, 12.0));
  const std::vector<bool> kept = keyframesOf(config, stamps, poses);
  std::vector<bool> expected(kept.size(), false);
  for (const int i : {0, 4, 8, 12, 22, 25, 26}) expected[static_cast<std::size_t>(i)] = true;
  EXPECT_EQ(kept, expected);

  // Every criterion off (the default): every scan is a keyframe.
  const std::vector<bool> all = keyframesOf(LoopDetectorConfig{}, stamps, poses);
  EXPECT_EQ(all, std::vector<bool>(kept.size(), true));
  // Distance only: turning in place keeps nothing.
  config.keyframe.min_rotation_deg = 0.0;
  const std::vector<bool> distance_only = keyframesOf(config, stamps, poses);
  EXPECT_FALSE(distance_only[12]);
}

TEST(KeyframePolicy, ValidationNamesTheKeys) {
  LoopDetectorConfig config;
  config.keyframe.min_distance = -1.0;
  config.keyframe.max_interval = std::nan("");
  config.exclusion_distance = -2.0;
  const std::vector<std::string> problems = config.validate();
  auto mentions = [&](const std::string& key) {
    for (const std::string& p : problems) {
      if (p.find(key) != std::string::npos) return true;
    }
    return false;
  };
  EXPECT_TRUE(mentions("keyframe.min_distance"));
  EXPECT_TRUE(mentions("keyframe.max_interval"));
  EXPECT_TRUE(mentions("exclusion_distance"));
  EXPECT_FALSE(mentions("keyframe.min_rotation_deg"));
}

class KeyframePolicyTest : public ::testing::Test {
 protected:
  void SetUp() override { ILC_SHARED_DATA_OR_SKIP(data_); }
  std::string data_;
};

TEST_F(KeyframePolicyTest, AStandingRobotClosesNoLoopWithItselfWithTheExclusionByDistance) {
  // The same real scan again and again at one pose, 0.1 s apart: only the first is a keyframe.
  // After the exclusion window's 3 scans the others find it and verification accepts it, but a
  // closure to the last keyframe itself is left out (the odometry says as much).
  const PointBuffer scan = test::loadKittiScan(0);
  const Eigen::Isometry3d pose = poseXYYaw(3.0, 1.0, 30.0);
  LoopDetectorConfig config = kittiConfig();
  config.exclusion_window = 3;
  config.keyframe.min_distance = 1.0;
  // Per scan: candidates verification accepted, closures returned, closures left out.
  struct Counts {
    std::vector<std::size_t> accepted, closures, suppressed;
  };
  auto run = [&](const LoopDetectorConfig& c) {
    LoopDetector detector(c);
    Counts n;
    for (int i = 0; i < 6; ++i) {
      const DetectionResult r = detector.process(scan.view(), 0.1 * i, pose);
      EXPECT_EQ(r.keyframe, i == 0) << "scan " << i;
      EXPECT_TRUE(r.queried);
      std::size_t accepted = 0;
      for (const LoopCandidate& k : r.candidates) accepted += k.accepted ? 1 : 0;
      n.accepted.push_back(accepted);
      n.closures.push_back(r.loop_closures.size());
      n.suppressed.push_back(r.closures_suppressed);
    }
    EXPECT_EQ(detector.size(), 1U);
    EXPECT_EQ(detector.status().keyframes_promoted, 0U);
    return n;
  };
  const std::vector<std::size_t> none(6, 0);
  const Counts window = run(config);
  EXPECT_EQ(window.accepted, (std::vector<std::size_t>{0, 0, 0, 0, 1, 1}));
  EXPECT_EQ(window.suppressed, (std::vector<std::size_t>{0, 0, 0, 0, 1, 1}));
  EXPECT_EQ(window.closures, none);
  // The exclusion by distance or by time leaves keyframe 0 out of retrieval altogether.
  LoopDetectorConfig by_distance = config;
  by_distance.exclusion_distance = 5.0;
  EXPECT_EQ(run(by_distance).accepted, none);
  LoopDetectorConfig by_seconds = config;
  by_seconds.exclusion_seconds = 0.45;  // scan 5 at 0.5 s is outside it
  EXPECT_EQ(run(by_seconds).accepted, (std::vector<std::size_t>{0, 0, 0, 0, 0, 1}));
  // With every scan a keyframe, the exclusion by distance still holds (scan 5 would find 0 and 1).
  LoopDetectorConfig every = by_distance;
  every.keyframe = KeyframeConfig{};
  LoopDetector detector(every);
  for (int i = 0; i < 6; ++i) {
    const DetectionResult r = detector.process(scan.view(), 0.1 * i, pose);
    EXPECT_TRUE(r.candidates.empty()) << "scan " << i;
  }
  EXPECT_EQ(detector.size(), 6U);
}

/// A place seen first at the origin (keyframe 0), two unrelated places, then the first place
/// again from a pose 1 m / 90 degrees away, by a scan that moved too little from the last
/// keyframe to be one (keyframe.min_distance 40 m). The odometry's poses are elsewhere: only
/// their relative motion counts.
struct Revisit {
  std::vector<PointBuffer> scans;
  std::vector<Eigen::Isometry3d> odometry;
  Eigen::Isometry3d offset = poseXYYaw(1.0, 0.0, 90.0);  ///< of the revisit in the first frame
};

Revisit revisit() {
  Revisit r;
  const PointBuffer place = test::loadKittiScan(0);
  r.scans = {place, test::loadKittiRevisitScan(850), test::loadKittiRevisitScan(88),
             seenFrom(place, r.offset)};
  // 50 m between keyframes, and the revisit 25.5 m and 10 degrees from the last: a long lever
  // arm, so that the rotation's uncertainty shows in the handed-on translation's.
  r.odometry = {poseXYYaw(0, 0, 0), poseXYYaw(50, 0, 5), poseXYYaw(100, 0, 0),
                poseXYYaw(125, 5, 10.0)};
  return r;
}

TEST_F(KeyframePolicyTest, AClosureOfANonKeyframeScanIsHandedOnToTheLastKeyframe) {
  const Revisit rv = revisit();
  LoopDetectorConfig config = kittiConfig();
  config.exclusion_window = 1;
  config.keyframe.min_distance = 40.0;
  // The made-up odometry puts the revisit 125 m from the place it sees after 125 m of travel:
  // odometry_check would rightly refuse that closure (its own test: test_closure_flow).
  config.odometry_check.max_drift = 0.0;
  LoopDetector detector(config);
  DetectionResult r;
  for (std::size_t i = 0; i < rv.scans.size(); ++i) {
    r = detector.process(rv.scans[i].view(), 10.0 * static_cast<double>(i), rv.odometry[i]);
    EXPECT_EQ(r.keyframe, i < 3) << "scan " << i;
  }
  EXPECT_EQ(detector.size(), 3U);
  EXPECT_FALSE(r.inserted);
  ASSERT_EQ(r.loop_closures.size(), 1U);
  const LoopClosure& c = r.loop_closures[0];
  EXPECT_EQ(c.match_id, 0U);
  EXPECT_TRUE(c.handed_on);
  EXPECT_EQ(c.query_id, 2U);
  EXPECT_DOUBLE_EQ(c.query_stamp, 20.0);
  EXPECT_DOUBLE_EQ(c.scan_stamp, 30.0);
  EXPECT_EQ(detector.status().closures_handed_on, 1U);
  EXPECT_EQ(detector.status().keyframes_promoted, 0U);

  // Truth: the revisit scan is at `offset` in keyframe 0's frame, and keyframe 2 is where the
  // odometry's motion from the scan puts it.
  const Eigen::Isometry3d truth = rv.offset * rv.odometry[3].inverse() * rv.odometry[2];
  const double t_err = (c.transform.translation() - truth.translation()).norm();
  const double r_err = rotationDeg(c.transform.linear().transpose() * truth.linear());
  std::cout << "handed-on closure: translation error " << t_err << " m, rotation error " << r_err
            << " deg (bounds 0.15 m, 1 deg)\n";
  EXPECT_LT(t_err, 0.15);
  EXPECT_LT(r_err, 1.0);

  // The scan's own closure (every scan a keyframe) and a Monte-Carlo image of its covariance:
  // perturbations on the left of T_mq (LoopClosure.msg's convention), carried to T_ma.
  LoopDetectorConfig every = config;
  every.keyframe = KeyframeConfig{};
  LoopDetector own_detector(every);
  DetectionResult own;
  for (std::size_t i = 0; i < rv.scans.size(); ++i)
    own = own_detector.process(rv.scans[i].view(), 10.0 * static_cast<double>(i), rv.odometry[i]);
  ASSERT_EQ(own.loop_closures.size(), 1U);
  const LoopClosure& mq = own.loop_closures[0];
  EXPECT_FALSE(mq.handed_on);
  EXPECT_EQ(mq.query_id, 3U);
  EXPECT_EQ(mq.inliers, c.inliers);  // the same verification
  const Eigen::Isometry3d query_T_anchor = rv.odometry[3].inverse() * rv.odometry[2];
  Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt(mq.covariance);
  ASSERT_EQ(llt.info(), Eigen::Success);
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  const int n = 20000;
  Eigen::Matrix<double, 6, 6> sample = Eigen::Matrix<double, 6, 6>::Zero();
  for (int k = 0; k < n; ++k) {
    Eigen::Matrix<double, 6, 1> z;
    for (int a = 0; a < 6; ++a) z(a) = normal(rng);
    const Eigen::Matrix<double, 6, 1> d = llt.matrixL() * z;
    Eigen::Isometry3d perturbed = mq.transform;
    const Eigen::Vector3d dtheta = d.tail<3>();
    perturbed.linear() =
        (dtheta.norm() > 0
             ? Eigen::AngleAxisd(dtheta.norm(), dtheta.normalized()).toRotationMatrix()
             : Eigen::Matrix3d::Identity()) *
        mq.transform.linear();
    perturbed.translation() = mq.transform.translation() + d.head<3>();
    const Eigen::Isometry3d ma = perturbed * query_T_anchor;
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = ma.translation() - c.transform.translation();
    const Eigen::AngleAxisd aa(ma.linear() * c.transform.linear().transpose());
    e.tail<3>() = aa.angle() * aa.axis();
    sample += e * e.transpose();
  }
  sample /= n;
  for (int a = 0; a < 6; ++a) {
    for (int b = 0; b < 6; ++b) {
      const double scale = std::sqrt(sample(a, a) * sample(b, b));
      EXPECT_NEAR(c.covariance(a, b) / scale, sample(a, b) / scale, 0.05)
          << "covariance (" << a << ", " << b << ")";
    }
  }
  // The lever arm of the rotation's uncertainty widens the translation's, by far more than the
  // 0.05 the comparison above allows (so that it tells the lever arm's term from none).
  const double handed_trace = c.covariance.topLeftCorner<3, 3>().trace();
  const double own_trace = mq.covariance.topLeftCorner<3, 3>().trace();
  std::cout << "translation variance: " << own_trace << " m^2 for the scan, " << handed_trace
            << " m^2 handed on\n";
  EXPECT_GT(handed_trace, 1.5 * own_trace);
}

TEST_F(KeyframePolicyTest, WithoutPosesAClosingScanIsKeptAsAKeyframe) {
  const Revisit rv = revisit();
  LoopDetectorConfig config = kittiConfig();
  config.exclusion_window = 1;
  config.keyframe.max_interval = 5.0;
  LoopDetector detector(config);
  DetectionResult r;
  // 10 s apart: every scan is a keyframe, except the revisit at 2 s after the third.
  const double stamps[] = {0.0, 10.0, 20.0, 22.0};
  for (std::size_t i = 0; i < rv.scans.size(); ++i) {
    r = detector.process(rv.scans[i].view(), stamps[i]);
    EXPECT_EQ(r.keyframe, i < 3) << "scan " << i;
  }
  ASSERT_EQ(r.loop_closures.size(), 1U);
  EXPECT_TRUE(r.promoted);
  EXPECT_TRUE(r.inserted);
  EXPECT_FALSE(r.loop_closures[0].handed_on);
  EXPECT_EQ(r.loop_closures[0].query_id, 3U);
  EXPECT_EQ(detector.size(), 4U);
  EXPECT_EQ(detector.status().keyframes_promoted, 1U);

  // With query_all off the scan is not queried at all.
  LoopDetectorConfig quiet = config;
  quiet.keyframe.query_all = false;
  LoopDetector silent(quiet);
  for (std::size_t i = 0; i < rv.scans.size(); ++i)
    r = silent.process(rv.scans[i].view(), stamps[i]);
  EXPECT_FALSE(r.queried);
  EXPECT_TRUE(r.candidates.empty());
  EXPECT_EQ(silent.size(), 3U);
}

}  // namespace
}  // namespace ilc
