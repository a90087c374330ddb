#include "intensity_loop_closure/eval/detector_evaluation.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <optional>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "intensity_loop_closure/image/panorama_builder.h"

namespace ilc {
namespace {

double millisecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

Panorama deepCopy(const Panorama& p) {
  Panorama c = p;
  c.intensity = p.intensity.clone();
  c.raw_intensity = p.raw_intensity.clone();
  c.range = p.range.clone();
  c.points = p.points.clone();
  c.mask = p.mask.clone();
  return c;
}

/// Whether two configurations give the same features (every field of FeatureConfig).
bool sameFeatures(const FeatureConfig& a, const FeatureConfig& b) {
  const auto fast = [](const FastConfig& f) { return std::tie(f.threshold, f.nonmax_suppression); };
  const auto orb = [](const OrbConfig& o) {
    return std::tie(o.features, o.scale_factor, o.levels, o.edge_threshold, o.patch_size,
                    o.harris_score, o.pyramid);
  };
  const auto brisk = [](const BriskConfig& k) {
    return std::tie(k.detector, k.threshold, k.octaves, k.pattern_scale, k.max_features,
                    k.implementation);
  };
  const auto surf = [](const SurfConfig& f) {
    return std::tie(f.detector, f.hessian_threshold, f.octaves, f.octave_layers, f.upright,
                    f.fast_filter_size, f.max_features);
  };
  const auto learned = [](const LearnedConfig& l) {
    return std::tie(l.model_path, l.convention, l.min_probability, l.max_features, l.nms_radius,
                    l.border, l.input_multiple, l.cell_size, l.align_columns);
  };
  return a.type == b.type && fast(a.fast) == fast(b.fast) && orb(a.orb) == orb(b.orb) &&
         brisk(a.brisk) == brisk(b.brisk) && surf(a.surf) == surf(b.surf) &&
         learned(a.learned) == learned(b.learned) && a.vertical_upsample == b.vertical_upsample &&
         a.seam_padding == b.seam_padding && a.max_invalid_fraction == b.max_invalid_fraction;
}

Features copyOf(const Features& f) {
  Features c = f;
  c.descriptors = f.descriptors.clone();
  return c;
}

}  // namespace

int binaryDescriptorBits(ExtractorType type) {
  switch (type) {
    case ExtractorType::kOrb:
      return 256;
    case ExtractorType::kBrisk:
      return 512;
    case ExtractorType::kSurf:
    case ExtractorType::kLearned:
      break;
  }
  return 0;
}

std::string configurationName(const LoopDetectorConfig& config) {
  std::string extractor = "learned";
  if (config.features.type != ExtractorType::kLearned) {
    extractor = toString(config.features.type);
    for (char& ch : extractor) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
    extractor = "FAST-" + extractor;
  }
  return extractor + (config.index == IndexType::kHbst ? "-HBST" : "-BoW") +
         (config.bev.enabled ? "+BEV" : "");
}

std::vector<EvaluationEntry> paperSweep(const LoopDetectorConfig& base,
                                        const std::string& learned_model) {
  struct Row {
    ExtractorType extractor;
    IndexType index;
  };
  // Sec. V, in the paper's order.
  const Row rows[] = {
      {ExtractorType::kOrb, IndexType::kHbst}, {ExtractorType::kBrisk, IndexType::kHbst},
      {ExtractorType::kOrb, IndexType::kBow},  {ExtractorType::kLearned, IndexType::kBow},
      {ExtractorType::kSurf, IndexType::kBow},
  };
  std::vector<EvaluationEntry> out;
  for (const Row& row : rows) {
    EvaluationEntry e;
    e.detector = base;
    if (base.features.type != row.extractor) {
      e.detector.features = FeatureConfig::paperPreset(row.extractor);
      // Hamming thresholds are in bits: scale them with the descriptor length (the paper gives
      // HBST's 25 bits for 256-bit ORB only). Measured on the simulated short drive, BRISK with
      // ORB's 25 / 64 bits reaches max F1 0.17 (retrieval) and 0.08 (verified); with 50 / 128
      // bits 0.63 and 0.76.
      const int from = binaryDescriptorBits(base.features.type);
      const int to = binaryDescriptorBits(row.extractor);
      if (from > 0 && to > 0 && from != to) {
        e.detector.hbst.match_distance = e.detector.hbst.match_distance *
                                         static_cast<uint32_t>(to) / static_cast<uint32_t>(from);
      }
    }
    if (row.extractor == ExtractorType::kLearned && !learned_model.empty()) {
      e.detector.features.learned.model_path = learned_model;
    }
    e.detector.index = row.index;
    e.detector.vocabulary_path.clear();
    e.detector.bev.enabled = false;  // the paper's: panoramas only
    e.name = configurationName(e.detector);
    out.push_back(std::move(e));
  }
  // Beyond the paper: the first with the bird's-eye view (the package's configuration).
  EvaluationEntry bev = out.front();
  bev.detector.bev = base.bev;
  bev.detector.bev.enabled = true;
  bev.name = configurationName(bev.detector);
  out.push_back(std::move(bev));
  return out;
}

std::string vocabularyKey(ExtractorType type) { return toString(type); }

std::string toString(Protocol protocol) {
  return protocol == Protocol::kRetrieval ? "retrieval" : "verified";
}

std::vector<QueryRecord> toRecords(const std::vector<QueryOutcome>& outcomes, Protocol protocol,
                                   bool verification) {
  std::vector<QueryRecord> records;
  records.reserve(outcomes.size());
  const bool by_inliers = protocol == Protocol::kVerified && verification;
  for (const QueryOutcome& o : outcomes) {
    QueryRecord r;
    r.query = o.query;
    if (by_inliers) {
      r.has_candidate = o.accepted;
      r.match = o.accepted_match;
      r.score = static_cast<double>(o.inliers);
    } else {
      r.has_candidate = o.retrieved;
      r.match = o.retrieved_match;
      r.score = o.retrieval_score;
    }
    records.push_back(r);
  }
  return records;
}

std::vector<double> totalMilliseconds(const std::vector<QueryOutcome>& outcomes,
                                      Protocol protocol) {
  std::vector<double> ms;
  ms.reserve(outcomes.size());
  for (const QueryOutcome& o : outcomes) {
    ms.push_back(protocol == Protocol::kRetrieval ? o.timings.total_ms - o.timings.verification_ms
                                                  : o.timings.total_ms);
  }
  return ms;
}

DetectorEvaluation::DetectorEvaluation(const ProjectionConfig& projection,
                                       std::vector<EvaluationEntry> entries, DetectorLog log)
    : projection_(projection), entries_(std::move(entries)) {
  for (EvaluationEntry& e : entries_) {
    e.detector.projection = projection_;
    e.detector.read_only = false;
    detectors_.push_back(std::make_unique<LoopDetector>(e.detector, log));
    if (detectors_.back()->size() != 0)
      throw std::invalid_argument("the database of '" + e.name + "' (" + e.detector.database_dir +
                                  ") already holds " + std::to_string(detectors_.back()->size()) +
                                  " keyframes; an evaluation needs an empty one");
  }
  ids_.resize(entries_.size());
  outcomes_.resize(entries_.size());
  // Entries with the same features share one extraction (ICP needs the scan's own cloud, which
  // processFeatures() does not carry, so those extract for themselves).
  for (std::size_t k = 0; k < entries_.size(); ++k) {
    feature_source_.push_back(k);
    if (entries_[k].detector.icp.enabled) continue;
    for (std::size_t j = 0; j < k; ++j) {
      if (feature_source_[j] == j && !entries_[j].detector.icp.enabled &&
          sameFeatures(entries_[j].detector.features, entries_[k].detector.features)) {
        feature_source_[k] = j;
        break;
      }
    }
  }
}

DetectorEvaluation::~DetectorEvaluation() = default;

void DetectorEvaluation::process(const PointView& scan, double stamp,
                                 const std::optional<Eigen::Isometry3d>& pose) {
  const auto start = std::chrono::steady_clock::now();
  const Panorama panorama = PanoramaBuilder(projection_).build(scan);
  processPanorama(panorama, stamp, millisecondsSince(start), pose);
}

void DetectorEvaluation::processPanorama(const Panorama& panorama, double stamp,
                                         double projection_ms,
                                         const std::optional<Eigen::Isometry3d>& pose) {
  const std::size_t index = stamps_.size();
  // Features extracted once for every group of entries that share them.
  std::vector<std::optional<Features>> shared(detectors_.size());
  std::vector<double> shared_ms(detectors_.size(), 0.0);
  // Per source: the bird's-eye settings, the features and their milliseconds.
  std::vector<std::optional<std::pair<std::string, std::pair<BevFeatures, double>>>> shared_bev(
      detectors_.size());
  for (std::size_t k = 0; k < detectors_.size(); ++k) {
    const std::size_t source = feature_source_[k];
    if (source == k || shared[source]) continue;
    const auto start = std::chrono::steady_clock::now();
    shared[source] = detectors_[source]->extract(panorama);
    shared_ms[source] = millisecondsSince(start);
  }
  for (std::size_t k = 0; k < detectors_.size(); ++k) {
    const std::size_t source = feature_source_[k];
    DetectionResult r;
    if (shared[source]) {
      // Each detector gets its own copy: none can see what another did to them.
      // The bird's-eye features too, once for the entries of one source with the same
      // bird's-eye settings (a verified row and its retrieval-only twin).
      BevFeatures bev;
      double bev_ms = 0.0;
      const BevConfig& bc = entries_[k].detector.bev;
      if (bc.enabled) {
        auto& cached = shared_bev[source];
        if (!cached || cached->first != bc.toString()) {
          const auto start = std::chrono::steady_clock::now();
          BevFeatures made = detectors_[k]->extractBev(panorama);
          cached.emplace(bc.toString(), std::make_pair(std::move(made), millisecondsSince(start)));
        }
        bev = copyOf(cached->second.first);
        bev_ms = cached->second.second;
      }
      r = detectors_[k]->processFeatures(copyOf(*shared[source]), std::move(bev), stamp, pose);
      r.timings.extraction_ms = shared_ms[source] + bev_ms;
      r.timings.total_ms += shared_ms[source] + bev_ms;
    } else {
      r = detectors_[k]->processPanorama(deepCopy(panorama), stamp, pose);
    }
    if (r.inserted) ids_[k][r.keyframe_id] = index;
    QueryOutcome o;
    o.query = index;
    o.stamp = stamp;
    o.keypoints = r.keypoints;
    o.candidates = r.candidates.size();
    o.timings = r.timings;
    o.timings.projection_ms = projection_ms;
    o.timings.total_ms += projection_ms;
    const auto scanOf = [&](uint64_t id) {
      const auto it = ids_[k].find(id);
      if (it == ids_[k].end())
        throw std::logic_error("'" + entries_[k].name + "' returned keyframe " +
                               std::to_string(id) + ", which it was never given");
      return it->second;
    };
    // Candidates come best retrieval score first (LoopDetector's contract).
    if (!r.candidates.empty()) {
      o.retrieved = true;
      o.retrieved_match = scanOf(r.candidates.front().match_id);
      o.retrieval_score = r.candidates.front().score;
    }
    // The best accepted, as the detector orders its closures (closure_order: the most inliers,
    // or the nearest of those with enough of them), then the better retrieval score. Its inliers
    // are the query's score, so that a threshold above them leaves the query without a match
    // (never an optimistic one).
    int most = 0;
    for (const LoopCandidate& c : r.candidates) {
      if (c.accepted) most = std::max(most, c.inliers);
    }
    const ClosureRanking ranking = entries_[k].detector.closureRanking(most);
    const auto better = [&](const LoopCandidate& c, const LoopCandidate& b) {
      const double dc = c.transform.translation().norm();
      const double db = b.transform.translation().norm();
      if (ranking.before(c.inliers, dc, b.inliers, db)) return true;
      if (ranking.before(b.inliers, db, c.inliers, dc)) return false;
      return c.score > b.score;
    };
    const LoopCandidate* best = nullptr;
    for (const LoopCandidate& c : r.candidates) {
      if (c.accepted && (best == nullptr || better(c, *best))) best = &c;
    }
    if (best != nullptr) {
      o.accepted = true;
      o.accepted_match = scanOf(best->closure_match_id);
      o.accepted_score = best->score;
      o.inliers = best->inliers;
      o.accepted_transform = best->transform;
    }
    if (entries_[k].detector.verification) {
      for (LoopClosure& c : r.loop_closures) {
        const std::size_t match = scanOf(c.match_id);
        const std::size_t query = scanOf(c.query_id);
        o.closures.push_back({match, query, std::move(c)});
      }
    }
    outcomes_[k].push_back(o);
  }
  stamps_.push_back(stamp);
}

VocabularyTrainingSet::VocabularyTrainingSet(const std::vector<FeatureConfig>& extractors) {
  for (const FeatureConfig& c : extractors) extractors_.push_back(createFeatureExtractor(c));
  descriptors_.resize(extractors_.size());
}

VocabularyTrainingSet::~VocabularyTrainingSet() = default;

void VocabularyTrainingSet::add(const Panorama& panorama) {
  for (std::size_t k = 0; k < extractors_.size(); ++k) {
    descriptors_[k].push_back(extractors_[k]->extract(panorama).descriptors);
  }
}

std::size_t VocabularyTrainingSet::descriptorCount(std::size_t k) const {
  std::size_t n = 0;
  for (const cv::Mat& d : descriptors_.at(k)) n += static_cast<std::size_t>(d.rows);
  return n;
}

BowVocabulary VocabularyTrainingSet::train(std::size_t k, const VocabularyTrainingConfig& config,
                                           const TrainingProgress& progress) const {
  if (descriptorCount(k) == 0)
    throw std::invalid_argument("no " + extractors_.at(k)->name() +
                                " descriptors to train a vocabulary on (" +
                                std::to_string(images()) + " training scans)");
  return trainVocabulary(descriptors_[k], config, progress);
}

}  // namespace ilc
