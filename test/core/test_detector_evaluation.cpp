// The evaluation harness: the paper's five configurations, the records judged under each
// protocol, and detectors run in lockstep over simulated scans, a sequence seen twice so that
// every scan of the second pass has its exact twin in the first.
#include <gtest/gtest.h>

#include <filesystem>
#include <vector>

#include "intensity_loop_closure/eval/detector_evaluation.h"
#include "intensity_loop_closure/image/cloud_decoder.h"
#include "intensity_loop_closure/image/panorama_builder.h"
#include "intensity_loop_closure/sim/sim_output.h"
#include "intensity_loop_closure/sim/sim_sequence.h"
#include "test_data.h"

namespace ilc {
namespace {

TEST(PaperSweep, FiveConfigurationsInThePapersOrderThenTheBirdsEyeView) {
  LoopDetectorConfig base;
  base.features.vertical_upsample = 2;  // as config/loop_closure.yaml for ORB
  base.exclusion_window = 77;
  base.bev.enabled = true;  // as config/loop_closure.yaml
  base.bev.levels = 2;
  const std::vector<EvaluationEntry> sweep = paperSweep(base, "/models/m.onnx");
  ASSERT_EQ(sweep.size(), 6U);
  // The paper's five on panoramas only; the sixth is the first with the base's bird's-eye view.
  for (std::size_t k = 0; k < 5; ++k) EXPECT_FALSE(sweep[k].detector.bev.enabled);
  EXPECT_EQ(sweep[5].name, "FAST-ORB-HBST+BEV");
  EXPECT_TRUE(sweep[5].detector.bev.enabled);
  EXPECT_EQ(sweep[5].detector.bev.levels, 2);
  EXPECT_EQ(sweep[5].detector.features.type, ExtractorType::kOrb);
  EXPECT_EQ(sweep[5].detector.index, IndexType::kHbst);
  base.bev.enabled = false;
  EXPECT_EQ(paperSweep(base, "/models/m.onnx")[5].name, "FAST-ORB-HBST+BEV");
  const std::vector<std::string> names = {"FAST-ORB-HBST", "FAST-BRISK-HBST", "FAST-ORB-BoW",
                                          "learned-BoW", "FAST-SURF-BoW"};
  const std::vector<ExtractorType> types = {ExtractorType::kOrb, ExtractorType::kBrisk,
                                            ExtractorType::kOrb, ExtractorType::kLearned,
                                            ExtractorType::kSurf};
  const std::vector<IndexType> indexes = {IndexType::kHbst, IndexType::kHbst, IndexType::kBow,
                                          IndexType::kBow, IndexType::kBow};
  for (std::size_t k = 0; k < 5; ++k) {
    SCOPED_TRACE(names[k]);
    EXPECT_EQ(sweep[k].name, names[k]);
    EXPECT_EQ(configurationName(sweep[k].detector), names[k]);
    EXPECT_EQ(sweep[k].detector.features.type, types[k]);
    EXPECT_EQ(sweep[k].detector.index, indexes[k]);
    EXPECT_EQ(sweep[k].detector.exclusion_window, 77);
    EXPECT_TRUE(sweep[k].detector.vocabulary_path.empty());
  }
  // ORB keeps the base's feature settings, the others get the paper's presets.
  EXPECT_EQ(sweep[0].detector.features.vertical_upsample, 2);
  EXPECT_EQ(sweep[2].detector.features.vertical_upsample, 2);
  EXPECT_EQ(sweep[1].detector.features.vertical_upsample, 1);
  EXPECT_EQ(sweep[3].detector.features.learned.model_path, "/models/m.onnx");
  // Bits scale with the descriptor: BRISK has 512, ORB 256.
  EXPECT_EQ(sweep[0].detector.hbst.match_distance, base.hbst.match_distance);
  EXPECT_EQ(sweep[1].detector.hbst.match_distance, 2 * base.hbst.match_distance);
  // The matcher's threshold is per 256 bits: it follows BRISK's length by itself.
  EXPECT_EQ(sweep[1].detector.matcher.max_hamming, base.matcher.max_hamming);
  EXPECT_EQ(sweep[4].detector.matcher.max_hamming, base.matcher.max_hamming);
  EXPECT_EQ(binaryDescriptorBits(ExtractorType::kBrisk), 512);
  EXPECT_EQ(binaryDescriptorBits(ExtractorType::kSurf), 0);
  EXPECT_EQ(vocabularyKey(ExtractorType::kLearned), "learned");
}

TEST(EvaluationRecords, EachProtocolJudgesItsCandidate) {
  std::vector<QueryOutcome> out(3);
  for (std::size_t i = 0; i < 3; ++i) out[i].query = i;
  out[1].retrieved = true;  // best retrieved: 0 (score 0.4); verification preferred nothing
  out[1].retrieved_match = 0;
  out[1].retrieval_score = 0.4;
  out[2].retrieved = true;  // best retrieved 0, but verification accepted 1 with 31 inliers
  out[2].retrieved_match = 0;
  out[2].retrieval_score = 0.5;
  out[2].accepted = true;
  out[2].accepted_match = 1;
  out[2].accepted_score = 0.3;
  out[2].inliers = 31;
  out[2].timings.total_ms = 10.0;
  out[2].timings.verification_ms = 4.0;

  const auto retrieval = toRecords(out, Protocol::kRetrieval, true);
  ASSERT_EQ(retrieval.size(), 3U);
  EXPECT_FALSE(retrieval[0].has_candidate);
  EXPECT_TRUE(retrieval[1].has_candidate);
  EXPECT_EQ(retrieval[1].match, 0U);
  EXPECT_EQ(retrieval[1].score, 0.4);
  EXPECT_EQ(retrieval[2].match, 0U);
  EXPECT_EQ(retrieval[2].score, 0.5);

  const auto verified = toRecords(out, Protocol::kVerified, true);
  EXPECT_FALSE(verified[1].has_candidate);  // rejected by verification
  EXPECT_TRUE(verified[2].has_candidate);
  EXPECT_EQ(verified[2].match, 1U);
  EXPECT_EQ(verified[2].score, 31.0);  // swept by inliers

  // Without verification every candidate counts as accepted: the retrieval records.
  const auto unverified = toRecords(out, Protocol::kVerified, false);
  EXPECT_TRUE(unverified[1].has_candidate);
  EXPECT_EQ(unverified[2].match, 0U);
  EXPECT_EQ(unverified[2].score, 0.5);

  EXPECT_EQ(totalMilliseconds(out, Protocol::kVerified)[2], 10.0);
  EXPECT_EQ(totalMilliseconds(out, Protocol::kRetrieval)[2], 6.0);
}

// Simulated OS1-64 scans of the short route, projected with the os1-64 preset.
class LockstepTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    SequenceConfig c;
    c.lidar = lidarPreset("os1-64");
    c.route = namedRoute("short");
    c.max_scans = kScans;
    SequenceSimulator seq(c);
    for (std::size_t k = 0; k < kScans; ++k) {
      SimScan s;
      seq.render(k, s);
      const PackedCloud cloud = packCloud(s, c.lidar);
      clouds_.push_back(decodeCloud(cloud.raw(), DecodeOptions{}));
      stamps_.push_back(seq.scanStamp(k));
      positions_.emplace_back(seq.poseAt(seq.scanStamp(k)).translation());
    }
  }

  static constexpr std::size_t kScans = 12;
  static inline std::vector<PointBuffer> clouds_;
  static inline std::vector<double> stamps_;
  static inline ScanPositions positions_;
};

TEST_F(LockstepTest, SecondPassFindsItsTwinAndRetrievalDoesNotDependOnVerification) {
  // The 12 scans, then the same 12 again (a revisit along the very same path): with a window of
  // 11, scan 12 + k may only return scans up to k, and its twin k is identical.
  const ProjectionConfig projection = test::sensorPreset("os1-64");
  LoopDetectorConfig verified;
  verified.exclusion_window = static_cast<int>(kScans) - 1;
  LoopDetectorConfig retrieval_only = verified;
  retrieval_only.verification = false;
  LoopDetectorConfig brisk = retrieval_only;
  brisk.features = FeatureConfig::paperPreset(ExtractorType::kBrisk);
  DetectorEvaluation evaluation(projection,
                                {{"on", verified}, {"off", retrieval_only}, {"brisk", brisk}});
  // The two ORB entries share one extraction; BRISK extracts its own.
  EXPECT_EQ(evaluation.featureSource(0), 0U);
  EXPECT_EQ(evaluation.featureSource(1), 0U);
  EXPECT_EQ(evaluation.featureSource(2), 2U);
  ScanPositions positions;
  for (int pass = 0; pass < 2; ++pass) {
    for (std::size_t k = 0; k < kScans; ++k) {
      evaluation.process(clouds_[k].view(), stamps_[k] + 100.0 * pass);
      positions.push_back(positions_[k]);
    }
  }
  ASSERT_EQ(evaluation.scans(), 2 * kScans);
  ASSERT_EQ(evaluation.entries(), 3U);
  EXPECT_EQ(evaluation.detector(0).size(), 2 * kScans);
  const auto& on = evaluation.outcomes(0);
  const auto& off = evaluation.outcomes(1);
  for (std::size_t i = 0; i < 2 * kScans; ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(on[i].query, i);
    EXPECT_GT(on[i].keypoints, 100U);
    EXPECT_GT(on[i].timings.projection_ms, 0.0);
    EXPECT_EQ(on[i].timings.projection_ms, off[i].timings.projection_ms);  // projected once
    EXPECT_EQ(on[i].timings.extraction_ms, off[i].timings.extraction_ms);  // extracted once
    EXPECT_EQ(on[i].keypoints, off[i].keypoints);
    EXPECT_NE(on[i].timings.extraction_ms, evaluation.outcomes(2)[i].timings.extraction_ms);
    // Retrieval is the same whether or not verification follows.
    EXPECT_EQ(on[i].retrieved, off[i].retrieved);
    EXPECT_EQ(on[i].retrieved_match, off[i].retrieved_match);
    EXPECT_EQ(on[i].retrieval_score, off[i].retrieval_score);
    EXPECT_EQ(on[i].candidates, off[i].candidates);
    EXPECT_EQ(off[i].inliers, 0);  // nothing was verified (not a timing: timings vary)
    if (i < kScans) {
      EXPECT_FALSE(on[i].retrieved);  // everything earlier is inside the window
      continue;
    }
    const std::size_t twin = i - kScans;
    if (twin > 0) {
      // The twin and the scan before it are retrievable; the twin wins with every descriptor.
      EXPECT_TRUE(on[i].retrieved);
      EXPECT_EQ(on[i].retrieved_match, twin);
      EXPECT_EQ(on[i].retrieval_score, 1.0);
      EXPECT_TRUE(on[i].accepted);
      EXPECT_EQ(on[i].accepted_match, twin);
      EXPECT_GE(on[i].inliers, verified.verifier.min_inliers);
      EXPECT_TRUE(off[i].accepted);
      EXPECT_EQ(off[i].inliers, 0);
    } else {
      EXPECT_EQ(on[i].retrieved_match, 0U);  // scan 12 may only see scan 0, its twin
    }
  }
  // Every query of the second pass has a true loop (its twin, 0 m away) and finds it.
  LoopTruthConfig truth;
  truth.exclusion_window = verified.exclusion_window;
  for (const Protocol p : {Protocol::kRetrieval, Protocol::kVerified}) {
    const PrSummary s = summarisePrCurve(computePrCurve(toRecords(on, p, true), positions, truth));
    EXPECT_EQ(s.queries_with_loop, kScans);
    EXPECT_EQ(s.max_f1, 1.0);
    EXPECT_EQ(s.recall_at_100_precision, 1.0);
  }
}

TEST_F(LockstepTest, RejectsADatabaseThatIsNotEmptyAndTrainsVocabularies) {
  const ProjectionConfig projection = test::sensorPreset("os1-64");
  VocabularyTrainingSet set({FeatureConfig::paperPreset(ExtractorType::kOrb),
                             FeatureConfig::paperPreset(ExtractorType::kSurf)});
  const PanoramaBuilder builder(projection);
  for (std::size_t k = 0; k < 4; ++k) set.add(builder.build(clouds_[k].view()));
  EXPECT_EQ(set.images(), 4U);
  EXPECT_EQ(set.extractors(), 2U);
  EXPECT_GT(set.descriptorCount(0), 400U);
  EXPECT_GT(set.descriptorCount(1), 400U);
  VocabularyTrainingConfig vc;
  vc.branching = 4;
  vc.levels = 2;
  const BowVocabulary voc = set.train(0, vc);
  EXPECT_EQ(voc.wordCount(), 16U);  // 4 x 4 leaves from several hundred descriptors
  const std::string file = ::testing::TempDir() + "/ilc_deval_orb.voc";
  voc.save(file);

  // A BoW configuration on that vocabulary, in a database folder used twice.
  LoopDetectorConfig c;
  c.index = IndexType::kBow;
  c.vocabulary_path = file;
  c.database_dir = ::testing::TempDir() + "/ilc_deval_db";
  std::filesystem::remove_all(c.database_dir);
  {
    DetectorEvaluation first(projection, {{"bow", c}});
    first.process(clouds_[0].view(), stamps_[0]);
    EXPECT_EQ(first.outcomes(0).size(), 1U);
  }
  EXPECT_THROW(DetectorEvaluation(projection, {{"bow", c}}), std::invalid_argument);
  std::filesystem::remove_all(c.database_dir);
  std::filesystem::remove(file);
}

}  // namespace
}  // namespace ilc
