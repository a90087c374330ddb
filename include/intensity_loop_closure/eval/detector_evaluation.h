#pragma once
/// @file detector_evaluation.h
/// @brief Running loop detectors over a scan sequence for the evaluation (paper Sec. V): several
/// configurations in lockstep (each scan is projected once and given to every detector), the
/// best candidate of each query recorded with and without verification, the paper's five
/// configurations, and vocabularies trained on scans kept out of the evaluation.

#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "intensity_loop_closure/detector/loop_detector.h"
#include "intensity_loop_closure/eval/evaluation.h"
#include "intensity_loop_closure/features/feature_extractor.h"
#include "intensity_loop_closure/image/panorama.h"
#include "intensity_loop_closure/image/point_view.h"
#include "intensity_loop_closure/image/projection_config.h"
#include "intensity_loop_closure/index/bow/vocabulary_training.h"

namespace ilc {

/// @brief A named detector configuration to evaluate.
struct EvaluationEntry {
  std::string name;  ///< e.g. "FAST-ORB-HBST"
  LoopDetectorConfig detector;
};

/// @brief The paper's name of a configuration: "FAST-ORB-HBST", "FAST-SURF-BoW", "learned-BoW"
/// (FAST keypoints for the hand-made descriptors, as in Sec. IV-B).
std::string configurationName(const LoopDetectorConfig& config);

/// @brief Bits of a binary descriptor (ORB 256, BRISK 512); 0 for float descriptors.
int binaryDescriptorBits(ExtractorType type);

/// @brief The paper's five configurations (Sec. V): FAST-ORB-HBST, FAST-BRISK-HBST,
/// FAST-ORB-BoW, learned-BoW (the paper's SuperPoint-DBoW2) and FAST-SURF-BoW, each @p base
/// with the extractor and index replaced. An extractor keeps @p base's feature settings when
/// @p base uses that extractor, else it gets the paper's preset (Table I), and the Hamming
/// threshold of HBST (hbst.match_distance, in bits) is scaled by the ratio of
/// the descriptor lengths (BRISK's 512 bits against ORB's 256: twice). @p learned_model is the
/// learned extractor's ONNX file. The BoW entries' vocabulary_path is left empty for the caller
/// to fill (see vocabularyKey()). The five have the bird's-eye view off (the paper's method); a
/// sixth, FAST-ORB-HBST+BEV, is the first with @p base's bird's-eye settings, turned on.
std::vector<EvaluationEntry> paperSweep(const LoopDetectorConfig& base,
                                        const std::string& learned_model);

/// @brief The name under which an extractor's vocabulary is trained and stored: "orb", "brisk",
/// "surf", "learned" (file <key>.voc in a vocabulary folder).
std::string vocabularyKey(ExtractorType type);

/// @brief Which result of a query is judged.
enum class Protocol {
  kRetrieval,  ///< the best retrieved candidate, swept by its retrieval score (the paper's)
  kVerified,   ///< the best accepted candidate, swept by its inlier count (verification on)
};
std::string toString(Protocol protocol);

/// @brief One closure verification accepted, as the detector hands it to a backend.
struct AcceptedClosure {
  std::size_t match = 0;  ///< scan index of the matched keyframe (closure.match_id is its id)
  /// Scan index of the query keyframe (closure.query_id): the query scan's own, or the last
  /// keyframe's when the closure was handed on to it (LoopClosure::handed_on).
  std::size_t query = 0;
  LoopClosure closure;  ///< as the detector returned it
};

/// @brief What one query produced in one configuration.
struct QueryOutcome {
  std::size_t query = 0;  ///< index of the scan in the evaluated sequence
  double stamp = 0.0;     ///< seconds
  std::size_t keypoints = 0;
  std::size_t candidates = 0;  ///< retrieved (outside the exclusion window)
  bool retrieved = false;      ///< some candidate was retrieved
  std::size_t retrieved_match = 0;
  double retrieval_score = 0.0;  ///< of the best retrieved candidate, 0..1
  bool accepted = false;         ///< verification accepted some candidate (off: = retrieved)
  std::size_t accepted_match = 0;
  double accepted_score = 0.0;  ///< retrieval score of the best accepted candidate
  int inliers = 0;              ///< of the best accepted candidate (0 without verification)
  /// Its transform (the scan's own, before any hand-on; identity without verification).
  Eigen::Isometry3d accepted_transform = Eigen::Isometry3d::Identity();
  /// Every closure the detector accepted (verification on), first by closure_order: what it
  /// publishes, and what the pose-error evaluation judges.
  std::vector<AcceptedClosure> closures;
  StageTimings timings;  ///< projection_ms is the shared projection's
};

/// @brief The records computePrCurve() judges. kRetrieval: the best retrieved candidate and its
/// retrieval score. kVerified: the best accepted candidate and its inlier count (a query whose
/// candidates were all rejected has no candidate); for a run without verification, where every
/// candidate counts as accepted, the same as kRetrieval.
std::vector<QueryRecord> toRecords(const std::vector<QueryOutcome>& outcomes, Protocol protocol,
                                   bool verification);

/// @brief The milliseconds per scan of a stage (or of the whole process() call) of @p outcomes.
/// For kRetrieval of a run with verification, the total excludes verification_ms (what the run
/// would have cost without it).
std::vector<double> totalMilliseconds(const std::vector<QueryOutcome>& outcomes, Protocol protocol);

/// @brief Several detectors fed the same scans in order. Each scan is projected once with the
/// shared projection, timed, and given to every detector; entries whose feature settings are
/// identical (and do not refine with ICP) share one extraction, whose time each of them reports.
/// Each query is answered, then added (the detector's own order). The detectors are given the
/// pose the scans come with (odometry) when the caller has one, for the keyframe policy and the
/// exclusion by distance; ground truth is the caller's, matched to stamps() afterwards
/// (ground_truth.h).
class DetectorEvaluation {
 public:
  /// @brief Creates one detector per entry, each with @p projection. Throws
  /// std::invalid_argument when a database already holds keyframes (an evaluation starts from an
  /// empty database), and what LoopDetector's constructor throws.
  DetectorEvaluation(const ProjectionConfig& projection, std::vector<EvaluationEntry> entries,
                     DetectorLog log = {});
  ~DetectorEvaluation();
  DetectorEvaluation(const DetectorEvaluation&) = delete;
  DetectorEvaluation& operator=(const DetectorEvaluation&) = delete;

  /// @brief Processes one scan (@p stamp in seconds). Throws std::invalid_argument for a scan
  /// the projection rejects (nothing is recorded then).
  void process(const PointView& scan, double stamp,
               const std::optional<Eigen::Isometry3d>& pose = std::nullopt);
  /// @brief Same from a panorama built with the shared projection in @p projection_ms.
  void processPanorama(const Panorama& panorama, double stamp, double projection_ms = 0.0,
                       const std::optional<Eigen::Isometry3d>& pose = std::nullopt);

  std::size_t scans() const { return stamps_.size(); }
  std::size_t entries() const { return entries_.size(); }
  const EvaluationEntry& entry(std::size_t k) const { return entries_.at(k); }
  const std::vector<QueryOutcome>& outcomes(std::size_t k) const { return outcomes_.at(k); }
  const LoopDetector& detector(std::size_t k) const { return *detectors_.at(k); }
  /// @brief The entry whose extraction entry @p k uses (k itself when it extracts its own).
  std::size_t featureSource(std::size_t k) const { return feature_source_.at(k); }
  const std::vector<double>& stamps() const { return stamps_; }

 private:
  ProjectionConfig projection_;
  std::vector<EvaluationEntry> entries_;
  std::vector<std::unique_ptr<LoopDetector>> detectors_;
  /// Per detector: keyframe id -> scan index (ids are the detector's business).
  std::vector<std::unordered_map<uint64_t, std::size_t>> ids_;
  std::vector<std::vector<QueryOutcome>> outcomes_;
  std::vector<std::size_t> feature_source_;
  std::vector<double> stamps_;
};

/// @brief Descriptors of training panoramas for several extractors, and the vocabularies
/// trained on them (hierarchical k-means, vocabulary_training.h).
class VocabularyTrainingSet {
 public:
  /// @brief One extractor per config (FeatureConfig::validate() problems throw).
  explicit VocabularyTrainingSet(const std::vector<FeatureConfig>& extractors);
  ~VocabularyTrainingSet();
  /// @brief Extracts the features of @p panorama with every extractor and keeps the descriptors.
  void add(const Panorama& panorama);
  std::size_t images() const { return descriptors_.empty() ? 0 : descriptors_.front().size(); }
  std::size_t extractors() const { return extractors_.size(); }
  /// @brief Descriptors kept for extractor @p k.
  std::size_t descriptorCount(std::size_t k) const;
  /// @brief Trains the vocabulary of extractor @p k. Throws std::invalid_argument when there is
  /// nothing to train on.
  BowVocabulary train(std::size_t k, const VocabularyTrainingConfig& config,
                      const TrainingProgress& progress = {}) const;

 private:
  std::vector<std::unique_ptr<FeatureExtractor>> extractors_;
  std::vector<std::vector<cv::Mat>> descriptors_;  ///< per extractor, per image
};

}  // namespace ilc
