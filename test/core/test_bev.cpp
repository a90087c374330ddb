/// The bird's-eye view: the image of a scan and of the same scan seen from another pose are
/// related by that planar motion; the planar fit recovers a motion among outliers, the same
/// both ways; guided matching pairs only near the prior; the features survive the store's
/// encoding; and the detector with the bird's-eye channel finds revisits of the simulated drive
/// from the other lane and in the opposite direction, with their pose.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <iostream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "command.h"
#include "intensity_loop_closure/common/binary_io.h"
#include "intensity_loop_closure/detector/descriptor_matcher.h"
#include "intensity_loop_closure/detector/loop_detector.h"
#include "intensity_loop_closure/detector/planar_fit.h"
#include "intensity_loop_closure/eval/closure_evaluation.h"
#include "intensity_loop_closure/features/bev_features.h"
#include "intensity_loop_closure/image/bev_image.h"
#include "intensity_loop_closure/image/cloud_decoder.h"
#include "intensity_loop_closure/io/config_yaml.h"
#include "intensity_loop_closure/sim/lidar_model.h"
#include "intensity_loop_closure/sim/sim_output.h"
#include "intensity_loop_closure/sim/sim_sequence.h"
#include "sim_scan.h"
#include "test_data.h"

namespace ilc {
namespace {

constexpr double kDeg = M_PI / 180.0;

Eigen::Isometry3d planarPose(double x, double y, double yaw_deg) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translate(Eigen::Vector3d(x, y, 0.0));
  t.rotate(Eigen::AngleAxisd(yaw_deg * kDeg, Eigen::Vector3d::UnitZ()));
  return t;
}

/// The returns of a simulated scan in its cloud frame.
std::vector<cv::Point3f> pointsOf(const SimScan& s) {
  std::vector<cv::Point3f> points;
  for (std::size_t i = 0; i < s.x.size(); ++i) {
    if (s.valid[i] != 0) points.emplace_back(s.x[i], s.y[i], s.z[i]);
  }
  return points;
}

/// @p points as a sensor at @p pose (in their frame) sees them.
std::vector<cv::Point3f> seenFrom(const std::vector<cv::Point3f>& points,
                                  const Eigen::Isometry3d& pose) {
  const Eigen::Isometry3d inv = pose.inverse();
  std::vector<cv::Point3f> out;
  out.reserve(points.size());
  for (const cv::Point3f& p : points) {
    const Eigen::Vector3d q = inv * Eigen::Vector3d(p.x, p.y, p.z);
    out.emplace_back(static_cast<float>(q.x()), static_cast<float>(q.y()),
                     static_cast<float>(q.z()));
  }
  return out;
}

TEST(BevImage, PixelsAndMetresAreInverseAndHeightsAreAboveTheGround) {
  BevConfig c;
  std::vector<cv::Point3f> points;
  // A flat road at z = -1.8 over the whole image, a 1.5 m box edge and a 6 m pole.
  for (float x = -39.5f; x < 39.5f; x += 0.3f) {
    for (float y = -39.5f; y < 39.5f; y += 0.3f) points.emplace_back(x, y, -1.8f);
  }
  points.emplace_back(10.0f, 5.0f, -1.8f + 1.5f);
  points.emplace_back(-20.0f, -8.0f, -1.8f + 6.0f);
  const BevImage bev = buildBevImage(points, c);
  ASSERT_EQ(bev.size(), 200);
  EXPECT_NEAR(bev.ground_z, -1.8, 1e-6);
  const cv::Point2f px = bev.toPixel(10.0f, 5.0f);
  const cv::Point2f back = bev.toMetric(px.x, px.y);
  EXPECT_NEAR(back.x, 10.0f, 1e-4);
  EXPECT_NEAR(back.y, 5.0f, 1e-4);
  // +x is up, +y is left.
  EXPECT_LT(px.y, 100.0f);
  EXPECT_LT(px.x, 100.0f);
  const auto at = [&](float x, float y) {
    const cv::Point2f p = bev.toPixel(x, y);
    return static_cast<int>(bev.image.at<uint8_t>(static_cast<int>(std::lround(p.y)),
                                                  static_cast<int>(std::lround(p.x))));
  };
  // (1.5 - 0.3) / (3.0 - 0.3) of 255; the pole saturates; the road is 0.
  EXPECT_EQ(at(10.0f, 5.0f), static_cast<int>(std::lround(255.0 * 1.2 / 2.7)));
  EXPECT_EQ(at(-20.0f, -8.0f), 255);
  EXPECT_EQ(cv::countNonZero(bev.image), 2);
}

TEST(BevImage, InvalidConfigurationsAreNamed) {
  BevConfig c;
  c.cell_size = 0.0;
  c.min_height = 4.0;
  c.top_k = -1;
  const std::vector<std::string> problems = c.validate();
  ASSERT_EQ(problems.size(), 3U);
  EXPECT_NE(problems[0].find("bev.cell_size = 0"), std::string::npos) << problems[0];
  EXPECT_NE(problems[1].find("bev.min_height = 4"), std::string::npos) << problems[1];
  EXPECT_NE(problems[2].find("bev.top_k = -1"), std::string::npos) << problems[2];
  EXPECT_THROW(buildBevImage(std::vector<cv::Point3f>{}, c), std::invalid_argument);
}

/// The test: a scan and the same scan seen from (3 m, 180 degrees) away give images
/// related by that planar motion within one cell; ORB on both and the planar fit recover it.
TEST(BevImage, AScanSeenFromThreeMetresAndHalfATurnAwayIsTheSameImageMovedSo) {
  const SimScan scan = test::simulatedScan("os1-64", 200);
  const std::vector<cv::Point3f> a_points = pointsOf(scan);
  ASSERT_GT(a_points.size(), 30000U);
  const Eigen::Isometry3d motion = planarPose(3.0, 0.0, 180.0);  // B's pose in A's frame
  BevConfig c;
  const BevImage a = buildBevImage(a_points, c);
  const BevImage b = buildBevImage(seenFrom(a_points, motion), c);
  // The same ground: the points within the image differ only at its border.
  EXPECT_NEAR(a.ground_z, b.ground_z, 0.05);
  int checked = 0;
  int related = 0;
  const Eigen::Isometry3d to_b = motion.inverse();
  for (int row = 0; row < a.size(); ++row) {
    for (int col = 0; col < a.size(); ++col) {
      const int v = a.image.at<uint8_t>(row, col);
      if (v == 0) continue;
      const cv::Point2f m = a.toMetric(static_cast<float>(col), static_cast<float>(row));
      const Eigen::Vector3d q = to_b * Eigen::Vector3d(m.x, m.y, 0.0);
      const cv::Point2f p = b.toPixel(static_cast<float>(q.x()), static_cast<float>(q.y()));
      const int bc = static_cast<int>(std::lround(p.x));
      const int br = static_cast<int>(std::lround(p.y));
      if (bc < 1 || br < 1 || bc >= b.size() - 1 || br >= b.size() - 1) continue;
      ++checked;
      // The highest point of A's cell lands within one cell of B's: some neighbour is as high
      // (the ground estimates may differ by a few cm: 3 grey levels).
      int best = 0;
      for (int dr = -1; dr <= 1; ++dr) {
        for (int dc = -1; dc <= 1; ++dc)
          best = std::max(best, int(b.image.at<uint8_t>(br + dr, bc + dc)));
      }
      if (best >= v - 3) ++related;
    }
  }
  std::cout << "[ bev ] " << related << " of " << checked
            << " occupied cells related by the motion within one cell\n";
  ASSERT_GT(checked, 500);
  EXPECT_GE(related, checked * 999 / 1000);

  BevExtractor extractor(c);
  const BevFeatures fa = extractor.extract(a);
  const BevFeatures fb = extractor.extract(b);
  ASSERT_GT(fa.size(), 100U);
  MatcherConfig matcher;
  const auto pairs = matchDescriptors(fb.descriptors, fa.descriptors, matcher);
  std::vector<cv::Point2f> q, m;
  for (const auto& p : pairs) {
    q.push_back(fb.points[static_cast<std::size_t>(p.first)]);
    m.push_back(fa.points[static_cast<std::size_t>(p.second)]);
  }
  const PlanarFit fit = ransacPlanar(q, m, 1.0, 500, 42);
  std::cout << "[ bev ] " << fa.size() << " / " << fb.size() << " keypoints, " << pairs.size()
            << " pairs, " << fit.inliers << " planar inliers: x " << fit.x << " y " << fit.y
            << " yaw " << fit.yaw / kDeg << "\n";
  EXPECT_GE(fit.inliers, 30);
  // p_a = fit(p_b): the fit is B's pose in A's frame, within one cell (0.4 m; and the yaw that
  // moves a keypoint 23 m away by one cell, 1 degree).
  EXPECT_NEAR(fit.x, 3.0, 0.4);
  EXPECT_NEAR(fit.y, 0.0, 0.4);
  EXPECT_NEAR(std::remainder(fit.yaw / kDeg - 180.0, 360.0), 0.0, 1.0);
}

TEST(PlanarFit, RecoversAMotionAmongOutliersTheSameBothWays) {
  std::vector<cv::Point2f> q, m;
  const double yaw = 100.0 * kDeg;
  const double c = std::cos(yaw), s = std::sin(yaw);
  uint32_t state = 7;
  const auto rnd = [&]() {  // deterministic, 0..1
    state = state * 1664525u + 1013904223u;
    return static_cast<double>(state >> 8) / static_cast<double>(1u << 24);
  };
  for (int i = 0; i < 100; ++i) {
    const double x = 60.0 * rnd() - 30.0, y = 60.0 * rnd() - 30.0;
    q.emplace_back(static_cast<float>(x), static_cast<float>(y));
    if (i % 5 < 2) {  // 40 % outliers
      m.emplace_back(static_cast<float>(60.0 * rnd() - 30.0),
                     static_cast<float>(60.0 * rnd() - 30.0));
    } else {
      const double noise = 0.1 * (rnd() - 0.5);
      m.emplace_back(static_cast<float>(c * x - s * y + 4.0 + noise),
                     static_cast<float>(s * x + c * y - 2.0 - noise));
    }
  }
  const PlanarFit f = ransacPlanar(q, m, 0.5, 500, 1);
  EXPECT_EQ(f.inliers, 60);
  EXPECT_NEAR(f.x, 4.0, 0.05);
  EXPECT_NEAR(f.y, -2.0, 0.05);
  EXPECT_NEAR(f.yaw, yaw, 0.005);
  const PlanarFit r = ransacPlanar(m, q, 0.5, 500, 1);
  EXPECT_EQ(r.inlier_indices, f.inlier_indices);
  // The inverse motion: R^T (p - t).
  const cv::Point2d back = r.apply(f.apply(cv::Point2d(3.0, -7.0)));
  EXPECT_NEAR(back.x, 3.0, 1e-3);
  EXPECT_NEAR(back.y, -7.0, 1e-3);
  EXPECT_EQ(ransacPlanar({q[0]}, {m[0]}, 0.5, 500, 1).inliers, 0);
  EXPECT_THROW(ransacPlanar(q, {m[0]}, 0.5, 500, 1), std::invalid_argument);
}

TEST(GuidedMatches, PairsOnlyNearThePriorTheSameBothWays) {
  // Four identical descriptors (look-alikes) at different places: the plain matcher's ratio
  // test drops them all; with the prior each pairs with the one where the prior moves it.
  cv::Mat d(4, 32, CV_8UC1, cv::Scalar(0x5a));
  const std::vector<cv::Point3f> a = {{0, 0, 0}, {10, 0, 0}, {0, 10, 0}, {5, 5, 1}};
  const Eigen::Isometry3d prior = planarPose(2.0, 1.0, 90.0);
  std::vector<cv::Point3f> b;
  for (const cv::Point3f& p : a) {
    const Eigen::Vector3d q = prior * Eigen::Vector3d(p.x, p.y, p.z);
    b.emplace_back(static_cast<float>(q.x() + 0.3), static_cast<float>(q.y()),
                   static_cast<float>(q.z()));
  }
  b[3].x += 5.0f;  // beyond the radius: no pair
  MatcherConfig config;
  EXPECT_TRUE(matchDescriptors(d, d, config).empty());
  const auto pairs = guidedMatches(d, a, d, b, prior, 1.0, config);
  const std::vector<std::pair<int, int>> want = {{0, 0}, {1, 1}, {2, 2}};
  EXPECT_EQ(pairs, want);
  auto back = guidedMatches(d, b, d, a, prior.inverse(), 1.0, config);
  for (auto& p : back) std::swap(p.first, p.second);
  std::sort(back.begin(), back.end());
  EXPECT_EQ(back, want);
  // A descriptor too far in Hamming distance does not pair, however close.
  cv::Mat far = d.clone();
  far.row(1).setTo(cv::Scalar(0xa5));
  EXPECT_EQ(guidedMatches(d, a, far, b, prior, 1.0, config).size(), 2U);
  EXPECT_THROW(guidedMatches(d, a, d, {b[0]}, prior, 1.0, config), std::invalid_argument);
}

TEST(BevFeatures, EncodeDecodeRoundTripAndTruncatedBytesAreAnError) {
  const SimScan scan = test::simulatedScan("os1-64", 40);
  BevExtractor extractor{BevConfig()};
  const BevFeatures f = extractor.extract(buildBevImage(pointsOf(scan), BevConfig()));
  ASSERT_GT(f.size(), 20U);
  const std::vector<uint8_t> bytes = encodeBevFeatures(f);
  const BevFeatures g = decodeBevFeatures(bytes, "test");
  ASSERT_EQ(g.size(), f.size());
  EXPECT_EQ(g.ground_z, f.ground_z);
  EXPECT_EQ(g.points[7], f.points[7]);
  EXPECT_EQ(cv::norm(g.descriptors, f.descriptors, cv::NORM_HAMMING), 0.0);
  std::vector<uint8_t> cut(bytes.begin(), bytes.end() - 5);
  EXPECT_THROW(decodeBevFeatures(cut, "test"), FormatError);
  BevFeatures bad = copyOf(f);
  bad.points.pop_back();
  EXPECT_THROW(encodeBevFeatures(bad), std::invalid_argument);
}

/// Revisits of the default simulated drive (town, seed 1; rendered without motion within the
/// sweep, so that the poses are exact) by category: per category 12 queries spread over the
/// drive, each against its nearest earlier scan among 30 keyframes of the drive. The issue's
/// goal is a recall of 0.75 per category, here with the pose within 0.3 m / 2 degrees.
class BevRevisitTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    SequenceConfig c;
    c.lidar = lidarPreset("os1-64");
    c.simulator.motion_distortion = false;
    seq_ = new SequenceSimulator(c);
    std::vector<std::optional<Eigen::Isometry3d>> poses;
    for (std::size_t k = 0; k < seq_->scanCount(); ++k) {
      poses.emplace_back(seq_->poseAt(seq_->scanStamp(k)));
    }
    poses_ = new std::vector<std::optional<Eigen::Isometry3d>>(poses);
    revisits_ = new std::vector<RevisitInfo>(classifyRevisits(poses, LoopTruthConfig{}));
  }
  static void TearDownTestSuite() {
    delete seq_;
    delete poses_;
    delete revisits_;
  }

  static PointBuffer cloud(std::size_t k) {
    SimScan s;
    seq_->render(k, s);
    return decodeCloud(packCloud(s, seq_->lidar()).raw(), DecodeOptions{});
  }

  /// The package's configuration (config/loop_closure.yaml), with the bird's-eye view on or off.
  static LoopDetectorConfig config(bool bev) {
    LoopDetectorConfig c = loadDetectorSettings("").detector;
    c.exclusion_window = 0;
    c.bev.enabled = bev;
    return c;
  }

  /// Queries of @p category: kQueries spread evenly over those of the drive.
  static constexpr std::size_t kQueries = 12;
  static std::vector<std::size_t> queries(RevisitCategory category) {
    std::vector<std::size_t> all;
    for (std::size_t k = 0; k < revisits_->size(); ++k) {
      if ((*revisits_)[k].category == category) all.push_back(k);
    }
    std::vector<std::size_t> picked;
    for (std::size_t i = 0; i < kQueries && !all.empty(); ++i) {
      picked.push_back(all[i * all.size() / kQueries]);
    }
    return picked;
  }

  struct Outcome {
    int found = 0;       ///< the best closure is within 5 m of the query (a true loop)
    int pose_ok = 0;     ///< ... with the pose within 0.3 m / 2 degrees
    int wrong_pose = 0;  ///< accepted closures off by more than 2 m / 10 degrees
    double worst_t = 0.0;
    double worst_r = 0.0;
  };

  /// The keyframes for @p picked: their nearest earlier scans, then others spread over the
  /// drive, 30 in all.
  static std::vector<std::size_t> keyframesFor(const std::vector<std::size_t>& picked) {
    std::vector<std::size_t> scans;  // keyframe id -> scan of the drive
    for (const std::size_t q : picked) scans.push_back(*(*revisits_)[q].nearest);
    const std::size_t step = seq_->scanCount() / 24;
    for (std::size_t k = 0; scans.size() < 30 && k < seq_->scanCount(); k += step) {
      if (std::find(scans.begin(), scans.end(), k) == scans.end()) scans.push_back(k);
    }
    return scans;
  }

  /// The keyframes of @p picked, then each query processed; its best closure is judged by the
  /// ground truth of the scan it matched (an earlier query too is a keyframe then).
  static Outcome run(const std::vector<std::size_t>& picked, bool bev) {
    std::vector<std::size_t> scans = keyframesFor(picked);
    LoopDetector detector(config(bev));
    for (const std::size_t k : scans) detector.process(cloud(k).view(), seq_->scanStamp(k));
    Outcome o;
    for (const std::size_t q : picked) {
      const DetectionResult r = detector.process(cloud(q).view(), seq_->scanStamp(q));
      scans.push_back(q);
      for (const LoopClosure& lc : r.loop_closures) {
        const Eigen::Isometry3d truth = (*(*poses_)[scans[lc.match_id]]).inverse() * *(*poses_)[q];
        const double t = (lc.transform.translation() - truth.translation()).norm();
        const double rot =
            Eigen::AngleAxisd(lc.transform.rotation().transpose() * truth.rotation()).angle() /
            kDeg;
        if (t > 2.0 || rot > 10.0) ++o.wrong_pose;
        if (&lc != &r.loop_closures.front()) continue;
        if (truth.translation().head<2>().norm() > 5.0) continue;
        ++o.found;
        o.worst_t = std::max(o.worst_t, t);
        o.worst_r = std::max(o.worst_r, rot);
        if (t <= 0.3 && rot <= 2.0) ++o.pose_ok;
      }
    }
    return o;
  }

  static SequenceSimulator* seq_;
  static std::vector<std::optional<Eigen::Isometry3d>>* poses_;
  static std::vector<RevisitInfo>* revisits_;
};

SequenceSimulator* BevRevisitTest::seq_ = nullptr;
std::vector<std::optional<Eigen::Isometry3d>>* BevRevisitTest::poses_ = nullptr;
std::vector<RevisitInfo>* BevRevisitTest::revisits_ = nullptr;

TEST_F(BevRevisitTest, FindsOtherLaneAndOppositeDirectionRevisitsWithTheirPose) {
  for (const RevisitCategory category :
       {RevisitCategory::kOtherLaneSameDirection, RevisitCategory::kSameLaneOppositeDirection,
        RevisitCategory::kOtherLaneOppositeDirection}) {
    const std::vector<std::size_t> picked = queries(category);
    ASSERT_EQ(picked.size(), kQueries) << toString(category);
    const Outcome without = run(picked, false);
    const Outcome with = run(picked, true);
    std::cout << "[ bev ] " << toString(category) << ": found " << with.found << " of " << kQueries
              << " (" << with.pose_ok << " within 0.3 m / 2 deg, worst " << with.worst_t << " m "
              << with.worst_r << " deg); without the bird's-eye view " << without.found << "\n";
    // The goal: recall 0.75 in each category (9 of 12) with the pose within 0.3 m / 2 degrees
    // (the tolerance for these revisits), and no closure with a wrong pose.
    EXPECT_GE(with.pose_ok, 9) << toString(category);
    EXPECT_EQ(with.wrong_pose, 0) << toString(category);
    EXPECT_EQ(without.wrong_pose, 0) << toString(category);
  }
}

/// A closure of the planar fit alone is reported with the bird's-eye floors (bev.planar_*), a
/// fit of panorama pairs with the verifier's: raising the planar floors to 1 m / 5 degrees
/// raises only the planar closures' covariance, and each closure's diagonal holds its floors.
TEST_F(BevRevisitTest, PlanarClosuresHaveTheirOwnCovarianceFloors) {
  std::vector<std::size_t> picked = queries(RevisitCategory::kOtherLaneSameDirection);
  const std::vector<std::size_t> opposite = queries(RevisitCategory::kOtherLaneOppositeDirection);
  picked.insert(picked.end(), opposite.begin(), opposite.end());
  const std::vector<std::size_t> scans = keyframesFor(picked);
  const auto closures = [&](const LoopDetectorConfig& c) {
    LoopDetector detector(c);
    for (const std::size_t k : scans) detector.process(cloud(k).view(), seq_->scanStamp(k));
    std::vector<LoopClosure> out;
    for (const std::size_t q : picked) {
      const DetectionResult r = detector.process(cloud(q).view(), seq_->scanStamp(q));
      out.insert(out.end(), r.loop_closures.begin(), r.loop_closures.end());
    }
    return out;
  };
  const LoopDetectorConfig normal = config(true);
  LoopDetectorConfig wide = normal;
  wide.bev.planar_translation_sd = 1.0;
  wide.bev.planar_rotation_sd = 5.0;
  const std::vector<LoopClosure> a = closures(normal);
  const std::vector<LoopClosure> b = closures(wide);
  ASSERT_EQ(a.size(), b.size());  // the floors do not change what is accepted
  int planar = 0, verifier = 0;
  const double deg = M_PI / 180.0;
  // Each of x, y, z holds at least t^2 and each of roll, pitch, yaw r^2 (metres, radians).
  const auto expectFloors = [](const LoopClosure& c, double t, double r) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_GE(c.covariance(k, k), t * t);
      EXPECT_GE(c.covariance(k + 3, k + 3), r * r);
    }
  };
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].match_id, b[i].match_id);
    const double apart = a[i].transform.translation().norm();
    if (closureSource(a[i]) == "bev_planar") {
      ++planar;
      const BevConfig& f = normal.bev;
      expectFloors(a[i], f.planar_translation_sd + f.planar_translation_sd_per_m * apart,
                   (f.planar_rotation_sd + f.planar_rotation_sd_per_m * apart) * deg);
      expectFloors(b[i], 1.0, 5.0 * deg);
    } else {
      ++verifier;
      const VerifierConfig& f = normal.verifier;
      expectFloors(a[i], f.min_translation_sd + f.translation_sd_per_m * apart,
                   (f.min_rotation_sd + f.rotation_sd_per_m * apart) * deg);
      EXPECT_TRUE(a[i].covariance.isApprox(b[i].covariance, 1e-12));
    }
  }
  std::cout << "[ bev ] " << planar << " planar closures, " << verifier << " of panorama pairs\n";
  ASSERT_GT(planar, 0);  // the case reaches the planar path
  ASSERT_GT(verifier, 0);
}

/// A persistent database keeps the bird's-eye features and index: reopened (snapshot loaded) or
/// rebuilt from the keyframes (snapshot deleted), it answers the revisits exactly as a detector
/// in memory; opened with the bird's-eye view off, it is refused by name.
TEST_F(BevRevisitTest, APersistentDatabaseKeepsTheBirdsEyeFeaturesAndIndex) {
  const std::vector<std::size_t> picked = queries(RevisitCategory::kOtherLaneSameDirection);
  const std::vector<std::size_t> scans = keyframesFor(picked);
  std::vector<PointBuffer> keyframe_clouds, query_clouds;
  for (const std::size_t k : scans) keyframe_clouds.push_back(cloud(k));
  for (const std::size_t q : picked) query_clouds.push_back(cloud(q));
  const auto answers = [&](LoopDetector& d) {
    std::vector<DetectionResult> out;
    for (std::size_t i = 0; i < picked.size(); ++i) {
      out.push_back(d.process(query_clouds[i].view(), 1000.0 + static_cast<double>(i)));
    }
    return out;
  };
  LoopDetector memory(config(true));
  for (std::size_t i = 0; i < scans.size(); ++i) {
    memory.process(keyframe_clouds[i].view(), static_cast<double>(i));
  }
  const std::size_t entries = memory.status().index_entries;
  const std::vector<DetectionResult> want = answers(memory);
  int closures = 0;
  for (const DetectionResult& r : want) closures += static_cast<int>(r.loop_closures.size());
  ASSERT_GE(closures, 3);  // the case reaches the bird's-eye path (the test above: 9 of 12)

  const std::string dir = test::makeTempDir("ilc_bev_db");
  LoopDetectorConfig c = config(true);
  c.database_dir = dir;
  c.snapshot_interval = 0;
  {
    LoopDetector writer(c);
    for (std::size_t i = 0; i < scans.size(); ++i) {
      writer.process(keyframe_clouds[i].view(), static_cast<double>(i));
    }
  }  // the snapshot is written on shutdown
  const auto expectSame = [&](const std::vector<DetectionResult>& got, const std::string& how) {
    ASSERT_EQ(got.size(), want.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
      ASSERT_EQ(got[i].loop_closures.size(), want[i].loop_closures.size()) << how << " " << i;
      for (std::size_t k = 0; k < got[i].loop_closures.size(); ++k) {
        const LoopClosure& a = got[i].loop_closures[k];
        const LoopClosure& b = want[i].loop_closures[k];
        EXPECT_EQ(a.match_id, b.match_id) << how;
        EXPECT_EQ(a.inliers, b.inliers) << how;
        EXPECT_EQ(closureSource(a), closureSource(b)) << how;
        EXPECT_TRUE(a.transform.isApprox(b.transform, 1e-9)) << how;
      }
    }
  };
  for (const bool keep_snapshot : {true, false}) {
    const std::string how = keep_snapshot ? "snapshot loaded" : "rebuilt from the keyframes";
    const std::string copy = test::makeTempDir("ilc_bev_db_copy");
    ASSERT_EQ(std::system(("cp -r " + dir + "/. " + copy).c_str()), 0);
    if (!keep_snapshot) {
      ASSERT_EQ(std::remove((copy + "/" + LoopDetector::kSnapshotFile).c_str()), 0);
    }
    std::vector<std::string> lines;
    LoopDetectorConfig reopen = c;
    reopen.database_dir = copy;
    LoopDetector d(reopen, [&](const std::string& l) { lines.push_back(l); });
    ASSERT_EQ(d.size(), scans.size());
    bool rebuilt = false;
    for (const std::string& l : lines)
      rebuilt = rebuilt || l.find("rebuilding") != std::string::npos;
    EXPECT_EQ(rebuilt, !keep_snapshot) << how;
    ASSERT_EQ(d.status().index_entries, entries) << how;
    expectSame(answers(d), how);
  }
  LoopDetectorConfig off = c;
  off.bev.enabled = false;
  try {
    LoopDetector d(off);
    FAIL() << "opened a bird's-eye database without the bird's-eye view";
  } catch (const ShapeMismatch& e) {
    EXPECT_NE(std::string(e.what()).find("bev"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace ilc
