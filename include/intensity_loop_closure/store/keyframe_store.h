#pragma once
/// @file keyframe_store.h
/// @brief The durable part of the loop-closure database: keyframes (id, session, stamp,
/// optional pose, keypoints with their 3D points, descriptors) in SQLite (WAL), one transaction
/// per keyframe, and the record of what shapes the database.

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "intensity_loop_closure/features/bev_features.h"
#include "intensity_loop_closure/features/feature_extractor.h"

struct sqlite3;

namespace ilc {

/// @brief A storage failure (SQLite error, unreadable or corrupted file, read-only misuse).
class StoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// @brief The database was made with a configuration that does not fit the one given.
class ShapeMismatch : public StoreError {
 public:
  using StoreError::StoreError;
};

/// @brief What shapes a database, as key -> value (e.g. "extractor" -> "orb",
/// "descriptor" -> "binary 32 bytes", "index" -> "hbst", "panorama_cols" -> "1024"). Recorded
/// when the database is created and compared key by key when it is opened again.
using StoreShape = std::map<std::string, std::string>;

/// @brief One stored scan.
struct Keyframe {
  uint64_t id = 0;       ///< unique across sessions, 0-based, assigned by the store
  uint32_t session = 0;  ///< run of the detector that recorded it
  double stamp = 0.0;    ///< seconds (acquisition time of the scan)
  std::optional<Eigen::Isometry3d> pose;  ///< sensor pose in the odometry/world frame, if known
  Features features;                      ///< keypoints (with 3D points) and descriptors
  std::vector<cv::Point3f> cloud;  ///< metres, sensor frame: downsampled scan for ICP (optional)
  std::optional<BevFeatures> bev;  ///< bird's-eye features, when the detector makes them
  /// The scan's sensor frame (the PointCloud2's header.frame_id; "" when not known, as for
  /// keyframes stored before schema 4).
  std::string frame_id;
};

/// @brief Result of an integrity check.
struct StoreReport {
  std::size_t keyframes = 0;
  std::size_t sessions = 0;
  std::size_t descriptors = 0;
  std::vector<std::string> problems;  ///< empty when everything checks out
};

/// @brief One session (run) of a database.
struct SessionSummary {
  uint32_t id = 0;
  std::size_t keyframes = 0;
  uint64_t first_id = 0;     ///< of its first keyframe (when it has any)
  double first_stamp = 0.0;  ///< seconds
  double last_stamp = 0.0;
};

/// @brief SQLite keyframe storage in a directory (file keyframes.sqlite).
class KeyframeStore {
 public:
  enum class Mode { kReadWrite, kReadOnly };
  static constexpr const char* kFileName = "keyframes.sqlite";

  static constexpr const char* kLockFile = "writer.lock";

  /// @brief Opens or creates the store in @p directory (created when missing, read-write only).
  /// A new store records @p shape; an existing one must have been made with the same shape,
  /// else ShapeMismatch names the first differing key with both values. Throws StoreError for
  /// a file that is not a database or is corrupted, and for a database that another writer
  /// holds open (an exclusive lock on DIR/writer.lock, which names its PID; the kernel releases
  /// it when that process ends, however it ends). Readers (kReadOnly) take no lock.
  KeyframeStore(const std::string& directory, const StoreShape& shape,
                Mode mode = Mode::kReadWrite);
  ~KeyframeStore();
  KeyframeStore(const KeyframeStore&) = delete;
  KeyframeStore& operator=(const KeyframeStore&) = delete;

  /// @brief Starts a new session (a run of the detector) and returns its id (1, 2, ...).
  uint32_t startSession();
  /// @brief Stores @p keyframe in one committed transaction and returns its id (also written
  /// into keyframe.id; keyframe.session is set to the current session). When this returns, the
  /// keyframe survives a crash of the process. Inside begin() / commit() it is committed with
  /// the transaction instead.
  uint64_t add(Keyframe& keyframe);
  /// @brief Starts a transaction (BEGIN IMMEDIATE): add() and startSession() then take effect
  /// at commit(), or not at all after rollback(). Throws StoreError.
  void begin();
  /// @brief Commits the transaction; on failure rolls it back and throws StoreError.
  void commit();
  /// @brief Rolls the transaction back (no-op without one); ids and session as before begin().
  void rollback() noexcept;

  std::size_t size() const;
  /// @brief Every session with its keyframe count and stamps, in id order.
  std::vector<SessionSummary> sessions() const;
  /// @brief Id the next keyframe will get (= number of keyframes stored).
  uint64_t nextId() const;
  uint32_t currentSession() const { return session_; }
  const StoreShape& shape() const { return shape_; }
  const std::string& directory() const { return directory_; }

  /// @brief Keyframe @p id; throws StoreError when absent or when its checksum does not match.
  Keyframe get(uint64_t id) const;
  /// @brief Calls @p visit for every keyframe with id >= @p first, in id order. The keyframe is
  /// the visitor's to move from.
  void forEach(uint64_t first, const std::function<void(Keyframe&)>& visit) const;
  /// @brief SQLite's integrity check, the checksum of every keyframe, and id continuity.
  StoreReport verify() const;

 private:
  void exec(const std::string& sql) const;
  std::string what() const;

  std::string directory_;
  Mode mode_;
  sqlite3* db_ = nullptr;
  StoreShape shape_;
  uint32_t session_ = 0;
  uint64_t next_id_ = 0;
  bool in_transaction_ = false;
  uint32_t session_at_begin_ = 0;
  uint64_t next_id_at_begin_ = 0;
  int lock_fd_ = -1;                ///< DIR/writer.lock, held with flock(LOCK_EX) by a writer
  std::string bev_column_ = "bev";  ///< "NULL" when reading a schema-2 file (no bev column)
  std::string frame_column_ = "frame_id";  ///< "NULL" when reading schema 2 or 3 (no frame_id)
};

/// @brief Serialisation of a keyframe's features (used by the store; exposed for tests).
std::vector<uint8_t> encodeFeatures(const Features& features);
Features decodeFeatures(const std::vector<uint8_t>& bytes, const std::string& what);
/// @brief The same from @p size bytes at @p data (e.g. SQLite's buffer of a row).
Features decodeFeatures(const uint8_t* data, std::size_t size, const std::string& what);

}  // namespace ilc
