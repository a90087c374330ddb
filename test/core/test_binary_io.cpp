#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "intensity_loop_closure/common/binary_io.h"

namespace ilc {
namespace {

std::string tempPath(const std::string& name) {
  return ::testing::TempDir() + "/ilc_binary_io_" + name + "_" + std::to_string(::getpid());
}

TEST(Crc32, MatchesTheStandardCheckValue) {
  // The CRC-32/ISO-HDLC check value of "123456789".
  EXPECT_EQ(crc32("123456789", 9), 0xCBF43926U);
  // Checksumming in pieces gives the same value.
  EXPECT_EQ(crc32("6789", 4, crc32("12345", 5)), 0xCBF43926U);
  EXPECT_EQ(crc32("", 0), 0U);
  // An empty part leaves the CRC as it is (zlib alone would return 0 for a null buffer).
  EXPECT_EQ(crc32(nullptr, 0, 0xCBF43926U), 0xCBF43926U);
}

/// The CRC-32 definition bit by bit (reflected polynomial 0xEDB88320, pre- and post-inverted):
/// the reference crc32() (zlib now, slicing-by-8 before) must equal on every buffer, so every
/// file written by an earlier version keeps a valid checksum.
uint32_t bitwiseCrc32(const std::vector<uint8_t>& bytes, uint32_t crc = 0) {
  uint32_t c = ~crc;
  for (const uint8_t b : bytes) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c & 1U) != 0U ? 0xEDB88320U ^ (c >> 1U) : c >> 1U;
  }
  return ~c;
}

TEST(Crc32, EqualsTheBitwiseDefinitionOnBuffersOfEveryLengthAndInPieces) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> byte(0, 255);
  for (std::size_t size : {1U, 3U, 7U, 8U, 9U, 15U, 16U, 17U, 63U, 64U, 65U, 1000U, 65537U}) {
    std::vector<uint8_t> bytes(size);
    for (auto& b : bytes) b = static_cast<uint8_t>(byte(rng));
    const uint32_t expected = bitwiseCrc32(bytes);
    EXPECT_EQ(crc32(bytes.data(), bytes.size()), expected) << size << " bytes";
    const std::size_t half = size / 3;
    EXPECT_EQ(crc32(bytes.data() + half, size - half, crc32(bytes.data(), half)), expected)
        << size << " bytes in two pieces";
  }
}

TEST(BinaryReaderWriter, RoundTripsValuesStringsAndVectors) {
  BinaryWriter out;
  out.put<uint32_t>(7);
  out.put<double>(-2.5);
  out.putString("hello");
  out.putVector(std::vector<uint16_t>{1, 2, 65535});
  BinaryReader in(out.buffer(), "buffer");
  EXPECT_EQ(in.get<uint32_t>(), 7U);
  EXPECT_EQ(in.get<double>(), -2.5);
  EXPECT_EQ(in.getString(), "hello");
  EXPECT_EQ(in.getVector<uint16_t>(10), (std::vector<uint16_t>{1, 2, 65535}));
  EXPECT_EQ(in.remaining(), 0U);
  EXPECT_THROW(in.get<uint8_t>(), FormatError);
}

TEST(BinaryReaderWriter, RejectsOversizedLengths) {
  BinaryWriter out;
  out.put<uint64_t>(1000000);  // a vector length far beyond the data
  BinaryReader in(out.buffer(), "buffer");
  try {
    in.getVector<float>(1U << 30);
    FAIL() << "expected FormatError";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("does not fit"), std::string::npos) << e.what();
  }
}

TEST(Envelope, RoundTripsAndRejectsDamage) {
  const std::string path = tempPath("env");
  const std::vector<uint8_t> payload = {1, 2, 3, 4, 5, 6, 7, 8, 9};
  saveEnvelope(path, "ILCTEST1", 3, payload);
  uint32_t version = 0;
  EXPECT_EQ(loadEnvelope(path, "ILCTEST1", 3, &version), payload);
  EXPECT_EQ(version, 3U);
  // Wrong magic, too new a version.
  EXPECT_THROW(loadEnvelope(path, "ILCOTHER", 3), FormatError);
  EXPECT_THROW(loadEnvelope(path, "ILCTEST1", 2), FormatError);

  std::vector<uint8_t> bytes = readFile(path);
  // Every truncation is rejected.
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(n));
    EXPECT_THROW(openEnvelope(cut, "ILCTEST1", 3, "cut"), FormatError) << "length " << n;
  }
  // Every single flipped bit is rejected (magic, version, size or checksum).
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    std::vector<uint8_t> bad = bytes;
    bad[i] = static_cast<uint8_t>(bad[i] ^ 0x10U);
    EXPECT_THROW(openEnvelope(bad, "ILCTEST1", 3, "bad"), FormatError) << "byte " << i;
  }
  std::remove(path.c_str());
}

TEST(AtomicWrite, ReplacesTheFileAndLeavesNoTemporary) {
  const std::string path = tempPath("atomic");
  writeFileAtomic(path, {1, 2, 3});
  writeFileAtomic(path, {4, 5});
  EXPECT_EQ(readFile(path), (std::vector<uint8_t>{4, 5}));
  EXPECT_THROW(readFile(path + ".tmp." + std::to_string(::getpid())), IoError);
  EXPECT_THROW(writeFileAtomic("/nonexistent-dir/x", {1}), IoError);
  std::remove(path.c_str());
}

TEST(AtomicWrite, UnfinishedTemporariesAreRemovedAndNothingElse) {
  // What killed writers left: two temporaries of `path`; beside them files that are not.
  const std::string path = tempPath("unfinished");
  writeFileAtomic(path, {1, 2, 3});
  writeFileAtomic(path + ".tmp.11", std::vector<uint8_t>(100, 7));
  writeFileAtomic(path + ".tmp.12", std::vector<uint8_t>(20, 7));
  writeFileAtomic(path + ".tmpx", {1});
  writeFileAtomic(path + "2.tmp.13", {1});
  std::size_t count = 0;
  EXPECT_EQ(removeUnfinishedWrites(path, &count), 120U);
  EXPECT_EQ(count, 2U);
  EXPECT_THROW(readFile(path + ".tmp.11"), IoError);
  EXPECT_THROW(readFile(path + ".tmp.12"), IoError);
  EXPECT_EQ(readFile(path), (std::vector<uint8_t>{1, 2, 3}));
  EXPECT_EQ(readFile(path + ".tmpx").size(), 1U);
  EXPECT_EQ(readFile(path + "2.tmp.13").size(), 1U);
  EXPECT_EQ(removeUnfinishedWrites(path, &count), 0U);
  EXPECT_EQ(count, 0U);
  for (const char* rest : {"", ".tmpx", "2.tmp.13"}) std::remove((path + rest).c_str());
}

}  // namespace
}  // namespace ilc
