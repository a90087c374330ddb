#include "intensity_loop_closure/store/keyframe_store.h"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>

#include "intensity_loop_closure/common/binary_io.h"

namespace ilc {
namespace {

constexpr uint32_t kFeaturesVersion = 1;
// 2: the cloud column, 3: the bev column, 4: the frame_id column
constexpr const char* kSchemaVersion = "4";

/// Bytes of a row's column, or of a buffer: a view, no copy.
struct Bytes {
  const uint8_t* data = nullptr;
  std::size_t size = 0;
  Bytes() = default;
  Bytes(const uint8_t* d, std::size_t n) : data(d), size(n) {}
  Bytes(const std::vector<uint8_t>& v) : data(v.data()), size(v.size()) {}  // NOLINT: implicit
  bool empty() const { return size == 0; }
};

/// A prepared statement that finalises itself.
class Statement {
 public:
  Statement(sqlite3* db, const std::string& sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql.c_str(), -1, &stmt_, nullptr) != SQLITE_OK) {
      throw StoreError("SQLite cannot prepare '" + sql + "': " + sqlite3_errmsg(db));
    }
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  void bind(int i, int64_t v) { check(sqlite3_bind_int64(stmt_, i, v)); }
  void bind(int i, double v) { check(sqlite3_bind_double(stmt_, i, v)); }
  void bind(int i, const std::string& v) {
    check(sqlite3_bind_text(stmt_, i, v.c_str(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  }
  void bindBlob(int i, const std::vector<uint8_t>& v) {
    check(sqlite3_bind_blob(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  }
  void bindNull(int i) { check(sqlite3_bind_null(stmt_, i)); }
  /// True while there is a row.
  bool step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw StoreError(std::string("SQLite error: ") + sqlite3_errmsg(db_));
  }
  int64_t integer(int col) const { return sqlite3_column_int64(stmt_, col); }
  double real(int col) const { return sqlite3_column_double(stmt_, col); }
  bool isNull(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }
  std::string text(int col) const {
    const unsigned char* t = sqlite3_column_text(stmt_, col);
    return t == nullptr ? std::string() : std::string(reinterpret_cast<const char*>(t));
  }
  std::vector<uint8_t> blob(int col) const {
    const Bytes b = view(col);
    return std::vector<uint8_t>(b.data, b.data + b.size);
  }
  /// The column's bytes in SQLite's buffer: valid until the next step() (no copy).
  Bytes view(int col) const {
    const auto* p = static_cast<const uint8_t*>(sqlite3_column_blob(stmt_, col));
    const int n = sqlite3_column_bytes(stmt_, col);
    return p == nullptr ? Bytes{} : Bytes{p, static_cast<std::size_t>(n)};
  }

 private:
  void check(int rc) {
    if (rc != SQLITE_OK) throw StoreError(std::string("SQLite bind error: ") + sqlite3_errmsg(db_));
  }
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

std::vector<uint8_t> encodePose(const Eigen::Isometry3d& pose) {
  BinaryWriter out;
  const Eigen::Quaterniond q(pose.linear());
  for (double v : {pose.translation().x(), pose.translation().y(), pose.translation().z(), q.x(),
                   q.y(), q.z(), q.w()}) {
    out.put<double>(v);
  }
  return out.release();
}

Eigen::Isometry3d decodePose(Bytes bytes, const std::string& what) {
  BinaryReader in(bytes.data, bytes.size, what);
  double v[7];
  for (double& x : v) x = in.get<double>();
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  pose.linear() = Eigen::Quaterniond(v[6], v[3], v[4], v[5]).normalized().toRotationMatrix();
  return pose;
}

/// Over every column; an empty (NULL) bev or frame_id column adds nothing, so rows of schemas 2
/// and 3 still match.
uint32_t rowChecksum(double stamp, int64_t session, Bytes pose, Bytes features, Bytes cloud,
                     Bytes bev, const std::string& frame_id) {
  uint32_t crc = crc32(&stamp, sizeof(stamp));
  crc = crc32(&session, sizeof(session), crc);
  crc = crc32(pose.data, pose.size, crc);
  crc = crc32(features.data, features.size, crc);
  crc = crc32(cloud.data, cloud.size, crc);
  crc = crc32(bev.data, bev.size, crc);
  return crc32(frame_id.data(), frame_id.size(), crc);
}

/// The checksum that builds before schema 3 wrote: their CRC restarted from 0 at every empty
/// part (zlib's answer to a null buffer), so a row without a cloud got 0. Such rows are still
/// read; rows written now carry rowChecksum().
uint32_t legacyRowChecksum(double stamp, int64_t session, Bytes pose, Bytes features, Bytes cloud) {
  const auto part = [](Bytes bytes, uint32_t crc) {
    return bytes.empty() ? 0U : crc32(bytes.data, bytes.size, crc);
  };
  uint32_t crc = crc32(&stamp, sizeof(stamp));
  crc = crc32(&session, sizeof(session), crc);
  crc = part(pose, crc);
  crc = part(features, crc);
  return part(cloud, crc);
}

std::vector<uint8_t> encodeCloud(const std::vector<cv::Point3f>& cloud) {
  std::vector<uint8_t> bytes(cloud.size() * sizeof(cv::Point3f));
  if (!cloud.empty()) std::memcpy(bytes.data(), cloud.data(), bytes.size());
  return bytes;
}

std::vector<cv::Point3f> decodeCloud(Bytes bytes, const std::string& what) {
  if (bytes.size % sizeof(cv::Point3f) != 0) {
    throw StoreError(what + ": cloud of " + std::to_string(bytes.size) +
                     " bytes is not a whole number of points");
  }
  std::vector<cv::Point3f> cloud(bytes.size / sizeof(cv::Point3f));
  if (!cloud.empty()) std::memcpy(cloud.data(), bytes.data, bytes.size);
  return cloud;
}

bool isDirectory(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

/// Takes the writer's lock of @p directory and writes this process's PID into it; returns the
/// descriptor that holds it. Throws StoreError naming the holder's PID when another has it.
int lockForWriting(const std::string& directory) {
  const std::string path = directory + "/" + KeyframeStore::kLockFile;
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) {
    const int error = errno;
    if (error == EACCES || error == EROFS) {
      throw StoreError("database '" + directory + "' is not writable (lock file '" + path +
                       "': " + std::strerror(error) +
                       "): give this user write access, or open it read-only (read_only: true)");
    }
    throw StoreError("cannot open the lock file '" + path + "': " + std::strerror(error));
  }
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    char buf[32] = {};
    const ssize_t n = ::pread(fd, buf, sizeof(buf) - 1, 0);
    ::close(fd);
    std::string holder = n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : "";
    while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' ')) holder.pop_back();
    if (error == EWOULDBLOCK) {
      throw StoreError("database '" + directory + "' is in use by another writer" +
                       (holder.empty() ? std::string() : " (PID " + holder + ")") +
                       ": stop it, or open the database read-only alongside (read_only: true)");
    }
    throw StoreError("cannot lock '" + path + "': " + std::strerror(error));
  }
  // The PID is for the message above only: a full disk must not keep a writer from starting.
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd, 0) == 0) {
    [[maybe_unused]] const ssize_t written = ::pwrite(fd, pid.data(), pid.size(), 0);
  }
  return fd;
}

}  // namespace

std::vector<uint8_t> encodeFeatures(const Features& features) {
  BinaryWriter out;
  out.put<uint32_t>(kFeaturesVersion);
  out.put<uint8_t>(static_cast<uint8_t>(features.format.kind));
  out.put<int32_t>(features.format.size);
  out.put<int32_t>(features.image_rows);
  out.put<int32_t>(features.image_cols);
  out.put<uint64_t>(features.keypoints.size());
  for (const Keypoint& k : features.keypoints) {
    out.put<float>(k.pixel.x);
    out.put<float>(k.pixel.y);
    out.put<float>(k.scale);
    out.put<float>(k.angle);
    out.put<float>(k.response);
    out.put<int32_t>(k.octave);
    out.put<float>(k.point.x);
    out.put<float>(k.point.y);
    out.put<float>(k.point.z);
    out.put<uint8_t>(k.has_point ? 1 : 0);
  }
  const cv::Mat d =
      features.descriptors.isContinuous() ? features.descriptors : features.descriptors.clone();
  out.put<int32_t>(d.rows);
  if (d.rows > 0) {
    if (d.rows != static_cast<int>(features.keypoints.size())) {
      throw std::invalid_argument("encodeFeatures: " + std::to_string(d.rows) +
                                  " descriptors for " + std::to_string(features.keypoints.size()) +
                                  " keypoints");
    }
    checkDescriptorFormat(d, features.format, "encodeFeatures");
    out.putBytes(d.data, d.total() * d.elemSize());
  }
  return out.release();
}

Features decodeFeatures(const std::vector<uint8_t>& bytes, const std::string& what) {
  return decodeFeatures(bytes.data(), bytes.size(), what);
}

Features decodeFeatures(const uint8_t* data, std::size_t size, const std::string& what) {
  BinaryReader in(data, size, what);
  if (in.get<uint32_t>() != kFeaturesVersion) in.fail("unsupported features version");
  Features f;
  f.format.kind = static_cast<DescriptorKind>(in.get<uint8_t>());
  f.format.size = in.get<int32_t>();
  if (!f.format.problem().empty() ||
      (f.format.kind != DescriptorKind::kBinary && f.format.kind != DescriptorKind::kFloat)) {
    in.fail("bad descriptor format");
  }
  f.image_rows = in.get<int32_t>();
  f.image_cols = in.get<int32_t>();
  const auto n = in.get<uint64_t>();
  if (n > in.remaining() / 37) in.fail("keypoint count does not fit");
  f.keypoints.resize(static_cast<std::size_t>(n));
  for (Keypoint& k : f.keypoints) {
    k.pixel.x = in.get<float>();
    k.pixel.y = in.get<float>();
    k.scale = in.get<float>();
    k.angle = in.get<float>();
    k.response = in.get<float>();
    k.octave = in.get<int32_t>();
    k.point.x = in.get<float>();
    k.point.y = in.get<float>();
    k.point.z = in.get<float>();
    k.has_point = in.get<uint8_t>() != 0;
  }
  const auto rows = in.get<int32_t>();
  if (rows != 0 && rows != static_cast<int32_t>(n))
    in.fail("descriptor rows do not match keypoints");
  if (rows > 0) {
    f.descriptors.create(rows, f.format.size, f.format.cvType());
    in.getBytes(f.descriptors.data, static_cast<std::size_t>(rows) * f.format.rowBytes());
  }
  if (in.remaining() != 0) in.fail("trailing bytes");
  return f;
}

KeyframeStore::KeyframeStore(const std::string& directory, const StoreShape& shape, Mode mode)
    : directory_(directory), mode_(mode) {
  if (mode == Mode::kReadWrite && !isDirectory(directory) &&
      ::mkdir(directory.c_str(), 0755) != 0 && errno != EEXIST) {
    throw StoreError("cannot create database directory '" + directory +
                     "': " + std::strerror(errno));
  }
  if (!isDirectory(directory))
    throw StoreError("database directory '" + directory + "' does not exist");
  if (mode == Mode::kReadWrite) lock_fd_ = lockForWriting(directory);
  const std::string path = directory + "/" + kFileName;
  const int flags =
      mode == Mode::kReadOnly ? SQLITE_OPEN_READONLY : (SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  if (sqlite3_open_v2(path.c_str(), &db_, flags | SQLITE_OPEN_FULLMUTEX, nullptr) != SQLITE_OK) {
    const std::string reason = db_ != nullptr ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    if (lock_fd_ >= 0) ::close(lock_fd_);
    throw StoreError("cannot open '" + path + "': " + reason);
  }
  sqlite3_busy_timeout(db_, 5000);
  try {
    if (mode == Mode::kReadWrite) {
      // WAL: a commit is one append to the log; FULL: it is on disk when add() returns.
      exec("PRAGMA journal_mode=WAL");
      exec("PRAGMA synchronous=FULL");
      exec("CREATE TABLE IF NOT EXISTS meta(key TEXT PRIMARY KEY, value TEXT NOT NULL)");
      exec("CREATE TABLE IF NOT EXISTS sessions(id INTEGER PRIMARY KEY, started REAL NOT NULL)");
      exec(
          "CREATE TABLE IF NOT EXISTS keyframes(id INTEGER PRIMARY KEY, session INTEGER NOT NULL,"
          " stamp REAL NOT NULL, pose BLOB, features BLOB NOT NULL, checksum INTEGER NOT NULL,"
          " cloud BLOB, bev BLOB, frame_id TEXT)");
    }
    StoreShape stored;
    {
      Statement s(db_, "SELECT key, value FROM meta");
      while (s.step()) stored[s.text(0)] = s.text(1);
    }
    if (stored.empty()) {
      if (mode == Mode::kReadOnly)
        throw StoreError(what() + " is empty (no database was made here)");
      exec("BEGIN IMMEDIATE");
      StoreShape record = shape;
      record["schema_version"] = kSchemaVersion;
      for (const auto& kv : record) {
        Statement s(db_, "INSERT INTO meta(key, value) VALUES(?, ?)");
        s.bind(1, kv.first);
        s.bind(2, kv.second);
        s.step();
      }
      exec("COMMIT");
      stored = record;
    } else {
      const std::string version = stored["schema_version"];
      if (version == "2" || version == "3") {
        // Schema 2 lacks the bev and frame_id columns, schema 3 frame_id: a writer adds them
        // (its rows keep NULL there), a reader reads NULL for them.
        if (mode == Mode::kReadWrite) {
          exec("BEGIN IMMEDIATE");
          if (version == "2") exec("ALTER TABLE keyframes ADD COLUMN bev BLOB");
          exec("ALTER TABLE keyframes ADD COLUMN frame_id TEXT");
          exec(std::string("UPDATE meta SET value = '") + kSchemaVersion +
               "' WHERE key = 'schema_version'");
          exec("COMMIT");
          stored["schema_version"] = kSchemaVersion;
        } else {
          if (version == "2") bev_column_ = "NULL";
          frame_column_ = "NULL";
        }
      } else if (version != kSchemaVersion) {
        throw StoreError(what() + " has schema version '" + version + "'; this build reads 2 to " +
                         kSchemaVersion);
      }
      for (const auto& kv : shape) {
        const auto it = stored.find(kv.first);
        const std::string have = it == stored.end() ? "(not recorded)" : it->second;
        if (have != kv.second) {
          throw ShapeMismatch(what() + " was built with " + kv.first + " = " + have +
                              ", but this configuration has " + kv.first + " = " + kv.second);
        }
      }
    }
    shape_ = stored;
    shape_.erase("schema_version");
    Statement count(db_, "SELECT COALESCE(MAX(id) + 1, 0) FROM keyframes");
    count.step();
    next_id_ = static_cast<uint64_t>(count.integer(0));
  } catch (...) {
    sqlite3_close(db_);
    db_ = nullptr;
    if (lock_fd_ >= 0) ::close(lock_fd_);
    throw;
  }
}

KeyframeStore::~KeyframeStore() {
  rollback();
  sqlite3_close(db_);
  if (lock_fd_ >= 0) ::close(lock_fd_);  // releases the writer's lock
}

void KeyframeStore::begin() {
  if (mode_ == Mode::kReadOnly) throw StoreError(what() + " is open read-only");
  if (in_transaction_) throw std::logic_error(what() + ": begin() inside a transaction");
  exec("BEGIN IMMEDIATE");
  in_transaction_ = true;
  session_at_begin_ = session_;
  next_id_at_begin_ = next_id_;
}

void KeyframeStore::commit() {
  if (!in_transaction_) throw std::logic_error(what() + ": commit() without begin()");
  try {
    exec("COMMIT");
  } catch (const StoreError&) {
    rollback();
    throw;
  }
  in_transaction_ = false;
}

void KeyframeStore::rollback() noexcept {
  if (!in_transaction_) return;
  if (sqlite3_get_autocommit(db_) == 0) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
  in_transaction_ = false;
  session_ = session_at_begin_;
  next_id_ = next_id_at_begin_;
}

std::string KeyframeStore::what() const { return "database '" + directory_ + "'"; }

void KeyframeStore::exec(const std::string& sql) const {
  char* error = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &error) != SQLITE_OK) {
    const std::string reason = error != nullptr ? error : "unknown error";
    sqlite3_free(error);
    throw StoreError(what() + ": " + reason + " (in '" + sql + "')");
  }
}

uint32_t KeyframeStore::startSession() {
  if (mode_ == Mode::kReadOnly) throw StoreError(what() + " is open read-only");
  Statement s(db_, "INSERT INTO sessions(started) VALUES(?)");
  s.bind(1, static_cast<double>(std::time(nullptr)));
  s.step();
  session_ = static_cast<uint32_t>(sqlite3_last_insert_rowid(db_));
  return session_;
}

uint64_t KeyframeStore::add(Keyframe& keyframe) {
  if (mode_ == Mode::kReadOnly) throw StoreError(what() + " is open read-only");
  if (session_ == 0) startSession();
  keyframe.id = next_id_;
  keyframe.session = session_;
  const std::vector<uint8_t> features = encodeFeatures(keyframe.features);
  const std::vector<uint8_t> pose =
      keyframe.pose ? encodePose(*keyframe.pose) : std::vector<uint8_t>();
  Statement s(db_,
              "INSERT INTO keyframes(id, session, stamp, pose, features, checksum, cloud, bev, "
              "frame_id) VALUES(?, ?, ?, ?, ?, ?, ?, ?, ?)");
  s.bind(1, static_cast<int64_t>(keyframe.id));
  s.bind(2, static_cast<int64_t>(session_));
  s.bind(3, keyframe.stamp);
  if (keyframe.pose) {
    s.bindBlob(4, pose);
  } else {
    s.bindNull(4);
  }
  s.bindBlob(5, features);
  const std::vector<uint8_t> cloud = encodeCloud(keyframe.cloud);
  const std::vector<uint8_t> bev =
      keyframe.bev ? encodeBevFeatures(*keyframe.bev) : std::vector<uint8_t>();
  s.bind(6, static_cast<int64_t>(rowChecksum(keyframe.stamp, session_, pose, features, cloud, bev,
                                             keyframe.frame_id)));
  if (cloud.empty()) {
    s.bindNull(7);
  } else {
    s.bindBlob(7, cloud);
  }
  if (keyframe.bev) {
    s.bindBlob(8, bev);
  } else {
    s.bindNull(8);
  }
  if (keyframe.frame_id.empty()) {
    s.bindNull(9);
  } else {
    s.bind(9, keyframe.frame_id);
  }
  try {
    s.step();  // autocommit: one transaction, durable when step() returns
  } catch (const StoreError& e) {
    // SQLite rolls a failed autocommit statement back; after an I/O error it may leave the
    // transaction open, and the next add() must not run inside it.
    if (in_transaction_) {
      rollback();
    } else if (sqlite3_get_autocommit(db_) == 0) {
      sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    }
    throw StoreError(what() + ": keyframe " + std::to_string(keyframe.id) +
                     " was not stored: " + e.what());
  }
  return next_id_++;
}

std::size_t KeyframeStore::size() const {
  Statement s(db_, "SELECT COUNT(*) FROM keyframes");
  s.step();
  return static_cast<std::size_t>(s.integer(0));
}

uint64_t KeyframeStore::nextId() const { return next_id_; }

std::vector<SessionSummary> KeyframeStore::sessions() const {
  std::vector<SessionSummary> out;
  Statement s(db_,
              "SELECT s.id, COUNT(k.id), MIN(k.id), MIN(k.stamp), MAX(k.stamp) FROM sessions s "
              "LEFT JOIN keyframes k ON k.session = s.id GROUP BY s.id ORDER BY s.id");
  while (s.step()) {
    SessionSummary summary;
    summary.id = static_cast<uint32_t>(s.integer(0));
    summary.keyframes = static_cast<std::size_t>(s.integer(1));
    if (summary.keyframes > 0) {
      summary.first_id = static_cast<uint64_t>(s.integer(2));
      summary.first_stamp = s.real(3);
      summary.last_stamp = s.real(4);
    }
    out.push_back(summary);
  }
  return out;
}

namespace {

Keyframe rowToKeyframe(const Statement& s, const std::string& what) {
  Keyframe k;
  k.id = static_cast<uint64_t>(s.integer(0));
  k.session = static_cast<uint32_t>(s.integer(1));
  k.stamp = s.real(2);
  // Views of SQLite's buffers (valid until the next step): checksummed and decoded in place.
  const Bytes pose = s.isNull(3) ? Bytes{} : s.view(3);
  const Bytes features = s.view(4);
  const auto stored = static_cast<uint32_t>(s.integer(5));
  const Bytes cloud = s.isNull(6) ? Bytes{} : s.view(6);
  const bool has_bev = !s.isNull(7);
  const Bytes bev = has_bev ? s.view(7) : Bytes{};
  k.frame_id = s.isNull(8) ? std::string() : s.text(8);
  const std::string name = what + " keyframe " + std::to_string(k.id);
  const auto session = static_cast<int64_t>(k.session);
  if (rowChecksum(k.stamp, session, pose, features, cloud, bev, k.frame_id) != stored &&
      (has_bev || legacyRowChecksum(k.stamp, session, pose, features, cloud) != stored)) {
    throw StoreError(name + ": checksum mismatch (corrupted)");
  }
  if (!pose.empty()) k.pose = decodePose(pose, name);
  k.cloud = decodeCloud(cloud, name);
  try {
    k.features = decodeFeatures(features.data, features.size, name);
    if (has_bev) k.bev = decodeBevFeatures(bev.data, bev.size, name + " bird's-eye features");
  } catch (const FormatError& e) {
    throw StoreError(e.what());
  }
  return k;
}

}  // namespace

Keyframe KeyframeStore::get(uint64_t id) const {
  Statement s(db_, "SELECT id, session, stamp, pose, features, checksum, cloud, " + bev_column_ +
                       ", " + frame_column_ + " FROM keyframes WHERE id = ?");
  s.bind(1, static_cast<int64_t>(id));
  if (!s.step()) throw StoreError(what() + " has no keyframe " + std::to_string(id));
  return rowToKeyframe(s, what());
}

void KeyframeStore::forEach(uint64_t first, const std::function<void(Keyframe&)>& visit) const {
  Statement s(db_, "SELECT id, session, stamp, pose, features, checksum, cloud, " + bev_column_ +
                       ", " + frame_column_ + " FROM keyframes WHERE id >= ? ORDER BY id");
  s.bind(1, static_cast<int64_t>(first));
  while (s.step()) {
    Keyframe k = rowToKeyframe(s, what());
    visit(k);
  }
}

StoreReport KeyframeStore::verify() const {
  StoreReport report;
  {
    Statement s(db_, "PRAGMA integrity_check");
    while (s.step()) {
      const std::string line = s.text(0);
      if (line != "ok") report.problems.push_back("SQLite integrity: " + line);
    }
  }
  {
    Statement s(db_, "SELECT COUNT(*) FROM sessions");
    s.step();
    report.sessions = static_cast<std::size_t>(s.integer(0));
  }
  uint64_t expected = 0;
  Statement s(db_, "SELECT id, session, stamp, pose, features, checksum, cloud, " + bev_column_ +
                       ", " + frame_column_ + " FROM keyframes ORDER BY id");
  while (s.step()) {
    const auto id = static_cast<uint64_t>(s.integer(0));
    if (id != expected) {
      report.problems.push_back("keyframe ids jump from " + std::to_string(expected) + " to " +
                                std::to_string(id));
    }
    expected = id + 1;
    try {
      const Keyframe k = rowToKeyframe(s, what());
      report.descriptors += static_cast<std::size_t>(k.features.descriptors.rows);
    } catch (const StoreError& e) {
      report.problems.push_back(e.what());
    }
    ++report.keyframes;
  }
  return report;
}

}  // namespace ilc
