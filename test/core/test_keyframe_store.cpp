#include <gtest/gtest.h>

#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>

#include "command.h"
#include "intensity_loop_closure/common/binary_io.h"
#include "intensity_loop_closure/store/keyframe_store.h"

namespace ilc {
namespace {

std::string tempDir() { return test::makeTempDir("ilc_store"); }

const StoreShape kShape = {
    {"extractor", "orb"}, {"descriptor", "binary 32 bytes"}, {"index", "hbst"}};

Keyframe makeKeyframe(int n, uint32_t seed, bool with_pose) {
  std::mt19937 rng(seed);
  Keyframe k;
  k.stamp = 1000.0 + seed;
  if (with_pose) {
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    p.translate(Eigen::Vector3d(seed, -2.0, 0.5));
    p.rotate(Eigen::AngleAxisd(0.3 * seed, Eigen::Vector3d::UnitZ()));
    k.pose = p;
    k.frame_id = "os_sensor";
    for (int i = 0; i < 50; ++i) {
      k.cloud.emplace_back(static_cast<float>(i), 0.5f * static_cast<float>(seed), -1.0f);
    }
  }
  k.features.format = DescriptorFormat{DescriptorKind::kBinary, 32};
  k.features.image_rows = 64;
  k.features.image_cols = 1024;
  k.features.descriptors.create(n, 32, CV_8UC1);
  for (int i = 0; i < n; ++i) {
    Keypoint kp;
    kp.pixel = cv::Point2f(static_cast<float>(rng() % 1024), static_cast<float>(rng() % 64));
    kp.scale = 31.0f;
    kp.angle = static_cast<float>(rng() % 360);
    kp.response = 0.001f * static_cast<float>(i);
    kp.octave = i % 3;
    kp.point = cv::Point3f(static_cast<float>(i), 2.0f, -1.0f);
    kp.has_point = i % 5 != 0;
    k.features.keypoints.push_back(kp);
    for (int b = 0; b < 32; ++b)
      k.features.descriptors.at<uint8_t>(i, b) = static_cast<uint8_t>(rng());
  }
  return k;
}

void expectSame(const Keyframe& a, const Keyframe& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.cloud, b.cloud);
  EXPECT_EQ(a.session, b.session);
  EXPECT_EQ(a.stamp, b.stamp);
  EXPECT_EQ(a.frame_id, b.frame_id);
  ASSERT_EQ(a.pose.has_value(), b.pose.has_value());
  if (a.pose) {
    EXPECT_TRUE(a.pose->isApprox(*b.pose, 1e-12));
  }
  ASSERT_EQ(a.features.size(), b.features.size());
  for (std::size_t i = 0; i < a.features.size(); ++i) {
    EXPECT_EQ(a.features.keypoints[i].pixel, b.features.keypoints[i].pixel);
    EXPECT_EQ(a.features.keypoints[i].point, b.features.keypoints[i].point);
    EXPECT_EQ(a.features.keypoints[i].has_point, b.features.keypoints[i].has_point);
    EXPECT_EQ(a.features.keypoints[i].octave, b.features.keypoints[i].octave);
  }
  EXPECT_EQ(cv::norm(a.features.descriptors, b.features.descriptors, cv::NORM_INF), 0.0);
  EXPECT_EQ(a.features.format, b.features.format);
}

TEST(KeyframeStore, StoresAndReloadsKeyframesAcrossSessions) {
  const std::string dir = tempDir();
  std::vector<Keyframe> written;
  {
    KeyframeStore store(dir, kShape);
    EXPECT_EQ(store.startSession(), 1U);
    for (uint32_t i = 0; i < 3; ++i) {
      Keyframe k = makeKeyframe(50 + static_cast<int>(i), i, i != 1);
      EXPECT_EQ(store.add(k), i);
      written.push_back(k);
    }
  }
  KeyframeStore again(dir, kShape);
  EXPECT_EQ(again.size(), 3U);
  EXPECT_EQ(again.nextId(), 3U);
  for (const Keyframe& k : written) expectSame(again.get(k.id), k);
  EXPECT_EQ(again.startSession(), 2U);
  Keyframe k = makeKeyframe(10, 9, true);
  EXPECT_EQ(again.add(k), 3U);
  EXPECT_EQ(k.session, 2U);
  std::vector<uint64_t> seen;
  again.forEach(2, [&](const Keyframe& kf) { seen.push_back(kf.id); });
  EXPECT_EQ(seen, (std::vector<uint64_t>{2, 3}));
  const StoreReport report = again.verify();
  EXPECT_TRUE(report.problems.empty());
  EXPECT_EQ(report.keyframes, 4U);
  EXPECT_EQ(report.sessions, 2U);
  EXPECT_EQ(report.descriptors, 50U + 51U + 52U + 10U);
}

TEST(KeyframeStore, ASecondWriterIsRefusedNamingThePidAndReadersMayJoin) {
  const std::string dir = tempDir();
  {
    KeyframeStore writer(dir, kShape);
    Keyframe k = makeKeyframe(5, 1, false);
    writer.add(k);
    const std::string pid = std::to_string(::getpid());
    try {
      KeyframeStore second(dir, kShape);
      FAIL() << "a second writer opened the database";
    } catch (const StoreError& e) {
      EXPECT_NE(std::string(e.what()).find("in use by another writer (PID " + pid + ")"),
                std::string::npos)
          << e.what();
    }
    // Another process is refused the same way (the lock is the kernel's, not this process's).
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      int code = 1;
      try {
        KeyframeStore other(dir, kShape);
      } catch (const StoreError& e) {
        code = std::string(e.what()).find("(PID " + pid + ")") != std::string::npos ? 0 : 2;
      }
      ::_exit(code);
    }
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
    KeyframeStore reader(dir, kShape, KeyframeStore::Mode::kReadOnly);
    EXPECT_EQ(reader.size(), 1U);
  }
  // Released with the writer: the next one opens.
  KeyframeStore next(dir, kShape);
  EXPECT_EQ(next.size(), 1U);
}

TEST(KeyframeStore, ARolledBackTransactionLeavesNothingAndReusesTheIds) {
  const std::string dir = tempDir();
  KeyframeStore store(dir, kShape);
  Keyframe a = makeKeyframe(5, 1, false);
  EXPECT_EQ(store.add(a), 0U);
  store.begin();
  Keyframe b = makeKeyframe(5, 2, true);
  EXPECT_EQ(store.add(b), 1U);
  store.rollback();
  EXPECT_EQ(store.size(), 1U);
  EXPECT_EQ(store.nextId(), 1U);
  store.begin();
  Keyframe c = makeKeyframe(6, 3, true);
  EXPECT_EQ(store.add(c), 1U);
  store.commit();
  EXPECT_EQ(store.size(), 2U);
  expectSame(store.get(1), c);
  EXPECT_TRUE(store.verify().problems.empty());
}

TEST(KeyframeStore, RefusesAnotherShapeNamingTheDifference) {
  const std::string dir = tempDir();
  { KeyframeStore store(dir, kShape); }
  StoreShape other = kShape;
  other["descriptor"] = "binary 64 bytes";
  try {
    KeyframeStore store(dir, other);
    FAIL() << "opened";
  } catch (const ShapeMismatch& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("descriptor = binary 32 bytes"), std::string::npos) << msg;
    EXPECT_NE(msg.find("descriptor = binary 64 bytes"), std::string::npos) << msg;
  }
  other = kShape;
  other["vocabulary"] = "abc";  // a key the database never recorded
  EXPECT_THROW(KeyframeStore(dir, other), ShapeMismatch);
}

TEST(KeyframeStore, ReadOnlyModeQueriesButNeverWrites) {
  const std::string dir = tempDir();
  EXPECT_THROW(KeyframeStore(dir + "/missing", kShape, KeyframeStore::Mode::kReadOnly), StoreError);
  {
    KeyframeStore store(dir, kShape);
    Keyframe k = makeKeyframe(5, 1, false);
    store.add(k);
  }
  KeyframeStore ro(dir, kShape, KeyframeStore::Mode::kReadOnly);
  EXPECT_EQ(ro.size(), 1U);
  Keyframe k = makeKeyframe(5, 2, false);
  EXPECT_THROW(ro.add(k), StoreError);
  EXPECT_THROW(ro.startSession(), StoreError);
}

TEST(KeyframeStore, CorruptionIsAClearErrorNeverACrash) {
  const std::string dir = tempDir();
  {
    KeyframeStore store(dir, kShape);
    Keyframe k = makeKeyframe(20, 1, true);
    store.add(k);
  }
  {  // flip a byte inside a stored blob, behind the store's back
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open((dir + "/" + KeyframeStore::kFileName).c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db,
                           "UPDATE keyframes SET features = "
                           "substr(features, 1, 40) || x'FF' || substr(features, 42)",
                           nullptr, nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(db);
  }
  KeyframeStore store(dir, kShape);
  EXPECT_THROW(store.get(0), StoreError);
  EXPECT_EQ(store.verify().problems.size(), 1U);
  EXPECT_THROW(store.get(7), StoreError);

  // The same for a keyframe without pose and cloud (the default: no ICP). Before schema 3 the
  // checksum of such a row restarted at every empty part and ended as 0: nothing was caught.
  const std::string plain = tempDir();
  {
    KeyframeStore s(plain, kShape);
    Keyframe k = makeKeyframe(20, 2, false);
    s.add(k);
  }
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open((plain + "/" + KeyframeStore::kFileName).c_str(), &db), SQLITE_OK);
    sqlite3_stmt* st = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(db, "SELECT checksum FROM keyframes", -1, &st, nullptr),
              SQLITE_OK);
    ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
    EXPECT_NE(sqlite3_column_int64(st, 0), 0);
    sqlite3_finalize(st);
    ASSERT_EQ(sqlite3_exec(db,
                           "UPDATE keyframes SET features = "
                           "substr(features, 1, 40) || x'FF' || substr(features, 42)",
                           nullptr, nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(db);
  }
  KeyframeStore plain_store(plain, kShape);
  EXPECT_THROW(plain_store.get(0), StoreError);
  EXPECT_EQ(plain_store.verify().problems.size(), 1U);

  // A file that is not a database at all.
  const std::string bad = tempDir();
  std::ofstream(bad + "/" + KeyframeStore::kFileName) << std::string(4096, 'x');
  try {
    KeyframeStore s(bad, kShape);
    FAIL();
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("not a database"), std::string::npos) << e.what();
  }
}

/// Bird's-eye features of @p n keypoints.
BevFeatures makeBev(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  BevFeatures b;
  b.ground_z = -1.75f;
  b.descriptors.create(n, 32, CV_8UC1);
  for (int i = 0; i < n; ++i) {
    b.points.emplace_back(0.4f * static_cast<float>(rng() % 200) - 40.0f,
                          0.4f * static_cast<float>(rng() % 200) - 40.0f);
    for (int k = 0; k < 32; ++k) b.descriptors.at<uint8_t>(i, k) = static_cast<uint8_t>(rng());
  }
  return b;
}

TEST(KeyframeStore, StoresBirdsEyeFeaturesAndChecksThem) {
  const std::string dir = tempDir();
  {
    KeyframeStore store(dir, kShape);
    Keyframe with = makeKeyframe(12, 1, true);
    with.bev = makeBev(30, 2);
    store.add(with);
    Keyframe without = makeKeyframe(12, 3, false);
    store.add(without);
    Keyframe empty = makeKeyframe(12, 4, false);
    empty.bev = BevFeatures();  // made, but no keypoint: not the same as none made
    store.add(empty);
  }
  KeyframeStore store(dir, kShape, KeyframeStore::Mode::kReadOnly);
  const Keyframe a = store.get(0);
  ASSERT_TRUE(a.bev.has_value());
  const BevFeatures want = makeBev(30, 2);
  EXPECT_EQ(a.bev->points, want.points);
  EXPECT_EQ(a.bev->ground_z, want.ground_z);
  EXPECT_EQ(cv::norm(a.bev->descriptors, want.descriptors, cv::NORM_INF), 0.0);
  EXPECT_FALSE(store.get(1).bev.has_value());
  ASSERT_TRUE(store.get(2).bev.has_value());
  EXPECT_TRUE(store.get(2).bev->empty());
  {  // a flipped byte in the bev column is caught by the row's checksum
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open((dir + "/" + KeyframeStore::kFileName).c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db,
                           "UPDATE keyframes SET bev = substr(bev, 1, 20) || x'FF' || "
                           "substr(bev, 22) WHERE id = 0",
                           nullptr, nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(db);
  }
  EXPECT_THROW(store.get(0), StoreError);
  EXPECT_EQ(store.verify().problems.size(), 1U);
}

std::string schemaVersion(const std::string& dir) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open((dir + "/" + KeyframeStore::kFileName).c_str(), &db), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, "SELECT value FROM meta WHERE key = 'schema_version'", -1, &st,
                               nullptr),
            SQLITE_OK);
  EXPECT_EQ(sqlite3_step(st), SQLITE_ROW);
  const std::string version = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
  sqlite3_finalize(st);
  sqlite3_close(db);
  return version;
}

/// Rewrites the keyframes table of the database in @p dir as an older schema made it: the
/// columns up to cloud, then @p more_columns (e.g. ", bev"), schema @p version, and @p extra_sql
/// after it. The table is rebuilt (DROP COLUMN needs SQLite 3.35).
bool rewriteAsSchema(const std::string& dir, const std::string& version,
                     const std::string& more_columns, const std::string& extra_sql) {
  const std::string columns = "id, session, stamp, pose, features, checksum, cloud" + more_columns;
  const std::string sql =
      "CREATE TABLE old(id INTEGER PRIMARY KEY, session INTEGER NOT NULL, stamp REAL NOT NULL,"
      " pose BLOB, features BLOB NOT NULL, checksum INTEGER NOT NULL, cloud BLOB" +
      (more_columns.empty() ? std::string() : more_columns + " BLOB") +
      "); INSERT INTO old SELECT " + columns +
      " FROM keyframes; DROP TABLE keyframes; ALTER TABLE old RENAME TO keyframes;"
      " UPDATE meta SET value = '" +
      version + "' WHERE key = 'schema_version'; " + extra_sql;
  sqlite3* db = nullptr;
  if (sqlite3_open((dir + "/" + KeyframeStore::kFileName).c_str(), &db) != SQLITE_OK) return false;
  const bool ok = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr) == SQLITE_OK;
  sqlite3_close(db);
  return ok;
}

/// Writes a keyframe with pose and cloud (no frame id: older schemas have none) and one
/// without, rewrites the file as schema @p version (rewriteAsSchema()), and checks that a reader
/// reads both as written and leaves the file as it is. Returns the first.
Keyframe writeOldDatabase(const std::string& dir, const std::string& version,
                          const std::string& more_columns, const std::string& extra_sql) {
  Keyframe old = makeKeyframe(15, 5, true);
  old.frame_id.clear();
  Keyframe plain = makeKeyframe(9, 8, false);  // no pose, no cloud
  {
    KeyframeStore store(dir, kShape);
    store.add(old);
    store.add(plain);
  }
  EXPECT_TRUE(rewriteAsSchema(dir, version, more_columns, extra_sql));
  KeyframeStore reader(dir, kShape, KeyframeStore::Mode::kReadOnly);
  expectSame(reader.get(0), old);
  expectSame(reader.get(1), plain);
  EXPECT_FALSE(reader.get(0).bev.has_value());
  EXPECT_TRUE(reader.verify().problems.empty());
  EXPECT_EQ(schemaVersion(dir), version);
  return old;
}

TEST(KeyframeStore, ADatabaseOfSchemaTwoIsReadAndAWriterUpgradesIt) {
  const std::string dir = tempDir();
  // What a build before the bev column made: schema 2, no bev column, and the checksum those
  // builds gave a row without a cloud.
  const Keyframe old =
      writeOldDatabase(dir, "2", "", "UPDATE keyframes SET checksum = 0 WHERE id = 1");
  {
    KeyframeStore writer(dir, kShape);
    expectSame(writer.get(0), old);
    Keyframe k = makeKeyframe(8, 6, false);
    k.bev = makeBev(10, 7);
    EXPECT_EQ(writer.add(k), 2U);
  }
  KeyframeStore again(dir, kShape, KeyframeStore::Mode::kReadOnly);
  EXPECT_TRUE(again.verify().problems.empty());
  ASSERT_TRUE(again.get(2).bev.has_value());
  EXPECT_EQ(again.get(2).bev->size(), 10U);
  EXPECT_EQ(schemaVersion(dir), "4");
}

TEST(KeyframeStore, ADatabaseOfSchemaThreeIsReadAndAWriterAddsTheFrameColumn) {
  const std::string dir = tempDir();
  // What a build before the frame_id column made: schema 3.
  const Keyframe old = writeOldDatabase(dir, "3", ", bev", "");
  {
    KeyframeStore writer(dir, kShape);
    expectSame(writer.get(0), old);
    Keyframe k = makeKeyframe(8, 6, true);
    ASSERT_EQ(k.frame_id, "os_sensor");
    EXPECT_EQ(writer.add(k), 2U);
  }
  EXPECT_EQ(schemaVersion(dir), "4");
  KeyframeStore again(dir, kShape, KeyframeStore::Mode::kReadOnly);
  EXPECT_TRUE(again.verify().problems.empty());
  EXPECT_EQ(again.get(0).frame_id, "");
  EXPECT_EQ(again.get(2).frame_id, "os_sensor");
}

TEST(KeyframeStore, TheFrameIdIsCoveredByTheChecksum) {
  const std::string dir = tempDir();
  KeyframeStore store(dir, kShape);
  Keyframe k = makeKeyframe(10, 3, true);
  store.add(k);
  ASSERT_EQ(store.get(0).frame_id, "os_sensor");
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open((dir + "/" + KeyframeStore::kFileName).c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db, "UPDATE keyframes SET frame_id = 'os_sensoR' WHERE id = 0", nullptr,
                           nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(db);
  }
  EXPECT_THROW(store.get(0), StoreError);
  EXPECT_EQ(store.verify().problems.size(), 1U);
}

TEST(FeaturesEncoding, RejectsTruncatedBytes) {
  const Keyframe k = makeKeyframe(4, 3, false);
  const std::vector<uint8_t> bytes = encodeFeatures(k.features);
  EXPECT_EQ(decodeFeatures(bytes, "ok").size(), 4U);
  for (std::size_t n = 0; n < bytes.size(); n += 7) {
    EXPECT_THROW(decodeFeatures(std::vector<uint8_t>(
                                    bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(n)),
                                "cut"),
                 FormatError);
  }
}

}  // namespace
}  // namespace ilc
