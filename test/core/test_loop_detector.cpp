/// Tests of the loop detector on real KITTI scans (HDL-64E, ../shared/data/kitti00): the scan
/// against itself seen from displaced poses, the exclusion window, sessions, read-only mode, the
/// persistent database (reopen, snapshot missing / truncated / corrupted / stale, incompatible
/// configuration, corrupted SQLite) and a SIGKILL crash test.

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "command.h"
#include "intensity_loop_closure/common/binary_io.h"
#include "intensity_loop_closure/detector/descriptor_matcher.h"
#include "intensity_loop_closure/detector/loop_detector.h"
#include "intensity_loop_closure/eval/ground_truth.h"
#include "intensity_loop_closure/image/panorama_builder.h"
#include "intensity_loop_closure/index/bow/vocabulary_training.h"
#include "intensity_loop_closure/io/kitti_reader.h"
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

/// The child of the crash test: runs the detector over the sequence in ILC_CRASH_CHILD_DIR and
/// writes each keyframe id to stdout once process() has returned it (i.e. reported it).
TEST(LoopDetectorCrashChild, Run) {
  const char* dir = std::getenv("ILC_CRASH_CHILD_DIR");
  if (dir == nullptr) GTEST_SKIP() << "only runs as the child of the crash test";
  LoopDetector detector(databaseConfig(dir));
  const Sequence& seq = sequence();
  for (std::size_t i = 0; i < seq.scans.size(); ++i) {
    const DetectionResult r = detector.process(seq.scans[i].view(), static_cast<double>(i));
    std::printf("reported %llu\n", static_cast<unsigned long long>(r.keyframe_id));
    std::fflush(stdout);
  }
  // Never reached in the test: the parent kills it first; the sleep keeps it alive until then.
  ::sleep(60);
}

TEST_F(LoopDetectorTest, SigkillMidRunLosesNothingThatWasReported) {
  for (const std::size_t kill_after : {1U, 5U, 9U}) {
    SCOPED_TRACE("killed after " + std::to_string(kill_after) + " reports");
    const std::string dir = tempDir();
    int out[2];
    ASSERT_EQ(::pipe(out), 0);
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      ::dup2(out[1], STDOUT_FILENO);
      ::close(out[0]);
      ::close(out[1]);
      ::setenv("ILC_CRASH_CHILD_DIR", dir.c_str(), 1);
      ::execl("/proc/self/exe", "test_loop_detector", "--gtest_filter=LoopDetectorCrashChild.Run",
              static_cast<char*>(nullptr));
      ::_exit(127);
    }
    ::close(out[1]);
    FILE* lines = ::fdopen(out[0], "r");
    std::size_t reported = 0;
    char line[256];
    while (reported < kill_after && std::fgets(line, sizeof line, lines) != nullptr) {
      unsigned long long id = 0;
      if (std::sscanf(line, "reported %llu", &id) == 1) {
        EXPECT_EQ(id, reported);
        ++reported;
      }
    }
    // The child may be in the middle of the next scan (extraction, commit or snapshot).
    ::kill(child, SIGKILL);
    int status = 0;
    ::waitpid(child, &status, 0);
    std::fclose(lines);
    ASSERT_TRUE(WIFSIGNALED(status)) << "child exited with " << status;
    ASSERT_EQ(reported, kill_after);

    // Reopened: every reported keyframe is there (and perhaps the one being committed).
    std::vector<std::string> log;
    LoopDetectorConfig ro = databaseConfig(dir);
    ro.read_only = true;
    auto reopened =
        std::make_unique<LoopDetector>(ro, [&](const std::string& l) { log.push_back(l); });
    ASSERT_GE(reopened->size(), kill_after);
    ASSERT_LE(reopened->size(), kill_after + 1);
    const std::size_t stored = reopened->size();
    for (std::size_t i = 0; i < stored; ++i) EXPECT_EQ(reopened->keyframe(i).stamp, double(i));
    KeyframeStore store(dir, reopened->shape(), KeyframeStore::Mode::kReadOnly);
    EXPECT_TRUE(store.verify().problems.empty());

    // The index (snapshot, if one was written, plus the replayed keyframes) answers as one
    // built from the same scans without a crash.
    reopened.reset();
    const std::string reference = tempDir();
    fill(reference, stored);
    EXPECT_EQ(answers(dir, nullptr), answers(reference, nullptr));
  }
}

}  // namespace
}  // namespace ilc
