#pragma once
/// @file database_snapshot.h
/// @brief The index snapshot of a database directory (the HBST tree or the BoW database, with
/// the shape of the configuration that wrote it and the keyframes it covers) and the report of
/// what a database directory holds (`ilc db`).

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "intensity_loop_closure/store/keyframe_store.h"

namespace ilc {

/// @brief File name of the index snapshot inside a database directory.
inline constexpr const char* kIndexSnapshotFile = "index.snapshot";

/// @brief The parts of an index snapshot file.
struct IndexSnapshot {
  std::string fingerprint;     ///< shapeFingerprint() of the configuration that wrote it
  uint64_t covered = 0;        ///< keyframes 0..covered-1 are in the index
  std::vector<uint8_t> index;  ///< HbstIndex::serialise() or BowDatabase::toBytes()
};

/// @brief The shape as one string, for the snapshot (which must have been made with the same).
std::string shapeFingerprint(const StoreShape& shape);

/// @brief The payload of a snapshot file (saveIndexSnapshot() adds the envelope).
std::vector<uint8_t> encodeIndexSnapshot(const std::string& fingerprint, uint64_t covered,
                                         const std::vector<uint8_t>& index);
/// @brief Writes @p payload (encodeIndexSnapshot()) atomically with magic, version and CRC-32.
void saveIndexSnapshot(const std::string& path, const std::vector<uint8_t>& payload);
/// @brief Reads a snapshot file (memory-mapped: the index bytes are copied once, out of the page
/// cache); throws FormatError / IoError for a damaged or missing one.
IndexSnapshot readIndexSnapshot(const std::string& path);
/// @brief The parts of a snapshot payload (what encodeIndexSnapshot() made) at @p data; throws
/// FormatError naming @p what for one that does not parse.
IndexSnapshot decodeIndexSnapshot(const uint8_t* data, std::size_t size, const std::string& what);

/// @brief Whether @p path names an existing file or directory.
bool pathExists(const std::string& path);

/// @brief What a database directory holds and, when verified, what is wrong with it.
struct DatabaseReport {
  std::string directory;
  StoreShape shape;  ///< what the database was made with
  std::vector<SessionSummary> sessions;
  std::size_t keyframes = 0;
  std::size_t descriptors = 0;     ///< counted when verifying
  std::size_t database_bytes = 0;  ///< keyframes.sqlite and its write-ahead log
  bool snapshot_present = false;
  std::size_t snapshot_bytes = 0;
  uint64_t snapshot_keyframes = 0;    ///< keyframes the snapshot covers
  std::string index;                  ///< one line on the snapshot's index
  bool index_checked = false;         ///< the snapshot was compared with a rebuild
  std::vector<std::string> problems;  ///< empty when everything checked is consistent
};

/// @brief Reads the database in @p directory (read-only). With @p verify: SQLite's integrity
/// check, every keyframe's checksum, id continuity, and the index snapshot compared byte for
/// byte with the index rebuilt from the keyframes it covers (BoW needs @p vocabulary_path).
/// Throws StoreError when the directory holds no readable database.
DatabaseReport inspectDatabase(const std::string& directory, bool verify,
                               const std::string& vocabulary_path = "");

}  // namespace ilc
