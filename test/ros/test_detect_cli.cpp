// `ilc detect` as a user runs it on a recording without ground truth: the simulator's short drive
// (a one-block loop, then its first street again), with its noisy odometry. Its closures go to
// closures.csv and, through the reference backend, into a trajectory that must be closer to the
// ground truth than the odometry; with --database on a disk that fills during the drive
// (RLIMIT_FSIZE through prlimit), the closures must be those of the run without a database and
// the database exactly what was written.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "closures_csv.h"
#include "command.h"
#include "ilc_program.h"
#include "intensity_loop_closure/eval/closure_evaluation.h"
#include "intensity_loop_closure/eval/ground_truth.h"
#include "intensity_loop_closure/eval/trajectory_error.h"

namespace {

using ilc::test::CommandResult;

std::string tempDir(const std::string& name) {
  return ilc::test::freshTempDir("ilc_detectcli", name);
}

nlohmann::json readJson(const std::string& path) {
  std::ifstream f(path);
  return nlohmann::json::parse(f);
}

/// The rows of closures.csv without the last columns from "persisted" on (which differ between
/// a run that writes every keyframe and one that cannot).
std::vector<std::string> closureRows(const std::string& path) {
  std::ifstream f(path);
  std::vector<std::string> rows;
  std::string line;
  std::getline(f, line);  // header
  while (std::getline(f, line)) {
    std::size_t pos = 0;
    for (int comma = 0; comma < 17 && pos != std::string::npos; ++comma) {
      pos = line.find(',', pos + 1);
    }
    rows.push_back(line.substr(0, pos));
  }
  return rows;
}

/// ATE (aligned, m) of a TUM file against the ground truth at its stamps.
double ate(const std::string& tum, const std::vector<ilc::StampedPose>& truth) {
  const std::vector<ilc::StampedPose> est = ilc::readGroundTruth(tum, ilc::PoseFormat::kTum);
  std::vector<double> stamps;
  std::vector<Eigen::Isometry3d> poses;
  for (const auto& p : est) {
    stamps.push_back(p.stamp);
    poses.push_back(p.pose);
  }
  const ilc::PoseAssociation a = ilc::associatePoses(stamps, truth, 1e-3);
  return ilc::absoluteTrajectoryError(poses, a.poses).rmse;
}

class DetectCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    sim_ = tempDir("sim");
    const CommandResult s = ilc::test::runIlc("simulate --route short --seed 1 -q --out " + sim_);
    ASSERT_EQ(s.status, 0) << s.out;
    // Every scan a keyframe (the paper's protocol: each query scan is a node of the graph);
    // the keyframe policy is tested below.
    memory_ = tempDir("memory");
    const CommandResult r =
        ilc::test::runIlc("detect " + sim_ + "/sequence.bag --odometry " + sim_ +
                          "/odometry_tum.txt --every-scan -q --out " + memory_);
    ASSERT_EQ(r.status, 0) << r.out;
    std::cout << r.out;
  }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(sim_);
    std::filesystem::remove_all(memory_);
  }
  static inline std::string sim_, memory_;
};

TEST_F(DetectCli, ClosuresAndTheBackendsTrajectory) {
  const nlohmann::json j = readJson(memory_ + "/summary.json");
  EXPECT_EQ(j["scans"], 589);
  EXPECT_EQ(j["keyframes_kept"], 589);
  EXPECT_EQ(j["keyframes_without_pose"], 0);
  EXPECT_EQ(j["rejected"], 0);
  const std::vector<std::string> rows = closureRows(memory_ + "/closures.csv");
  EXPECT_EQ(rows.size(), j["closures"].get<std::size_t>());
  // 120 scans of the drive have a true loop within 5 m, 132 within 10 m (more than 120 scans
  // back; see test_evaluate_cli). The bird's-eye view also closes loops with scans 5-10 m away
  // (with the right pose: `ilc evaluate` judges every closure of this drive against the ground
  // truth, all 126 are true loops at 10 m), so at most 132 scans close a loop, and the goal of
  // recall at zero wrong closures asks for most of the 120 (at least the paper's 0.7088: 86).
  const std::size_t with_closure = j["scans_with_closure"].get<std::size_t>();
  EXPECT_LE(with_closure, 132U);
  EXPECT_GE(with_closure, 86U);
  // The graph: a vertex per keyframe, an odometry edge between consecutive ones, an edge per
  // closure.
  std::ifstream g2o(memory_ + "/graph.g2o");
  std::size_t vertices = 0, edges = 0;
  std::string line;
  while (std::getline(g2o, line)) {
    vertices += line.rfind("VERTEX_SE3:QUAT ", 0) == 0;
    edges += line.rfind("EDGE_SE3:QUAT ", 0) == 0;
  }
  EXPECT_EQ(vertices, 589U);
  EXPECT_EQ(edges, 588U + rows.size());
  // What the closures do to the map: the optimised trajectory is closer to the ground truth
  // than the odometry (goal of the trust issue: at most a fifth on the default drive; on this
  // short one the odometry drifts less, so at most half).
  const std::vector<ilc::StampedPose> truth =
      ilc::readGroundTruth(sim_ + "/ground_truth_tum.txt", ilc::PoseFormat::kTum);
  const double before = ate(memory_ + "/keyframes_tum.txt", truth);
  const double after = ate(memory_ + "/optimised_tum.txt", truth);
  std::printf("[ measured ] %zu scans with a closure, ATE odometry %.3f m -> optimised %.3f m\n",
              with_closure, before, after);
  EXPECT_LE(after, before / 2.0);
}

/// Vertex ids and loop-edge (match, query) pairs of a g2o file written by `ilc detect`; the
/// odometry edges join consecutive vertices.
struct G2oGraph {
  std::set<uint64_t> vertices;
  std::vector<std::pair<uint64_t, uint64_t>> loops;
};

G2oGraph readG2o(const std::string& path) {
  G2oGraph g;
  std::ifstream in(path);
  std::string line;
  std::vector<std::pair<uint64_t, uint64_t>> edges;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string tag;
    fields >> tag;
    uint64_t a = 0, b = 0;
    if (tag == "VERTEX_SE3:QUAT" && fields >> a) g.vertices.insert(a);
    if (tag == "EDGE_SE3:QUAT" && fields >> a >> b) edges.emplace_back(a, b);
  }
  // Odometry edges join a vertex to the next one; the rest are closures.
  std::vector<uint64_t> order(g.vertices.begin(), g.vertices.end());
  std::set<std::pair<uint64_t, uint64_t>> consecutive;
  for (std::size_t i = 1; i < order.size(); ++i) consecutive.emplace(order[i - 1], order[i]);
  for (const auto& e : edges) {
    if (consecutive.erase(e) == 0) g.loops.push_back(e);
  }
  return g;
}

TEST_F(DetectCli, TheKeyframePolicyBoundsKeyframesAndClosures) {
  // The package's configuration: a keyframe when the odometry says the sensor moved 3 m, every
  // scan queried, one closure per keyframe.
  const std::string out = tempDir("policy");
  const CommandResult r = ilc::test::runIlc("detect " + sim_ + "/sequence.bag --odometry " + sim_ +
                                            "/odometry_tum.txt -q --out " + out);
  ASSERT_EQ(r.status, 0) << r.out;
  const nlohmann::json j = readJson(out + "/summary.json");
  const nlohmann::json every = readJson(memory_ + "/summary.json");
  EXPECT_EQ(j["scans"], 589);
  const auto kept = j["keyframes_kept"].get<std::size_t>();
  const nlohmann::json& k = j["keyframe_policy"];
  EXPECT_EQ(k["min_distance_m"].get<double>(), 3.0);
  // The goal: keyframes at most a third of the scans (at about 0.8 m per scan, a
  // keyframe every 3 m keeps about a quarter), at most one closure per keyframe, and the
  // queries that are not keyframes still answered.
  EXPECT_LE(kept, 589U / 3);
  EXPECT_EQ(k["non_keyframes"].get<std::size_t>() + kept - k["promoted"].get<std::size_t>(), 589U);
  EXPECT_EQ(k["promoted"], 0);  // every scan has a pose
  const auto closures = j["closures"].get<std::size_t>();
  EXPECT_LE(closures, kept);
  ASSERT_GT(closures, 0U);
  // Every closure joins two keyframes: both ends are vertices of the graph.
  const G2oGraph g = readG2o(out + "/graph.g2o");
  EXPECT_EQ(g.vertices.size(), kept);
  EXPECT_EQ(g.loops.size(), closures);
  for (const auto& [match, query] : g.loops) {
    EXPECT_TRUE(g.vertices.count(match)) << match;
    EXPECT_TRUE(g.vertices.count(query)) << query;
  }
  // The closures a backend gets still correct the map (at most half the odometry's error, the
  // bound of the every-scan run above).
  const std::vector<ilc::StampedPose> truth =
      ilc::readGroundTruth(sim_ + "/ground_truth_tum.txt", ilc::PoseFormat::kTum);
  const double before = ate(out + "/keyframes_tum.txt", truth);
  const double after = ate(out + "/optimised_tum.txt", truth);
  std::printf(
      "[ measured ] keyframe policy: %zu of 589 scans kept (every scan: %zu closures), %zu "
      "closures, %zu handed on to the last keyframe, ATE odometry %.3f m -> optimised %.3f m\n",
      kept, every["closures"].get<std::size_t>(), closures,
      k["closures_handed_on"].get<std::size_t>(), before, after);
  EXPECT_LE(after, before / 2.0);
  std::filesystem::remove_all(out);
}

TEST_F(DetectCli, AFullDiskDoesNotSwitchLoopClosureOff) {
  ASSERT_EQ(ilc::test::runCommand("command -v prlimit").status, 0) << "prlimit (util-linux)";
  // 589 keyframes take about 12 MB; a 3 MB limit fills the disk after about a hundred, before
  // the revisit that closes the loops.
  const std::string db = tempDir("db"), out = tempDir("full");
  const CommandResult r = ilc::test::runCommand(
      "sh -c \"trap '' XFSZ; exec prlimit --fsize=3000000 -- \\\"\\$@\\\"\" sh " +
      std::string(ILC_BINARY) + " detect " + sim_ + "/sequence.bag --odometry " + sim_ +
      "/odometry_tum.txt --every-scan --database " + db + " -q --out " + out);
  ASSERT_EQ(r.status, 0) << r.out;
  const nlohmann::json j = readJson(out + "/summary.json");
  const nlohmann::json& d = j["database"];
  // The case reached the fallback before the revisit (scan 476 closes the first loop).
  ASSERT_GT(d["persist_failures"].get<int>(), 0) << r.out;
  const std::size_t written = d["persisted_this_run"].get<std::size_t>();
  EXPECT_LT(written, 470U);
  EXPECT_EQ(d["unpersisted_keyframes"].get<std::size_t>(), 589U - written);
  EXPECT_EQ(d["dropped_keyframes"], 0);
  // Every scan queried (deskewed with the same odometry), with the closures of the run without a
  // database.
  EXPECT_EQ(j["scans"], 589);
  const std::vector<std::string> full = closureRows(out + "/closures.csv");
  const std::vector<std::string> memory = closureRows(memory_ + "/closures.csv");
  ASSERT_GT(memory.size(), 0U);
  EXPECT_EQ(full, memory);
  // The log says what was not written; the database is exactly what was, and checks out.
  EXPECT_NE(r.out.find("loop closure goes on"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("shutting down with " + std::to_string(589 - written) + " keyframes"),
            std::string::npos)
      << r.out;
  const CommandResult v = ilc::test::runIlc("db verify " + db + " --json");
  EXPECT_EQ(v.status, 0) << v.out;
  const nlohmann::json report = ilc::test::lastJson(v);
  EXPECT_EQ(report["keyframes"], written);
  EXPECT_TRUE(report["problems"].empty()) << v.out;
  // With room again, the next run continues the database after its last keyframe.
  const std::string out2 = tempDir("again");
  const CommandResult again = ilc::test::runIlc("detect " + sim_ + "/sequence.bag --database " +
                                                db + " --max-scans 10 -q --out " + out2);
  ASSERT_EQ(again.status, 0) << again.out;
  const nlohmann::json j2 = readJson(out2 + "/summary.json");
  EXPECT_EQ(j2["database"]["session"], 2);
  EXPECT_EQ(j2["database"]["keyframes"], written + 10);
  EXPECT_EQ(j2["database"]["persisted_this_run"], 10);
  std::printf("[ measured ] disk full after %zu keyframes: %zu closures, as without a database\n",
              written, full.size());
  for (const auto& dir : {db, out, out2}) std::filesystem::remove_all(dir);
}

using ilc::test::CsvClosure;
using ilc::test::readClosuresCsv;

TEST_F(DetectCli, TheBagsOdometryTopicGivesTheRunOfItsTumFile) {
  // The simulated bag carries the noisy odometry of odometry_tum.txt also as nav_msgs/Odometry
  // of the sensor frame (/odometry/noisy, full precision; the TUM file has 6 decimals): the same
  // keyframes and closures, transforms within what the rounding moves.
  const std::string out = tempDir("odometry_topic");
  const CommandResult r =
      ilc::test::runIlc("detect " + sim_ + "/sequence.bag --odometry-topic /odometry/noisy " +
                        "--every-scan -q --out " + out);
  ASSERT_EQ(r.status, 0) << r.out;
  const nlohmann::json j = readJson(out + "/summary.json");
  EXPECT_NE(j["poses"]["source"].get<std::string>().find("/odometry/noisy"), std::string::npos)
      << j["poses"];
  EXPECT_EQ(j["poses"]["scans_with_pose"], 589);
  EXPECT_EQ(j["keyframes_without_pose"], 0);
  const std::vector<CsvClosure> topic = readClosuresCsv(out + "/closures.csv");
  const std::vector<CsvClosure> file = readClosuresCsv(memory_ + "/closures.csv");
  ASSERT_EQ(topic.size(), file.size());
  ASSERT_GT(file.size(), 0U);
  double worst_m = 0.0, worst_deg = 0.0;
  for (std::size_t i = 0; i < file.size(); ++i) {
    EXPECT_EQ(topic[i].query_id, file[i].query_id) << "closure " << i;
    EXPECT_EQ(topic[i].match_id, file[i].match_id) << "closure " << i;
    EXPECT_EQ(topic[i].inliers, file[i].inliers) << "closure " << i;
    const ilc::ClosurePoseError e = ilc::closurePoseError(topic[i].transform, file[i].transform);
    worst_m = std::max(worst_m, e.translation_m);
    worst_deg = std::max(worst_deg, e.rotation_deg);
  }
  std::printf(
      "[ measured ] %zu closures by the odometry topic, as by the TUM file; transforms "
      "apart by at most %.2g m, %.2g deg\n",
      file.size(), worst_m, worst_deg);
  EXPECT_LT(worst_m, 1e-3);
  EXPECT_LT(worst_deg, 1e-2);
  std::filesystem::remove_all(out);
}

TEST_F(DetectCli, TheBagsTfGivesEveryKeyframeItsTruePose) {
  // The simulator's /tf is the ground truth (odom -> os_sensor at 50 Hz): with --tf-frame odom
  // each keyframe's pose is the ground truth at its stamp, and so is the truth each closure is
  // judged against.
  const std::string out = tempDir("tf");
  const CommandResult r =
      ilc::test::runIlc("detect " + sim_ + "/sequence.bag --tf-frame odom -q --out " + out);
  ASSERT_EQ(r.status, 0) << r.out;
  const nlohmann::json j = readJson(out + "/summary.json");
  EXPECT_EQ(j["poses"]["scans_with_pose"], 589);
  EXPECT_EQ(j["poses"]["scans_without_pose"], 0);
  EXPECT_EQ(j["deskew"]["outcomes"]["applied"], 589);
  const std::vector<ilc::StampedPose> truth = ilc::sortedByStamp(
      ilc::readGroundTruth(sim_ + "/ground_truth_tum.txt", ilc::PoseFormat::kTum));
  const std::vector<ilc::StampedPose> keyframes =
      ilc::readGroundTruth(out + "/keyframes_tum.txt", ilc::PoseFormat::kTum);
  // The keyframe policy by the true poses: a keyframe every 3 m (at most a third of the scans).
  ASSERT_GT(keyframes.size(), 1U);
  EXPECT_LE(3 * keyframes.size(), 589U + 3U);
  ilc::PoseAssociation counts;
  double worst = 0.0;
  for (const ilc::StampedPose& k : keyframes) {
    const auto t = ilc::associatePose(truth, k.stamp, 1e-4, counts);
    ASSERT_TRUE(t) << "no ground truth at " << k.stamp;
    worst = std::max(worst, ilc::closurePoseError(k.pose, *t).translation_m);
  }
  EXPECT_EQ(counts.exact, keyframes.size());
  EXPECT_LT(worst, 1e-5);  // the TUM files' 6 decimals
  // Every closure against the true relative pose of its keyframes: none wrong by the trust
  // issue's 2 m / 10 degrees.
  const std::vector<CsvClosure> closures = readClosuresCsv(out + "/closures.csv");
  ASSERT_GT(closures.size(), 0U);
  double worst_m = 0.0, worst_deg = 0.0;
  for (const CsvClosure& c : closures) {
    const auto q = ilc::associatePose(truth, c.query_stamp, 1e-4, counts);
    const auto m = ilc::associatePose(truth, c.match_stamp, 1e-4, counts);
    ASSERT_TRUE(q && m) << "closure " << c.query_id << " -> " << c.match_id;
    const ilc::ClosurePoseError e = ilc::closurePoseError(c.transform, m->inverse() * *q);
    worst_m = std::max(worst_m, e.translation_m);
    worst_deg = std::max(worst_deg, e.rotation_deg);
  }
  std::printf(
      "[ measured ] poses from tf: %zu keyframes at their true poses (%.1g m), %zu "
      "closures, worst %.3f m / %.3f deg from the truth\n",
      keyframes.size(), worst, closures.size(), worst_m, worst_deg);
  EXPECT_LT(worst_m, 2.0);
  EXPECT_LT(worst_deg, 10.0);
  std::filesystem::remove_all(out);
}

TEST_F(DetectCli, AFrameTheBagsTfLacksLeavesScansWithoutPoseAndSaysSo) {
  const std::string out = tempDir("tf_map");
  const CommandResult r = ilc::test::runIlc(
      "detect " + sim_ + "/sequence.bag --tf-frame map --max-scans 30 --out " + out);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("tf: no pose of 'os_sensor' in 'map'"), std::string::npos) << r.out;
  const nlohmann::json j = readJson(out + "/summary.json");
  EXPECT_EQ(j["scans"], 30);
  EXPECT_EQ(j["poses"]["scans_without_pose"], 30);
  EXPECT_EQ(j["keyframes_without_pose"], 30);
  EXPECT_FALSE(j["poses"]["last_tf_error"].get<std::string>().empty());
  std::filesystem::remove_all(out);
}

TEST_F(DetectCli, PoseSourcesAreCheckedBeforeAnyScan) {
  const std::string out = tempDir("bad_poses");
  const std::string bag = sim_ + "/sequence.bag";
  const CommandResult two = ilc::test::runIlc("detect " + bag + " --odometry " + sim_ +
                                              "/odometry_tum.txt --tf-frame odom -q --out " + out);
  EXPECT_NE(two.status, 0);
  EXPECT_NE(two.out.find("give one"), std::string::npos) << two.out;
  const CommandResult topic =
      ilc::test::runIlc("detect " + bag + " --odometry-topic /odom -q --out " + out);
  EXPECT_NE(topic.status, 0);
  // The message names the bag's odometry topics.
  EXPECT_NE(topic.out.find("/odometry/noisy"), std::string::npos) << topic.out;
  EXPECT_EQ(topic.out.find("detecting"), std::string::npos) << topic.out;
  std::filesystem::remove_all(out);
}

}  // namespace
