#pragma once
/// @file loop_detector.h
/// @brief The loop detector that the nodelet and the offline tools drive: panorama -> features ->
/// index query (HBST or bag of words) with the recent scans excluded -> geometric verification of
/// the best candidates -> the keyframe committed to the database -> the loop closures.

#include <cstdint>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "intensity_loop_closure/detector/detector_config.h"
#include "intensity_loop_closure/detector/geometric_verifier.h"
#include "intensity_loop_closure/features/bev_features.h"
#include "intensity_loop_closure/features/feature_extractor.h"
#include "intensity_loop_closure/image/panorama.h"
#include "intensity_loop_closure/image/point_view.h"
#include "intensity_loop_closure/index/bow/bow_database.h"
#include "intensity_loop_closure/index/hbst/hbst_index.h"
#include "intensity_loop_closure/refine/icp_refiner.h"
#include "intensity_loop_closure/store/database_snapshot.h"
#include "intensity_loop_closure/store/keyframe_store.h"

namespace ilc {

class PanoramaBuilder;
struct PlanarFit;

/// @brief The scan cannot be processed: the projection rejects it, or its features do not fit
/// the detector (descriptor format, one descriptor per keypoint). Nothing was stored or indexed.
class ScanRejected : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// @brief Milliseconds spent in each stage of one process() call.
struct StageTimings {
  double projection_ms = 0.0;
  double extraction_ms = 0.0;
  double query_ms = 0.0;
  double verification_ms = 0.0;
  double insertion_ms = 0.0;  ///< database commit and index update
  double total_ms = 0.0;
};

/// @brief One retrieved candidate and what verification made of it.
struct LoopCandidate {
  uint64_t match_id = 0;
  double score = 0.0;  ///< retrieval score, 0..1
  int matches = 0;     ///< descriptor pairs offered to verification (0 when off)
  int inliers = 0;     ///< 0 when verification is off or failed
  bool accepted = false;
  std::string reason;         ///< why verification rejected it ("" when accepted)
  double icp_fitness = -1.0;  ///< metres^2 when ICP ran, else -1
  /// The accepted transform (LoopClosure::transform of this scan, before any hand-on);
  /// identity unless accepted.
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();
  /// Retrieved by the bird's-eye index only (it follows the panorama's candidates).
  bool from_bev = false;
  /// The keyframe the accepted closure is expressed to, and of which `transform` is the pose:
  /// match_id, or the neighbour of it nearest the scan (LoopDetectorConfig::retarget_radius).
  uint64_t closure_match_id = 0;
};

/// @brief An accepted loop closure, ready for a pose-graph backend.
struct LoopClosure {
  uint64_t query_id = 0;  ///< keyframe id of the query scan (its would-be id in read-only mode)
  /// The keyframe the closure is to: the one verification matched (verified_match_id), or, when
  /// retargeted, its neighbour nearest the scan.
  uint64_t match_id = 0;
  /// The keyframe whose keypoints verification paired with the scan's (inlier_pairs' second
  /// indices are its keypoints).
  uint64_t verified_match_id = 0;
  /// Re-expressed from verified_match_id to match_id, a neighbour of it in the same session
  /// nearer the scan, by the motion between their poses (LoopDetectorConfig::retarget_radius):
  /// the covariance is rotated into the new keyframe's frame (the odometry's own is not added).
  bool retargeted = false;
  uint32_t query_session = 0;
  uint32_t match_session = 0;
  double query_stamp = 0.0;  ///< seconds
  double match_stamp = 0.0;
  /// The match keyframe's sensor frame as stored (LoopDetector::setFrameId() when it was
  /// recorded; "" when unknown).
  std::string match_frame_id;
  /// Poses of the query and match keyframes' sensor frames in the fixed (odometry) frame, as
  /// given to process() when they were recorded; for a handed-on closure the query pose is the
  /// keyframe's it was handed to. A match of another session has its pose in that session's
  /// fixed frame, which need not share an origin with this one's.
  std::optional<Eigen::Isometry3d> query_pose;
  std::optional<Eigen::Isometry3d> match_pose;
  double score = 0.0;  ///< retrieval score, 0..1
  int matches = 0;     ///< descriptor pairs (0 without verification)
  int inliers = 0;     ///< RANSAC inliers (0 without verification)
  bool verified = false;
  double rmse = 0.0;              ///< metres, over the inliers
  double rotation_sd = 0.0;       ///< degrees (VerificationResult::rotation_sd)
  InlierGeometry geometry;        ///< shape of the inlier set (VerificationResult::geometry)
  double keypoint_overlap = 0.0;  ///< keypointOverlap() of the fit over every keypoint
  bool icp_refined = false;       ///< the transform is GICP's (else RANSAC's)
  double icp_fitness = -1.0;      ///< metres^2 when ICP ran, else -1
  /// Verified on pairs guided by the bird's-eye planar fit (the panorama's own pairs failed).
  bool bev_guided = false;
  int bev_inliers = 0;  ///< inliers of the bird's-eye planar fit (0 when it did not run)
  /// The pose is the bird's-eye planar fit's (with the ground planes): neither the panorama's
  /// pairs nor the guided ones verified, and inliers is the planar fit's count.
  bool bev_planar = false;
  /// Found by a scan that is not a keyframe (KeyframeConfig::query_all) and handed on from the
  /// last keyframe before it: query_id, query_session, query_stamp and transform are that
  /// keyframe's, by the motion between the two poses, and the covariance carries the rotation's
  /// uncertainty over that lever arm (the odometry's own is not added). inlier_pairs stay the
  /// scan's.
  bool handed_on = false;
  double scan_stamp = 0.0;  ///< seconds: the stamp of the scan that found the closure
  /// Pose of the query sensor frame in the match sensor frame (p_match = transform * p_query);
  /// identity without verification.
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();
  /// Over (x, y, z, roll, pitch, yaw), metres and radians; without verification a large
  /// diagonal (the transform is unknown).
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Identity();
  /// Inlier keypoint pairs (query keypoint index, match keypoint index), for drawing.
  std::vector<std::pair<int, int>> inlier_pairs;
};

/// @brief How a closure's transform was found: "panorama" (the panorama's descriptor pairs),
/// "bev_guided" (panorama pairs near where the bird's-eye planar fit puts them) or "bev_planar"
/// (the planar fit alone, with the ground planes).
std::string closureSource(const LoopClosure& closure);

/// @brief What one process() call produced.
struct DetectionResult {
  /// Id given to the scan; when it is not kept (read-only mode, a scan the keyframe policy
  /// leaves out) the id it would have had, which the next keyframe gets.
  uint64_t keyframe_id = 0;
  uint32_t session = 0;
  /// Kept as a keyframe (indexed for later scans); false in read-only mode and when the database
  /// failed and the memory fallback is full (memory_fallback_keyframes).
  bool inserted = false;
  /// Written to the database file; false without a database, in read-only mode, and while the
  /// keyframe is held in memory because the database failed (see DetectorStatus).
  bool persisted = false;
  /// Keyframes held in memory, this one included, after this scan (DetectorStatus).
  std::size_t unpersisted_keyframes = 0;
  std::size_t keypoints = 0;
  std::vector<LoopCandidate> candidates;   ///< retrieved, best retrieval score first
  std::vector<LoopClosure> loop_closures;  ///< accepted, first by closure_order
  /// Accepted closures left out (their candidates say accepted): to a place another closure
  /// of the scan goes to, or that had one less than place.min_interval before (PlaceConfig);
  /// beyond max_closures_per_scan or keyframe.max_closures; or, for a scan that is not a
  /// keyframe, to the last keyframe itself.
  std::size_t closures_suppressed = 0;
  /// The keyframe policy (KeyframeConfig) made the scan a keyframe; false: queried only (or,
  /// with query_all off, not even queried). Whether it was kept is `inserted`.
  bool keyframe = true;
  /// A scan the policy did not choose, kept as a keyframe because it closed a loop that could
  /// not be handed on to the last keyframe (no pose).
  bool promoted = false;
  /// The index was queried (false: not a keyframe, and query_all off).
  bool queried = true;
  StageTimings timings;
  Panorama panorama;  ///< of the query scan (for display)
  Features features;  ///< of the query scan
  BevFeatures bev;    ///< of the query scan (empty unless bev.enabled)
};

/// @brief What the detector holds, for status reports.
struct DetectorStatus {
  std::size_t keyframes = 0;
  uint32_t session = 0;
  std::size_t index_entries = 0;    ///< descriptors (HBST) or postings (BoW)
  uint64_t snapshot_keyframes = 0;  ///< keyframes covered by the last snapshot written or loaded
  /// Keyframes held in memory because writing them to the database failed (count, now).
  std::size_t unpersisted_keyframes = 0;
  /// Scans not kept as keyframes because the memory fallback was full (count, since start).
  uint64_t dropped_keyframes = 0;
  /// Failed attempts to write a keyframe to the database (count, since start).
  uint64_t persist_failures = 0;
  std::string last_persist_error;  ///< "" when no write failed
  /// Scans given to process() since start (count).
  uint64_t scans = 0;
  /// Of those, scans the keyframe policy did not make keyframes (count, since start).
  uint64_t non_keyframes = 0;
  /// Non-keyframe scans kept as keyframes because their closure could not be handed on.
  uint64_t keyframes_promoted = 0;
  /// Closures of non-keyframe scans handed on to the last keyframe (count, since start).
  uint64_t closures_handed_on = 0;
  /// Returned closures re-expressed to a neighbour of their match nearer the scan
  /// (LoopClosure::retargeted; count, since start).
  uint64_t closures_retargeted = 0;
  /// Accepted closures left out (DetectionResult::closures_suppressed; count, since start).
  uint64_t closures_suppressed = 0;
};

/// @brief The thresholds that may change while a detector runs (the nodelet's
/// dynamic_reconfigure): they decide which closures a scan returns, not what the database holds.
struct RuntimeThresholds {
  double min_score = 0.0;  ///< LoopDetectorConfig::min_score
  int top_k = 5;           ///< LoopDetectorConfig::top_k
  int min_inliers = 20;    ///< VerifierConfig::min_inliers
  /// BevConfig::min_accept_inliers: planar inliers of a bird's-eye closure on its own (0: never)
  int bev_min_accept_inliers = 40;
  int max_closures_per_scan = 1;  ///< LoopDetectorConfig::max_closures_per_scan

  bool operator==(const RuntimeThresholds& o) const {
    return min_score == o.min_score && top_k == o.top_k && min_inliers == o.min_inliers &&
           bev_min_accept_inliers == o.bev_min_accept_inliers &&
           max_closures_per_scan == o.max_closures_per_scan;
  }
};

/// @brief A keyframe as the detector keeps it in memory for verification and display.
struct StoredKeyframe {
  uint64_t id = 0;
  uint32_t session = 0;
  double stamp = 0.0;
  std::optional<Eigen::Isometry3d> pose;
  std::string frame_id;  ///< sensor frame (Keyframe::frame_id; "" when unknown)
  cv::Mat descriptors;
  std::vector<cv::Point3f> points;  ///< per keypoint (NaN when it has none)
  std::vector<cv::Point2f> pixels;  ///< per keypoint, panorama pixels
  std::vector<cv::Point3f> cloud;   ///< downsampled scan for ICP (empty when ICP is off)
  BevFeatures bev;                  ///< bird's-eye features (empty unless bev.enabled)

  /// @brief Bytes of what it holds per keypoint and point: descriptors, 3D points, pixels, cloud
  /// and bird's-eye descriptors (not the index's share, nor the containers' overhead).
  std::size_t heldBytes() const {
    return descriptors.total() * descriptors.elemSize() +
           (points.size() + cloud.size()) * sizeof(cv::Point3f) +
           pixels.size() * sizeof(cv::Point2f) +
           bev.descriptors.total() * bev.descriptors.elemSize();
  }
};

/// @brief Receives one line for each notable event (snapshot rebuilt, replayed, written).
using DetectorLog = std::function<void(const std::string&)>;

/// @brief Loop detection over a stream of scans with a durable database.
///
/// The database directory holds keyframes.sqlite (see KeyframeStore) and index.snapshot (the
/// HBST tree or the BoW database, with the number of keyframes it covers). On start the snapshot
/// is loaded and the keyframes stored after it are replayed into the index; a snapshot that is
/// missing, stale (covers more keyframes than are stored, or was made with other parameters) or
/// corrupted is rebuilt from the keyframes, with a log line saying so. Every keyframe is
/// committed in its own transaction before process() returns its loop closures.
///
/// When the commit fails (disk full, read-only file system, I/O error) the scan is still queried
/// and its closures returned: the keyframe is indexed and held in memory (at most
/// memory_fallback_keyframes; later scans are then queried only), and written, in id order, at
/// the next attempt that succeeds (after 1, 2, 4, ... s of scan time, at most
/// database_retry_max_interval). No snapshot is written while keyframes are held, so the
/// database is always exactly the keyframes written, with a snapshot that covers no more.
///
/// Not thread-safe: one thread calls process(), saveSnapshot() and startSession().
class LoopDetector {
 public:
  static constexpr const char* kSnapshotFile = kIndexSnapshotFile;

  /// @brief Throws std::invalid_argument for an invalid configuration, ShapeMismatch when the
  /// database was made with an incompatible one, StoreError when it cannot be opened.
  /// @p warn gets the lines about failures (database writes, snapshots); when empty, @p log does.
  explicit LoopDetector(LoopDetectorConfig config, DetectorLog log = {}, DetectorLog warn = {});
  /// @brief Writes the held keyframes and the index snapshot (read-write databases); says in a
  /// warning how many keyframes could not be written.
  ~LoopDetector();
  LoopDetector(const LoopDetector&) = delete;
  LoopDetector& operator=(const LoopDetector&) = delete;

  /// @brief Runs the whole pipeline on one scan. Throws ScanRejected for a scan the projection
  /// rejects. A database that fails to take the keyframe does not make it throw (see the class
  /// comment). Any other exception (e.g. from the index) leaves store and index as they were
  /// before the call: the keyframe is committed in one transaction with its index update.
  DetectionResult process(const PointView& scan, double stamp,
                          const std::optional<Eigen::Isometry3d>& pose = std::nullopt);
  /// @brief Same from a panorama already built with this detector's projection, or rendered
  /// from a local map of its sensor (LocalMap::render(): more rows, the same columns). The
  /// keyframes of one database should come from one of the two.
  DetectionResult processPanorama(Panorama panorama, double stamp,
                                  const std::optional<Eigen::Isometry3d>& pose = std::nullopt);
  /// @brief Same from features already extracted with this detector's extractor (e.g. once per
  /// extractor for several index configurations); the result has no panorama. Throws
  /// ScanRejected for features of another format or without one descriptor per keypoint.
  DetectionResult processFeatures(Features features, double stamp,
                                  const std::optional<Eigen::Isometry3d>& pose = std::nullopt);
  /// @brief Same with the scan's bird's-eye features (extractBev()), for bev.enabled.
  DetectionResult processFeatures(Features features, BevFeatures bev, double stamp,
                                  const std::optional<Eigen::Isometry3d>& pose = std::nullopt);
  /// @brief Features of @p panorama with this detector's extractor.
  Features extract(const Panorama& panorama) const { return extractor_->extract(panorama); }
  /// @brief Bird's-eye features of @p panorama (empty when bev.enabled is false).
  BevFeatures extractBev(const Panorama& panorama) const;

  /// @brief Scores and verifies one scan against keyframe @p match_id only, without inserting it
  /// (for `ilc match` and diagnostics): one candidate, verified whatever its score and whether
  /// or not verification is configured. Throws std::out_of_range for an unknown keyframe.
  DetectionResult compare(const PointView& scan, double stamp, uint64_t match_id);
  /// @brief Same from a panorama (e.g. of a local map) instead of a scan.
  DetectionResult comparePanorama(Panorama panorama, double stamp, uint64_t match_id);

  /// @brief Writes the held keyframes and the index snapshot now and waits for it (no-op in
  /// memory or read-only mode). Throws StoreError when keyframes stay held, IoError when the
  /// snapshot cannot be written. The periodic snapshots of process() are written on a background
  /// thread.
  void saveSnapshot();
  /// @brief Writes the keyframes held in memory now, whatever the back-off; true when none is
  /// held afterwards.
  bool persistHeld();
  /// @brief Ends the current session and starts a new one; returns its id. Scans of the new
  /// session are not excluded by the previous session's recent scans. Throws StoreError when
  /// keyframes of the current session stay held (they must be written under it).
  uint32_t startSession();

  /// @brief Test hook: called between the keyframe's store insert and its index update, inside
  /// the transaction (an exception from it must leave store and index as they were).
  void setIndexFaultForTesting(std::function<void(uint64_t)> hook) {
    index_fault_ = std::move(hook);
  }

  /// @brief The thresholds in use (RuntimeThresholds).
  RuntimeThresholds thresholds() const;
  /// @brief Uses @p thresholds from the next scan on. Throws std::invalid_argument naming the
  /// key, and changes nothing, when the configuration with them does not validate.
  void setThresholds(const RuntimeThresholds& thresholds);

  /// @brief The sensor frame of the scans that follow (the PointCloud2's header.frame_id),
  /// stored with each keyframe and returned as LoopClosure::match_frame_id; "" by default.
  void setFrameId(std::string frame_id) { frame_id_ = std::move(frame_id); }
  const std::string& frameId() const { return frame_id_; }

  std::size_t size() const { return keyframes_.size(); }
  uint32_t session() const { return session_; }
  DetectorStatus status() const;
  const LoopDetectorConfig& config() const { return config_; }
  /// @brief Keyframe @p id (throws std::out_of_range).
  const StoredKeyframe& keyframe(uint64_t id) const { return keyframes_.at(id); }
  /// @brief What shapes the database for this configuration (see KeyframeStore).
  StoreShape shape() const;
  std::string extractorName() const;

 private:
  struct Index;

  void openDatabase();
  struct LoadedIndex;
  /// The index snapshot file, read and decoded (LoadedIndex says what made it unusable).
  LoadedIndex readIndexFile() const;
  /// Installs @p loaded when it fits the keyframes, else rebuilds the index from them; then
  /// indexes the keyframes stored after the snapshot.
  void loadIndex(LoadedIndex loaded);
  void addToIndex(const StoredKeyframe& keyframe);
  /// The candidates among keyframes below @p end; with bag of words, the scan's vector is kept
  /// for addToIndex() should it become keyframe @p keyframe_id.
  std::vector<LoopCandidate> retrieve(const Features& features, const BevFeatures& bev,
                                      uint64_t end, uint64_t keyframe_id);
  /// Whether the keyframe policy keeps a scan at @p stamp with @p pose.
  bool isKeyframe(double stamp, const std::optional<Eigen::Isometry3d>& pose) const;
  /// One past the last keyframe id the current scan may retrieve (the exclusion window).
  uint64_t candidateEnd(double stamp) const;
  /// Hands the closures of a non-keyframe scan at @p pose on to the last keyframe, leaving out
  /// (counted in @p suppressed) those to that keyframe itself; false (and nothing changed) when
  /// the scan or the keyframe has no pose.
  bool handOn(std::vector<LoopClosure>& closures, const std::optional<Eigen::Isometry3d>& pose,
              std::size_t& suppressed) const;
  /// Re-expresses a verified closure to the keyframe nearest the scan among its match's
  /// neighbours (same session, poses within retarget_radius of the match's, ids below @p end);
  /// false (and nothing changed) when none is nearer or retargeting is off.
  bool retarget(LoopClosure& closure, uint64_t end) const;
  /// Appends a kept keyframe (and what the exclusion window needs of it).
  void keep(StoredKeyframe stored, double stamp);
  /// @brief Whether match keyframes @p a and @p b are one place (config_.place).
  bool samePlace(uint64_t a, uint64_t b) const;
  /// @brief Leaves out closures to a place that had a returned closure less than
  /// place.min_interval seconds before @p stamp, counting them in @p suppressed.
  void suppressTooSoon(std::vector<LoopClosure>& closures, double stamp, std::size_t& suppressed);
  /// @brief Remembers the returned closures of the scan at @p stamp for place.min_interval.
  void rememberPlaces(const std::vector<LoopClosure>& closures, double stamp);
  /// Verifies the candidates; accepted closures may be retargeted to keyframes below @p end.
  void verifyCandidates(const Features& features, const std::vector<cv::Point3f>& cloud,
                        const std::optional<Eigen::Isometry3d>& pose, DetectionResult& result,
                        uint64_t end);
  /// Why a verified closure of the scan at @p pose contradicts the poses (odometry_check), or
  /// "".
  std::string odometryProblem(const LoopClosure& closure,
                              const std::optional<Eigen::Isometry3d>& pose) const;
  bool verifyCandidate(const Features& features, const std::vector<cv::Point3f>& cloud,
                       const DetectionResult& result, LoopCandidate& c, LoopClosure& closure) const;
  struct PairFit;
  PairFit verifyPairs(const Features& features, const StoredKeyframe& match,
                      const std::vector<std::pair<int, int>>& pairs) const;
  PairFit planarClosure(const Features& features, const StoredKeyframe& match,
                        const std::vector<cv::Point2f>& query_points,
                        const std::vector<cv::Point2f>& match_points, const PlanarFit& planar,
                        const Eigen::Isometry3d& pose) const;
  DetectionResult processWithCloud(Features features, BevFeatures bev,
                                   std::vector<cv::Point3f> cloud, double stamp,
                                   const std::optional<Eigen::Isometry3d>& pose);
  void log(const std::string& line) const;
  void warn(const std::string& line) const;
  /// Commits @p keyframe (its id must be the store's next); false, counted and logged, when the
  /// database fails. With @p index, it is indexed inside the transaction.
  bool persist(Keyframe& keyframe, double stamp, const StoredKeyframe* index = nullptr);
  void onPersistFailure(const StoreError& e, double stamp);
  /// persistHeld() at scan time @p stamp (for the back-off).
  bool persistHeld(double stamp);
  void hold(Keyframe keyframe);
  void holdOrDrop(Keyframe keyframe, StoredKeyframe& stored, DetectionResult& result);
  std::string heldRange() const;
  void pollSnapshot();
  std::vector<uint8_t> snapshotPayload() const;
  void startBackgroundSnapshot();
  void waitForSnapshot();

  LoopDetectorConfig config_;
  DetectorLog log_;
  DetectorLog warn_;
  std::unique_ptr<PanoramaBuilder> builder_;
  std::unique_ptr<FeatureExtractor> extractor_;
  std::unique_ptr<BevExtractor> bev_extractor_;  ///< when bev.enabled
  std::shared_ptr<const BowVocabulary> vocabulary_;
  std::unique_ptr<Index> index_;
  std::unique_ptr<KeyframeStore> store_;
  std::unique_ptr<GeometricVerifier> verifier_;
  std::vector<StoredKeyframe> keyframes_;
  /// What the exclusion window needs of each keyframe of the current session (in id order).
  struct Recent {
    uint64_t scan = 0;         ///< scans of the session before it
    double stamp = 0.0;        ///< seconds
    double travelled = 0.0;    ///< metres of travel in the session before it
    std::size_t closures = 0;  ///< returned with it: its own and those handed on to it
  };
  std::vector<Recent> recent_;
  /// Returned closures of the last place.min_interval seconds: scan stamp, match keyframe.
  std::deque<std::pair<double, uint64_t>> place_closures_;
  uint64_t session_scans_ = 0;  ///< scans processed in the current session, this one included
  double travelled_ = 0.0;      ///< metres between the session's consecutive poses
  std::optional<Eigen::Vector3d> last_position_;  ///< of the last scan with a pose
  uint64_t scans_ = 0;
  uint64_t non_keyframes_ = 0;
  uint64_t promoted_ = 0;
  uint64_t handed_on_ = 0;
  uint64_t retargeted_ = 0;
  uint64_t suppressed_ = 0;
  uint32_t session_ = 1;
  std::string frame_id_;                 ///< setFrameId()
  uint64_t session_start_ = 0;           ///< first keyframe id of the current session
  uint64_t snapshot_keyframes_ = 0;      ///< covered by the snapshot file on disk
  uint64_t snapshot_job_keyframes_ = 0;  ///< covered by the one being written
  uint64_t next_snapshot_at_ = 0;        ///< keyframe count that starts the next periodic one
  int snapshot_backoff_ = 1;             ///< snapshot intervals to wait after a failure
  std::future<void> snapshot_job_;       ///< the periodic snapshot being written

  // The memory fallback: keyframes indexed but not yet written, in id order.
  std::deque<Keyframe> held_;
  uint64_t dropped_keyframes_ = 0;
  uint64_t persist_failures_ = 0;
  std::string last_persist_error_;
  double retry_interval_ = 0.0;  ///< s of scan time between attempts; 0 while writes succeed
  double retry_at_ = 0.0;        ///< scan stamp of the next attempt
  double failed_at_ = 0.0;       ///< scan stamp of the last failure
  bool fallback_full_logged_ = false;
  std::function<void(uint64_t)> index_fault_;
};

/// @brief The keyframe of @p features as the detector stores it (a copy of their descriptors).
StoredKeyframe toStoredKeyframe(uint64_t id, uint32_t session, double stamp,
                                const std::optional<Eigen::Isometry3d>& pose,
                                const Features& features);
/// @brief The same, taking @p features' descriptors over (no copy).
StoredKeyframe toStoredKeyframe(uint64_t id, uint32_t session, double stamp,
                                const std::optional<Eigen::Isometry3d>& pose, Features&& features);

}  // namespace ilc
