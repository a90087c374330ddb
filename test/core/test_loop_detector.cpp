/// Tests of the loop detector on real KITTI scans (HDL-64E, ../shared/data/kitti00): the scan
/// against itself seen from displaced poses, the exclusion window, sessions, read-only mode, the
/// persistent database (reopen, snapshot missing / truncated / corrupted / stale, incompatible
/// configuration, corrupted SQLite) and the crash tests: SIGKILL at any time, in a snapshot's
/// write and in SQLite's checkpoint, and a database folder made read-only while running.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <linux/capability.h>
#include <poll.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "command.h"
#include "intensity_loop_closure/common/binary_io.h"
#include "intensity_loop_closure/common/descriptor_distance.h"
#include "intensity_loop_closure/detector/descriptor_matcher.h"
#include "intensity_loop_closure/detector/loop_detector.h"
#include "intensity_loop_closure/eval/ground_truth.h"
#include "intensity_loop_closure/image/panorama_builder.h"
#include "intensity_loop_closure/index/bow/vocabulary_training.h"
#include "intensity_loop_closure/io/kitti_reader.h"
#include "intensity_loop_closure/store/database_snapshot.h"
#include "intensity_loop_closure/store/keyframe_store.h"
#include "test_data.h"

namespace ilc {
namespace {

using test::poseXYYaw;
using test::seenFrom;

std::string tempDir() { return test::makeTempDir("ilc_detector"); }

double translationError(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}

double rotationErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.rotation().transpose() * b.rotation()).angle() * 180.0 / M_PI;
}

LoopDetectorConfig kittiConfig() {
  LoopDetectorConfig c;
  c.projection = test::sensorPreset("hdl64e");
  c.features = FeatureConfig::paperPreset(ExtractorType::kOrb);
  c.features.vertical_upsample = 2;
  return c;
}

/// A sequence of real scans: the KITTI frames, each seen from a few displaced poses, so that
/// later scans revisit earlier ones.
struct Sequence {
  std::vector<PointBuffer> scans;
  std::vector<Eigen::Isometry3d> poses;
};

const Sequence& sequence() {
  static const Sequence s = [] {
    Sequence seq;
    const int frames[] = {0, 5, 15};
    const Eigen::Isometry3d offsets[] = {poseXYYaw(0, 0, 0), poseXYYaw(1.5, 0.5, 20),
                                         poseXYYaw(-1.0, 1.0, -40), poseXYYaw(2.0, -1.0, 90)};
    std::vector<PointBuffer> base;
    for (const int f : frames) base.push_back(test::loadKittiScan(f));
    for (const auto& offset : offsets) {
      for (std::size_t f = 0; f < base.size(); ++f) {
        seq.scans.push_back(seenFrom(base[f], offset));
        seq.poses.push_back(offset);
      }
    }
    return seq;
  }();
  return s;
}

class LoopDetectorTest : public ::testing::Test {
 protected:
  void SetUp() override { ILC_SHARED_DATA_OR_SKIP(data_); }
  std::string data_;
};

TEST_F(LoopDetectorTest, RecoversTheDisplacementOfARealScanSeenFromAnotherPose) {
  const PointBuffer scan = test::loadKittiScan(0);
  // The pose the verifier finds, down to 15 inliers: the default bound of 20 rejects the view
  // from 3 m turned by 180 degrees (15 inliers), the price of refusing unrelated scans' 14-18.
  LoopDetectorConfig config = kittiConfig();
  config.verifier.min_inliers = 15;
  LoopDetector detector(config);
  detector.process(scan.view(), 0.0);
  struct Case {
    double x, y, yaw;
  };
  // 1-3 m away, up to 180 degrees of yaw. Measured errors: 0-0.08 m (0.008-0.16 m before the
  // verifier kept its least-squares refinement by the MSAC cost), 26-280 inliers; at 90 degrees
  // (256 columns) the circular ORB pyramid gives the same keypoints and the error is 0.
  const Case cases[] = {{1.0, 0.0, 0.0},      {0.0, 0.0, 90.0},  {2.0, 0.0, 0.0},
                        {0.0, 2.0, 45.0},     {-2.0, 1.5, 90.0}, {3.0, 0.0, 180.0},
                        {-1.0, -2.5, -135.0}, {0.5, 1.0, -170.0}};
  for (const Case& c : cases) {
    const Eigen::Isometry3d truth = poseXYYaw(c.x, c.y, c.yaw);
    const DetectionResult r = detector.compare(seenFrom(scan, truth).view(), 1.0, 0);
    SCOPED_TRACE("pose " + std::to_string(c.x) + ", " + std::to_string(c.y) + ", yaw " +
                 std::to_string(c.yaw));
    ASSERT_EQ(r.candidates.size(), 1U);
    ASSERT_EQ(r.loop_closures.size(), 1U) << r.candidates[0].reason;
    const LoopClosure& lc = r.loop_closures[0];
    EXPECT_EQ(lc.query_id, 1U);
    EXPECT_EQ(lc.match_id, 0U);
    EXPECT_TRUE(lc.verified);
    EXPECT_GE(lc.inliers, 15);
    // transform = pose of the query sensor in the match sensor frame = the displacement.
    EXPECT_LT(translationError(lc.transform, truth), 0.12);
    EXPECT_LT(rotationErrorDeg(lc.transform, truth), 2.0);
    EXPECT_GT(lc.covariance(0, 0), 0.0);
    EXPECT_LT(lc.covariance(0, 0), 0.01);
    EXPECT_EQ(static_cast<int>(lc.inlier_pairs.size()), lc.inliers);
    std::printf(
        "view (%.1f, %.1f) m, yaw %.0f deg: %d inliers, error %.3f m / %.2f deg, "
        "rotation sd %.3f deg\n",
        c.x, c.y, c.yaw, lc.inliers, translationError(lc.transform, truth),
        rotationErrorDeg(lc.transform, truth), lc.rotation_sd);
  }
  EXPECT_EQ(detector.size(), 1U);  // compare() never inserts
}

TEST_F(LoopDetectorTest, GicpRefinesTheRansacTransform) {
  const PointBuffer scan = test::loadKittiScan(0);
  // GICP alone: the same cloud moved by a known transform, started 0.4 m and 3 degrees off.
  const PanoramaBuilder builder(kittiConfig().projection);
  const std::vector<cv::Point3f> cloud = icpCloud(builder.build(scan.view()), 0.5);
  EXPECT_GT(cloud.size(), 5000U);
  EXPECT_LT(cloud.size(), 60000U);
  const Eigen::Isometry3d truth = poseXYYaw(1.5, -0.5, 30.0);
  std::vector<cv::Point3f> moved;  // the cloud in a frame where p_match = truth * p_moved
  for (const cv::Point3f& p : cloud) {
    const Eigen::Vector3d q = truth.inverse() * Eigen::Vector3d(p.x, p.y, p.z);
    moved.emplace_back(static_cast<float>(q.x()), static_cast<float>(q.y()),
                       static_cast<float>(q.z()));
  }
  IcpConfig icp;
  icp.enabled = true;
  const IcpResult r = refineWithGicp(moved, cloud, truth * poseXYYaw(0.3, 0.25, 3.0), icp);
  EXPECT_TRUE(r.converged);
  EXPECT_TRUE(r.trusted) << r.reason;
  EXPECT_LT(translationError(r.transform, truth), 0.02);
  EXPECT_LT(rotationErrorDeg(r.transform, truth), 0.2);
  EXPECT_LT(r.fitness, 0.01);

  // In the detector, from the RANSAC transform of a scan seen 2 m and 90 degrees away.
  LoopDetectorConfig config = kittiConfig();
  config.icp.enabled = true;
  LoopDetector detector(config);
  detector.process(scan.view(), 0.0);
  const Eigen::Isometry3d displaced = poseXYYaw(-2.0, 1.5, 90.0);
  const DetectionResult d = detector.compare(seenFrom(scan, displaced).view(), 1.0, 0);
  ASSERT_EQ(d.loop_closures.size(), 1U) << d.candidates[0].reason;
  const LoopClosure& lc = d.loop_closures[0];
  EXPECT_TRUE(lc.icp_refined);
  EXPECT_GE(lc.icp_fitness, 0.0);
  EXPECT_LT(translationError(lc.transform, displaced), 0.1);
  EXPECT_LT(rotationErrorDeg(lc.transform, displaced), 1.0);
  // The keyframe's cloud persists with it.
  EXPECT_FALSE(detector.keyframe(0).cloud.empty());
}

TEST_F(LoopDetectorTest, RetrievesAndVerifiesARotatedRevisit) {
  const PointBuffer scan = test::loadKittiScan(0);
  LoopDetectorConfig config = kittiConfig();
  config.exclusion_window = 0;
  LoopDetector detector(config);
  detector.process(test::loadKittiScan(15).view(), 0.0);
  detector.process(scan.view(), 1.0);
  const Eigen::Isometry3d truth = poseXYYaw(1.0, 0.0, 90.0);
  const DetectionResult r = detector.process(seenFrom(scan, truth).view(), 2.0);
  ASSERT_FALSE(r.candidates.empty());
  EXPECT_EQ(r.candidates[0].match_id, 1U);
  ASSERT_FALSE(r.loop_closures.empty());
  EXPECT_EQ(r.loop_closures[0].match_id, 1U);
  EXPECT_LT(translationError(r.loop_closures[0].transform, truth), 0.2);
  EXPECT_LT(rotationErrorDeg(r.loop_closures[0].transform, truth), 2.0);
}

/// Frames 0 and 15 of KITTI 00 are 9 m apart on a street with different facades in view; frame 15
/// is also turned by 180 degrees and moved 32 m, so that what it shares with frame 0 no longer
/// lines up. Retrieval does not return frame 0; verified against it anyway (compare()), the
/// scan is rejected at verification's first stage: fewer descriptor pairs than min_inliers (the
/// geometric stage is the real non-loop's, below). Measured: 4 pairs.
TEST_F(LoopDetectorTest, RejectsAnUnrelatedRealScan) {
  LoopDetectorConfig config = kittiConfig();
  config.exclusion_window = 0;
  LoopDetector detector(config);
  detector.process(test::loadKittiScan(0).view(), 0.0);
  const PointBuffer moved = seenFrom(test::loadKittiScan(15), poseXYYaw(-30, 10, 180));
  const DetectionResult r0 = detector.process(moved.view(), 1.0);
  EXPECT_TRUE(r0.loop_closures.empty());
  const DetectionResult r = detector.compare(moved.view(), 1.0, 0);
  ASSERT_EQ(r.candidates.size(), 1U);  // it reached verification
  const LoopCandidate& c = r.candidates[0];
  std::printf("unrelated scan: %zu retrieved; against frame 0 %d inliers of %d pairs (%s)\n",
              r0.candidates.size(), c.inliers, c.matches, c.reason.c_str());
  EXPECT_LT(c.matches, config.verifier.min_inliers);
  EXPECT_NE(c.reason.find("too few correspondences"), std::string::npos) << c.reason;
  EXPECT_TRUE(r.loop_closures.empty());
  EXPECT_FALSE(c.accepted);
}

/// The real revisit of KITTI 00 (frames 52 and 4501, 461 s apart, 2.96 m) in both directions:
/// verified against the given keyframe (compare(): HBST at tau 25 bits retrieves neither
/// direction on these HDL-64E scans, whose intensity the paper finds unstable: max F1 0.097 on
/// KITTI), accepted, and its pose within the goal of 0.3 m / 1 degree of the ground truth; the
/// two directions make the same decision with inverse transforms. The real non-loop (88 / 850,
/// 309 m apart) offers verification more pairs than min_inliers and is rejected.
/// Measured: 22 inliers of 40 pairs both ways, 0.22 m / 0.69 deg; the non-loop 0 of 24.
TEST_F(LoopDetectorTest, RealKittiRevisitInBothDirectionsAndARealNonLoop) {
  const std::string data = test::sharedDataDir();
  const Eigen::Isometry3d p52 = test::kittiLidarPose(52), p4501 = test::kittiLidarPose(4501);
  LoopDetectorConfig config = kittiConfig();
  config.exclusion_window = 0;
  std::vector<Eigen::Isometry3d> found;
  for (const bool forward : {true, false}) {
    LoopDetector detector(config);
    const int first = forward ? 52 : 4501, second = forward ? 4501 : 52;
    detector.process(test::loadKittiRevisitScan(first).view(), 0.0);
    const DetectionResult q = detector.process(test::loadKittiRevisitScan(second).view(), 1.0);
    std::printf("query %d: %zu candidates retrieved\n", second, q.candidates.size());
    const DetectionResult r = detector.compare(test::loadKittiRevisitScan(second).view(), 1.0, 0);
    ASSERT_FALSE(r.candidates.empty()) << "query " << second;
    ASSERT_FALSE(r.loop_closures.empty()) << "query " << second << ": " << r.candidates[0].reason;
    const LoopClosure& lc = r.loop_closures[0];
    const Eigen::Isometry3d truth = forward ? p52.inverse() * p4501 : p4501.inverse() * p52;
    const double t = translationError(lc.transform, truth),
                 a = rotationErrorDeg(lc.transform, truth);
    std::printf("query %d against %d: %d inliers of %d pairs, error %.3f m / %.3f deg\n", second,
                first, lc.inliers, lc.matches, t, a);
    EXPECT_LT(t, 0.3);
    EXPECT_LT(a, 1.0);
    found.push_back(lc.transform);
  }
  const Eigen::Isometry3d round_trip = found[0] * found[1];
  // The symmetric verifier (same pairs, side-independent order) gives exact inverses up to
  // rounding: measured 4e-15 m / 2e-15 deg.
  EXPECT_LT(round_trip.translation().norm(), 1e-6);
  EXPECT_LT(Eigen::AngleAxisd(round_trip.linear()).angle() * 180.0 / M_PI, 1e-6);

  LoopDetector detector(config);
  detector.process(test::loadKittiRevisitScan(88).view(), 0.0);
  const DetectionResult r0 = detector.process(test::loadKittiRevisitScan(850).view(), 1.0);
  std::printf("query 850: %zu candidates retrieved\n", r0.candidates.size());
  const DetectionResult r = detector.compare(test::loadKittiRevisitScan(850).view(), 1.0, 0);
  ASSERT_EQ(r.candidates.size(), 1U);
  // Enough pairs reached RANSAC that only their geometry can reject them.
  ASSERT_GT(r.candidates[0].matches, config.verifier.min_inliers);
  EXPECT_TRUE(r.loop_closures.empty());
  for (const LoopCandidate& c : r.candidates) {
    std::printf("non-loop 850 against 88: %d inliers of %d pairs (%s)\n", c.inliers, c.matches,
                c.reason.c_str());
    EXPECT_FALSE(c.accepted);
  }
}

/// Every ordered pair of the real KITTI 00 scans in the shared data (frames 0-5, 15, 52, 88,
/// 850, 4501: neighbours 0.86 m apart, a revisit, places 9-500 m apart) verified against each
/// other: whatever is accepted must have the right pose (the trust issue's goal: no closure
/// wrong by more than 2 m / 10 degrees), and both orders of a pair decide alike. Measured: 20 of
/// 110 ordered pairs accepted, the worst 0.57 m / 0.69 degrees from the ground truth.
TEST_F(LoopDetectorTest, NoRealPairIsAcceptedWithAWrongPose) {
  const std::string data = test::sharedDataDir();
  const int frames[] = {0, 1, 2, 3, 4, 5, 15, 52, 88, 850, 4501};
  std::vector<PointBuffer> scans;
  std::vector<Eigen::Isometry3d> poses;
  LoopDetectorConfig config = kittiConfig();
  config.exclusion_window = 0;
  LoopDetector detector(config);
  for (const int f : frames) {
    scans.push_back(f <= 15 ? test::loadKittiScan(f) : test::loadKittiRevisitScan(f));
    poses.push_back(test::kittiLidarPose(static_cast<std::size_t>(f)));
    detector.process(scans.back().view(), static_cast<double>(scans.size()));
  }
  const std::size_t n = scans.size();
  std::vector<std::vector<int>> accepted(n, std::vector<int>(n, -1));
  std::size_t accepted_pairs = 0, verified_pairs = 0;
  double worst_t = 0.0, worst_r = 0.0;
  for (std::size_t q = 0; q < n; ++q) {
    for (std::size_t m = 0; m < n; ++m) {
      if (q == m) continue;
      const DetectionResult r = detector.compare(scans[q].view(), 100.0, m);
      ASSERT_EQ(r.candidates.size(), 1U);
      if (r.candidates[0].matches >= config.verifier.min_inliers) ++verified_pairs;
      accepted[q][m] = r.loop_closures.empty() ? 0 : 1;
      if (r.loop_closures.empty()) continue;
      ++accepted_pairs;
      const Eigen::Isometry3d truth = poses[m].inverse() * poses[q];
      const double t = translationError(r.loop_closures[0].transform, truth);
      const double a = rotationErrorDeg(r.loop_closures[0].transform, truth);
      worst_t = std::max(worst_t, t);
      worst_r = std::max(worst_r, a);
      EXPECT_LE(t, 2.0) << "frame " << frames[q] << " against " << frames[m];
      EXPECT_LE(a, 10.0) << "frame " << frames[q] << " against " << frames[m];
    }
  }
  for (std::size_t q = 0; q < n; ++q) {
    for (std::size_t m = 0; m < q; ++m) {
      EXPECT_EQ(accepted[q][m], accepted[m][q]) << frames[q] << " / " << frames[m];
    }
  }
  std::printf(
      "%zu of %zu ordered pairs accepted (%zu offered at least min_inliers pairs), worst "
      "pose error %.3f m / %.3f deg\n",
      accepted_pairs, n * (n - 1), verified_pairs, worst_t, worst_r);
  // Frames 0-5 lie within 4.3 m of each other: each of 1-5 must be accepted against some
  // earlier one, as `ilc evaluate` on the KITTI folder requires (so the pose checks above judged
  // real closures). (4 / 5 itself is rejected both ways: rotation sd 0.65 deg > 0.5.)
  for (std::size_t k = 1; k < 6; ++k) {
    int any = 0;
    for (std::size_t j = 0; j < k; ++j) any += accepted[k][j];
    EXPECT_GT(any, 0) << "frame " << frames[k];
  }
}

TEST_F(LoopDetectorTest, IgnoresCandidatesInsideTheExclusionWindow) {
  const PointBuffer scan = test::loadKittiScan(0);
  LoopDetectorConfig config = kittiConfig();
  config.exclusion_window = 3;
  LoopDetector detector(config);
  for (int i = 0; i < 4; ++i) {
    const DetectionResult r = detector.process(scan.view(), i);
    EXPECT_TRUE(r.candidates.empty()) << "scan " << i;
    EXPECT_EQ(r.keyframe_id, static_cast<uint64_t>(i));
  }
  // Scan 4 may match scan 0 only (1, 2 and 3 are the last 3).
  const DetectionResult r = detector.process(scan.view(), 4.0);
  ASSERT_EQ(r.candidates.size(), 1U);
  EXPECT_EQ(r.candidates[0].match_id, 0U);
  ASSERT_EQ(r.loop_closures.size(), 1U);
  EXPECT_EQ(r.loop_closures[0].match_id, 0U);
  // The same scan again: the transform is the identity.
  EXPECT_LT(r.loop_closures[0].transform.translation().norm(), 0.02);
  EXPECT_GT(r.timings.total_ms, 0.0);
  EXPECT_GT(r.timings.extraction_ms, 0.0);
  EXPECT_EQ(detector.size(), 5U);
}

TEST_F(LoopDetectorTest, WithoutVerificationReportsTheBestCandidateUnverified) {
  const PointBuffer scan = test::loadKittiScan(0);
  LoopDetectorConfig config = kittiConfig();
  config.exclusion_window = 0;
  config.verification = false;
  LoopDetector detector(config);
  detector.process(test::loadKittiScan(15).view(), 0.0);
  detector.process(scan.view(), 1.0);
  const DetectionResult r = detector.process(scan.view(), 2.0);
  ASSERT_FALSE(r.candidates.empty());
  EXPECT_EQ(r.candidates[0].match_id, 1U);  // the identical scan scores best
  EXPECT_GT(r.candidates[0].score, 0.9);
  if (r.candidates.size() > 1) {
    EXPECT_LT(r.candidates[1].score, 0.1);
  }
  ASSERT_EQ(r.loop_closures.size(), 1U);
  EXPECT_FALSE(r.loop_closures[0].verified);
  EXPECT_EQ(r.loop_closures[0].match_id, 1U);
  EXPECT_EQ(r.loop_closures[0].inliers, 0);
}

/// The candidates (id, score) the detector gives each scan of the sequence, querying only.
std::vector<std::vector<std::pair<uint64_t, double>>> queryAll(LoopDetector& detector) {
  std::vector<std::vector<std::pair<uint64_t, double>>> all;
  for (const PointBuffer& scan : sequence().scans) {
    const DetectionResult r = detector.process(scan.view(), 0.0);
    std::vector<std::pair<uint64_t, double>> c;
    for (const LoopCandidate& k : r.candidates) c.emplace_back(k.match_id, k.score);
    all.push_back(c);
  }
  return all;
}

LoopDetectorConfig databaseConfig(const std::string& dir) {
  LoopDetectorConfig c = kittiConfig();
  c.database_dir = dir;
  c.exclusion_window = 2;
  c.snapshot_interval = 4;
  return c;
}

/// Fills a database with @p n scans of the sequence from @p first on.
void fill(const std::string& dir, std::size_t n, std::size_t first = 0) {
  LoopDetector detector(databaseConfig(dir));
  for (std::size_t i = first; i < first + n; ++i) {
    detector.process(sequence().scans[i].view(), static_cast<double>(i - first),
                     sequence().poses[i]);
  }
}

/// What a read-only detector over @p dir answers for every scan, and the log lines it wrote.
std::vector<std::vector<std::pair<uint64_t, double>>> answers(const std::string& dir,
                                                              std::vector<std::string>* log) {
  LoopDetectorConfig c = databaseConfig(dir);
  c.read_only = true;
  LoopDetector detector(c, [&](const std::string& line) {
    if (log) log->push_back(line);
  });
  return queryAll(detector);
}

bool anyContains(const std::vector<std::string>& lines, const std::string& text) {
  for (const auto& l : lines) {
    if (l.find(text) != std::string::npos) return true;
  }
  return false;
}

TEST_F(LoopDetectorTest, DatabasePersistsAcrossRunsAndSessions) {
  const std::string dir = tempDir();
  fill(dir, 6);
  {
    LoopDetector detector(databaseConfig(dir));
    EXPECT_EQ(detector.size(), 6U);
    EXPECT_EQ(detector.session(), 2U);
    EXPECT_EQ(detector.keyframe(3).stamp, 3.0);
    ASSERT_TRUE(detector.keyframe(3).pose.has_value());
    // Frame 0 seen from 0.3 m and 30 degrees away; the previous session's scans 0 and 3 show the
    // same place and are not excluded by the window (it covers the current session only). (A
    // view 1.4-2.5 m away, like scan 6, is retrieved or not by HBST's 25 bits depending on the
    // keypoints: 8 of the 12 scans of the sequence are, with either ORB pyramid, but not the
    // same 8. Retrieval across translation is measured on the simulated drive instead.)
    const Eigen::Isometry3d pose = poseXYYaw(0.3, 0.0, 30.0);
    const DetectionResult r = detector.process(seenFrom(test::loadKittiScan(0), pose).view(), 6.0);
    EXPECT_EQ(r.session, 2U);
    EXPECT_EQ(r.keyframe_id, 6U);
    ASSERT_FALSE(r.loop_closures.empty());
    const LoopClosure& lc = r.loop_closures[0];
    EXPECT_TRUE(lc.match_id == 0U || lc.match_id == 3U) << lc.match_id;
    EXPECT_EQ(lc.match_session, 1U);
    EXPECT_EQ(lc.query_session, 2U);
    const Eigen::Isometry3d truth = sequence().poses[lc.match_id].inverse() * pose;
    EXPECT_LT(translationError(lc.transform, truth), 0.2);
  }
  // Read-only: queries, never inserts.
  LoopDetectorConfig ro = databaseConfig(dir);
  ro.read_only = true;
  LoopDetector reader(ro);
  EXPECT_EQ(reader.size(), 7U);
  const DetectionResult r = reader.process(sequence().scans[7].view(), 7.0);
  EXPECT_FALSE(r.inserted);
  EXPECT_EQ(reader.size(), 7U);
  EXPECT_FALSE(r.loop_closures.empty());
}

TEST_F(LoopDetectorTest, MissingTruncatedCorruptedOrStaleSnapshotsAreRebuilt) {
  const std::string dir = tempDir();
  fill(dir, 9);  // snapshot every 4: covers 8 keyframes, then 9 on shutdown
  std::vector<std::string> log;
  const auto reference = answers(dir, &log);
  EXPECT_TRUE(log.empty()) << log[0];
  const std::string snapshot = dir + "/" + LoopDetector::kSnapshotFile;
  const std::vector<uint8_t> good = readFile(snapshot);

  // Missing.
  std::remove(snapshot.c_str());
  log.clear();
  EXPECT_EQ(answers(dir, &log), reference);
  EXPECT_TRUE(anyContains(log, "missing: rebuilding the index from 9 keyframes"));

  // Truncated.
  writeFileAtomic(
      snapshot, std::vector<uint8_t>(good.begin(),
                                     good.begin() + static_cast<std::ptrdiff_t>(good.size() / 2)));
  log.clear();
  EXPECT_EQ(answers(dir, &log), reference);
  EXPECT_TRUE(anyContains(log, "corrupted")) << (log.empty() ? "" : log[0]);

  // One flipped byte.
  std::vector<uint8_t> flipped = good;
  flipped[flipped.size() / 2] ^= 0x40;
  writeFileAtomic(snapshot, flipped);
  log.clear();
  EXPECT_EQ(answers(dir, &log), reference);
  EXPECT_TRUE(anyContains(log, "corrupted"));

  // Stale: a snapshot of 9 keyframes in a database of 4.
  const std::string small = tempDir();
  fill(small, 4);
  writeFileAtomic(small + "/" + LoopDetector::kSnapshotFile, good);
  log.clear();
  answers(small, &log);
  EXPECT_TRUE(anyContains(log, "stale (covers 9 keyframes, the database has 4)"));

  // An older snapshot is extended by replaying the keyframes stored after it.
  const std::string older = tempDir();
  fill(older, 4);
  const std::vector<uint8_t> four = readFile(older + "/" + LoopDetector::kSnapshotFile);
  writeFileAtomic(snapshot, four);
  log.clear();
  EXPECT_EQ(answers(dir, &log), reference);
  EXPECT_TRUE(anyContains(log, "covers 4 keyframes: replayed the 5 stored after it"));
}

TEST_F(LoopDetectorTest, InspectionCountsAndVerifiesTheIndexAgainstTheKeyframes) {
  const std::string dir = tempDir();
  fill(dir, 9);
  fill(dir, 2, 9);  // a second session
  DatabaseReport r = inspectDatabase(dir, true);
  EXPECT_EQ(r.keyframes, 11U);
  ASSERT_EQ(r.sessions.size(), 2U);
  EXPECT_EQ(r.sessions[0].keyframes, 9U);
  EXPECT_EQ(r.sessions[1].keyframes, 2U);
  EXPECT_EQ(r.sessions[1].first_id, 9U);
  EXPECT_EQ(r.shape.at("extractor"), "orb");
  EXPECT_EQ(r.snapshot_keyframes, 11U);
  EXPECT_TRUE(r.index_checked);
  EXPECT_GT(r.descriptors, 11U * 100U);
  EXPECT_NE(r.index.find("hbst: " + std::to_string(r.descriptors) + " descriptors"),
            std::string::npos)
      << r.index;
  EXPECT_TRUE(r.problems.empty()) << r.problems[0];

  // A well-formed snapshot of other keyframes: consistent on its own, wrong for this database.
  const std::string other = tempDir();
  fill(other, 11, 1);
  writeFileAtomic(dir + "/" + LoopDetector::kSnapshotFile,
                  readFile(other + "/" + LoopDetector::kSnapshotFile));
  r = inspectDatabase(dir, true);
  ASSERT_EQ(r.problems.size(), 1U);
  EXPECT_NE(r.problems[0].find("differs from the tree rebuilt from its 11 keyframes"),
            std::string::npos)
      << r.problems[0];
  EXPECT_THROW(inspectDatabase(tempDir(), false), StoreError);
}

TEST_F(LoopDetectorTest, AnIncompatibleConfigurationIsAClearError) {
  const std::string dir = tempDir();
  fill(dir, 2);
  LoopDetectorConfig brisk = databaseConfig(dir);
  brisk.features = FeatureConfig::paperPreset(ExtractorType::kBrisk);
  try {
    LoopDetector detector(brisk);
    FAIL() << "opened an ORB database with BRISK";
  } catch (const ShapeMismatch& e) {
    const std::string what = e.what();
    // The first differing key, with both values.
    EXPECT_NE(what.find("descriptor = binary 32 bytes"), std::string::npos) << what;
    EXPECT_NE(what.find("descriptor = binary 64 bytes"), std::string::npos) << what;
  }
  LoopDetectorConfig tau = databaseConfig(dir);
  tau.hbst.match_distance = 30;
  EXPECT_THROW(LoopDetector{tau}, ShapeMismatch);
}

TEST_F(LoopDetectorTest, ACorruptedDatabaseFileIsAClearError) {
  const std::string dir = tempDir();
  fill(dir, 3);
  {
    std::fstream f(dir + "/" + KeyframeStore::kFileName,
                   std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(0);
    f.write("this is not SQLite", 18);
  }
  try {
    LoopDetector detector(databaseConfig(dir));
    FAIL() << "opened a corrupted database";
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find(dir), std::string::npos) << e.what();
  }
}

TEST_F(LoopDetectorTest, BagOfWordsIndexRetrievesVerifiesAndPersists) {
  // A small vocabulary (k 8, L 3) from the descriptors of the sequence's scans.
  LoopDetectorConfig config = kittiConfig();
  const std::unique_ptr<FeatureExtractor> extractor = createFeatureExtractor(config.features);
  const PanoramaBuilder builder(config.projection);
  std::vector<cv::Mat> training;
  for (const PointBuffer& scan : sequence().scans) {
    training.push_back(extractor->extract(builder.build(scan.view())).descriptors);
  }
  VocabularyTrainingConfig vc;
  vc.branching = 8;
  vc.levels = 3;
  const std::string dir = tempDir();
  config.vocabulary_path = dir + "/vocabulary.bin";
  trainVocabulary(training, vc).save(config.vocabulary_path);
  config.index = IndexType::kBow;
  config.database_dir = dir + "/db";
  config.exclusion_window = 2;
  std::vector<std::vector<std::pair<uint64_t, double>>> first;
  {
    LoopDetector detector(config);
    EXPECT_EQ(detector.shape().at("index"), "bow");
    EXPECT_NE(detector.shape().at("vocabulary").find("crc32"), std::string::npos);
    for (std::size_t i = 0; i < 6; ++i) detector.process(sequence().scans[i].view(), double(i));
    // Scan 6 is frame 0 seen from 1.6 m and 20 degrees away: scan 0 or 3 (frame 0 again).
    const DetectionResult r = detector.process(sequence().scans[6].view(), 6.0);
    ASSERT_FALSE(r.loop_closures.empty());
    EXPECT_EQ(r.loop_closures[0].match_id % 3, 0U);
    EXPECT_GT(r.candidates[0].score, 0.0);
  }
  // Reopened from the BoW snapshot: the same answers as a rebuild.
  LoopDetectorConfig ro = config;
  ro.read_only = true;
  std::vector<std::string> log;
  std::vector<std::vector<uint64_t>> with_snapshot;
  {
    LoopDetector reader(ro, [&](const std::string& l) { log.push_back(l); });
    EXPECT_EQ(reader.size(), 7U);
    for (const PointBuffer& scan : sequence().scans) {
      std::vector<uint64_t> ids;
      for (const LoopCandidate& c : reader.process(scan.view(), 0.0).candidates) {
        ids.push_back(c.match_id);
      }
      with_snapshot.push_back(ids);
    }
  }
  EXPECT_TRUE(log.empty());
  std::remove((config.database_dir + "/" + LoopDetector::kSnapshotFile).c_str());
  LoopDetector rebuilt(ro, [&](const std::string& l) { log.push_back(l); });
  EXPECT_TRUE(anyContains(log, "missing: rebuilding the index from 7 keyframes"));
  for (std::size_t q = 0; q < sequence().scans.size(); ++q) {
    std::vector<uint64_t> ids;
    for (const LoopCandidate& c : rebuilt.process(sequence().scans[q].view(), 0.0).candidates) {
      ids.push_back(c.match_id);
    }
    EXPECT_EQ(ids, with_snapshot[q]) << "query " << q;
  }
  // Another vocabulary is another database.
  VocabularyTrainingConfig other = vc;
  other.seed = 7;
  trainVocabulary(training, other).save(config.vocabulary_path);
  EXPECT_THROW(LoopDetector{config}, ShapeMismatch);
}

TEST(LoopDetectorConfig, ValidateNamesParameterValueAndAllowedValues) {
  LoopDetectorConfig c;
  c.exclusion_window = -1;
  c.top_k = 0;
  c.index = IndexType::kBow;
  const auto problems = c.validate();
  ASSERT_EQ(problems.size(), 3U);
  EXPECT_NE(problems[0].find("vocabulary"), std::string::npos);
  EXPECT_EQ(problems[1], "exclusion_window = -1 is not allowed (0 or more scans)");
  EXPECT_EQ(problems[2], "top_k = 0 is not allowed (1 or more)");
  LoopDetectorConfig surf;
  surf.features = FeatureConfig::paperPreset(ExtractorType::kSurf);
  ASSERT_EQ(surf.validate().size(), 1U);
  EXPECT_NE(surf.validate()[0].find("HBST needs binary"), std::string::npos);
  EXPECT_THROW(LoopDetector{surf}, std::invalid_argument);
  LoopDetectorConfig fallback;
  fallback.memory_fallback_keyframes = -1;
  fallback.database_retry_max_interval = 0.5;
  const auto f = fallback.validate();
  ASSERT_EQ(f.size(), 2U);
  EXPECT_EQ(f[0], "memory_fallback_keyframes = -1 is not allowed (1 or more keyframes)");
  EXPECT_EQ(f[1], "database_retry_max_interval = 0.5 is not allowed (1 s or more)");
}

TEST(LoopDetectorMatcher, PairsNearestNeighboursWithinTheDistanceThatPassTheRatioTest) {
  cv::Mat a = cv::Mat::zeros(3, 32, CV_8UC1);
  cv::Mat b = cv::Mat::zeros(3, 32, CV_8UC1);
  a.at<uint8_t>(0, 0) = 0xFF;  // a0 = b0 exactly
  b.at<uint8_t>(0, 0) = 0xFF;
  a.row(1).setTo(0xF0);  // a1 = b1 exactly
  b.row(1).setTo(0xF0);
  a.row(2).setTo(0x0F);  // a2 is 128 bits from b2: beyond max_hamming
  b.row(2).setTo(0xFF);
  b.at<uint8_t>(2, 0) = 0x0F;
  MatcherConfig config;
  const auto pairs = matchDescriptors(a, b, config);
  ASSERT_EQ(pairs.size(), 2U);
  EXPECT_EQ(pairs[0], std::make_pair(0, 0));
  EXPECT_EQ(pairs[1], std::make_pair(1, 1));
}

/// The Hamming threshold follows the descriptor's length: max_hamming is per 256 bits, so
/// 512-bit descriptors (BRISK) may differ in twice as many bits.
/// The matcher's rules written out plainly: every distance, nearest and second nearest of each
/// row of both sides, the ratio test, the bound and the directions.
std::vector<std::pair<int, int>> referenceMatches(const cv::Mat& a, const cv::Mat& b,
                                                  const MatcherConfig& c) {
  const double max_d = c.max_hamming * 8.0 * a.cols / 256.0;
  const auto distance = [&](int i, int j) {
    int d = 0;
    for (int k = 0; k < a.cols; ++k)
      d += __builtin_popcount(a.at<uint8_t>(i, k) ^ b.at<uint8_t>(j, k));
    return double(d);
  };
  struct Best {
    double best = 1e300, second = 1e300;
    int index = -1;
  };
  std::vector<Best> fw(static_cast<std::size_t>(a.rows)), bw(static_cast<std::size_t>(b.rows));
  for (int i = 0; i < a.rows; ++i) {
    for (int j = 0; j < b.rows; ++j) {
      const double d = distance(i, j);
      for (auto [n, k] : {std::make_pair(&fw[static_cast<std::size_t>(i)], j),
                          std::make_pair(&bw[static_cast<std::size_t>(j)], i)}) {
        if (d < n->best) {
          n->second = n->best;
          n->best = d;
          n->index = k;
        } else if (d < n->second) {
          n->second = d;
        }
      }
    }
  }
  const auto passes = [&](const Best& n) {
    return n.index >= 0 && n.best <= max_d &&
           !(c.ratio < 1.0 && n.second < 1e300 && n.best >= c.ratio * n.second);
  };
  std::set<std::pair<int, int>> out;
  for (int i = 0; i < a.rows; ++i) {
    const Best& f = fw[static_cast<std::size_t>(i)];
    if (!passes(f)) continue;
    const Best& r = bw[static_cast<std::size_t>(f.index)];
    const bool both = c.directions == MatchDirections::kBoth;
    if ((c.mutual || both) && r.index != i) continue;
    if (both && !passes(r)) continue;
    out.emplace(i, f.index);
  }
  if (c.directions == MatchDirections::kEither) {
    for (int j = 0; j < b.rows; ++j) {
      const Best& r = bw[static_cast<std::size_t>(j)];
      if (!passes(r)) continue;
      if (c.mutual && fw[static_cast<std::size_t>(r.index)].index != j) continue;
      out.emplace(r.index, j);
    }
  }
  return {out.begin(), out.end()};
}

TEST(LoopDetectorMatcher, GivesThePairsOfThePlainRulesForEveryDirectionAndLength) {
  // Descriptors in clusters of near copies (ties and near ties of distances, as repeated
  // structures give), 32 and 64 bytes, every direction, with and without the mutual check and
  // the ratio test.
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> byte(0, 255), flip(0, 255);
  for (const int bytes : {32, 64}) {
    const auto make = [&](int rows, const cv::Mat& centres) {
      cv::Mat m(rows, bytes, CV_8UC1);
      for (int i = 0; i < rows; ++i) {
        centres.row(i % centres.rows).copyTo(m.row(i));
        for (int k = 0; k < bytes; ++k) {
          if (flip(rng) < 24) m.at<uint8_t>(i, k) ^= static_cast<uint8_t>(1 << (byte(rng) % 8));
        }
      }
      return m;
    };
    cv::Mat centres(40, bytes, CV_8UC1);
    for (int i = 0; i < centres.rows; ++i) {
      for (int k = 0; k < bytes; ++k) centres.at<uint8_t>(i, k) = static_cast<uint8_t>(byte(rng));
    }
    const cv::Mat a = make(150, centres), b = make(170, centres);
    std::size_t checked = 0;
    for (const MatchDirections directions :
         {MatchDirections::kQuery, MatchDirections::kEither, MatchDirections::kBoth}) {
      for (const bool mutual : {false, true}) {
        for (const double ratio : {1.0, 0.95, 0.8}) {
          MatcherConfig c;
          c.directions = directions;
          c.mutual = mutual;
          c.ratio = ratio;
          const auto got = matchDescriptors(a, b, c);
          const auto want = referenceMatches(a, b, c);
          EXPECT_EQ(got, want) << bytes << " bytes, directions " << static_cast<int>(directions)
                               << ", mutual " << mutual << ", ratio " << ratio;
          checked += want.size();
        }
      }
    }
    EXPECT_GT(checked, 500U);  // the cases found pairs to compare
  }
}

TEST(LoopDetectorMatcher, BothPopcountPathsGiveThePlainRulesPairs) {
  // matchDescriptors takes AVX-512's vector popcount where the CPU has it, POPCNT otherwise
  // (vectorPopcount(), chosen once per process). The test above checks the path this process
  // runs; here the same test runs again in a child process with the vector path ruled out.
  std::printf("[ measure  ] this process: %s popcount\n",
              vectorPopcount() ? "AVX-512 vector" : "scalar");
  const test::CommandResult r = test::runCommand(
      "ILC_VECTOR_POPCNT=0 /proc/" + std::to_string(::getpid()) +
      "/exe "
      "--gtest_filter=LoopDetectorMatcher.GivesThePairsOfThePlainRulesForEveryDirectionAndLength");
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("[  PASSED  ] 1 test."), std::string::npos) << r.out;
}

TEST(LoopDetectorMatcher, TheHammingThresholdIsPer256Bits) {
  cv::Mat a = cv::Mat::zeros(2, 64, CV_8UC1);
  cv::Mat b = cv::Mat::zeros(2, 64, CV_8UC1);
  b.row(0).colRange(0, 12).setTo(0xFF);  // 96 bits from a0: within 64 x 512 / 256 = 128
  a.row(1).setTo(0xFF);
  b.row(1).setTo(0xFF);
  b.row(1).colRange(0, 17).setTo(0x00);  // 136 bits from a1: beyond 128
  MatcherConfig config;
  config.ratio = 1.0;
  config.directions = MatchDirections::kQuery;
  const auto pairs = matchDescriptors(a, b, config);
  ASSERT_EQ(pairs.size(), 1U);
  EXPECT_EQ(pairs[0], std::make_pair(0, 0));
  // With 256-bit descriptors the same 96 bits are beyond 64.
  const auto short_pairs =
      matchDescriptors(a.colRange(0, 32).clone(), b.colRange(0, 32).clone(), config);
  EXPECT_TRUE(short_pairs.empty());
}

// ---- crash safety ---------------------------------------------------------------------------

/// An SQLite VFS that hands everything to the default one, except that, once armed, the first
/// write to a main database file (in WAL mode only a checkpoint writes there) is made and then
/// its thread stops after saying so on stdout: the parent kills the process mid-checkpoint.
namespace checkpoint_pause {

sqlite3_vfs* real_vfs = nullptr;
std::atomic<bool> armed{false};

struct File {
  sqlite3_file base;
  sqlite3_file* real;  // the default VFS's file, just after this struct
  bool main_db;
};

sqlite3_file* realOf(sqlite3_file* f) { return reinterpret_cast<File*>(f)->real; }
const sqlite3_io_methods& realMethods(sqlite3_file* f) { return *realOf(f)->pMethods; }

int fileWrite(sqlite3_file* f, const void* data, int amount, sqlite3_int64 offset) {
  const int rc = realMethods(f).xWrite(realOf(f), data, amount, offset);
  if (reinterpret_cast<File*>(f)->main_db && armed.load()) {
    static const char line[] = "checkpoint write\n";
    if (::write(STDOUT_FILENO, line, sizeof line - 1) < 0) ::_exit(4);
    for (;;) ::pause();
  }
  return rc;
}

const sqlite3_io_methods* methods() {
  static const sqlite3_io_methods m = [] {
    sqlite3_io_methods io{};
    io.iVersion = 3;
    io.xClose = [](sqlite3_file* f) { return realMethods(f).xClose(realOf(f)); };
    io.xRead = [](sqlite3_file* f, void* data, int amount, sqlite3_int64 offset) {
      return realMethods(f).xRead(realOf(f), data, amount, offset);
    };
    io.xWrite = &fileWrite;
    io.xTruncate = [](sqlite3_file* f, sqlite3_int64 size) {
      return realMethods(f).xTruncate(realOf(f), size);
    };
    io.xSync = [](sqlite3_file* f, int flags) { return realMethods(f).xSync(realOf(f), flags); };
    io.xFileSize = [](sqlite3_file* f, sqlite3_int64* size) {
      return realMethods(f).xFileSize(realOf(f), size);
    };
    io.xLock = [](sqlite3_file* f, int lock) { return realMethods(f).xLock(realOf(f), lock); };
    io.xUnlock = [](sqlite3_file* f, int lock) { return realMethods(f).xUnlock(realOf(f), lock); };
    io.xCheckReservedLock = [](sqlite3_file* f, int* out) {
      return realMethods(f).xCheckReservedLock(realOf(f), out);
    };
    io.xFileControl = [](sqlite3_file* f, int op, void* arg) {
      return realMethods(f).xFileControl(realOf(f), op, arg);
    };
    io.xSectorSize = [](sqlite3_file* f) { return realMethods(f).xSectorSize(realOf(f)); };
    io.xDeviceCharacteristics = [](sqlite3_file* f) {
      return realMethods(f).xDeviceCharacteristics(realOf(f));
    };
    io.xShmMap = [](sqlite3_file* f, int page, int size, int extend, void volatile** out) {
      return realMethods(f).xShmMap(realOf(f), page, size, extend, out);
    };
    io.xShmLock = [](sqlite3_file* f, int offset, int n, int flags) {
      return realMethods(f).xShmLock(realOf(f), offset, n, flags);
    };
    io.xShmBarrier = [](sqlite3_file* f) { realMethods(f).xShmBarrier(realOf(f)); };
    io.xShmUnmap = [](sqlite3_file* f, int remove) {
      return realMethods(f).xShmUnmap(realOf(f), remove);
    };
    io.xFetch = [](sqlite3_file* f, sqlite3_int64 offset, int amount, void** out) {
      return realMethods(f).xFetch(realOf(f), offset, amount, out);
    };
    io.xUnfetch = [](sqlite3_file* f, sqlite3_int64 offset, void* p) {
      return realMethods(f).xUnfetch(realOf(f), offset, p);
    };
    return io;
  }();
  return &m;
}

/// Makes this VFS the default one of the process (before the detector opens its database).
void install() {
  static sqlite3_vfs vfs;
  real_vfs = sqlite3_vfs_find(nullptr);
  ASSERT_NE(real_vfs, nullptr);
  ASSERT_GE(real_vfs->iVersion, 1);
  vfs = *real_vfs;
  vfs.pNext = nullptr;
  vfs.zName = "ilc_checkpoint_pause";
  vfs.szOsFile = static_cast<int>(sizeof(File)) + real_vfs->szOsFile;
  vfs.xOpen = [](sqlite3_vfs*, const char* name, sqlite3_file* file, int flags, int* out) {
    File* f = reinterpret_cast<File*>(file);
    f->real = reinterpret_cast<sqlite3_file*>(f + 1);
    f->main_db = (flags & SQLITE_OPEN_MAIN_DB) != 0;
    const int rc = real_vfs->xOpen(real_vfs, name, f->real, flags, out);
    // Only the default VFS's unix files are wrapped; they have methods of version 3.
    f->base.pMethods = f->real->pMethods != nullptr ? methods() : nullptr;
    if (f->real->pMethods != nullptr && f->real->pMethods->iVersion < 3) ::_exit(5);
    return rc;
  };
  vfs.xDelete = [](sqlite3_vfs*, const char* name, int sync) {
    return real_vfs->xDelete(real_vfs, name, sync);
  };
  vfs.xAccess = [](sqlite3_vfs*, const char* name, int flags, int* out) {
    return real_vfs->xAccess(real_vfs, name, flags, out);
  };
  vfs.xFullPathname = [](sqlite3_vfs*, const char* name, int size, char* out) {
    return real_vfs->xFullPathname(real_vfs, name, size, out);
  };
  ASSERT_EQ(sqlite3_vfs_register(&vfs, 1), SQLITE_OK);
}

}  // namespace checkpoint_pause

/// Takes from this (root) process the capabilities that let it write where the file modes
/// forbid it, so that a folder made read-only is read-only for it too.
bool dropFileCapabilities() {
  __user_cap_header_struct header{};
  header.version = _LINUX_CAPABILITY_VERSION_3;
  __user_cap_data_struct data[2] = {};
  if (::syscall(SYS_capget, &header, data) != 0) return false;
  for (const int cap : {CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH, CAP_FOWNER}) {
    data[cap / 32].effective &= ~(1U << (cap % 32));
  }
  return ::syscall(SYS_capset, &header, data) == 0;
}

uint64_t bytesOf(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 ? static_cast<uint64_t>(st.st_size) : 0;
}

void makeReadOnly(const std::string& dir, bool read_only) {
  for (const char* name : {KeyframeStore::kFileName, "keyframes.sqlite-wal", "keyframes.sqlite-shm",
                           KeyframeStore::kLockFile, LoopDetector::kSnapshotFile}) {
    ::chmod((dir + "/" + name).c_str(), read_only ? 0444 : 0644);
  }
  ::chmod(dir.c_str(), read_only ? 0555 : 0755);
}

/// The child of the crash tests: runs the detector over the sequence in ILC_CRASH_CHILD_DIR and
/// writes each keyframe id to stdout once process() has returned it (i.e. reported it).
/// ILC_CRASH_CHILD_MODE: "checkpoint" stops in SQLite's checkpoint when the detector closes;
/// "read-only" makes the folder read-only after 6 scans and goes on, then reopens it; "wait"
/// says "opened" once the detector is open and waits for a line on stdin.
TEST(LoopDetectorCrashChild, Run) {
  const char* dir = std::getenv("ILC_CRASH_CHILD_DIR");
  if (dir == nullptr) GTEST_SKIP() << "only runs as the child of the crash tests";
  const char* mode_env = std::getenv("ILC_CRASH_CHILD_MODE");
  const std::string mode = mode_env != nullptr ? mode_env : "";
  if (mode == "checkpoint") checkpoint_pause::install();
  if (mode == "read-only" && ::geteuid() == 0) {
    ASSERT_TRUE(dropFileCapabilities());
  }
  auto detector =
      std::make_unique<LoopDetector>(databaseConfig(dir), nullptr, [](const std::string& line) {
        std::printf("warning: %s\n", line.c_str());
        std::fflush(stdout);
      });
  if (mode == "wait") {
    // The parent prepares the folder after the detector has opened it (and removed what an
    // earlier writer left there).
    std::printf("opened\n");
    std::fflush(stdout);
    char go[8];
    if (std::fgets(go, sizeof go, stdin) == nullptr) ::_exit(6);
  }
  const Sequence& seq = sequence();
  for (std::size_t i = 0; i < seq.scans.size(); ++i) {
    if (mode == "read-only" && i == 6) {
      makeReadOnly(dir, true);
      std::printf("folder made read-only\n");
    }
    const DetectionResult r = detector->process(seq.scans[i].view(), static_cast<double>(i));
    std::printf("reported %llu persisted %d\n", static_cast<unsigned long long>(r.keyframe_id),
                r.persisted ? 1 : 0);
    std::fflush(stdout);
  }
  if (mode == "checkpoint") checkpoint_pause::armed = true;
  // Closing writes the index snapshot, and the last connection's close checkpoints the WAL
  // into the database file.
  detector.reset();
  std::printf("closed\n");
  std::fflush(stdout);
  if (mode == "read-only") {
    try {
      LoopDetector writer(databaseConfig(dir));
      std::printf("writer opened\n");
    } catch (const std::exception& e) {
      std::printf("writer refused: %s\n", e.what());
    }
    LoopDetectorConfig ro = databaseConfig(dir);
    ro.read_only = true;
    try {
      LoopDetector reader(ro);
      std::printf("reader opened %zu\n", reader.size());
    } catch (const std::exception& e) {
      std::printf("reader refused: %s\n", e.what());
    }
    std::fflush(stdout);
    return;
  }
  // Never reached in the tests: the parent kills it first; the sleep keeps it alive until then.
  ::sleep(60);
}

/// A child process running LoopDetectorCrashChild.Run, and what it wrote.
class CrashChild {
 public:
  CrashChild(const std::string& dir, const std::string& mode) {
    int out[2];
    int in[2];
    if (::pipe(out) != 0 || ::pipe(in) != 0) throw std::runtime_error("pipe");
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error("fork");
    if (pid_ == 0) {
      ::dup2(out[1], STDOUT_FILENO);
      ::dup2(in[0], STDIN_FILENO);
      for (const int fd : {out[0], out[1], in[0], in[1]}) ::close(fd);
      ::setenv("ILC_CRASH_CHILD_DIR", dir.c_str(), 1);
      ::setenv("ILC_CRASH_CHILD_MODE", mode.c_str(), 1);
      ::execl("/proc/self/exe", "test_loop_detector", "--gtest_filter=LoopDetectorCrashChild.Run",
              static_cast<char*>(nullptr));
      ::_exit(127);
    }
    ::close(out[1]);
    ::close(in[0]);
    out_ = ::fdopen(out[0], "r");
    in_ = in[1];
  }
  ~CrashChild() {
    if (pid_ > 0 && !reaped_) kill();
    if (out_ != nullptr) std::fclose(out_);
    ::close(in_);
  }
  pid_t pid() const { return pid_; }
  /// Lets a child in mode "wait" go on.
  void go() {
    if (::write(in_, "go\n", 3) != 3) throw std::runtime_error("cannot write to the child");
  }

  /// Reads lines until one starts with @p prefix (true) or the child's output ends (false).
  bool readUntil(const std::string& prefix) {
    char line[4096];
    while (std::fgets(line, sizeof line, out_) != nullptr) {
      const std::string l(line);
      lines_.push_back(l);
      unsigned long long id = 0;
      int persisted = 0;
      if (std::sscanf(line, "reported %llu persisted %d", &id, &persisted) == 2) {
        reported_.push_back(id);
        if (persisted == 1) persisted_.push_back(id);
      }
      if (!prefix.empty() && l.compare(0, prefix.size(), prefix) == 0) return true;
    }
    return false;
  }
  /// Reads until @p n keyframes were reported; false if the output ended first.
  bool readReports(std::size_t n) {
    while (reported_.size() < n) {
      if (!readUntil("reported ")) return false;
    }
    return true;
  }
  /// SIGKILLs the child, reads what it had written before and reaps it; true if the signal
  /// killed it.
  bool kill() {
    ::kill(pid_, SIGKILL);
    readUntil("");
    return WIFSIGNALED(reap());
  }
  /// Waits for the child and reads all it wrote; returns its wait status.
  int finish() {
    readUntil("");
    return reap();
  }
  const std::vector<uint64_t>& reported() const { return reported_; }
  const std::vector<uint64_t>& persisted() const { return persisted_; }
  std::size_t count(const std::string& text) const {
    return static_cast<std::size_t>(std::count_if(lines_.begin(), lines_.end(), [&](const auto& l) {
      return l.find(text) != std::string::npos;
    }));
  }
  /// The lines that hold @p text (all of them without).
  std::string lines(const std::string& text = "") const {
    std::string all;
    for (const auto& l : lines_) {
      if (l.find(text) != std::string::npos) all += l;
    }
    return all;
  }
  std::string output() const { return lines(); }

 private:
  int reap() {
    int status = 0;
    ::waitpid(pid_, &status, 0);
    reaped_ = true;
    return status;
  }
  pid_t pid_ = -1;
  FILE* out_ = nullptr;
  int in_ = -1;
  bool reaped_ = false;
  std::vector<std::string> lines_;
  std::vector<uint64_t> reported_;
  std::vector<uint64_t> persisted_;
};

/// Every reported keyframe of @p dir is there, with its stamp (session @p first on, stamps 0, 1,
/// ...), perhaps one more (the one being committed); the store verifies. Returns the count.
std::size_t expectReportedKeyframesKept(const std::string& dir, std::size_t first,
                                        const std::vector<uint64_t>& reported,
                                        std::vector<std::string>* log) {
  for (std::size_t i = 0; i < reported.size(); ++i) EXPECT_EQ(reported[i], first + i);
  LoopDetector reopened(databaseConfig(dir), [&](const std::string& l) { log->push_back(l); });
  EXPECT_GE(reopened.size(), first + reported.size());
  EXPECT_LE(reopened.size(), first + reported.size() + 1);
  for (std::size_t i = first; i < reopened.size(); ++i) {
    EXPECT_EQ(reopened.keyframe(i).stamp, double(i - first));
  }
  KeyframeStore store(dir, reopened.shape(), KeyframeStore::Mode::kReadOnly);
  const StoreReport report = store.verify();
  EXPECT_TRUE(report.problems.empty()) << report.problems.front();
  return reopened.size();
}

/// A database with the same history and no crash: @p first scans, then, as a second session,
/// the sequence from its start up to @p total keyframes, then one more writer's start.
std::string uninterrupted(std::size_t first, std::size_t total) {
  const std::string reference = tempDir();
  if (first > 0) fill(reference, first);
  fill(reference, total - first);
  { LoopDetector writer(databaseConfig(reference)); }
  return reference;
}

TEST_F(LoopDetectorTest, SigkillMidRunLosesNothingThatWasReported) {
  for (const std::size_t kill_after : {1U, 5U, 9U}) {
    SCOPED_TRACE("killed after " + std::to_string(kill_after) + " reports");
    const std::string dir = tempDir();
    CrashChild child(dir, "");
    ASSERT_TRUE(child.readReports(kill_after)) << child.output();
    // The child may be in the middle of the next scan (extraction, commit or snapshot).
    ASSERT_TRUE(child.kill()) << child.output();
    std::vector<std::string> log;
    const std::size_t stored = expectReportedKeyframesKept(dir, 0, child.reported(), &log);
    // The index (snapshot, if one was written, plus the replayed keyframes) answers as one
    // built from the same scans without a crash.
    EXPECT_EQ(answers(dir, nullptr), answers(uninterrupted(0, stored), nullptr));
  }
}

TEST_F(LoopDetectorTest, SigkillDuringASnapshotWriteKeepsThePreviousSnapshotAndLosesNothing) {
  // A first session of 4 keyframes and its snapshot; the second one's periodic snapshot (at 8
  // keyframes, snapshot_interval 4) goes to its temporary file, here a FIFO of 4 KB, which this
  // test reads 4 KB of: the writer's thread is then in the middle of writing, and the process
  // is killed.
  const std::string dir = tempDir();
  fill(dir, 4);
  const std::string snapshot = dir + "/" + LoopDetector::kSnapshotFile;
  ASSERT_EQ(readIndexSnapshot(snapshot).covered, 4U);
  CrashChild child(dir, "wait");
  ASSERT_TRUE(child.readUntil("opened")) << child.output();
  const std::string fifo = snapshot + ".tmp." + std::to_string(child.pid());
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0) << std::strerror(errno);
  const int fd = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  ASSERT_GE(fd, 0) << std::strerror(errno);
  const int pipe_bytes = ::fcntl(fd, F_SETPIPE_SZ, 4096);
  ASSERT_GT(pipe_bytes, 0) << std::strerror(errno);
  child.go();
  std::vector<uint8_t> written;
  const auto read_available = [&]() {
    uint8_t buf[4096];
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n > 0) written.insert(written.end(), buf, buf + n);
    return n;
  };
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (written.size() < 4096 && std::chrono::steady_clock::now() < deadline) {
    pollfd p{fd, POLLIN, 0};
    ::poll(&p, 1, 100);
    if (read_available() <= 0) ::usleep(1000);
  }
  // While the write is stuck, the scans go on: ids 4..10 are reported; id 11 is the 12th
  // keyframe, whose next snapshot waits for this one.
  const bool went_on = written.size() >= 4096 && child.readReports(7);
  const bool killed = child.kill();
  ASSERT_GE(written.size(), 4096U) << "the snapshot was not started: " << child.output();
  ASSERT_TRUE(went_on) << child.output();
  ASSERT_TRUE(killed) << child.output();
  // What the writer had put into the pipe before the kill; all of it is what a regular file
  // would hold.
  while (read_available() > 0) {
  }
  ::close(fd);
  ASSERT_EQ(::unlink(fifo.c_str()), 0);
  {
    std::ofstream partial(fifo, std::ios::binary);
    partial.write(reinterpret_cast<const char*>(written.data()),
                  static_cast<std::streamsize>(written.size()));
  }
  const std::size_t reported = child.reported().size();
  ASSERT_EQ(reported, 7U) << child.output();

  std::vector<std::string> log;
  const std::size_t stored = expectReportedKeyframesKept(dir, 4, child.reported(), &log);
  // The unfinished file is removed, and the snapshot of the first session is the one loaded.
  EXPECT_FALSE(pathExists(fifo));
  EXPECT_TRUE(anyContains(log, "removed 1 unfinished index snapshot file(s) (" +
                                   std::to_string(written.size()) + " bytes)"))
      << ::testing::PrintToString(log);
  EXPECT_TRUE(anyContains(log, "index snapshot covers 4 keyframes: replayed the " +
                                   std::to_string(stored - 4) + " stored after it"))
      << ::testing::PrintToString(log);
  const std::string reference = uninterrupted(4, stored);
  // The write was interrupted: a whole snapshot of 8 keyframes is larger than what it wrote.
  {
    const std::string whole = tempDir();
    fill(whole, 4);
    fill(whole, 4);
    const uint64_t whole_bytes = bytesOf(whole + "/" + LoopDetector::kSnapshotFile);
    EXPECT_LT(written.size(), whole_bytes);
    std::printf("[ measured ] killed after %zu of %llu snapshot bytes, %zu keyframes reported\n",
                written.size(), static_cast<unsigned long long>(whole_bytes), reported);
  }
  EXPECT_EQ(answers(dir, nullptr), answers(reference, nullptr));
}

TEST_F(LoopDetectorTest, SigkillDuringSqlitesCheckpointLosesNothing) {
  // The child's SQLite stops in the first write to the database file after the last scan, i.e.
  // in the checkpoint of the WAL when the detector closes, and is killed there.
  const std::string dir = tempDir();
  CrashChild child(dir, "checkpoint");
  ASSERT_TRUE(child.readUntil("checkpoint write")) << child.output();
  ASSERT_TRUE(child.kill()) << child.output();
  ASSERT_EQ(child.reported().size(), sequence().scans.size());
  EXPECT_EQ(child.count("closed"), 0U);
  // The WAL is still there (a finished close removes it): the database file is half updated.
  const std::string db = dir + "/" + KeyframeStore::kFileName;
  const uint64_t wal = bytesOf(db + "-wal");
  ASSERT_GT(wal, 0U);
  std::printf("[ measured ] killed in the checkpoint: %llu bytes of WAL, %llu of database\n",
              static_cast<unsigned long long>(wal), static_cast<unsigned long long>(bytesOf(db)));
  std::vector<std::string> log;
  const std::size_t stored = expectReportedKeyframesKept(dir, 0, child.reported(), &log);
  EXPECT_EQ(stored, sequence().scans.size());
  EXPECT_EQ(answers(dir, nullptr), answers(uninterrupted(0, stored), nullptr));
}

TEST_F(LoopDetectorTest, AFolderMadeReadOnlyWhileRunningLosesNothingAndOpensReadOnlyAfter) {
  // After 6 scans the child (root without the capabilities that override file modes, or
  // another user) makes the database folder and its files read-only and goes on. Linux keeps
  // the files it has open writable (a remount read-only is refused while they are open): the
  // keyframes are still committed; new files (the snapshot's) cannot be made.
  const std::string dir = tempDir();
  CrashChild child(dir, "read-only");
  const int status = child.finish();
  makeReadOnly(dir, false);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status << child.output();
  ASSERT_EQ(child.count("folder made read-only"), 1U) << child.output();
  // It went on: every scan was reported, and the snapshot's failure was reached.
  ASSERT_EQ(child.reported().size(), sequence().scans.size()) << child.output();
  EXPECT_GE(child.count("could not write the index snapshot"), 1U) << child.output();
  EXPECT_EQ(child.persisted(), child.reported()) << child.output();
  // Afterwards a writer is refused with a reason; a reader opens it and has every keyframe.
  EXPECT_EQ(child.count("writer refused: database '" + dir + "' is not writable"), 1U)
      << child.output();
  EXPECT_EQ(child.count("open it read-only (read_only: true)"), 1U) << child.output();
  EXPECT_EQ(child.count("reader opened " + std::to_string(sequence().scans.size())), 1U)
      << child.output();
  std::printf("[ measured ] %zu snapshot failures; %s", child.count("could not write"),
              child.lines("writer refused").c_str());
  std::vector<std::string> log;
  const std::size_t stored = expectReportedKeyframesKept(dir, 0, child.reported(), &log);
  EXPECT_EQ(stored, sequence().scans.size());
  EXPECT_EQ(answers(dir, nullptr), answers(uninterrupted(0, stored), nullptr));
}

}  // namespace
}  // namespace ilc
