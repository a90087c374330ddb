#include "intensity_loop_closure/detector/loop_detector.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "intensity_loop_closure/common/config_problems.h"
#include "intensity_loop_closure/detector/descriptor_matcher.h"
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
  lc.query_session = result.session;
  lc.match_session = match.session;
  lc.match_stamp = match.stamp;
  lc.score = c.score;
}

}  // namespace

StoredKeyframe toStoredKeyframe(uint64_t id, uint32_t session, double stamp,
                                const std::optional<Eigen::Isometry3d>& pose,
                                const Features& features) {
  StoredKeyframe k;
  k.id = id;
  k.session = session;
  k.stamp = stamp;
  k.pose = pose;
  // A copy: the caller keeps the features (DetectionResult::features) and may change them.
  k.descriptors = features.descriptors.clone();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  k.points.reserve(features.size());
  k.pixels.reserve(features.size());
  for (const Keypoint& kp : features.keypoints) {
    k.points.push_back(kp.has_point ? kp.point : cv::Point3f(nan, nan, nan));
    k.pixels.push_back(kp.pixel);
  }
  return k;
}

/// The retrieval index: one of the two kinds.
struct LoopDetector::Index {
  std::unique_ptr<HbstIndex> hbst;
  std::unique_ptr<BowDatabase> bow;
  HbstQueryResult hbst_result;

  std::size_t images = 0;  // keyframes added

  std::size_t entries() const {
    if (hbst) return hbst->descriptorCount();
    return bow ? bow->postingCount() : 0;
  }
  std::vector<uint8_t> serialise() const { return hbst ? hbst->serialise() : bow->toBytes(); }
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

void LoopDetector::openDatabase() {
  const KeyframeStore::Mode mode =
      config_.read_only ? KeyframeStore::Mode::kReadOnly : KeyframeStore::Mode::kReadWrite;
  store_ = std::make_unique<KeyframeStore>(config_.database_dir, shape(), mode);
  keyframes_.reserve(store_->size());
  store_->forEach(0, [&](const Keyframe& k) {
    if (k.id != keyframes_.size()) {
      throw StoreError("database '" + config_.database_dir +
                       "': keyframe ids are not contiguous (" + std::to_string(k.id) + " after " +
                       std::to_string(keyframes_.size()) + ")");
    }
    keyframes_.push_back(toStoredKeyframe(k.id, k.session, k.stamp, k.pose, k.features));
    keyframes_.back().cloud = k.cloud;
  });
  loadIndex();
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

void LoopDetector::loadIndex() {
  const std::string path = config_.database_dir + "/" + kSnapshotFile;
  std::string rebuild_reason;
  uint64_t covered = 0;
  if (!pathExists(path)) {
    rebuild_reason = "missing";
  } else {
    try {
      const IndexSnapshot snapshot = readIndexSnapshot(path);
      covered = snapshot.covered;
      const std::vector<uint8_t>& bytes = snapshot.index;
      if (snapshot.fingerprint != shapeFingerprint(shape())) {
        rebuild_reason = "stale (made with another configuration)";
      } else if (covered > keyframes_.size()) {
        rebuild_reason = "stale (covers " + std::to_string(covered) +
                         " keyframes, the database has " + std::to_string(keyframes_.size()) + ")";
      } else if (index_->hbst) {
        HbstIndex loaded = HbstIndex::deserialise(bytes, "index snapshot '" + path + "'");
        if (loaded.config() != config_.hbst ||
            loaded.descriptorBits() != index_->hbst->descriptorBits()) {
          rebuild_reason = "stale (another HBST configuration)";
        } else {
          *index_->hbst = std::move(loaded);
        }
      } else {
        *index_->bow = BowDatabase::fromBytes(bytes, "index snapshot '" + path + "'", vocabulary_);
        if (index_->bow->size() != covered) {
          rebuild_reason = "corrupted (holds " + std::to_string(index_->bow->size()) +
                           " images for " + std::to_string(covered) + " keyframes)";
        }
      }
    } catch (const std::exception& e) {
      rebuild_reason = std::string("corrupted (") + e.what() + ")";
    }
  }
  if (!rebuild_reason.empty()) {
    if (index_->hbst) index_->hbst->clear();
    if (index_->bow) index_->bow->clear();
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
  if (index_->hbst) {
    index_->hbst->add(keyframe.id, keyframe.descriptors);
  } else {
    const ImageId id = index_->bow->add(keyframe.descriptors);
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
  // The tree is copied here (tens of ms at 10k keyframes); checksum, write and fsync (seconds
  // for a large tree) run on another thread, so process() does not stall on the disk.
  auto payload = std::make_shared<std::vector<uint8_t>>(snapshotPayload());
  const std::string path = config_.database_dir + "/" + kSnapshotFile;
  snapshot_job_keyframes_ = keyframes_.size();
  next_snapshot_at_ = keyframes_.size() + static_cast<uint64_t>(config_.snapshot_interval);
  snapshot_job_ =
      std::async(std::launch::async, [payload, path]() { saveIndexSnapshot(path, *payload); });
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
  keyframes_.push_back(std::move(stored));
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
  return s;
}

std::vector<LoopCandidate> LoopDetector::retrieve(const Features& features, uint64_t query_id) {
  // Candidates: every earlier session, and the current one up to the exclusion window.
  const uint64_t window = static_cast<uint64_t>(config_.exclusion_window);
  const uint64_t recent_start = query_id > window ? query_id - window : 0;
  const uint64_t end = std::min<uint64_t>(index_->images, std::max(session_start_, recent_start));
  std::vector<LoopCandidate> candidates;
  if (end == 0 || features.descriptors.rows == 0) return candidates;
  const auto k = static_cast<std::size_t>(config_.top_k);
  if (index_->hbst) {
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
    for (const BowQueryResult& r : index_->bow->query(features.descriptors, options)) {
      LoopCandidate c;
      c.match_id = r.image;
      c.score = r.score;
      candidates.push_back(c);
    }
  }
  return candidates;
}

bool LoopDetector::verifyCandidate(const Features& features, const std::vector<cv::Point3f>& cloud,
                                   const DetectionResult& result, LoopCandidate& c,
                                   LoopClosure& lc) const {
  const StoredKeyframe& match = keyframes_.at(c.match_id);
  identify(lc, result, c, match);
  const auto pairs = matchDescriptors(features.descriptors, match.descriptors, config_.matcher);
  std::vector<Eigen::Vector3d> q;
  std::vector<Eigen::Vector3d> m;
  std::vector<std::pair<int, int>> used;
  q.reserve(pairs.size());
  m.reserve(pairs.size());
  used.reserve(pairs.size());
  for (const auto& p : pairs) {
    const Keypoint& kq = features.keypoints[static_cast<std::size_t>(p.first)];
    const cv::Point3f& pm = match.points[static_cast<std::size_t>(p.second)];
    if (!kq.has_point || !std::isfinite(pm.x)) continue;
    q.emplace_back(kq.point.x, kq.point.y, kq.point.z);
    m.emplace_back(pm.x, pm.y, pm.z);
    used.push_back(p);
  }
  c.matches = static_cast<int>(used.size());
  VerificationResult v = verifier_->verify(q, m);
  if (v.accepted) {
    // Every keypoint with a 3D point, paired or not: the two scenes must agree beyond the pairs.
    std::vector<Eigen::Vector3d> all_q, all_m;
    for (const Keypoint& k : features.keypoints) {
      if (k.has_point) all_q.emplace_back(k.point.x, k.point.y, k.point.z);
    }
    for (const cv::Point3f& p : match.points) {
      if (std::isfinite(p.x)) all_m.emplace_back(p.x, p.y, p.z);
    }
    lc.keypoint_overlap =
        keypointOverlap(v.transform, all_q, all_m, config_.verifier.overlap_distance);
    if (config_.verifier.min_keypoint_overlap > 0.0 &&
        lc.keypoint_overlap < config_.verifier.min_keypoint_overlap) {
      v.accepted = false;
      std::ostringstream why;
      why.precision(3);
      why << "the scenes do not overlap beyond the pairs (" << 100.0 * lc.keypoint_overlap
          << " % of the keypoints within " << config_.verifier.overlap_distance << " m)";
      v.reason = why.str();
    }
  }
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

void LoopDetector::verifyCandidates(const Features& features, const std::vector<cv::Point3f>& cloud,
                                    DetectionResult& result) {
  for (LoopCandidate& c : result.candidates) {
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
      result.loop_closures.push_back(std::move(lc));
    }
  }
  if (config_.verification) {
    std::stable_sort(
        result.loop_closures.begin(), result.loop_closures.end(),
        [](const LoopClosure& a, const LoopClosure& b) { return a.inliers > b.inliers; });
  }
}

DetectionResult LoopDetector::compare(const PointView& scan, double stamp, uint64_t match_id) {
  if (match_id >= keyframes_.size()) {
    throw std::out_of_range("keyframe " + std::to_string(match_id) + " is not in the database (" +
                            std::to_string(keyframes_.size()) + " keyframes)");
  }
  DetectionResult result;
  auto t = Clock::now();
  result.panorama = builder_->build(scan);
  result.timings.projection_ms = msSince(t);
  t = Clock::now();
  result.features = extractor_->extract(result.panorama);
  result.timings.extraction_ms = msSince(t);
  result.keypoints = result.features.size();
  result.keyframe_id = keyframes_.size();
  result.session = session_;
  t = Clock::now();
  LoopCandidate c;
  c.match_id = match_id;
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
  std::vector<cv::Point3f> cloud;
  if (config_.icp.enabled) cloud = icpCloud(panorama, config_.icp.voxel_size);
  const double extraction_ms = msSince(t);
  DetectionResult result = processWithCloud(std::move(features), std::move(cloud), stamp, pose);
  result.panorama = std::move(panorama);
  result.timings.extraction_ms = extraction_ms;
  result.timings.total_ms += extraction_ms;
  return result;
}

DetectionResult LoopDetector::processFeatures(Features features, double stamp,
                                              const std::optional<Eigen::Isometry3d>& pose) {
  return processWithCloud(std::move(features), {}, stamp, pose);
}

DetectionResult LoopDetector::processWithCloud(Features features, std::vector<cv::Point3f> cloud,
                                               double stamp,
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
  DetectionResult result;
  result.features = std::move(features);
  result.keypoints = result.features.size();
  result.keyframe_id = keyframes_.size();
  result.session = session_;

  auto t = Clock::now();
  result.candidates = retrieve(result.features, result.keyframe_id);
  result.timings.query_ms = msSince(t);

  t = Clock::now();
  verifyCandidates(result.features, cloud, result);
  for (LoopClosure& lc : result.loop_closures) lc.query_stamp = stamp;
  result.timings.verification_ms = msSince(t);

  t = Clock::now();
  if (!config_.read_only) {
    StoredKeyframe stored =
        toStoredKeyframe(result.keyframe_id, session_, stamp, pose, result.features);
    stored.cloud = std::move(cloud);
    if (store_) {
      Keyframe k;
      k.id = result.keyframe_id;
      k.stamp = stamp;
      k.pose = pose;
      k.features = result.features;
      k.cloud = stored.cloud;
      // Held keyframes go first (ids in order); a stamp before the last failure (a bag played
      // again, a clock reset) retries at once.
      if (!held_.empty() && (stamp >= retry_at_ || stamp < failed_at_)) persistHeld(stamp);
      if (held_.empty()) {
        // Committed (with its index update) before anything is reported; when the database
        // fails, indexed and held.
        result.persisted = persist(k, stamp, &stored);
        if (!result.persisted) hold(std::move(k));
        keyframes_.push_back(std::move(stored));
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
      keyframes_.push_back(std::move(stored));
      result.inserted = true;
    }
  }
  result.unpersisted_keyframes = held_.size();
  result.timings.insertion_ms = msSince(t);
  result.timings.total_ms = result.timings.extraction_ms + result.timings.query_ms +
                            result.timings.verification_ms + result.timings.insertion_ms;
  return result;
}

}  // namespace ilc
