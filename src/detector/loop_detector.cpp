#include "intensity_loop_closure/detector/loop_detector.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "intensity_loop_closure/common/binary_io.h"
#include "intensity_loop_closure/common/config_problems.h"
#include "intensity_loop_closure/detector/descriptor_matcher.h"
#include "intensity_loop_closure/detector/planar_fit.h"
#include "intensity_loop_closure/image/panorama_builder.h"

namespace ilc {
namespace {

/// Variance (m^2, rad^2) reported for an unverified loop closure: its transform is unknown.
constexpr double kUnknownVariance = 1e6;

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

/// The ids, sessions, stamp and score of the closure of @p result's scan with @p c.
void identify(LoopClosure& lc, const DetectionResult& result, const LoopCandidate& c,
              const StoredKeyframe& match) {
  lc.query_id = result.keyframe_id;
  lc.match_id = c.match_id;
  lc.verified_match_id = c.match_id;
  lc.query_session = result.session;
  lc.match_session = match.session;
  lc.match_stamp = match.stamp;
  lc.match_frame_id = match.frame_id;
  lc.match_pose = match.pose;
  lc.score = c.score;
}

/// The rotation taking a sensor frame to its level frame (the ground plane z = a x + b y + c's
/// normal to +z), and the sensor's height above that plane, metres.
Eigen::Matrix3d levelOf(const cv::Vec3f& plane, double& height) {
  const double a = plane[0], b = plane[1], c = plane[2];
  const double norm = std::sqrt(1.0 + a * a + b * b);
  height = -c / norm;
  return Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d(-a, -b, 1.0) / norm,
                                            Eigen::Vector3d::UnitZ())
      .toRotationMatrix();
}

/// The 3D pose of a planar fit between two bird's-eye views (p_match = T p_query): the planar
/// motion between the level frames, the height from the difference of the two sensors' heights
/// above their ground.
Eigen::Isometry3d poseOfPlanarFit(const PlanarFit& f, const BevFeatures& query,
                                  const BevFeatures& match) {
  double hq = 0.0, hm = 0.0;
  const Eigen::Matrix3d lq = levelOf(query.ground_plane, hq);
  const Eigen::Matrix3d lm = levelOf(match.ground_plane, hm);
  Eigen::Isometry3d planar = Eigen::Isometry3d::Identity();
  planar.linear() = Eigen::AngleAxisd(f.yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  planar.translation() = Eigen::Vector3d(f.x, f.y, hq - hm);
  Eigen::Isometry3d to_level_q = Eigen::Isometry3d::Identity();
  to_level_q.linear() = lq;
  Eigen::Isometry3d to_level_m = Eigen::Isometry3d::Identity();
  to_level_m.linear() = lm;
  return to_level_m.inverse() * planar * to_level_q;
}

}  // namespace

/// keypointOverlap() under @p transform of every keypoint with a 3D point of both scans, paired
/// or not: the two scenes must agree beyond the pairs.
double sceneOverlap(const Features& query, const StoredKeyframe& match,
                    const Eigen::Isometry3d& transform, double distance) {
  std::vector<Eigen::Vector3d> all_q, all_m;
  for (const Keypoint& k : query.keypoints) {
    if (k.has_point) all_q.emplace_back(k.point.x, k.point.y, k.point.z);
  }
  for (const cv::Point3f& p : match.points) {
    if (std::isfinite(p.x)) all_m.emplace_back(p.x, p.y, p.z);
  }
  return keypointOverlap(transform, all_q, all_m, distance);
}

/// Why a fit whose scenes overlap by @p overlap is rejected against @p min_overlap (0 = off;
/// "" when it passes); @p key names the bound when it is not min_keypoint_overlap.
std::string overlapProblem(double overlap, double min_overlap, const VerifierConfig& config,
                           const char* key = nullptr) {
  if (min_overlap <= 0.0 || overlap >= min_overlap) return "";
  std::ostringstream why;
  why.precision(3);
  why << "the scenes do not overlap beyond the pairs (" << 100.0 * overlap
      << " % of the keypoints within " << config.overlap_distance << " m";
  if (key != nullptr) why << ", " << key << " " << 100.0 * min_overlap << " %";
  why << ")";
  return why.str();
}

std::string overlapProblem(double overlap, const VerifierConfig& config) {
  return overlapProblem(overlap, config.min_keypoint_overlap, config);
}

std::string closureSource(const LoopClosure& closure) {
  if (closure.bev_planar) return "bev_planar";
  return closure.bev_guided ? "bev_guided" : "panorama";
}

namespace {

StoredKeyframe storedKeyframe(uint64_t id, uint32_t session, double stamp,
                              const std::optional<Eigen::Isometry3d>& pose, cv::Mat descriptors,
                              const std::vector<Keypoint>& keypoints) {
  StoredKeyframe k;
  k.id = id;
  k.session = session;
  k.stamp = stamp;
  k.pose = pose;
  k.descriptors = std::move(descriptors);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  k.points.reserve(keypoints.size());
  k.pixels.reserve(keypoints.size());
  for (const Keypoint& kp : keypoints) {
    k.points.push_back(kp.has_point ? kp.point : cv::Point3f(nan, nan, nan));
    k.pixels.push_back(kp.pixel);
  }
  return k;
}

}  // namespace

StoredKeyframe toStoredKeyframe(uint64_t id, uint32_t session, double stamp,
                                const std::optional<Eigen::Isometry3d>& pose,
                                const Features& features) {
  // A copy: the caller keeps the features (DetectionResult::features) and may change them.
  return storedKeyframe(id, session, stamp, pose, features.descriptors.clone(), features.keypoints);
}

StoredKeyframe toStoredKeyframe(uint64_t id, uint32_t session, double stamp,
                                const std::optional<Eigen::Isometry3d>& pose, Features&& features) {
  return storedKeyframe(id, session, stamp, pose, std::move(features.descriptors),
                        features.keypoints);
}

/// The retrieval index: one of the two kinds, and the bird's-eye HBST when bev.enabled.
struct LoopDetector::Index {
  std::unique_ptr<HbstIndex> hbst;
  std::unique_ptr<BowDatabase> bow;
  std::unique_ptr<HbstIndex> bev;
  HbstQueryResult hbst_result;
  HbstQueryResult bev_result;
  /// Bag of words: the vector of the scan being processed, made by retrieve() and added by
  /// addToIndex() when that scan becomes keyframe query_bow_id: one transform per scan.
  BowVector query_bow;
  std::optional<uint64_t> query_bow_id;

  std::size_t images = 0;  // keyframes added

  std::size_t entries() const {
    const std::size_t bev_entries = bev ? bev->descriptorCount() : 0;
    if (hbst) return hbst->descriptorCount() + bev_entries;
    return (bow ? bow->postingCount() : 0) + bev_entries;
  }
  /// What serialise() needs of the index, taken in one pass: the HBST trees' payloads (their
  /// envelopes not yet made) or the BoW database's bytes.
  struct Capture {
    bool hbst = false;
    std::vector<uint8_t> main;
    std::optional<std::vector<uint8_t>> bev;
  };
  Capture capture() const {
    Capture c;
    c.hbst = hbst != nullptr;
    c.main = hbst ? hbst->payload() : bow->toBytes();
    if (bev) c.bev = bev->payload();
    return c;
  }
  /// The main index's bytes; with the bird's-eye index, their length first and its bytes after.
  /// The same bytes as serialise() (made from a capture, e.g. on the snapshot writer's thread).
  static std::vector<uint8_t> seal(const Capture& c) {
    std::vector<uint8_t> main = c.hbst ? HbstIndex::sealPayload(c.main) : c.main;
    if (!c.bev) return main;
    BinaryWriter out;
    out.put<uint64_t>(main.size());
    out.putBytes(main.data(), main.size());
    const std::vector<uint8_t> b = HbstIndex::sealPayload(*c.bev);
    out.putBytes(b.data(), b.size());
    return out.release();
  }
  std::vector<uint8_t> serialise() const { return seal(capture()); }
};

/// A verifier's outcome on one set of descriptor pairs.
struct LoopDetector::PairFit {
  VerificationResult v;
  std::vector<std::pair<int, int>> used;  ///< the pairs with a 3D point on both sides
  double keypoint_overlap = 0.0;
};

LoopDetector::LoopDetector(LoopDetectorConfig config, DetectorLog log, DetectorLog warn)
    : config_(std::move(config)), log_(std::move(log)), warn_(std::move(warn)) {
  throwIfProblems(config_.validate(), "loop detector");
  extractor_ = createFeatureExtractor(config_.features);
  // Validated here so that a bad projection fails at start-up, not on the first scan.
  builder_ = std::make_unique<PanoramaBuilder>(config_.projection);
  const DescriptorFormat format = extractor_->descriptorFormat();
  index_ = std::make_unique<Index>();
  if (config_.index == IndexType::kHbst) {
    if (format.kind != DescriptorKind::kBinary) {
      throw std::invalid_argument("index hbst needs binary descriptors; " + extractorName() +
                                  " gives " + format.toString());
    }
    index_->hbst =
        std::make_unique<HbstIndex>(static_cast<std::size_t>(format.size) * 8, config_.hbst);
  } else {
    vocabulary_ =
        std::make_shared<const BowVocabulary>(BowVocabulary::load(config_.vocabulary_path));
    if (vocabulary_->format() != format) {
      throw std::invalid_argument("vocabulary '" + config_.vocabulary_path + "' was trained on " +
                                  vocabulary_->format().toString() + " descriptors, but " +
                                  extractorName() + " gives " + format.toString());
    }
    index_->bow = std::make_unique<BowDatabase>(vocabulary_);
  }
  if (config_.bev.enabled) {
    bev_extractor_ = std::make_unique<BevExtractor>(config_.bev);
    index_->bev = std::make_unique<HbstIndex>(256, config_.hbst);
  }
  verifier_ = std::make_unique<GeometricVerifier>(config_.verifier);
  if (!config_.database_dir.empty()) openDatabase();
}

LoopDetector::~LoopDetector() {
  try {
    waitForSnapshot();
    if (!held_.empty() && !persistHeld()) {
      warn("shutting down with " + std::to_string(held_.size()) + " keyframes (" + heldRange() +
           ") not written: " + last_persist_error_ + "; the database holds the " +
           std::to_string(held_.front().id) +
           " keyframes written before them, its index snapshot covers " +
           std::to_string(snapshot_keyframes_));
      return;
    }
    saveSnapshot();
  } catch (const std::exception& e) {
    warn(std::string("could not write the index snapshot on shutdown: ") + e.what());
  }
  if (dropped_keyframes_ > 0) {
    warn(std::to_string(dropped_keyframes_) +
         " scans were queried but not kept as keyframes: the memory fallback was full "
         "(memory_fallback_keyframes " +
         std::to_string(config_.memory_fallback_keyframes) + ")");
  }
}

std::string LoopDetector::extractorName() const { return extractor_->name(); }

BevFeatures LoopDetector::extractBev(const Panorama& panorama) const {
  return bev_extractor_ ? bev_extractor_->extract(panorama) : BevFeatures();
}

StoreShape LoopDetector::shape() const {
  StoreShape s;
  s["extractor"] = toString(config_.features.type);
  s["descriptor"] = extractor_->descriptorFormat().toString();
  s["index"] = toString(config_.index);
  if (config_.index == IndexType::kHbst) {
    const HbstConfig& h = config_.hbst;
    s["hbst"] = "max_leaf_size " + std::to_string(h.max_leaf_size) + ", max_imbalance " +
                formatDouble(h.max_imbalance) + ", match_distance " +
                std::to_string(h.match_distance) + ", split_retry_growth " +
                formatDouble(h.split_retry_growth);
  } else {
    std::ostringstream crc;
    crc << std::hex << vocabulary_->checksum();
    s["vocabulary"] =
        "crc32 " + crc.str() + ", " + std::to_string(vocabulary_->wordCount()) + " words";
  }
  if (config_.bev.enabled) s["bev"] = config_.bev.toString();
  s["panorama"] = std::to_string(config_.projection.height) + " x " +
                  std::to_string(config_.projection.width) + " (" +
                  toString(config_.projection.mode) + ")";
  return s;
}

void LoopDetector::log(const std::string& line) const {
  if (log_) log_(line);
}

void LoopDetector::warn(const std::string& line) const {
  if (warn_) {
    warn_(line);
  } else {
    log(line);
  }
}

/// The index snapshot as read from its file, before it is compared with the keyframes.
struct LoopDetector::LoadedIndex {
  bool exists = false;
  bool fingerprint_matches = false;
  uint64_t covered = 0;
  std::string error;          ///< reading or decoding failed: "corrupted (error)"
  bool other_config = false;  ///< decoded, but made with another HBST configuration
  std::optional<HbstIndex> hbst, bev;
  std::optional<BowDatabase> bow;
};

void LoopDetector::openDatabase() {
  const KeyframeStore::Mode mode =
      config_.read_only ? KeyframeStore::Mode::kReadOnly : KeyframeStore::Mode::kReadWrite;
  store_ = std::make_unique<KeyframeStore>(config_.database_dir, shape(), mode);
  // The store compares the keys this configuration has; one that has no bird's-eye view must
  // not take a database whose keyframes need one (nor add keyframes without it).
  const auto bev = store_->shape().find("bev");
  if (!config_.bev.enabled && bev != store_->shape().end()) {
    const std::string was = bev->second;
    store_.reset();
    throw ShapeMismatch("database '" + config_.database_dir + "' was built with bev = " + was +
                        ", but this configuration has the bird's-eye view off (bev.enabled)");
  }
  if (!config_.read_only) {
    // This process holds the writer's lock: a temporary snapshot file is one a killed writer
    // did not finish (the snapshot itself is the previous one, written atomically).
    std::size_t count = 0;
    const uint64_t bytes =
        removeUnfinishedWrites(config_.database_dir + "/" + kSnapshotFile, &count);
    if (count > 0) {
      log("removed " + std::to_string(count) + " unfinished index snapshot file(s) (" +
          std::to_string(bytes) + " bytes) that an interrupted writer left");
    }
  }
  // The index snapshot is read and decoded on a second thread meanwhile (it needs no keyframe);
  // where no thread can be started, here after the keyframes (deferred).
  std::future<LoadedIndex> index_file =
      std::async(std::launch::async | std::launch::deferred, [this] { return readIndexFile(); });
  keyframes_.reserve(store_->size());
  store_->forEach(0, [&](Keyframe& k) {
    if (k.id != keyframes_.size()) {
      throw StoreError("database '" + config_.database_dir +
                       "': keyframe ids are not contiguous (" + std::to_string(k.id) + " after " +
                       std::to_string(keyframes_.size()) + ")");
    }
    keyframes_.push_back(toStoredKeyframe(k.id, k.session, k.stamp, k.pose, std::move(k.features)));
    keyframes_.back().cloud = std::move(k.cloud);
    keyframes_.back().frame_id = std::move(k.frame_id);
    if (config_.bev.enabled) {
      if (!k.bev) {
        throw StoreError("database '" + config_.database_dir + "': keyframe " +
                         std::to_string(k.id) + " has no bird's-eye features");
      }
      keyframes_.back().bev = std::move(*k.bev);
    }
  });
  loadIndex(index_file.get());
  if (config_.read_only) {
    session_ = 0;
  } else {
    try {
      session_ = store_->startSession();
    } catch (const StoreError& e) {
      // A robot restarted on a full disk still closes loops: the session is recorded with its
      // first keyframe that can be written (KeyframeStore::add starts it then, with this id).
      const std::vector<SessionSummary> sessions = store_->sessions();
      session_ = sessions.empty() ? 1 : sessions.back().id + 1;
      warn("database '" + config_.database_dir + "' cannot record session " +
           std::to_string(session_) + " (" + e.what() +
           "): keyframes are held in memory until it takes writes");
    }
  }
  session_start_ = keyframes_.size();
}

LoopDetector::LoadedIndex LoopDetector::readIndexFile() const {
  // Reads only the file and the configuration (no keyframe, no member that changes): it runs
  // on its own thread while openDatabase() reads the keyframes.
  const std::string path = config_.database_dir + "/" + kSnapshotFile;
  LoadedIndex loaded;
  loaded.exists = pathExists(path);
  if (!loaded.exists) return loaded;
  try {
    const IndexSnapshot snapshot = readIndexSnapshot(path);
    loaded.covered = snapshot.covered;
    loaded.fingerprint_matches = snapshot.fingerprint == shapeFingerprint(shape());
    if (!loaded.fingerprint_matches) return loaded;
    const std::string what = "index snapshot '" + path + "'";
    // Decoded where they are in the snapshot's bytes (no copies).
    const uint8_t* main = snapshot.index.data();
    std::size_t main_size = snapshot.index.size();
    if (index_->bev) {
      // The main index's bytes after their length, then the bird's-eye index's.
      BinaryReader in(snapshot.index, what);
      const auto length = in.get<uint64_t>();
      if (length > in.remaining()) in.fail("main index length does not fit");
      main_size = static_cast<std::size_t>(length);
      main = in.take(main_size);
      const std::size_t rest = in.remaining();
      HbstIndex bev_index = HbstIndex::deserialise(in.take(rest), rest, what + " (bird's-eye)");
      if (bev_index.config() != config_.hbst || bev_index.descriptorBits() != 256) {
        throw std::invalid_argument("another bird's-eye HBST configuration");
      }
      loaded.bev = std::move(bev_index);
    }
    if (index_->hbst) {
      HbstIndex hbst = HbstIndex::deserialise(main, main_size, what);
      loaded.other_config =
          hbst.config() != config_.hbst || hbst.descriptorBits() != index_->hbst->descriptorBits();
      if (!loaded.other_config) loaded.hbst = std::move(hbst);
    } else {
      loaded.bow = BowDatabase::fromBytes(main, main_size, what, vocabulary_);
    }
  } catch (const std::exception& e) {
    loaded.error = std::string("corrupted (") + e.what() + ")";
  }
  return loaded;
}

void LoopDetector::loadIndex(LoadedIndex loaded) {
  const std::string path = config_.database_dir + "/" + kSnapshotFile;
  uint64_t covered = loaded.covered;
  std::string rebuild_reason;
  if (!loaded.exists) {
    rebuild_reason = "missing";
  } else if (!loaded.error.empty() && !loaded.fingerprint_matches) {
    rebuild_reason = loaded.error;  // the file itself did not read
  } else if (!loaded.fingerprint_matches) {
    rebuild_reason = "stale (made with another configuration)";
  } else if (covered > keyframes_.size()) {
    rebuild_reason = "stale (covers " + std::to_string(covered) + " keyframes, the database has " +
                     std::to_string(keyframes_.size()) + ")";
  } else if (!loaded.error.empty()) {
    rebuild_reason = loaded.error;
  } else if (loaded.other_config) {
    rebuild_reason = "stale (another HBST configuration)";
  } else if (loaded.bow && loaded.bow->size() != covered) {
    rebuild_reason = "corrupted (holds " + std::to_string(loaded.bow->size()) + " images for " +
                     std::to_string(covered) + " keyframes)";
  } else {
    if (loaded.hbst) *index_->hbst = std::move(*loaded.hbst);
    if (loaded.bow) *index_->bow = std::move(*loaded.bow);
    if (loaded.bev) *index_->bev = std::move(*loaded.bev);
  }
  if (!rebuild_reason.empty()) {
    if (index_->hbst) index_->hbst->clear();
    if (index_->bow) index_->bow->clear();
    if (index_->bev) index_->bev->clear();
    covered = 0;
    if (!keyframes_.empty() || rebuild_reason != "missing") {
      log("index snapshot '" + path + "' " + rebuild_reason + ": rebuilding the index from " +
          std::to_string(keyframes_.size()) + " keyframes");
    }
  }
  index_->images = static_cast<std::size_t>(covered);
  for (std::size_t i = index_->images; i < keyframes_.size(); ++i) addToIndex(keyframes_[i]);
  if (rebuild_reason.empty() && covered < keyframes_.size()) {
    log("index snapshot covers " + std::to_string(covered) + " keyframes: replayed the " +
        std::to_string(keyframes_.size() - covered) + " stored after it");
  }
  snapshot_keyframes_ = rebuild_reason.empty() ? covered : 0;
  if (!rebuild_reason.empty() && !config_.read_only && !keyframes_.empty()) {
    try {
      saveSnapshot();
    } catch (const std::exception& e) {  // StoreError, or IoError from writing the file
      // A full disk must not stop the detector from starting: the index is in memory, and the
      // next snapshot (or the next start) writes it.
      warn(std::string("could not write the rebuilt index snapshot: ") + e.what());
    }
  }
  next_snapshot_at_ = keyframes_.size() + static_cast<uint64_t>(config_.snapshot_interval);
}

void LoopDetector::addToIndex(const StoredKeyframe& keyframe) {
  // The bird's-eye index first: its descriptors were made here and checked by HbstIndex; were
  // the main index to throw after it, the extra image has the id of the next keyframe, and
  // queries see only ids below index_->images.
  if (index_->bev && !keyframe.bev.empty()) index_->bev->add(keyframe.id, keyframe.bev.descriptors);
  if (index_->hbst) {
    index_->hbst->add(keyframe.id, keyframe.descriptors);
  } else {
    ImageId id = 0;
    if (index_->query_bow_id == keyframe.id) {
      index_->query_bow_id.reset();  // a retry after a failure transforms again
      id = index_->bow->add(index_->query_bow);
    } else {
      id = index_->bow->add(keyframe.descriptors);
    }
    if (id != keyframe.id) {
      throw std::logic_error("BoW image id " + std::to_string(id) + " for keyframe " +
                             std::to_string(keyframe.id));
    }
  }
  ++index_->images;
}

std::vector<uint8_t> LoopDetector::snapshotPayload() const {
  return encodeIndexSnapshot(shapeFingerprint(shape()), keyframes_.size(), index_->serialise());
}

void LoopDetector::waitForSnapshot() {
  if (!snapshot_job_.valid()) return;
  try {
    snapshot_job_.get();
    snapshot_keyframes_ = snapshot_job_keyframes_;
    snapshot_backoff_ = 1;
  } catch (const std::exception& e) {
    // The file on disk is the previous one (written atomically). The next periodic attempt
    // waits 2, 4, ... up to 32 snapshot intervals, so a full disk does not make every scan
    // serialise the index again.
    snapshot_backoff_ = std::min(2 * snapshot_backoff_, 32);
    next_snapshot_at_ = keyframes_.size() + static_cast<uint64_t>(snapshot_backoff_) *
                                                static_cast<uint64_t>(config_.snapshot_interval);
    warn(std::string("could not write the index snapshot: ") + e.what() + "; next attempt after " +
         std::to_string(next_snapshot_at_) + " keyframes");
  }
}

void LoopDetector::pollSnapshot() {
  if (snapshot_job_.valid() &&
      snapshot_job_.wait_for(std::chrono::seconds(0)) == std::future_status::ready) {
    waitForSnapshot();
  }
}

void LoopDetector::saveSnapshot() {
  if (!store_ || config_.read_only) return;
  waitForSnapshot();
  if (!held_.empty() && !persistHeld()) {
    throw StoreError(std::to_string(held_.size()) + " keyframes (" + heldRange() +
                     ") are held in memory because the database does not take writes (" +
                     last_persist_error_ + "); the index snapshot is not written");
  }
  if (snapshot_keyframes_ == keyframes_.size() &&
      pathExists(config_.database_dir + "/" + kSnapshotFile)) {
    return;
  }
  saveIndexSnapshot(config_.database_dir + "/" + kSnapshotFile, snapshotPayload());
  snapshot_keyframes_ = keyframes_.size();
  next_snapshot_at_ = keyframes_.size() + static_cast<uint64_t>(config_.snapshot_interval);
}

void LoopDetector::startBackgroundSnapshot() {
  waitForSnapshot();
  // The previous job may only now have failed: its backoff moved the next attempt on.
  if (keyframes_.size() < next_snapshot_at_) return;
  // The tree is copied here, once (about 100 ms at 36k keyframes); its envelope, the
  // snapshot's, the checksums, the write and fsync (seconds for a large tree) run on another
  // thread, so process() does not stall on the disk.
  auto capture = std::make_shared<Index::Capture>(index_->capture());
  const std::string path = config_.database_dir + "/" + kSnapshotFile;
  const std::string fingerprint = shapeFingerprint(shape());
  const uint64_t covered = keyframes_.size();
  snapshot_job_keyframes_ = keyframes_.size();
  next_snapshot_at_ = keyframes_.size() + static_cast<uint64_t>(config_.snapshot_interval);
  snapshot_job_ = std::async(std::launch::async, [capture, path, fingerprint, covered]() {
    saveIndexSnapshot(path, encodeIndexSnapshot(fingerprint, covered, Index::seal(*capture)));
  });
}

std::string LoopDetector::heldRange() const {
  if (held_.empty()) return "none";
  return "ids " + std::to_string(held_.front().id) + ".." + std::to_string(held_.back().id);
}

void LoopDetector::onPersistFailure(const StoreError& e, double stamp) {
  ++persist_failures_;
  last_persist_error_ = e.what();
  failed_at_ = stamp;
  const double max_interval = config_.database_retry_max_interval;
  const bool first = retry_interval_ == 0.0;
  const double previous = retry_interval_;
  retry_interval_ = first ? 1.0 : std::min(2.0 * retry_interval_, max_interval);
  retry_at_ = stamp + retry_interval_;
  // One line when the database first fails, then one per attempt while the interval grows
  // and one per attempt at the longest interval: at most one a minute by default.
  if (first || retry_interval_ > previous || retry_interval_ >= max_interval) {
    std::ostringstream line;
    line << e.what() << ". "
         << std::min(held_.size() + (first ? std::size_t{1} : std::size_t{0}),
                     static_cast<std::size_t>(config_.memory_fallback_keyframes))
         << " keyframes held in memory (at most " << config_.memory_fallback_keyframes
         << "), loop closure goes on; " << persist_failures_
         << " failed writes so far, next attempt in " << retry_interval_ << " s";
    warn(line.str());
  }
}

bool LoopDetector::persist(Keyframe& keyframe, double stamp, const StoredKeyframe* index) {
  const uint64_t expected = keyframe.id;
  const auto checkId = [&](uint64_t id) {
    if (id != expected) {
      store_->rollback();
      throw std::logic_error("database '" + config_.database_dir + "' gave id " +
                             std::to_string(id) + " to keyframe " + std::to_string(expected));
    }
  };
  if (index == nullptr) {
    uint64_t id = 0;
    try {
      id = store_->add(keyframe);
    } catch (const StoreError& e) {
      onPersistFailure(e, stamp);
      return false;
    }
    checkId(id);
    return true;
  }
  // One transaction over the store's insert and the index update: an exception from either
  // leaves both as they were. The index is updated even when the store fails (the keyframe is
  // then held); a commit that fails after the index update holds it as well.
  bool staged = false;
  try {
    store_->begin();
    checkId(store_->add(keyframe));
    staged = true;
  } catch (const StoreError& e) {
    store_->rollback();
    onPersistFailure(e, stamp);
  } catch (...) {
    store_->rollback();
    throw;
  }
  try {
    if (index_fault_) index_fault_(expected);
    addToIndex(*index);
  } catch (...) {
    store_->rollback();
    throw;
  }
  if (!staged) return false;
  try {
    store_->commit();
  } catch (const StoreError& e) {
    onPersistFailure(e, stamp);
    return false;
  }
  return true;
}

bool LoopDetector::persistHeld() { return persistHeld(failed_at_); }

bool LoopDetector::persistHeld(double stamp) {
  if (!store_ || config_.read_only) return true;
  const std::size_t before = held_.size();
  const uint64_t first = before > 0 ? held_.front().id : 0;
  while (!held_.empty()) {
    if (!persist(held_.front(), stamp)) return false;
    held_.pop_front();
  }
  if (before > 0) {
    log("database '" + config_.database_dir + "' takes writes again: wrote the " +
        std::to_string(before) + " keyframes held in memory (ids " + std::to_string(first) + ".." +
        std::to_string(first + before - 1) + ")");
  }
  retry_interval_ = 0.0;
  fallback_full_logged_ = false;
  return true;
}

void LoopDetector::hold(Keyframe keyframe) {
  // The held copy owns its descriptors: the caller gets result.features and may change them.
  keyframe.features.descriptors = keyframe.features.descriptors.clone();
  held_.push_back(std::move(keyframe));
}

void LoopDetector::holdOrDrop(Keyframe keyframe, StoredKeyframe& stored, DetectionResult& result) {
  const double keyframe_stamp = keyframe.stamp;
  if (held_.size() >= static_cast<std::size_t>(config_.memory_fallback_keyframes)) {
    ++dropped_keyframes_;
    if (!fallback_full_logged_) {
      fallback_full_logged_ = true;
      warn("memory fallback full: " + std::to_string(held_.size()) +
           " keyframes held (memory_fallback_keyframes); later scans are queried but not kept "
           "until database '" +
           config_.database_dir + "' takes writes again");
    }
    return;
  }
  addToIndex(stored);
  hold(std::move(keyframe));
  keep(std::move(stored), keyframe_stamp);
  result.inserted = true;
}

uint32_t LoopDetector::startSession() {
  if (config_.read_only) return session_;
  if (!held_.empty() && !persistHeld()) {
    throw StoreError("cannot start a session: " + std::to_string(held_.size()) +
                     " keyframes of session " + std::to_string(session_) +
                     " are held in memory because the database does not take writes (" +
                     last_persist_error_ + ")");
  }
  session_ = store_ ? store_->startSession() : session_ + 1;
  session_start_ = keyframes_.size();
  recent_.clear();
  session_scans_ = 0;
  travelled_ = 0.0;
  last_position_.reset();
  return session_;
}

DetectorStatus LoopDetector::status() const {
  DetectorStatus s;
  s.keyframes = keyframes_.size();
  s.session = session_;
  s.index_entries = index_->entries();
  s.snapshot_keyframes = snapshot_keyframes_;
  s.unpersisted_keyframes = held_.size();
  s.dropped_keyframes = dropped_keyframes_;
  s.persist_failures = persist_failures_;
  s.last_persist_error = last_persist_error_;
  s.scans = scans_;
  s.non_keyframes = non_keyframes_;
  s.keyframes_promoted = promoted_;
  s.closures_handed_on = handed_on_;
  s.closures_retargeted = retargeted_;
  s.closures_suppressed = suppressed_;
  return s;
}

bool LoopDetector::isKeyframe(double stamp, const std::optional<Eigen::Isometry3d>& pose) const {
  const KeyframeConfig& policy = config_.keyframe;
  if (policy.everyScan() || keyframes_.size() <= session_start_) return true;
  const StoredKeyframe& last = keyframes_.back();
  if (stamp < last.stamp) return true;  // a bag played again, a clock reset
  if (pose) {
    if (!last.pose) return true;
    if (policy.min_distance <= 0.0 && policy.min_rotation_deg <= 0.0) return true;
    const Eigen::Isometry3d motion = last.pose->inverse() * *pose;
    const double distance = motion.translation().norm();
    const double rotation_deg =
        Eigen::AngleAxisd(motion.linear()).angle() * 180.0 / 3.14159265358979323846;
    return (policy.min_distance > 0.0 && distance >= policy.min_distance) ||
           (policy.min_rotation_deg > 0.0 && rotation_deg >= policy.min_rotation_deg);
  }
  return policy.max_interval <= 0.0 || stamp - last.stamp >= policy.max_interval;
}

uint64_t LoopDetector::candidateEnd(double stamp) const {
  // Candidates: every earlier session, and the current one up to the exclusion window: its
  // keyframes at most exclusion_window scans, exclusion_seconds or exclusion_distance metres
  // back are left out (a suffix of the session's keyframes, as all three grow with the id).
  const uint64_t window = static_cast<uint64_t>(config_.exclusion_window);
  uint64_t end = keyframes_.size();
  while (end > session_start_) {
    const Recent& k = recent_[end - 1 - session_start_];
    // This scan is number session_scans_ - 1 of the session.
    const bool excluded =
        k.scan + window + 1 >= session_scans_ ||
        (config_.exclusion_seconds > 0.0 && stamp - k.stamp < config_.exclusion_seconds) ||
        (config_.exclusion_distance > 0.0 && travelled_ - k.travelled < config_.exclusion_distance);
    if (!excluded) break;
    --end;
  }
  return std::min<uint64_t>(index_->images, end);
}

RuntimeThresholds LoopDetector::thresholds() const {
  RuntimeThresholds t;
  t.min_score = config_.min_score;
  t.top_k = config_.top_k;
  t.min_inliers = config_.verifier.min_inliers;
  t.bev_min_accept_inliers = config_.bev.min_accept_inliers;
  t.max_closures_per_scan = config_.max_closures_per_scan;
  return t;
}

void LoopDetector::setThresholds(const RuntimeThresholds& t) {
  LoopDetectorConfig changed = config_;
  changed.min_score = t.min_score;
  changed.top_k = t.top_k;
  changed.verifier.min_inliers = t.min_inliers;
  changed.bev.min_accept_inliers = t.bev_min_accept_inliers;
  changed.max_closures_per_scan = t.max_closures_per_scan;
  throwIfProblems(changed.validate(), "loop detector thresholds");
  if (changed.verifier.min_inliers != config_.verifier.min_inliers) {
    verifier_ = std::make_unique<GeometricVerifier>(changed.verifier);
  }
  // Field by field: the background snapshot reads other fields of config_ meanwhile.
  config_.min_score = t.min_score;
  config_.top_k = t.top_k;
  config_.verifier.min_inliers = t.min_inliers;
  config_.bev.min_accept_inliers = t.bev_min_accept_inliers;
  config_.max_closures_per_scan = t.max_closures_per_scan;
}

bool LoopDetector::handOn(std::vector<LoopClosure>& closures,
                          const std::optional<Eigen::Isometry3d>& pose,
                          std::size_t& suppressed) const {
  if (!pose || keyframes_.size() <= session_start_) return false;
  const StoredKeyframe& anchor = keyframes_.back();
  if (!anchor.pose) return false;
  // A closure to the last keyframe itself says what the odometry says already (a robot that
  // stands still): it is left out.
  const auto to_anchor =
      std::remove_if(closures.begin(), closures.end(),
                     [&](const LoopClosure& c) { return c.match_id == anchor.id; });
  suppressed += static_cast<std::size_t>(closures.end() - to_anchor);
  closures.erase(to_anchor, closures.end());
  // p_match = T_mq p_query and p_query = T_qa p_anchor, so T_ma = T_mq T_qa. A perturbation on
  // the left of T_mq, (Exp(dθ) R, t + dt), gives T_ma's translation t_ma + dt + dθ x v with
  // v = R t_qa: its covariance is J Σ Jᵀ with J = [I, -[v]x; 0, I].
  const Eigen::Isometry3d query_T_anchor = pose->inverse() * *anchor.pose;
  for (LoopClosure& c : closures) {
    c.query_id = anchor.id;
    c.query_session = anchor.session;
    c.query_stamp = anchor.stamp;
    c.query_pose = anchor.pose;
    c.handed_on = true;
    if (!c.verified) continue;  // the transform is unknown either way
    const Eigen::Vector3d v = c.transform.linear() * query_T_anchor.translation();
    Eigen::Matrix<double, 6, 6> j = Eigen::Matrix<double, 6, 6>::Identity();
    j.block<3, 3>(0, 3) << 0.0, v.z(), -v.y(), -v.z(), 0.0, v.x(), v.y(), -v.x(), 0.0;
    c.covariance = j * c.covariance * j.transpose();
    c.transform = c.transform * query_T_anchor;
  }
  return true;
}

bool LoopDetector::retarget(LoopClosure& c, uint64_t end) const {
  const double radius = config_.retarget_radius;
  if (radius <= 0.0 || !c.verified) return false;
  const StoredKeyframe& match = keyframes_.at(c.match_id);
  if (!match.pose) return false;
  // The scan's distance to neighbour n is |T_nm T_mq|'s translation, T_nm by the poses. The
  // neighbours are the contiguous run of the match's session around it within the radius (a
  // later pass of the same street is another place) and below the exclusion window, at most
  // kMaxRetargetSteps each way (a robot that stood still keeps every keyframe in the radius).
  constexpr uint64_t kMaxRetargetSteps = 1000;
  double nearest = c.transform.translation().norm();
  const StoredKeyframe* best = nullptr;
  Eigen::Isometry3d best_T_match = Eigen::Isometry3d::Identity();
  const auto consider = [&](uint64_t id) {
    const StoredKeyframe& n = keyframes_[id];
    if (n.session != match.session || !n.pose ||
        (n.pose->translation() - match.pose->translation()).norm() > radius) {
      return false;
    }
    const Eigen::Isometry3d n_T_match = n.pose->inverse() * *match.pose;
    const double d = (n_T_match * c.transform).translation().norm();
    if (d < nearest) {
      nearest = d;
      best = &n;
      best_T_match = n_T_match;
    }
    return true;
  };
  for (uint64_t id = match.id; id > 0 && match.id - id < kMaxRetargetSteps && consider(id - 1);
       --id) {
  }
  for (uint64_t id = match.id + 1; id < end && id - match.id <= kMaxRetargetSteps && consider(id);
       ++id) {
  }
  if (best == nullptr) return false;
  // p_n = T_nm p_m, so T_nq = T_nm T_mq. A perturbation on the left of T_mq, (Exp(dθ) R,
  // t + dt), becomes (Exp(R_nm dθ) R_nq, t_nq + R_nm dt): J = diag(R_nm, R_nm).
  Eigen::Matrix<double, 6, 6> j = Eigen::Matrix<double, 6, 6>::Zero();
  j.block<3, 3>(0, 0) = best_T_match.linear();
  j.block<3, 3>(3, 3) = best_T_match.linear();
  c.covariance = j * c.covariance * j.transpose();
  c.transform = best_T_match * c.transform;
  c.match_id = best->id;
  c.match_stamp = best->stamp;
  c.match_frame_id = best->frame_id;
  c.match_pose = best->pose;
  c.retargeted = true;
  return true;
}

void LoopDetector::keep(StoredKeyframe stored, double stamp) {
  keyframes_.push_back(std::move(stored));
  recent_.push_back({session_scans_ - 1, stamp, travelled_, 0});
}

std::vector<LoopCandidate> LoopDetector::retrieve(const Features& features, const BevFeatures& bev,
                                                  uint64_t end, uint64_t keyframe_id) {
  std::vector<LoopCandidate> candidates;
  if (end == 0) return candidates;
  const auto k = static_cast<std::size_t>(config_.top_k);
  if (features.descriptors.rows == 0) {
  } else if (index_->hbst) {
    index_->hbst->match(features.descriptors, end, index_->hbst_result);
    for (const HbstImageScore& s : index_->hbst_result.images) {
      if (candidates.size() == k) break;
      if (s.score < config_.min_score) break;  // best first
      LoopCandidate c;
      c.match_id = s.image_id;
      c.score = s.score;
      candidates.push_back(c);
    }
  } else {
    BowQueryOptions options;
    options.max_results = k;
    options.min_score = config_.min_score;
    options.max_image_id = static_cast<int64_t>(end) - 1;
    if (config_.bow_normalise && index_->bow->size() > 0) {
      options.normalise_by_previous = true;
      options.previous_image_id = static_cast<int64_t>(index_->bow->size()) - 1;
    }
    index_->query_bow = vocabulary_->transform(features.descriptors);
    index_->query_bow_id = keyframe_id;
    for (const BowQueryResult& r : index_->bow->query(index_->query_bow, options)) {
      LoopCandidate c;
      c.match_id = r.image;
      c.score = r.score;
      candidates.push_back(c);
    }
  }
  if (index_->bev && !bev.empty()) {
    // The bird's-eye index's best that the panorama's did not retrieve, after them.
    index_->bev->match(bev.descriptors, end, index_->bev_result);
    int added = 0;
    for (const HbstImageScore& s : index_->bev_result.images) {
      if (added == config_.bev.top_k || s.score < config_.min_score) break;
      const bool known =
          std::any_of(candidates.begin(), candidates.end(),
                      [&](const LoopCandidate& c) { return c.match_id == s.image_id; });
      if (known) continue;
      LoopCandidate c;
      c.match_id = s.image_id;
      c.score = s.score;
      c.from_bev = true;
      candidates.push_back(c);
      ++added;
    }
  }
  return candidates;
}

LoopDetector::PairFit LoopDetector::verifyPairs(
    const Features& features, const StoredKeyframe& match,
    const std::vector<std::pair<int, int>>& pairs) const {
  PairFit fit;
  std::vector<Eigen::Vector3d> q;
  std::vector<Eigen::Vector3d> m;
  q.reserve(pairs.size());
  m.reserve(pairs.size());
  fit.used.reserve(pairs.size());
  for (const auto& p : pairs) {
    const Keypoint& kq = features.keypoints[static_cast<std::size_t>(p.first)];
    const cv::Point3f& pm = match.points[static_cast<std::size_t>(p.second)];
    if (!kq.has_point || !std::isfinite(pm.x)) continue;
    q.emplace_back(kq.point.x, kq.point.y, kq.point.z);
    m.emplace_back(pm.x, pm.y, pm.z);
    fit.used.push_back(p);
  }
  VerificationResult& v = fit.v;
  v = verifier_->verify(q, m);
  if (v.accepted) {
    fit.keypoint_overlap =
        sceneOverlap(features, match, v.transform, config_.verifier.overlap_distance);
    v.reason = overlapProblem(fit.keypoint_overlap, config_.verifier);
    v.accepted = v.reason.empty();
  }
  return fit;
}

LoopDetector::PairFit LoopDetector::planarClosure(const Features& features,
                                                  const StoredKeyframe& match,
                                                  const std::vector<cv::Point2f>& query_points,
                                                  const std::vector<cv::Point2f>& match_points,
                                                  const PlanarFit& planar,
                                                  const Eigen::Isometry3d& pose) const {
  PairFit fit;
  VerificationResult& v = fit.v;
  v.correspondences = static_cast<int>(query_points.size());
  v.inliers = planar.inliers;
  v.inlier_ratio = query_points.empty() ? 0.0
                                        : static_cast<double>(planar.inliers) /
                                              static_cast<double>(query_points.size());
  v.transform = pose;
  // The shape of the inliers on the ground, the worse of the two sides.
  std::vector<Eigen::Vector3d> q3, m3;
  double ssr = 0.0;
  for (const int i : planar.inlier_indices) {
    const cv::Point2f& q = query_points[static_cast<std::size_t>(i)];
    const cv::Point2f& m = match_points[static_cast<std::size_t>(i)];
    q3.emplace_back(q.x, q.y, 0.0);
    m3.emplace_back(m.x, m.y, 0.0);
    const cv::Point2d d = planar.apply(cv::Point2d(q.x, q.y)) - cv::Point2d(m.x, m.y);
    ssr += d.dot(d);
  }
  std::vector<int> all(q3.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  const InlierGeometry gq = inlierGeometry(q3, all, config_.verifier.near_range);
  const InlierGeometry gm = inlierGeometry(m3, all, config_.verifier.near_range);
  v.geometry.near_fraction = std::max(gq.near_fraction, gm.near_fraction);
  v.geometry.azimuth_span_deg = std::min(gq.azimuth_span_deg, gm.azimuth_span_deg);
  v.geometry.line_spread = std::min(gq.line_spread, gm.line_spread);
  const double n = std::max(1, planar.inliers);
  v.rmse = std::sqrt(ssr / n);
  // Covariance: the planar fit's floors (growing with the distance apart) plus its own spread
  // on x, y and yaw; height, roll and pitch come from the ground planes.
  const VerifierConfig& vc = config_.verifier;
  const BevConfig& bc = config_.bev;
  const double apart = pose.translation().norm();
  const double t_floor = bc.planar_translation_sd + bc.planar_translation_sd_per_m * apart;
  const double r_floor =
      (bc.planar_rotation_sd + bc.planar_rotation_sd_per_m * apart) * M_PI / 180.0;
  const double spread = std::max(v.geometry.line_spread, 0.1);
  const double var_xy = t_floor * t_floor + v.rmse * v.rmse / n;
  const double var_yaw = r_floor * r_floor + v.rmse * v.rmse / (n * spread * spread);
  const double tilt = 0.3 * M_PI / 180.0;  // of a ground plane fitted over 3-25 m
  v.covariance = Eigen::Matrix<double, 6, 6>::Zero();
  v.covariance.diagonal() << var_xy, var_xy, t_floor * t_floor + 0.05 * 0.05,
      r_floor * r_floor + tilt * tilt, r_floor * r_floor + tilt * tilt, var_yaw;
  v.rotation_sd = std::sqrt(var_yaw) * 180.0 / M_PI;
  if (v.geometry.line_spread < config_.bev.min_spread) {
    std::ostringstream why;
    why.precision(3);
    why << "planar inliers on a line (spread " << v.geometry.line_spread << " m < "
        << config_.bev.min_spread << ")";
    v.reason = why.str();
    return fit;
  }
  fit.keypoint_overlap = sceneOverlap(features, match, pose, vc.overlap_distance);
  v.reason = overlapProblem(fit.keypoint_overlap, vc);
  v.accepted = v.reason.empty();
  return fit;
}

bool LoopDetector::verifyCandidate(const Features& features, const std::vector<cv::Point3f>& cloud,
                                   const DetectionResult& result, LoopCandidate& c,
                                   LoopClosure& lc) const {
  const StoredKeyframe& match = keyframes_.at(c.match_id);
  identify(lc, result, c, match);
  PairFit fit = verifyPairs(
      features, match, matchDescriptors(features.descriptors, match.descriptors, config_.matcher));
  c.matches = static_cast<int>(fit.used.size());
  if (fit.v.accepted) {
    // The panorama's own pairs need more of the scenes to agree (geometric_verifier.h); the
    // bird's-eye paths below may still verify the candidate.
    fit.v.reason = overlapProblem(fit.keypoint_overlap, config_.verifier.min_panorama_overlap,
                                  config_.verifier, "min_panorama_overlap");
    fit.v.accepted = fit.v.reason.empty();
  }
  if (!fit.v.accepted && bev_extractor_ && !result.bev.empty() && !match.bev.empty()) {
    // The bird's-eye path: a planar fit of the bird's-eye features, then the panorama's
    // keypoints paired near where that fit moves them, verified as before (every check).
    const BevFeatures& qb = result.bev;
    const BevFeatures& mb = match.bev;
    const auto bev_pairs = matchDescriptors(qb.descriptors, mb.descriptors, config_.matcher);
    std::vector<cv::Point2f> q2, m2;
    for (const auto& p : bev_pairs) {
      q2.push_back(qb.points[static_cast<std::size_t>(p.first)]);
      m2.push_back(mb.points[static_cast<std::size_t>(p.second)]);
    }
    const PlanarFit planar = ransacPlanar(q2, m2, config_.bev.inlier_distance,
                                          config_.verifier.max_iterations, config_.verifier.seed);
    lc.bev_inliers = planar.inliers;
    const Eigen::Isometry3d planar_pose = poseOfPlanarFit(planar, qb, mb);
    if (planar.inliers < config_.bev.min_inliers) {
      fit.v.reason += "; bird's-eye: " + std::to_string(planar.inliers) + " planar inliers of " +
                      std::to_string(bev_pairs.size()) + " pairs";
    } else {
      const Eigen::Isometry3d& prior = planar_pose;
      const float nan = std::numeric_limits<float>::quiet_NaN();
      std::vector<cv::Point3f> query_points;
      query_points.reserve(features.keypoints.size());
      for (const Keypoint& k : features.keypoints) {
        query_points.push_back(k.has_point ? k.point : cv::Point3f(nan, nan, nan));
      }
      PairFit guided = verifyPairs(
          features, match,
          guidedMatches(features.descriptors, query_points, match.descriptors, match.points, prior,
                        config_.bev.guided_radius, config_.matcher));
      if (guided.v.accepted) {
        // Once more around the verified pose, nearer (twice the inlier distance): the pairs
        // the planar seed missed at the far keypoints, and a fit on more of them.
        PairFit again =
            verifyPairs(features, match,
                        guidedMatches(features.descriptors, query_points, match.descriptors,
                                      match.points, guided.v.transform,
                                      2.0 * config_.verifier.inlier_distance, config_.matcher));
        if (again.v.accepted && again.v.inliers >= guided.v.inliers) guided = std::move(again);
        fit = std::move(guided);
        lc.bev_guided = true;
        c.matches = static_cast<int>(fit.used.size());
      } else {
        fit.v.reason += "; bird's-eye guided (" + std::to_string(planar.inliers) +
                        " planar inliers): " + guided.v.reason;
        if (config_.bev.min_accept_inliers > 0 &&
            planar.inliers >= config_.bev.min_accept_inliers) {
          PairFit alone = planarClosure(features, match, q2, m2, planar, planar_pose);
          if (alone.v.accepted) {
            fit = std::move(alone);
            lc.bev_planar = true;
            c.matches = static_cast<int>(q2.size());  // the bird's-eye pairs
          } else {
            fit.v.reason += "; planar fit alone: " + alone.v.reason;
          }
        }
      }
    }
  }
  VerificationResult& v = fit.v;
  const std::vector<std::pair<int, int>>& used = fit.used;
  lc.keypoint_overlap = fit.keypoint_overlap;
  c.inliers = v.inliers;
  c.accepted = v.accepted;
  c.reason = v.reason;
  lc.matches = c.matches;
  lc.inliers = v.inliers;
  lc.verified = true;
  lc.rmse = v.rmse;
  lc.rotation_sd = v.rotation_sd;
  lc.geometry = v.geometry;
  lc.transform = v.transform;
  lc.covariance = v.covariance;
  lc.inlier_pairs.reserve(v.inlier_indices.size());
  for (const int i : v.inlier_indices) lc.inlier_pairs.push_back(used[static_cast<std::size_t>(i)]);
  if (!v.accepted || !config_.icp.enabled) return v.accepted;
  if (cloud.empty() || match.cloud.empty())
    return true;  // no clouds (e.g. keyframes from
                  // before ICP was turned on)
  const IcpResult icp = refineWithGicp(cloud, match.cloud, v.transform, config_.icp);
  c.icp_fitness = icp.fitness;
  lc.icp_fitness = icp.fitness;
  if (icp.trusted) {
    lc.transform = icp.transform;
    lc.icp_refined = true;
    return true;
  }
  if (config_.icp.reject_on_failure) {
    c.accepted = false;
    c.reason = icp.reason;
    return false;
  }
  return true;
}

std::string LoopDetector::odometryProblem(const LoopClosure& closure,
                                          const std::optional<Eigen::Isometry3d>& pose) const {
  const OdometryCheckConfig& oc = config_.odometry_check;
  if (oc.max_drift <= 0.0 || !pose) return "";
  const StoredKeyframe& match = keyframes_.at(closure.match_id);
  // Poses compare within one session (its keyframes from session_start_ on).
  if (!match.pose || match.id < session_start_ || match.session != session_) return "";
  const double path = travelled_ - recent_.at(match.id - session_start_).travelled;
  const Eigen::Vector3d by_poses = (match.pose->inverse() * *pose).translation();
  const double error = (by_poses - closure.transform.translation()).norm();
  if (error <= oc.allowed(path)) return "";
  std::ostringstream why;
  why.precision(3);
  why << "the poses contradict the closure: " << error << " m from their relative pose after "
      << path << " m of travel > odometry_check " << oc.min_error << " m + " << oc.max_drift
      << " x the path";
  return why.str();
}

void LoopDetector::verifyCandidates(const Features& features, const std::vector<cv::Point3f>& cloud,
                                    const std::optional<Eigen::Isometry3d>& pose,
                                    DetectionResult& result, uint64_t end) {
  for (LoopCandidate& c : result.candidates) {
    c.closure_match_id = c.match_id;
    LoopClosure lc;
    if (!config_.verification) {
      c.accepted = result.loop_closures.empty();  // the best candidate only
      if (!c.accepted) {
        c.reason = "not the best candidate (verification off)";
        continue;
      }
      identify(lc, result, c, keyframes_.at(c.match_id));
      lc.covariance = Eigen::Matrix<double, 6, 6>::Identity() * kUnknownVariance;
      result.loop_closures.push_back(std::move(lc));
      continue;
    }
    if (verifyCandidate(features, cloud, result, c, lc)) {
      const std::string contradiction = odometryProblem(lc, pose);
      if (!contradiction.empty()) {
        c.accepted = false;
        c.reason = contradiction;
        continue;
      }
      retarget(lc, end);
      c.transform = lc.transform;
      c.closure_match_id = lc.match_id;
      const double apart = lc.transform.translation().norm();
      if (config_.max_closure_distance > 0.0 && apart > config_.max_closure_distance) {
        // Verified, but a backend's map is better without closures this long on the simulated
        // drives (doc/configuration.md#retargeting).
        std::ostringstream why;
        why.precision(3);
        why << "closure " << apart << " m from its keyframe > max_closure_distance "
            << config_.max_closure_distance << " m";
        c.accepted = false;
        c.reason = why.str();
        continue;
      }
      result.loop_closures.push_back(std::move(lc));
    }
  }
  if (config_.verification) {
    auto& closures = result.loop_closures;
    int most = 0;
    for (const LoopClosure& c : closures) most = std::max(most, c.inliers);
    const ClosureRanking ranking = config_.closureRanking(most);
    std::stable_sort(closures.begin(), closures.end(),
                     [&](const LoopClosure& a, const LoopClosure& b) {
                       return ranking.before(a.inliers, a.transform.translation().norm(), b.inliers,
                                             b.transform.translation().norm());
                     });
    // Non-maximum suppression: the first closure to each place.
    std::size_t kept = 0;
    for (std::size_t i = 0; i < closures.size(); ++i) {
      const bool seen = std::any_of(
          closures.begin(), closures.begin() + static_cast<std::ptrdiff_t>(kept),
          [&](const LoopClosure& k) { return samePlace(k.match_id, closures[i].match_id); });
      if (seen) {
        ++result.closures_suppressed;
      } else {
        if (kept != i) closures[kept] = std::move(closures[i]);
        ++kept;
      }
    }
    closures.resize(kept);
  }
  const auto max = static_cast<std::size_t>(config_.max_closures_per_scan);
  if (max > 0 && result.loop_closures.size() > max) {
    result.closures_suppressed += result.loop_closures.size() - max;
    result.loop_closures.resize(max);
  }
}

bool LoopDetector::samePlace(uint64_t a, uint64_t b) const {
  const StoredKeyframe& ka = keyframes_.at(a);
  const StoredKeyframe& kb = keyframes_.at(b);
  return config_.place.samePlace(ka.session, ka.id, ka.pose ? &*ka.pose : nullptr, kb.session,
                                 kb.id, kb.pose ? &*kb.pose : nullptr);
}

void LoopDetector::suppressTooSoon(std::vector<LoopClosure>& closures, double stamp,
                                   std::size_t& suppressed) {
  const double interval = config_.place.min_interval;
  if (interval <= 0.0) return;
  // Forgotten: closures older than the interval, and those stamped after this scan (a bag
  // played again, a clock reset).
  place_closures_.erase(std::remove_if(place_closures_.begin(), place_closures_.end(),
                                       [&](const std::pair<double, uint64_t>& p) {
                                         return p.first <= stamp - interval || p.first > stamp;
                                       }),
                        place_closures_.end());
  const auto too_soon = std::remove_if(closures.begin(), closures.end(), [&](const LoopClosure& c) {
    return std::any_of(
        place_closures_.begin(), place_closures_.end(),
        [&](const std::pair<double, uint64_t>& p) { return samePlace(p.second, c.match_id); });
  });
  suppressed += static_cast<std::size_t>(closures.end() - too_soon);
  closures.erase(too_soon, closures.end());
}

void LoopDetector::rememberPlaces(const std::vector<LoopClosure>& closures, double stamp) {
  if (config_.place.min_interval <= 0.0) return;
  for (const LoopClosure& c : closures) place_closures_.emplace_back(stamp, c.match_id);
}

DetectionResult LoopDetector::compare(const PointView& scan, double stamp, uint64_t match_id) {
  const auto t = Clock::now();
  Panorama panorama = builder_->build(scan);
  const double projection_ms = msSince(t);
  DetectionResult result = comparePanorama(std::move(panorama), stamp, match_id);
  result.timings.projection_ms = projection_ms;
  result.timings.total_ms += projection_ms;
  return result;
}

DetectionResult LoopDetector::comparePanorama(Panorama panorama, double stamp, uint64_t match_id) {
  if (match_id >= keyframes_.size()) {
    throw std::out_of_range("keyframe " + std::to_string(match_id) + " is not in the database (" +
                            std::to_string(keyframes_.size()) + " keyframes)");
  }
  DetectionResult result;
  result.panorama = std::move(panorama);
  auto t = Clock::now();
  result.features = extractor_->extract(result.panorama);
  result.bev = extractBev(result.panorama);
  result.timings.extraction_ms = msSince(t);
  result.keypoints = result.features.size();
  result.keyframe_id = keyframes_.size();
  result.session = session_;
  t = Clock::now();
  LoopCandidate c;
  c.match_id = match_id;
  c.closure_match_id = match_id;  // compare() does not retarget: the caller chose the keyframe
  if (index_->hbst) {
    index_->hbst->match(result.features.descriptors, match_id + 1, index_->hbst_result);
    for (const HbstImageScore& s : index_->hbst_result.images) {
      if (s.image_id == match_id) c.score = s.score;
    }
  } else if (result.features.descriptors.rows > 0) {
    c.score = index_->bow->score(vocabulary_->transform(result.features.descriptors),
                                 static_cast<ImageId>(match_id));
  }
  result.timings.query_ms = msSince(t);
  t = Clock::now();
  LoopClosure lc;
  const std::vector<cv::Point3f> cloud = config_.icp.enabled
                                             ? icpCloud(result.panorama, config_.icp.voxel_size)
                                             : std::vector<cv::Point3f>();
  const bool accepted = verifyCandidate(result.features, cloud, result, c, lc);
  lc.query_stamp = stamp;
  result.candidates.push_back(c);
  if (accepted) result.loop_closures.push_back(std::move(lc));
  result.timings.verification_ms = msSince(t);
  result.timings.total_ms = result.timings.projection_ms + result.timings.extraction_ms +
                            result.timings.query_ms + result.timings.verification_ms;
  return result;
}

DetectionResult LoopDetector::process(const PointView& scan, double stamp,
                                      const std::optional<Eigen::Isometry3d>& pose) {
  const auto start = Clock::now();
  Panorama pano;
  try {
    pano = builder_->build(scan);
  } catch (const std::invalid_argument& e) {
    throw ScanRejected(e.what());
  }
  const double projection_ms = msSince(start);
  DetectionResult result = processPanorama(std::move(pano), stamp, pose);
  result.timings.projection_ms = projection_ms;
  result.timings.total_ms += projection_ms;
  return result;
}

DetectionResult LoopDetector::processPanorama(Panorama panorama, double stamp,
                                              const std::optional<Eigen::Isometry3d>& pose) {
  const auto t = Clock::now();
  Features features = extractor_->extract(panorama);
  BevFeatures bev = extractBev(panorama);
  std::vector<cv::Point3f> cloud;
  if (config_.icp.enabled) cloud = icpCloud(panorama, config_.icp.voxel_size);
  const double extraction_ms = msSince(t);
  DetectionResult result =
      processWithCloud(std::move(features), std::move(bev), std::move(cloud), stamp, pose);
  result.panorama = std::move(panorama);
  result.timings.extraction_ms = extraction_ms;
  result.timings.total_ms += extraction_ms;
  return result;
}

DetectionResult LoopDetector::processFeatures(Features features, double stamp,
                                              const std::optional<Eigen::Isometry3d>& pose) {
  return processWithCloud(std::move(features), {}, {}, stamp, pose);
}

DetectionResult LoopDetector::processFeatures(Features features, BevFeatures bev, double stamp,
                                              const std::optional<Eigen::Isometry3d>& pose) {
  return processWithCloud(std::move(features), std::move(bev), {}, stamp, pose);
}

DetectionResult LoopDetector::processWithCloud(Features features, BevFeatures bev,
                                               std::vector<cv::Point3f> cloud, double stamp,
                                               const std::optional<Eigen::Isometry3d>& pose) {
  if (features.format != extractor_->descriptorFormat() && !features.empty()) {
    throw ScanRejected("processFeatures: " + features.format.toString() +
                       " descriptors, the detector's extractor gives " +
                       extractor_->descriptorFormat().toString());
  }
  if (static_cast<std::size_t>(features.descriptors.rows) != features.keypoints.size()) {
    throw ScanRejected("processFeatures: " + std::to_string(features.descriptors.rows) +
                       " descriptors for " + std::to_string(features.keypoints.size()) +
                       " keypoints");
  }
  if (static_cast<std::size_t>(bev.descriptors.rows) != bev.points.size() ||
      (!bev.empty() && (bev.descriptors.type() != CV_8UC1 || bev.descriptors.cols != 32))) {
    throw ScanRejected(
        "processFeatures: bird's-eye features need one 32-byte ORB descriptor per "
        "keypoint");
  }
  if (!bev.empty() && !bev_extractor_) {
    throw ScanRejected("processFeatures: bird's-eye features for a detector without bev.enabled");
  }
  DetectionResult result;
  result.features = std::move(features);
  result.bev = std::move(bev);
  result.keypoints = result.features.size();
  result.keyframe_id = keyframes_.size();
  result.session = session_;
  ++scans_;
  ++session_scans_;
  if (pose) {
    if (last_position_) travelled_ += (pose->translation() - *last_position_).norm();
    last_position_ = pose->translation();
  }
  result.keyframe = config_.read_only || isKeyframe(stamp, pose);
  if (!result.keyframe) ++non_keyframes_;
  result.queried = result.keyframe || config_.keyframe.query_all;

  auto t = Clock::now();
  const uint64_t end = candidateEnd(stamp);
  index_->query_bow_id.reset();
  if (result.queried) {
    result.candidates = retrieve(result.features, result.bev, end, result.keyframe_id);
  }
  result.timings.query_ms = msSince(t);

  t = Clock::now();
  verifyCandidates(result.features, cloud, pose, result, end);
  suppressTooSoon(result.loop_closures, stamp, result.closures_suppressed);
  for (LoopClosure& lc : result.loop_closures) {
    lc.query_stamp = stamp;
    lc.scan_stamp = stamp;
    lc.query_pose = pose;
  }
  if (!result.keyframe && !result.loop_closures.empty()) {
    // The closure belongs to a pose-graph node: the last keyframe's when the motion to it is
    // known, else this scan's, kept as a keyframe.
    if (handOn(result.loop_closures, pose, result.closures_suppressed)) {
      // At most keyframe.max_closures per keyframe: the scans between two keyframes would
      // otherwise hand on one measurement of one place several times.
      Recent& anchor = recent_.back();
      const auto limit = static_cast<std::size_t>(config_.keyframe.max_closures);
      if (limit > 0) {
        const std::size_t room = anchor.closures >= limit ? 0 : limit - anchor.closures;
        if (result.loop_closures.size() > room) {
          result.closures_suppressed += result.loop_closures.size() - room;
          result.loop_closures.resize(room);
        }
      }
      anchor.closures += result.loop_closures.size();
      handed_on_ += result.loop_closures.size();
    } else {
      result.promoted = true;
      ++promoted_;
    }
  }
  rememberPlaces(result.loop_closures, stamp);
  for (const LoopClosure& lc : result.loop_closures) retargeted_ += lc.retargeted ? 1 : 0;
  result.timings.verification_ms = msSince(t);

  t = Clock::now();
  if (!config_.read_only && (result.keyframe || result.promoted)) {
    StoredKeyframe stored =
        toStoredKeyframe(result.keyframe_id, session_, stamp, pose, result.features);
    stored.cloud = std::move(cloud);
    stored.frame_id = frame_id_;
    // A copy that owns its descriptors: the caller keeps result.bev and may change it.
    if (bev_extractor_) stored.bev = copyOf(result.bev);
    if (store_) {
      Keyframe k;
      k.id = result.keyframe_id;
      k.stamp = stamp;
      k.pose = pose;
      k.frame_id = frame_id_;
      k.features = result.features;
      k.cloud = stored.cloud;
      if (bev_extractor_) k.bev = stored.bev;
      // Held keyframes go first (ids in order); a stamp before the last failure (a bag played
      // again, a clock reset) retries at once.
      if (!held_.empty() && (stamp >= retry_at_ || stamp < failed_at_)) persistHeld(stamp);
      if (held_.empty()) {
        // Committed (with its index update) before anything is reported; when the database
        // fails, indexed and held.
        result.persisted = persist(k, stamp, &stored);
        if (!result.persisted) hold(std::move(k));
        keep(std::move(stored), stamp);
        result.inserted = true;
      } else {
        holdOrDrop(std::move(k), stored, result);
      }
      pollSnapshot();
      if (config_.snapshot_interval > 0 && held_.empty() &&
          keyframes_.size() >= next_snapshot_at_) {
        startBackgroundSnapshot();
      }
    } else {
      addToIndex(stored);
      keep(std::move(stored), stamp);
      result.inserted = true;
    }
  }
  if (result.inserted) recent_.back().closures = result.loop_closures.size();
  suppressed_ += result.closures_suppressed;
  result.unpersisted_keyframes = held_.size();
  result.timings.insertion_ms = msSince(t);
  result.timings.total_ms = result.timings.extraction_ms + result.timings.query_ms +
                            result.timings.verification_ms + result.timings.insertion_ms;
  return result;
}

}  // namespace ilc
