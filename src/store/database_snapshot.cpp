#include "intensity_loop_closure/store/database_snapshot.h"

#include <sys/stat.h>

#include <memory>

#include "intensity_loop_closure/common/binary_io.h"
#include "intensity_loop_closure/index/bow/bow_database.h"
#include "intensity_loop_closure/index/hbst/hbst_index.h"

namespace ilc {
namespace {

constexpr char kSnapshotMagic[9] = "ILCSNAP1";
constexpr uint32_t kSnapshotVersion = 1;

std::size_t fileSize(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 ? static_cast<std::size_t>(st.st_size) : 0;
}

}  // namespace

bool pathExists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

std::string shapeFingerprint(const StoreShape& shape) {
  std::string s;
  for (const auto& kv : shape) s += kv.first + "=" + kv.second + ";";
  return s;
}

std::vector<uint8_t> encodeIndexSnapshot(const std::string& fingerprint, uint64_t covered,
                                         const std::vector<uint8_t>& index) {
  BinaryWriter out;
  out.putString(fingerprint);
  out.put<uint64_t>(covered);
  out.putVector(index);
  return out.release();
}

void saveIndexSnapshot(const std::string& path, const std::vector<uint8_t>& payload) {
  saveEnvelope(path, kSnapshotMagic, kSnapshotVersion, payload);
}

IndexSnapshot decodeIndexSnapshot(const uint8_t* data, std::size_t size, const std::string& what) {
  BinaryReader in(data, size, what);
  IndexSnapshot c;
  c.fingerprint = in.getString();
  c.covered = in.get<uint64_t>();
  c.index = in.getVector<uint8_t>(size);
  if (in.remaining() != 0) in.fail("trailing bytes");
  return c;
}

IndexSnapshot readIndexSnapshot(const std::string& path) {
  const MappedFile file(path);
  const std::string what = "index snapshot '" + path + "'";
  const EnvelopeView view =
      viewEnvelope(file.data(), file.size(), kSnapshotMagic, kSnapshotVersion, what);
  return decodeIndexSnapshot(view.payload, view.size, what);
}

DatabaseReport inspectDatabase(const std::string& directory, bool verify,
                               const std::string& vocabulary_path) {
  DatabaseReport r;
  r.directory = directory;
  const KeyframeStore store(directory, StoreShape{}, KeyframeStore::Mode::kReadOnly);
  r.shape = store.shape();
  r.sessions = store.sessions();
  r.keyframes = store.size();
  const std::string db = directory + "/" + KeyframeStore::kFileName;
  r.database_bytes = fileSize(db) + fileSize(db + "-wal");
  const std::string path = directory + "/" + kIndexSnapshotFile;
  r.snapshot_present = pathExists(path);
  r.snapshot_bytes = fileSize(path);
  if (verify) {
    const StoreReport report = store.verify();
    r.descriptors = report.descriptors;
    r.problems = report.problems;
    if (report.sessions != r.sessions.size()) {
      r.problems.push_back("session count differs between the sessions table and the report");
    }
  }
  if (!r.snapshot_present) {
    r.index = "no snapshot (the index is rebuilt from the keyframes on open)";
    return r;
  }
  IndexSnapshot snapshot;
  try {
    snapshot = readIndexSnapshot(path);
  } catch (const std::exception& e) {
    r.problems.push_back(std::string("index snapshot unreadable (it is rebuilt on open): ") +
                         e.what());
    return r;
  }
  r.snapshot_keyframes = snapshot.covered;
  if (snapshot.fingerprint != shapeFingerprint(r.shape)) {
    r.problems.push_back("index snapshot was made with another configuration (rebuilt on open)");
    return r;
  }
  if (snapshot.covered > r.keyframes) {
    r.problems.push_back("index snapshot covers " + std::to_string(snapshot.covered) +
                         " keyframes, the database has " + std::to_string(r.keyframes) +
                         " (rebuilt on open)");
    return r;
  }
  // The detector records its index as "hbst" or "bow" (LoopDetector::shape()).
  const bool hbst = r.shape["index"] == "hbst";
  try {
    if (hbst) {
      const HbstIndex index =
          HbstIndex::deserialise(snapshot.index, "index snapshot '" + path + "'");
      const HbstTreeStats stats = index.stats();
      r.index = "hbst: " + std::to_string(stats.descriptors) + " descriptors, " +
                std::to_string(stats.leaves) + " leaves, depth " + std::to_string(stats.max_depth);
      if (verify) {
        HbstIndex rebuilt(index.descriptorBits(), index.config());
        store.forEach(0, [&](const Keyframe& k) {
          if (k.id < snapshot.covered) rebuilt.add(k.id, k.features.descriptors);
        });
        r.index_checked = true;
        if (rebuilt.serialise() != snapshot.index) {
          r.problems.push_back("the HBST snapshot differs from the tree rebuilt from its " +
                               std::to_string(snapshot.covered) + " keyframes");
        }
      }
    } else if (!vocabulary_path.empty()) {
      auto vocabulary = std::make_shared<const BowVocabulary>(BowVocabulary::load(vocabulary_path));
      const BowDatabase index =
          BowDatabase::fromBytes(snapshot.index, "index snapshot '" + path + "'", vocabulary);
      r.index = "bow: " + std::to_string(index.size()) + " images, " +
                std::to_string(index.postingCount()) + " postings";
      if (verify) {
        BowDatabase rebuilt(vocabulary);
        store.forEach(0, [&](const Keyframe& k) {
          if (k.id < snapshot.covered) rebuilt.add(k.features.descriptors);
        });
        r.index_checked = true;
        if (rebuilt.toBytes() != snapshot.index) {
          r.problems.push_back("the BoW snapshot differs from the database rebuilt from its " +
                               std::to_string(snapshot.covered) + " keyframes");
        }
      }
    } else {
      r.index = "bow (give the vocabulary to read and check it)";
    }
  } catch (const std::exception& e) {
    r.problems.push_back(std::string("index snapshot: ") + e.what());
  }
  return r;
}

}  // namespace ilc
