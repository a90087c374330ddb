// libFuzzer target for the decoders of what the package reads back from disk: a keyframe row's
// features and bird's-eye features (SQLite blobs), the index snapshot's payload, an HBST tree and a bag-of-words
// vocabulary. The first byte picks the decoder; the rest is its input. The HBST tree and the
// vocabulary sit in a checksummed envelope, which random bytes never pass, so the harness wraps
// the bytes in a valid envelope: the fuzzer explores the decoders, not CRC-32. Any crash, leak
// or sanitizer report is a bug; the only exceptions allowed are the documented ones
// (FormatError for a malformed input, std::invalid_argument for parameters that fail
// validation).
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "intensity_loop_closure/common/binary_io.h"
#include "intensity_loop_closure/features/bev_features.h"
#include "intensity_loop_closure/index/bow/bow_vocabulary.h"
#include "intensity_loop_closure/index/hbst/hbst_index.h"
#include "intensity_loop_closure/store/database_snapshot.h"
#include "intensity_loop_closure/store/keyframe_store.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::vector<uint8_t> body(data + 1, data + size);
  try {
    switch (data[0] % 5) {
      case 0:
        ilc::decodeFeatures(body, "fuzz keyframe");
        break;
      case 1:
        ilc::decodeIndexSnapshot(body.data(), body.size(), "fuzz snapshot");
        break;
      case 2: {
        static constexpr char kHbstMagic[9] = "ILCHBST1";  // hbst_index.cpp's, version 1
        const std::vector<uint8_t> file = ilc::makeEnvelope(kHbstMagic, 1, body);
        const ilc::HbstIndex index = ilc::HbstIndex::deserialise(file, "fuzz hbst");
        (void)index.descriptorCount();
        break;
      }
      case 3: {
        const ilc::BevFeatures f = ilc::decodeBevFeatures(body, "fuzz bird's-eye features");
        (void)f.size();
        break;
      }
      default: {
        const std::vector<uint8_t> file =
            ilc::makeEnvelope(ilc::BowVocabulary::kMagic, ilc::BowVocabulary::kVersion, body);
        const ilc::BowVocabulary v = ilc::BowVocabulary::fromBytes(file, "fuzz vocabulary");
        (void)v.wordCount();
        break;
      }
    }
  } catch (const ilc::FormatError&) {
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
