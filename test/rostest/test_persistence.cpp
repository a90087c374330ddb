// The database across runs of the standalone node, and start-up failures: a first run stores
// one pass of a street and save_database writes the index snapshot; a second run on the same
// database_dir is session 2 and closes loops against session 1's keyframes. Invalid parameters
// and a database made with another extractor make the node (and a nodelet loaded into a manager)
// fail to start, with a message naming the parameter, its value and the allowed values.
#include <gtest/gtest.h>

#include <filesystem>

#include <nodelet/NodeletList.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Log.h>

#include "intensity_loop_closure/GetStatus.h"
#include "intensity_loop_closure/LoopClosureArray.h"
#include "intensity_loop_closure/ResetSession.h"
#include "intensity_loop_closure/SaveDatabase.h"
#include "revisit_bags.h"
#include "revisit_checks.h"
#include "rostest_support.h"

namespace ilc {
namespace test {
namespace {

// The node's topics and services are in its namespace (here the root), like a nodelet's.
const std::string kNode = "/persist";

std::vector<std::string> nodeCommand(const std::string& name,
                                     const std::vector<std::string>& params) {
  std::vector<std::string> argv = {develBinDir() + "/loop_closure_node",
                                   "__name:=" + name.substr(1), "points:=/points"};
  for (const auto& p : params) argv.push_back("_" + p);
  return argv;
}

intensity_loop_closure::GetStatus::Response status() {
  intensity_loop_closure::GetStatus s;
  EXPECT_TRUE(callService("/get_status", s));
  return s.response;
}

TEST(Persistence, SaveThenRestartFindsLoopsAgainstThePreviousSession) {
  const ScopedTempDir tmp("persist");
  const std::string& dir = tmp.path();
  const std::string db = dir + "/db";
  const RevisitBags bags = writeRevisitBags(dir);
  const std::size_t n1 = bags.first.stamps.size(), n2 = bags.second.stamps.size();
  const std::vector<std::string> params = {"database_dir:=" + db, "queue_policy:=process_all",
                                           "exclusion_window:=20"};
  const std::string remap = bags.topic + ":=/points";
  ros::NodeHandle nh;
  {
    ChildProcess node(nodeCommand(kNode, params), dir + "/run1.log");
    ASSERT_TRUE(waitForSubscriber("/points", kNode, 60.0)) << node.output();
    ASSERT_TRUE(playBag(bags.first.path, {remap}));
    ASSERT_TRUE(spinUntil([&] { return status().processed == n1; }, 60.0)) << node.output();
    EXPECT_EQ(status().session, 1U);
    intensity_loop_closure::SaveDatabase save;
    ASSERT_TRUE(callService("/save_database", save));
    EXPECT_TRUE(save.response.success) << save.response.message;
    EXPECT_EQ(save.response.database_dir, db);
    EXPECT_EQ(save.response.keyframes, n1);
    EXPECT_EQ(save.response.snapshot_keyframes, n1);
    EXPECT_TRUE(std::filesystem::exists(db + "/index.snapshot"));
    EXPECT_TRUE(std::filesystem::exists(db + "/keyframes.sqlite"));
    node.stop();
    EXPECT_EQ(node.exitCode(), 0) << node.output();
  }
  {
    ChildProcess node(nodeCommand(kNode, params), dir + "/run2.log");
    Collector<intensity_loop_closure::LoopClosureArray> results(nh, "/loop_closures");
    ASSERT_TRUE(waitForSubscriber("/points", kNode, 60.0)) << node.output();
    ASSERT_TRUE(spinUntil([&] { return results.subscriber().getNumPublishers() > 0; }, 30.0));
    const auto start = status();
    EXPECT_EQ(start.keyframes, n1);
    EXPECT_EQ(start.session, 2U);
    EXPECT_EQ(start.snapshot_keyframes, n1);
    ASSERT_TRUE(playBag(bags.second.path, {remap}));
    ASSERT_TRUE(spinUntil([&] { return results.size() >= n2; }, 60.0)) << node.output();
    const KeyframeTruth truth = truthOf(bags);
    std::size_t with_loop = 0;
    for (const auto& r : results.messages()) {
      EXPECT_EQ(r->query_session, 2U);
      EXPECT_GE(r->query_id, n1);
      for (const auto& c : r->closures) {
        EXPECT_EQ(c.query_session, 2U);
        EXPECT_EQ(c.match_session, 1U) << "the second pass only overlaps the first session";
        EXPECT_LT(c.match_id, n1);
      }
      checkClosures(r->closures, truth, n1 - 1);
      with_loop += r->closures.empty() ? 0U : 1U;
    }
    std::printf("persistence: %zu of %zu scans of session 2 close a loop with session 1\n",
                with_loop, n2);
    EXPECT_GE(with_loop, n2 / 2);
    // reset_session: session 3 starts, the keyframes stay.
    intensity_loop_closure::ResetSession reset;
    ASSERT_TRUE(callService("/reset_session", reset));
    EXPECT_TRUE(reset.response.success);
    EXPECT_EQ(reset.response.previous_session, 2U);
    EXPECT_EQ(reset.response.session, 3U);
    EXPECT_EQ(status().session, 3U);
    EXPECT_EQ(status().keyframes, n1 + n2);
    node.stop();
    EXPECT_EQ(node.exitCode(), 0) << node.output();
  }
}

/// @p argv under a limit on the size of the files it writes (SIGXFSZ ignored, so that a write
/// past the limit fails with EFBIG like one on a full disk fails with ENOSPC).
std::vector<std::string> withFileSizeLimit(std::uintmax_t bytes, std::vector<std::string> argv) {
  std::vector<std::string> out = {
      "/bin/sh", "-c", "trap '' XFSZ; exec prlimit --fsize=" + std::to_string(bytes) + " -- \"$@\"",
      "sh"};
  out.insert(out.end(), argv.begin(), argv.end());
  return out;
}

TEST(Persistence, AFullDiskDoesNotSwitchLoopClosureOff) {
  ASSERT_TRUE(onPath("prlimit")) << "prlimit (util-linux) is needed to fill the disk";
  const ScopedTempDir tmp("full");
  const std::string& dir = tmp.path();
  const std::string db = dir + "/db", db_clean = dir + "/db_clean";
  const RevisitBags bags = writeRevisitBags(dir);
  const std::size_t n1 = bags.first.stamps.size(), n2 = bags.second.stamps.size();
  const std::vector<std::string> params = {"queue_policy:=process_all", "exclusion_window:=20"};
  const std::string remap = bags.topic + ":=/points";
  ros::NodeHandle nh;
  auto withDatabase = [&](const std::string& d) {
    std::vector<std::string> p = params;
    p.push_back("database_dir:=" + d);
    return nodeCommand(kNode, p);
  };
  {  // Session 1 on a disk with room.
    ChildProcess node(withDatabase(db), dir + "/run1.log");
    ASSERT_TRUE(waitForSubscriber("/points", kNode, 60.0)) << node.output();
    ASSERT_TRUE(playBag(bags.first.path, {remap}));
    ASSERT_TRUE(spinUntil([&] { return status().processed == n1; }, 60.0)) << node.output();
    node.stop();
    ASSERT_EQ(node.exitCode(), 0) << node.output();
  }
  std::filesystem::copy(db, db_clean, std::filesystem::copy_options::recursive);
  // Session 2, once on the copy with room (the reference), once with the disk full after half
  // of what session 1 wrote: the write-ahead log takes about n1 / 2 keyframes, then no more.
  const std::uintmax_t limit = std::filesystem::file_size(db + "/keyframes.sqlite") / 2;
  std::vector<intensity_loop_closure::LoopClosureArrayConstPtr> reference, full;
  intensity_loop_closure::GetStatus::Response during;
  std::string full_log;
  for (const bool limited : {false, true}) {
    const std::vector<std::string> command =
        limited ? withFileSizeLimit(limit, withDatabase(db)) : withDatabase(db_clean);
    ChildProcess node(command, dir + (limited ? "/full.log" : "/clean.log"));
    Collector<intensity_loop_closure::LoopClosureArray> results(nh, "/loop_closures");
    ASSERT_TRUE(waitForSubscriber("/points", kNode, 60.0)) << node.output();
    ASSERT_TRUE(spinUntil([&] { return results.subscriber().getNumPublishers() > 0; }, 30.0));
    ASSERT_TRUE(playBag(bags.second.path, {remap}));
    ASSERT_TRUE(spinUntil([&] { return results.size() >= n2; }, 60.0)) << node.output();
    if (limited) during = status();
    node.stop();
    EXPECT_EQ(node.exitCode(), 0) << node.output();
    (limited ? full : reference) = results.messages();
    if (limited) full_log = node.output();
  }
  // The case reached the fallback: writes failed and keyframes were held.
  ASSERT_GT(during.persist_failures, 0U) << full_log;
  ASSERT_GT(during.unpersisted_keyframes, 0U);
  EXPECT_EQ(during.dropped_keyframes, 0U);
  EXPECT_EQ(during.errors, 0U) << "a full disk is not a processing error";
  EXPECT_EQ(during.keyframes, n1 + n2);
  EXPECT_FALSE(during.last_persist_error.empty());
  // Every scan published, with the closures of the run with room.
  ASSERT_EQ(full.size(), n2);
  ASSERT_EQ(reference.size(), n2);
  std::size_t persisted = 0, held = 0, closures = 0;
  for (std::size_t i = 0; i < n2; ++i) {
    const auto& a = *full[i];
    const auto& b = *reference[i];
    EXPECT_TRUE(a.inserted);
    EXPECT_TRUE(b.persisted);
    if (a.persisted) {
      ++persisted;
      EXPECT_EQ(held, 0U) << "keyframes are written in order: none after the first held one";
    } else {
      ++held;
      EXPECT_EQ(a.unpersisted_keyframes, held);
    }
    EXPECT_EQ(a.query_id, b.query_id);
    ASSERT_EQ(a.closures.size(), b.closures.size()) << "scan " << i;
    for (std::size_t k = 0; k < a.closures.size(); ++k) {
      EXPECT_EQ(a.closures[k].match_id, b.closures[k].match_id) << "scan " << i;
      EXPECT_EQ(a.closures[k].inliers, b.closures[k].inliers) << "scan " << i;
    }
    closures += a.closures.size();
  }
  std::printf(
      "full disk: %zu of %zu keyframes of session 2 written, %zu held; %zu closures, as "
      "with room\n",
      persisted, n2, held, closures);
  EXPECT_GE(closures, n2 / 2);
  EXPECT_NE(full_log.find("loop closure goes on"), std::string::npos) << full_log;
  EXPECT_NE(full_log.find(std::to_string(held) + " keyframes"), std::string::npos) << full_log;
  EXPECT_NE(full_log.find("not written"), std::string::npos) << full_log;
  // The database is exactly what was written, and it checks out.
  std::string verify;
  EXPECT_EQ(runCommand(develBinDir() + "/ilc db verify " + db + " --json", &verify), 0) << verify;
  EXPECT_NE(verify.find("\"keyframes\": " + std::to_string(n1 + persisted)), std::string::npos)
      << verify;
}

/// Runs the node with @p params and expects it to exit 1 with @p message in its output.
void expectStartupFailure(const std::string& name, const std::vector<std::string>& params,
                          const std::string& message, const std::string& log) {
  ChildProcess node(nodeCommand(name, params), log);
  ASSERT_TRUE(node.wait(60.0)) << "the node kept running with " << params.front();
  EXPECT_EQ(node.exitCode(), 1);
  const std::string out = node.output();
  EXPECT_NE(out.find(message), std::string::npos) << out;
  EXPECT_NE(out.find("parameter namespace " + name), std::string::npos) << out;
}

TEST(StartupErrors, InvalidParametersStopTheNodeWithANamedError) {
  const ScopedTempDir tmp("startup");
  const std::string& dir = tmp.path();
  expectStartupFailure("/bad_policy", {"queue_policy:=fifo"},
                       "queue_policy = fifo is not allowed (drop_oldest, process_all)",
                       dir + "/a.log");
  expectStartupFailure("/bad_key", {"top_kk:=3"}, "unknown key 'top_kk'", dir + "/b.log");
  expectStartupFailure("/bad_index", {"index:=kdtree"}, "kdtree", dir + "/c.log");
  expectStartupFailure("/bad_window", {"exclusion_window:=-5"}, "exclusion_window", dir + "/d.log");
}

TEST(StartupErrors, ADatabaseOfAnotherExtractorIsRefused) {
  const ScopedTempDir tmp("shape");
  const std::string& dir = tmp.path();
  {
    ChildProcess node(nodeCommand("/orb_db", {"database_dir:=" + dir + "/db"}), dir + "/a.log");
    ASSERT_TRUE(waitForSubscriber("/points", "/orb_db", 60.0)) << node.output();
    node.stop();
    EXPECT_EQ(node.exitCode(), 0) << node.output();
  }
  // A nested parameter (features/extractor) is set on the server, as rosparam load would.
  ros::param::set("/brisk_db/features/extractor", std::string("brisk"));
  ChildProcess node(nodeCommand("/brisk_db", {"database_dir:=" + dir + "/db"}), dir + "/b.log");
  ASSERT_TRUE(node.wait(60.0));
  EXPECT_EQ(node.exitCode(), 1);
  const std::string out = node.output();
  // The core names the first differing key of the database's shape with both values: ORB's
  // 256-bit descriptors against BRISK's 512 bits.
  EXPECT_NE(out.find("cannot start"), std::string::npos) << out;
  EXPECT_NE(out.find("binary 32 bytes"), std::string::npos) << out;
  EXPECT_NE(out.find("binary 64 bytes"), std::string::npos) << out;
}

TEST(StartupErrors, ANodeletWithInvalidParametersFailsToLoadAndTheManagerKeepsRunning) {
  ros::NodeHandle nh;
  std::vector<std::string> log;
  std::mutex log_mutex;
  ros::Subscriber rosout =
      nh.subscribe<rosgraph_msgs::Log>("/rosout", 100, [&](const rosgraph_msgs::Log::ConstPtr& m) {
        std::lock_guard<std::mutex> lock(log_mutex);
        if (m->name == "/lc_manager") log.push_back(m->msg);
      });
  ASSERT_TRUE(waitForSubscriber("/rosout", ros::this_node::getName(), 10.0));
  ASSERT_TRUE(spinUntil([&] { return rosout.getNumPublishers() > 0; }, 10.0));
  spinUntil([] { return false; }, 2.0);  // the manager's /rosout connection too
  const ScopedTempDir tmp("bad_nodelet");
  const std::string& dir = tmp.path();
  ChildProcess loader(
      {"/usr/lib/nodelet/nodelet", "load", "intensity_loop_closure/LoopClosureNodelet",
       "/lc_manager", "__name:=bad_nodelet", "_queue_size:=0", "--no-bond"},
      dir + "/loader.log");
  ASSERT_TRUE(loader.wait(60.0));
  EXPECT_NE(loader.exitCode(), 0) << loader.output();
  const std::string expected = "queue_size = 0 is not allowed (an integer from 1 to 100000)";
  EXPECT_TRUE(spinUntil(
      [&] {
        std::lock_guard<std::mutex> lock(log_mutex);
        for (const auto& l : log) {
          if (l.find(expected) != std::string::npos) return true;
        }
        return false;
      },
      10.0))
      << "no message from the manager with '" << expected << "'";
  nodelet::NodeletList list;
  ASSERT_TRUE(callService("/lc_manager/list", list)) << "the manager is gone";
  for (const auto& n : list.response.nodelets) EXPECT_NE(n, "/bad_nodelet");
}

}  // namespace
}  // namespace test
}  // namespace ilc

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_persistence");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
