#include "intensity_loop_closure/core/loop_detector.h"

#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "intensity_loop_closure/core/binary_io.h"
#include "intensity_loop_closure/core/config_problems.h"
#include "intensity_loop_closure/core/descriptor_distance.h"
#include "intensity_loop_closure/core/enum_names.h"
#include "intensity_loop_closure/core/panorama_builder.h"

namespace ilc {
namespace {

constexpr EnumName<IndexType> kIndexNames[] = {{"hbst", IndexType::kHbst},
                                               {"bow", IndexType::kBow}};

constexpr EnumName<MatchDirections> kDirectionNames[] = {{"query", MatchDirections::kQuery},
                                                         {"either", MatchDirections::kEither},
                                                         {"both", MatchDirections::kBoth}};

constexpr char kSnapshotMagic[9] = "ILCSNAP1";
constexpr uint32_t kSnapshotVersion = 1;
/// Variance (m^2, rad^2) reported for an unverified loop closure: its transform is unknown.
constexpr double kUnknownVariance = 1e6;

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

bool fileExists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

/// The shape as one string, for the snapshot (which must have been made with the same one).
std::string shapeFingerprint(const StoreShape& shape) {
  std::string s;
  for (const auto& kv : shape) s += kv.first + "=" + kv.second + ";";
  return s;
}

std::string formatDouble(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

/// Nearest and second-nearest distances of each row of one side.
struct Nearest {
  double best = std::numeric_limits<double>::infinity();
  double second = std::numeric_limits<double>::infinity();
  int index = -1;
  void offer(double d, int i) {
    if (d < best) {
      second = best;
      best = d;
      index = i;
    } else if (d < second) {
      second = d;
    }
  }
};

/// The parts of an index snapshot file.
struct SnapshotContents {
  std::string fingerprint;  // shapeFingerprint() of the configuration that wrote it
  uint64_t covered = 0;     // keyframes 0..covered-1 are in the index
  std::vector<uint8_t> index;
};

SnapshotContents readSnapshot(const std::string& path) {
  const std::vector<uint8_t> payload = loadEnvelope(path, kSnapshotMagic, kSnapshotVersion);
  BinaryReader in(payload, "index snapshot '" + path + "'");
  SnapshotContents c;
  c.fingerprint = in.getString();
  c.covered = in.get<uint64_t>();
  c.index = in.getVector<uint8_t>(payload.size());
  if (in.remaining() != 0) in.fail("trailing bytes");
  return c;
}

std::size_t fileSize(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 ? static_cast<std::size_t>(st.st_size) : 0;
}

template <typename Distance>
std::vector<std::pair<int, int>> matchWith(int rows_a, int rows_b, const Distance& distance,
                                           double max_distance, const MatcherConfig& config) {
  std::vector<Nearest> forward(static_cast<std::size_t>(rows_a));
  std::vector<Nearest> backward(static_cast<std::size_t>(rows_b));
  for (int i = 0; i < rows_a; ++i) {
    Nearest& f = forward[static_cast<std::size_t>(i)];
    for (int j = 0; j < rows_b; ++j) {
      const double d = distance(i, j);
      f.offer(d, j);
      backward[static_cast<std::size_t>(j)].offer(d, i);
    }
  }
  const auto passes = [&](const Nearest& n) {
    if (n.index < 0 || n.best > max_distance) return false;
    return !(config.ratio < 1.0 && std::isfinite(n.second) && n.best >= config.ratio * n.second);
  };
  std::vector<std::pair<int, int>> pairs;
  const bool both = config.directions == MatchDirections::kBoth;
  for (int i = 0; i < rows_a; ++i) {
    const Nearest& f = forward[static_cast<std::size_t>(i)];
    if (!passes(f)) continue;
    const Nearest& back = backward[static_cast<std::size_t>(f.index)];
    if ((config.mutual || both) && back.index != i) continue;
    if (both && !passes(back)) continue;
    pairs.emplace_back(i, f.index);
  }
  if (config.directions == MatchDirections::kEither) {
    // The pairs of the other direction too, so that the set does not depend on which scan is
    // the query (each direction's ratio test keeps pairs the other's rejects).
    for (int j = 0; j < rows_b; ++j) {
      const Nearest& b = backward[static_cast<std::size_t>(j)];
      if (!passes(b)) continue;
      if (config.mutual && forward[static_cast<std::size_t>(b.index)].index != j) continue;
      pairs.emplace_back(b.index, j);
    }
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  }
  return pairs;
}

}  // namespace

MatchDirections parseMatchDirections(const std::string& text) {
  return parseEnum(text, "matcher.directions", kDirectionNames);
}
std::string toString(MatchDirections directions) { return enumName(directions, kDirectionNames); }

IndexType parseIndexType(const std::string& text) { return parseEnum(text, "index", kIndexNames); }
std::string toString(IndexType type) { return enumName(type, kIndexNames); }

std::vector<std::string> LoopDetectorConfig::validate() const {
  std::vector<std::string> problems;
  auto add = [&](const std::string& p) { problems.push_back(p); };
  for (const std::string& p : features.validate()) add("features." + p);
  if (index == IndexType::kHbst) {
    for (const std::string& p : hbst.validate()) add("hbst." + p);
    if (features.type == ExtractorType::kSurf || features.type == ExtractorType::kLearned) {
      add(describeProblem(
          "index", "hbst",
          "bow (" + toString(features.type) + " descriptors are float; HBST needs binary ones)"));
    }
  } else if (vocabulary_path.empty()) {
    add(describeProblem("vocabulary", "''",
                        "a vocabulary file (index bow needs one; make it "
                        "with `ilc train-vocabulary`)"));
  }
  for (const std::string& p : verifier.validate()) add("verifier." + p);
  for (const std::string& p : icp.validate()) add(p);
  if (exclusion_window < 0) {
    add(describeProblem("exclusion_window", std::to_string(exclusion_window), "0 or more scans"));
  }
  if (top_k < 1) add(describeProblem("top_k", std::to_string(top_k), "1 or more"));
  if (!(min_score >= 0.0 && min_score <= 1.0)) {
    add(describeProblem("min_score", formatDouble(min_score), "0..1"));
  }
  if (!(matcher.ratio > 0.0 && matcher.ratio <= 1.0)) {
    add(describeProblem("matcher.ratio", formatDouble(matcher.ratio), "(0, 1]"));
  }
  if (matcher.max_hamming < 0) {
    add(describeProblem("matcher.max_hamming", std::to_string(matcher.max_hamming), "0 or more"));
  }
  if (!(matcher.max_l2 > 0.0)) {
    add(describeProblem("matcher.max_l2", formatDouble(matcher.max_l2), "more than 0"));
  }
  if (snapshot_interval < 0) {
    add(describeProblem("snapshot_interval", std::to_string(snapshot_interval),
                        "0 (only on shutdown) or more keyframes"));
  }
  if (read_only && database_dir.empty()) {
    add(describeProblem("read_only", "true", "false without a database_dir (nothing to read)"));
  }
  return problems;
}

StoredKeyframe toStoredKeyframe(uint64_t id, uint32_t session, double stamp,
                                const std::optional<Eigen::Isometry3d>& pose,
                                const Features& features) {
  StoredKeyframe k;
  k.id = id;
  k.session = session;
  k.stamp = stamp;
  k.pose = pose;
  k.descriptors =
      features.descriptors.isContinuous() ? features.descriptors : features.descriptors.clone();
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

LoopDetector::LoopDetector(LoopDetectorConfig config, DetectorLog log)
    : config_(std::move(config)), log_(std::move(log)) {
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
    saveSnapshot();
  } catch (const std::exception& e) {
    log(std::string("could not write the index snapshot on shutdown: ") + e.what());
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
    session_ = store_->startSession();
  }
  session_start_ = keyframes_.size();
}

void LoopDetector::loadIndex() {
  const std::string path = config_.database_dir + "/" + kSnapshotFile;
  std::string rebuild_reason;
  uint64_t covered = 0;
  if (!fileExists(path)) {
    rebuild_reason = "missing";
  } else {
    try {
      const SnapshotContents snapshot = readSnapshot(path);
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
  if (!rebuild_reason.empty() && !config_.read_only && !keyframes_.empty()) saveSnapshot();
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
  BinaryWriter out;
  out.putString(shapeFingerprint(shape()));
  out.put<uint64_t>(keyframes_.size());
  out.putVector(index_->serialise());
  return out.release();
}

void LoopDetector::waitForSnapshot() {
  if (!snapshot_job_.valid()) return;
  try {
    snapshot_job_.get();
  } catch (const std::exception& e) {
    snapshot_keyframes_ = 0;  // the file on disk is the previous one (written atomically)
    log(std::string("could not write the index snapshot: ") + e.what());
  }
}

void LoopDetector::saveSnapshot() {
  if (!store_ || config_.read_only) return;
  waitForSnapshot();
  if (snapshot_keyframes_ == keyframes_.size() &&
      fileExists(config_.database_dir + "/" + kSnapshotFile)) {
    return;
  }
  saveEnvelope(config_.database_dir + "/" + kSnapshotFile, kSnapshotMagic, kSnapshotVersion,
               snapshotPayload());
  snapshot_keyframes_ = keyframes_.size();
}

void LoopDetector::startBackgroundSnapshot() {
  waitForSnapshot();
  // The tree is copied here (tens of ms at 10k keyframes); checksum, write and fsync (seconds
  // for a large tree) run on another thread, so process() does not stall on the disk.
  auto payload = std::make_shared<std::vector<uint8_t>>(snapshotPayload());
  const std::string path = config_.database_dir + "/" + kSnapshotFile;
  snapshot_keyframes_ = keyframes_.size();
  snapshot_job_ = std::async(std::launch::async, [payload, path]() {
    saveEnvelope(path, kSnapshotMagic, kSnapshotVersion, *payload);
  });
}

uint32_t LoopDetector::startSession() {
  if (config_.read_only) return session_;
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
  return s;
}

std::vector<std::pair<int, int>> LoopDetector::matchDescriptors(const cv::Mat& query,
                                                                const cv::Mat& candidate,
                                                                const MatcherConfig& config) {
  if (query.empty() || candidate.empty()) return {};
  if (query.type() != candidate.type() || query.cols != candidate.cols) {
    throw std::invalid_argument("matchDescriptors: descriptors of different formats");
  }
  const cv::Mat a = query.isContinuous() ? query : query.clone();
  const cv::Mat b = candidate.isContinuous() ? candidate : candidate.clone();
  if (a.type() == CV_8UC1) {
    const auto bytes = static_cast<std::size_t>(a.cols);
    // max_hamming is per 256 bits (ORB's length): longer descriptors get proportionally more.
    const double max_d = config.max_hamming * static_cast<double>(8 * bytes) / 256.0;
    if (bytes == 32) {
      return matchWith(
          a.rows, b.rows,
          [&](int i, int j) { return double(hammingDistanceFixed<4>(a.ptr(i), b.ptr(j))); }, max_d,
          config);
    }
    if (bytes == 64) {
      return matchWith(
          a.rows, b.rows,
          [&](int i, int j) { return double(hammingDistanceFixed<8>(a.ptr(i), b.ptr(j))); }, max_d,
          config);
    }
    return matchWith(
        a.rows, b.rows,
        [&](int i, int j) { return double(hammingDistance(a.ptr(i), b.ptr(j), bytes)); }, max_d,
        config);
  }
  if (a.type() != CV_32FC1) throw std::invalid_argument("matchDescriptors: unsupported type");
  const auto dims = static_cast<std::size_t>(a.cols);
  const double max_sq = config.max_l2 * config.max_l2;
  // Squared distances keep the order; the ratio test is applied to distances, so compare the
  // squares with the squared ratio.
  MatcherConfig squared = config;
  squared.ratio = config.ratio * config.ratio;
  return matchWith(
      a.rows, b.rows,
      [&](int i, int j) {
        return double(squaredL2Distance(a.ptr<float>(i), b.ptr<float>(j), dims));
      },
      max_sq, squared);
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
  lc.query_id = result.keyframe_id;
  lc.match_id = c.match_id;
  lc.query_session = result.session;
  lc.match_session = match.session;
  lc.match_stamp = match.stamp;
  lc.score = c.score;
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
      const StoredKeyframe& match = keyframes_.at(c.match_id);
      lc.query_id = result.keyframe_id;
      lc.match_id = c.match_id;
      lc.query_session = result.session;
      lc.match_session = match.session;
      lc.match_stamp = match.stamp;
      lc.score = c.score;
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
  Panorama pano = builder_->build(scan);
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
    throw std::invalid_argument("processFeatures: " + features.format.toString() +
                                " descriptors, the detector's extractor gives " +
                                extractor_->descriptorFormat().toString());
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
      k.stamp = stamp;
      k.pose = pose;
      k.features = result.features;
      k.cloud = stored.cloud;
      const uint64_t id = store_->add(k);  // committed before anything is reported
      if (id != result.keyframe_id) {
        throw StoreError("database '" + config_.database_dir + "' gave id " + std::to_string(id) +
                         " to keyframe " + std::to_string(result.keyframe_id));
      }
    }
    addToIndex(stored);
    keyframes_.push_back(std::move(stored));
    result.inserted = true;
    if (store_ && config_.snapshot_interval > 0 &&
        keyframes_.size() - snapshot_keyframes_ >=
            static_cast<uint64_t>(config_.snapshot_interval)) {
      startBackgroundSnapshot();
    }
  }
  result.timings.insertion_ms = msSince(t);
  result.timings.total_ms = result.timings.extraction_ms + result.timings.query_ms +
                            result.timings.verification_ms + result.timings.insertion_ms;
  return result;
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
  const std::string path = directory + "/" + LoopDetector::kSnapshotFile;
  r.snapshot_present = fileExists(path);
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
  SnapshotContents snapshot;
  try {
    snapshot = readSnapshot(path);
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
  const bool hbst = r.shape["index"] == toString(IndexType::kHbst);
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
