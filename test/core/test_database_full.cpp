/// Faults of the database. One that stops taking writes (a full disk, made here with
/// RLIMIT_FSIZE: every write past the limit fails with EFBIG, as one past the end of a full file
/// system fails with ENOSPC) must not switch loop closure off: the scans are still queried, with
/// the same closures as a detector without a database, the keyframes are held in memory and
/// written when the database takes writes again, and a detector that ends first leaves exactly
/// what was written. An exception between the store's insert and the index update leaves both
/// as they were; features that do not fit are rejected before anything is stored.

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "command.h"
#include "intensity_loop_closure/common/binary_io.h"
#include "intensity_loop_closure/detector/loop_detector.h"
#include "intensity_loop_closure/image/cloud_decoder.h"
#include "intensity_loop_closure/image/panorama_builder.h"
#include "intensity_loop_closure/sim/lidar_model.h"
#include "intensity_loop_closure/sim/sim_output.h"
#include "intensity_loop_closure/sim/sim_sequence.h"
#include "intensity_loop_closure/store/database_snapshot.h"
#include "intensity_loop_closure/store/keyframe_store.h"
#include "test_data.h"

namespace ilc {
namespace {

/// Files written by this process may not grow past @p bytes while it lives (SIGXFSZ ignored, so
/// the write fails with EFBIG instead of killing the process).
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    previous_handler_ = ::signal(SIGXFSZ, SIG_IGN);
    ::getrlimit(RLIMIT_FSIZE, &previous_);
    rlimit limit = previous_;
    limit.rlim_cur = bytes;
    ok_ = ::setrlimit(RLIMIT_FSIZE, &limit) == 0;
  }
  ~FileSizeLimit() { lift(); }
  FileSizeLimit(const FileSizeLimit&) = delete;
  FileSizeLimit& operator=(const FileSizeLimit&) = delete;
  bool ok() const { return ok_; }
  void lift() {
    if (lifted_) return;
    lifted_ = true;
    ::setrlimit(RLIMIT_FSIZE, &previous_);
    ::signal(SIGXFSZ, previous_handler_);
  }

 private:
  rlimit previous_{};
  sighandler_t previous_handler_ = SIG_DFL;
  bool ok_ = false;
  bool lifted_ = false;
};

off_t fileSize(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 ? st.st_size : 0;
}

/// A limit at the smallest of the database's files: none of them can grow.
rlim_t fullAt(const std::string& dir) {
  off_t smallest = fileSize(dir + "/" + KeyframeStore::kFileName);
  const off_t wal = fileSize(dir + "/" + std::string(KeyframeStore::kFileName) + "-wal");
  if (wal > 0) smallest = std::min(smallest, wal);
  return static_cast<rlim_t>(smallest);
}

/// 30 scans of the simulator's short route (OS1-64, the simulator's default sensor), each
/// visited again later so that the later visit closes a loop.
class DatabaseFullTest : public ::testing::Test {
 protected:
  static constexpr std::size_t kScans = 30;

  static void SetUpTestSuite() {
    SequenceConfig c;
    c.lidar = lidarPreset("os1-64");
    c.route = namedRoute("short");
    c.max_scans = kScans;
    SequenceSimulator seq(c);
    for (std::size_t k = 0; k < kScans; ++k) {
      SimScan s;
      seq.render(k, s);
      clouds_.push_back(decodeCloud(packCloud(s, c.lidar).raw(), DecodeOptions{}));
    }
  }

  static LoopDetectorConfig config(const std::string& dir) {
    LoopDetectorConfig c;
    c.projection = test::sensorPreset("os1-64");
    c.exclusion_window = static_cast<int>(kScans) - 1;
    c.database_dir = dir;
    c.snapshot_interval = 8;
    return c;
  }

  /// Scan @p n of the stream: the route's scans, then the same again; one scan a second, so
  /// that the back-off (in seconds of scan time) is reached in a few scans.
  static const PointBuffer& scan(std::size_t n) { return clouds_[n % kScans]; }
  static double stamp(std::size_t n) { return static_cast<double>(n); }

  /// What a detector without a database answers for scans 0 .. @p count - 1.
  static std::vector<DetectionResult> reference(std::size_t count) {
    LoopDetector memory(config(""));
    std::vector<DetectionResult> out;
    for (std::size_t n = 0; n < count; ++n) out.push_back(memory.process(scan(n).view(), stamp(n)));
    return out;
  }

  static void expectSameClosures(const DetectionResult& got, const DetectionResult& want,
                                 std::size_t n) {
    ASSERT_EQ(got.loop_closures.size(), want.loop_closures.size()) << "scan " << n;
    for (std::size_t i = 0; i < got.loop_closures.size(); ++i) {
      const LoopClosure& a = got.loop_closures[i];
      const LoopClosure& b = want.loop_closures[i];
      EXPECT_EQ(a.query_id, b.query_id) << "scan " << n;
      EXPECT_EQ(a.match_id, b.match_id) << "scan " << n;
      EXPECT_EQ(a.inliers, b.inliers) << "scan " << n;
      EXPECT_TRUE(a.transform.isApprox(b.transform, 1e-9)) << "scan " << n;
    }
  }

  static inline std::vector<PointBuffer> clouds_;
};

TEST_F(DatabaseFullTest, ClosuresGoOnWhileTheDiskIsFullAndEveryKeyframeIsWrittenAfter) {
  const std::size_t first_pass = kScans;  // scans 0..29 written normally
  const std::size_t full = 10;            // scans 30..39 while the disk is full
  const std::size_t total = 2 * kScans;   // scans 40..59 after space returns
  const std::vector<DetectionResult> want = reference(total);
  std::size_t closures_while_full = 0;
  for (std::size_t n = first_pass; n < first_pass + full; ++n) {
    closures_while_full += want[n].loop_closures.size();
  }
  ASSERT_GE(closures_while_full, full / 2) << "the revisit closes loops without a database";

  const std::string dir = test::makeTempDir("ilc_full");
  std::vector<std::string> warnings;
  std::size_t persisted_again_at = 0;
  {
    LoopDetector detector(config(dir), {},
                          [&](const std::string& line) { warnings.push_back(line); });
    for (std::size_t n = 0; n < first_pass; ++n) {
      const DetectionResult r = detector.process(scan(n).view(), stamp(n));
      ASSERT_TRUE(r.persisted) << "scan " << n;
    }
    FileSizeLimit limit(fullAt(dir));
    ASSERT_TRUE(limit.ok());
    for (std::size_t n = first_pass; n < first_pass + full; ++n) {
      const DetectionResult r = detector.process(scan(n).view(), stamp(n));
      EXPECT_TRUE(r.inserted) << "scan " << n;
      EXPECT_EQ(r.keyframe_id, n);
      expectSameClosures(r, want[n], n);
    }
    DetectorStatus s = detector.status();
    // The case reached the fallback: the database refused the keyframes of the full phase.
    ASSERT_GT(s.persist_failures, 0U);
    EXPECT_EQ(s.unpersisted_keyframes, full);
    EXPECT_EQ(s.keyframes, first_pass + full);
    EXPECT_EQ(s.dropped_keyframes, 0U);
    EXPECT_NE(s.last_persist_error.find("not stored"), std::string::npos) << s.last_persist_error;
    // One warning when the database failed, then one per attempt while the back-off grows:
    // attempts 1, 3 and 7 s after the failure in 10 s of scans, never one per scan.
    EXPECT_GE(warnings.size(), 1U);
    EXPECT_LE(warnings.size(), 4U);
    EXPECT_NE(warnings.front().find("loop closure goes on"), std::string::npos) << warnings.front();
    // An explicit save is one more attempt; it fails, and no snapshot may cover held keyframes.
    EXPECT_THROW(detector.saveSnapshot(), StoreError);

    limit.lift();
    for (std::size_t n = first_pass + full; n < total; ++n) {
      const DetectionResult r = detector.process(scan(n).view(), stamp(n));
      expectSameClosures(r, want[n], n);
      if (r.persisted && persisted_again_at == 0) persisted_again_at = n;
      if (persisted_again_at != 0) {
        EXPECT_TRUE(r.persisted) << "scan " << n;
      }
    }
    s = detector.status();
    EXPECT_EQ(s.unpersisted_keyframes, 0U);
    EXPECT_EQ(s.keyframes, total);
  }
  // Written at the next attempt: after 5 failed attempts the back-off is 16 s.
  ASSERT_NE(persisted_again_at, 0U);
  EXPECT_LE(persisted_again_at - (first_pass + full), 16U) << persisted_again_at;
  std::printf("[ measured ] held %zu keyframes, written again at scan %zu, %zu warnings\n", full,
              persisted_again_at, warnings.size());

  // Every keyframe is in the database, in order, with a consistent snapshot.
  const DatabaseReport report = inspectDatabase(dir, true);
  EXPECT_TRUE(report.problems.empty()) << report.problems.front();
  EXPECT_TRUE(report.index_checked);
  EXPECT_EQ(report.keyframes, total);
  EXPECT_LE(report.snapshot_keyframes, total);
  {
    KeyframeStore store(dir, {}, KeyframeStore::Mode::kReadOnly);
    const StoreReport verify = store.verify();
    EXPECT_TRUE(verify.problems.empty());
    EXPECT_EQ(verify.keyframes, total);
    const std::vector<SessionSummary> sessions = store.sessions();
    ASSERT_EQ(sessions.size(), 1U);
    EXPECT_EQ(sessions[0].keyframes, total);
  }
  // Reopened, it answers as a database that never lost its disk.
  const std::string clean_dir = test::makeTempDir("ilc_full_clean");
  {
    LoopDetector clean(config(clean_dir));
    for (std::size_t n = 0; n < total; ++n) clean.process(scan(n).view(), stamp(n));
  }
  LoopDetectorConfig ro = config(dir);
  ro.read_only = true;
  LoopDetector reopened(ro);
  ASSERT_EQ(reopened.size(), total);
  ro.database_dir = clean_dir;
  LoopDetector clean(ro);
  for (std::size_t n = 0; n < kScans; n += 7) {
    const DetectionResult a = reopened.process(scan(n).view(), stamp(total + n));
    const DetectionResult b = clean.process(scan(n).view(), stamp(total + n));
    ASSERT_EQ(a.candidates.size(), b.candidates.size()) << "scan " << n;
    for (std::size_t i = 0; i < a.candidates.size(); ++i) {
      EXPECT_EQ(a.candidates[i].match_id, b.candidates[i].match_id);
    }
  }
}

TEST_F(DatabaseFullTest, EndingWhileTheDiskIsFullLeavesExactlyWhatWasWritten) {
  const std::string dir = test::makeTempDir("ilc_full_end");
  std::vector<std::string> warnings;
  std::size_t written = 0;
  {
    // Declared before the detector, so that the detector ends while the limit holds.
    std::optional<FileSizeLimit> limit;
    LoopDetector detector(config(dir), {},
                          [&](const std::string& line) { warnings.push_back(line); });
    for (std::size_t n = 0; n < kScans; ++n) detector.process(scan(n).view(), stamp(n));
    limit.emplace(fullAt(dir));
    ASSERT_TRUE(limit->ok());
    for (std::size_t n = kScans; n < kScans + 12; ++n) {
      const DetectionResult r = detector.process(scan(n).view(), stamp(n));
      if (r.persisted) ++written;
    }
    ASSERT_EQ(detector.status().unpersisted_keyframes + written, 12U);
    ASSERT_GT(detector.status().unpersisted_keyframes, 0U);  // the case reached the fallback
    warnings.clear();
  }
  const std::size_t held = 12 - written;
  // The destructor's last attempt fails (one warning), then it says what was not written.
  ASSERT_FALSE(warnings.empty());
  EXPECT_LE(warnings.size(), 2U);
  EXPECT_NE(warnings.back().find(std::to_string(held) + " keyframes"), std::string::npos)
      << warnings.back();
  EXPECT_NE(warnings.back().find("not written"), std::string::npos) << warnings.back();

  const DatabaseReport report = inspectDatabase(dir, true);
  EXPECT_TRUE(report.problems.empty()) << report.problems.front();
  EXPECT_TRUE(report.index_checked);
  EXPECT_EQ(report.keyframes, kScans + written);
  EXPECT_LE(report.snapshot_keyframes, kScans + written);
  // The next run continues after the last keyframe written.
  LoopDetector next(config(dir));
  EXPECT_EQ(next.size(), kScans + written);
  const DetectionResult r = next.process(scan(0).view(), stamp(100));
  EXPECT_EQ(r.keyframe_id, kScans + written);
  EXPECT_TRUE(r.persisted);
}

TEST_F(DatabaseFullTest, ARestartOnAFullDiskStillClosesLoopsAndRecordsItsSessionLater) {
  const std::string dir = test::makeTempDir("ilc_full_restart");
  // A first run that ends without closing the database (a crash, a power cut): its write-ahead
  // log stays, and the next run must append to it to record anything.
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    {
      LoopDetectorConfig c = config(dir);
      c.snapshot_interval = 0;
      auto* detector = new LoopDetector(c);  // never destroyed: no checkpoint, no snapshot
      for (std::size_t n = 0; n < kScans; ++n) detector->process(scan(n).view(), stamp(n));
    }
    ::_exit(0);
  }
  int child_status = 0;
  ASSERT_EQ(::waitpid(child, &child_status, 0), child);
  ASSERT_TRUE(WIFEXITED(child_status) && WEXITSTATUS(child_status) == 0);
  const std::string wal = dir + "/" + std::string(KeyframeStore::kFileName) + "-wal";
  ASSERT_GT(fileSize(wal), 0) << "the first run left its write-ahead log";

  std::vector<std::string> warnings;
  std::optional<FileSizeLimit> limit;
  limit.emplace(static_cast<rlim_t>(fileSize(wal)));
  ASSERT_TRUE(limit->ok());
  {
    LoopDetector detector(config(dir), {},
                          [&](const std::string& line) { warnings.push_back(line); });
    // The case reached the fallback at start: the session could not be recorded.
    bool session_warning = false;
    for (const auto& w : warnings) {
      session_warning |= w.find("cannot record session 2") != std::string::npos;
    }
    ASSERT_TRUE(session_warning) << (warnings.empty() ? "no warning" : warnings.front());
    EXPECT_EQ(detector.session(), 2U);
    EXPECT_EQ(detector.size(), kScans);
    std::size_t closures = 0;
    for (std::size_t n = kScans; n < kScans + 6; ++n) {
      const DetectionResult r = detector.process(scan(n).view(), stamp(n));
      EXPECT_TRUE(r.inserted);
      EXPECT_FALSE(r.persisted);
      // The second visit closes loops with the first run's keyframes (an earlier session).
      if (!r.loop_closures.empty() && r.loop_closures.front().match_id == n - kScans) ++closures;
    }
    EXPECT_EQ(closures, 6U);
    EXPECT_EQ(detector.status().unpersisted_keyframes, 6U);
    limit->lift();
    EXPECT_TRUE(detector.persistHeld());
    EXPECT_EQ(detector.status().unpersisted_keyframes, 0U);
  }
  KeyframeStore store(dir, {}, KeyframeStore::Mode::kReadOnly);
  EXPECT_TRUE(store.verify().problems.empty());
  const std::vector<SessionSummary> sessions = store.sessions();
  ASSERT_EQ(sessions.size(), 2U);
  EXPECT_EQ(sessions[0].keyframes, kScans);
  EXPECT_EQ(sessions[1].id, 2U);
  EXPECT_EQ(sessions[1].keyframes, 6U);
  EXPECT_EQ(sessions[1].first_id, kScans);
}

TEST_F(DatabaseFullTest, AnExceptionBetweenStoreAndIndexLeavesBothAsTheyWere) {
  const std::string dir = test::makeTempDir("ilc_fault");
  const std::size_t total = kScans + 10;
  // The reference: the same scans without the failed attempt.
  const std::vector<DetectionResult> want = reference(total);
  {
    LoopDetector detector(config(dir));
    bool fail_once = true;
    detector.setIndexFaultForTesting([&](uint64_t id) {
      if (id == 10 && fail_once) {
        fail_once = false;
        throw std::runtime_error("injected fault");
      }
    });
    for (std::size_t n = 0; n < 10; ++n) detector.process(scan(n).view(), stamp(n));
    const DetectorStatus before = detector.status();
    EXPECT_THROW(detector.process(scan(10).view(), stamp(10)), std::runtime_error);
    ASSERT_FALSE(fail_once) << "the fault was injected";
    const DetectorStatus after = detector.status();
    EXPECT_EQ(after.keyframes, 10U);
    EXPECT_EQ(after.index_entries, before.index_entries);
    EXPECT_EQ(after.persist_failures, 0U);
    // The next scans go on with the id the failed one would have had.
    for (std::size_t n = 10; n < total; ++n) {
      const DetectionResult r = detector.process(scan(n).view(), stamp(n));
      ASSERT_EQ(r.keyframe_id, n);
      EXPECT_TRUE(r.persisted);
      expectSameClosures(r, want[n], n);
    }
  }
  const DatabaseReport report = inspectDatabase(dir, true);
  EXPECT_TRUE(report.problems.empty()) << report.problems.front();
  EXPECT_EQ(report.keyframes, total);
}

TEST_F(DatabaseFullTest, FeaturesWithoutADescriptorPerKeypointAreRejectedAndNothingIsStored) {
  const std::string dir = test::makeTempDir("ilc_rows");
  LoopDetector detector(config(dir));
  const LoopDetectorConfig c = config(dir);
  Features f = detector.extract(PanoramaBuilder(c.projection).build(scan(0).view()));
  ASSERT_GT(f.size(), 10U);
  f.keypoints.pop_back();
  EXPECT_THROW(detector.processFeatures(f, 0.0), ScanRejected);
  EXPECT_EQ(detector.size(), 0U);
  EXPECT_EQ(detector.status().index_entries, 0U);
  f.descriptors = f.descriptors.rowRange(0, static_cast<int>(f.keypoints.size())).clone();
  DetectionResult r = detector.processFeatures(f, 0.0);
  EXPECT_TRUE(r.persisted);
  EXPECT_EQ(r.keyframe_id, 0U);
  // The detector keeps its own copy of the descriptors: changing the caller's leaves it.
  const cv::Mat stored = detector.keyframe(0).descriptors.clone();
  r.features.descriptors.setTo(0);
  EXPECT_EQ(cv::norm(detector.keyframe(0).descriptors, stored, cv::NORM_INF), 0.0);
}

TEST_F(DatabaseFullTest, ASnapshotThatCannotBeWrittenBacksOffAndNothingElseStops) {
  // The snapshot's path is a folder: renaming the written file over it fails, every time,
  // while SQLite takes every keyframe.
  // A first run writes 10 keyframes and its snapshot; then the snapshot is replaced by a folder,
  // so the next start must rebuild the index and cannot write it.
  const std::string dir = test::makeTempDir("ilc_snapfail");
  const std::size_t first = 10;
  {
    LoopDetector detector(config(dir));
    for (std::size_t n = 0; n < first; ++n) detector.process(scan(n).view(), stamp(n));
  }
  const std::string snapshot = dir + "/" + LoopDetector::kSnapshotFile;
  ASSERT_EQ(std::remove(snapshot.c_str()), 0);
  ASSERT_EQ(::mkdir(snapshot.c_str(), 0755), 0);
  std::vector<std::string> warnings;
  LoopDetectorConfig c = config(dir);
  c.snapshot_interval = 2;
  const std::size_t total = 2 * kScans;
  // The reference: one detector over the same scans, with the first run's as a first session.
  std::vector<DetectionResult> want;
  {
    const std::string ref_dir = test::makeTempDir("ilc_snapfail_ref");
    {
      LoopDetector ref(config(ref_dir));
      for (std::size_t n = 0; n < first; ++n) ref.process(scan(n).view(), stamp(n));
    }
    LoopDetector ref(config(ref_dir));
    for (std::size_t n = 0; n < total; ++n) {
      want.push_back(n < first ? DetectionResult{} : ref.process(scan(n).view(), stamp(n)));
    }
  }
  {
    // It starts: the rebuilt index is in memory, and one warning says it could not be written.
    LoopDetector detector(c, {}, [&](const std::string& line) { warnings.push_back(line); });
    ASSERT_FALSE(warnings.empty());
    EXPECT_NE(warnings.front().find("could not write the rebuilt index snapshot"),
              std::string::npos)
        << warnings.front();
    EXPECT_EQ(detector.size(), first);
    for (std::size_t n = first; n < total; ++n) {
      const DetectionResult r = detector.process(scan(n).view(), stamp(n));
      ASSERT_TRUE(r.persisted) << "scan " << n;
      expectSameClosures(r, want[n], n);
    }
    EXPECT_EQ(detector.status().snapshot_keyframes, 0U);
    EXPECT_THROW(detector.saveSnapshot(), IoError);
    std::size_t snapshot_lines = 0;
    for (const auto& w : warnings) {
      snapshot_lines += w.find("could not write the index snapshot") != std::string::npos;
    }
    // The case reached the snapshot's failure, and it backed off: with an attempt every 2
    // keyframes, 25 attempts in 50 keyframes. Backing off 2, 4, 8, 16 intervals from the
    // keyframe where a failure is seen (one after its start at the earliest), the attempts
    // start at keyframe 12, then no earlier than 17, 26 and 43; the fifth would be after 60.
    // However late the writer's thread finishes, there are no more than 4.
    ASSERT_GE(snapshot_lines, 1U) << "no snapshot was attempted";
    EXPECT_LE(snapshot_lines, 4U);
    std::printf("[ measured ] %zu failed periodic snapshots in %zu keyframes\n", snapshot_lines,
                total - first);
  }
  KeyframeStore store(dir, {}, KeyframeStore::Mode::kReadOnly);
  EXPECT_EQ(store.size(), total);
  EXPECT_TRUE(store.verify().problems.empty());
}

TEST_F(DatabaseFullTest, BeyondTheMemoryBoundScansAreQueriedButNotKept) {
  const std::string dir = test::makeTempDir("ilc_full_bound");
  LoopDetectorConfig c = config(dir);
  c.memory_fallback_keyframes = 3;
  // Keyframe ids stop growing while scans are not kept, so a window of 29 keyframes would cover
  // the first visit; 5 leaves it to the second.
  c.exclusion_window = 5;
  std::vector<std::string> warnings;
  LoopDetector detector(c, {}, [&](const std::string& line) { warnings.push_back(line); });
  const std::size_t before = kScans / 2;
  for (std::size_t n = 0; n < before; ++n) detector.process(scan(n).view(), stamp(n));
  FileSizeLimit limit(fullAt(dir));
  ASSERT_TRUE(limit.ok());
  std::size_t kept = 0;
  for (std::size_t n = before; n < kScans + 5; ++n) {
    const DetectionResult r = detector.process(scan(n).view(), stamp(n));
    EXPECT_FALSE(r.persisted);
    if (r.inserted) ++kept;
    // The second visit of scans 0..4 (written before the disk filled) closes loops with them.
    if (n >= kScans) {
      ASSERT_FALSE(r.loop_closures.empty()) << "scan " << n;
      EXPECT_EQ(r.loop_closures.front().match_id, n - kScans);
    }
  }
  const DetectorStatus s = detector.status();
  ASSERT_GT(s.persist_failures, 0U);
  EXPECT_EQ(kept, 3U);
  EXPECT_EQ(s.unpersisted_keyframes, 3U);
  EXPECT_EQ(s.keyframes, before + 3);
  EXPECT_EQ(s.dropped_keyframes, kScans + 5 - before - 3);
  std::size_t full_lines = 0;
  for (const auto& w : warnings) full_lines += w.find("memory fallback full") != std::string::npos;
  EXPECT_EQ(full_lines, 1U);
  limit.lift();
}

}  // namespace
}  // namespace ilc
