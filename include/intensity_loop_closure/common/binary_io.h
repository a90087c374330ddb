#pragma once
/// @file binary_io.h
/// @brief Bounds-checked binary serialisation, CRC-32, and the checksummed file envelope that every
/// file format of the package uses (magic number, version, payload, checksum; atomic writes).

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

// Every format of the package is little-endian and is written by copying values as the host
// holds them: a big-endian host would write files no other machine reads. Refuse to build there
// rather than write them (byte swapping in BinaryWriter/BinaryReader would be the port).
#if defined(__BYTE_ORDER__) && defined(__ORDER_LITTLE_ENDIAN__)
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "intensity_loop_closure's file formats need a little-endian host");
#endif

namespace ilc {

/// @brief A file or buffer is truncated, corrupted, of another kind or of an unsupported version.
class FormatError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// @brief An operating-system level I/O failure (cannot open, write, rename, fsync).
class IoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// @brief CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320) of @p size bytes, eight bytes
/// per step (slicing-by-8 tables).
/// @param crc previous value, to checksum data given in pieces (0 to start).
uint32_t crc32(const void* data, std::size_t size, uint32_t crc = 0);

/// @brief Appends little-endian plain values to a growing byte buffer.
class BinaryWriter {
 public:
  /// @brief Appends the bytes of a trivially copyable value.
  template <typename T>
  void put(const T& value) {
    static_assert(std::is_trivially_copyable<T>::value, "put() takes trivially copyable values");
    putBytes(&value, sizeof(T));
  }
  /// @brief Appends raw bytes.
  void putBytes(const void* data, std::size_t size);
  /// @brief Appends a length-prefixed (uint32) string.
  void putString(const std::string& text);
  /// @brief Appends a length-prefixed (uint64) vector of trivially copyable values.
  template <typename T>
  void putVector(const std::vector<T>& values) {
    static_assert(std::is_trivially_copyable<T>::value,
                  "putVector() takes trivially copyable values");
    put<uint64_t>(values.size());
    putBytes(values.data(), values.size() * sizeof(T));
  }
  /// @brief Reserves capacity for @p bytes more bytes.
  void reserve(std::size_t bytes) { buffer_.reserve(buffer_.size() + bytes); }
  const std::vector<uint8_t>& buffer() const { return buffer_; }
  /// @brief Moves the buffer out; the writer is empty afterwards.
  std::vector<uint8_t> release() { return std::move(buffer_); }

 private:
  std::vector<uint8_t> buffer_;
};

/// @brief Reads values written by BinaryWriter; every read is bounds-checked and a short buffer
/// raises FormatError naming @p what and the offset.
class BinaryReader {
 public:
  BinaryReader(const uint8_t* data, std::size_t size, std::string what)
      : data_(data), size_(size), what_(std::move(what)) {}
  explicit BinaryReader(const std::vector<uint8_t>& bytes, std::string what)
      : BinaryReader(bytes.data(), bytes.size(), std::move(what)) {}

  template <typename T>
  T get() {
    static_assert(std::is_trivially_copyable<T>::value, "get() takes trivially copyable values");
    T value;
    getBytes(&value, sizeof(T));
    return value;
  }
  /// @brief Copies @p size bytes out, or throws FormatError when fewer remain.
  void getBytes(void* out, std::size_t size) {
    const uint8_t* src = take(size);
    if (size > 0) std::memcpy(out, src, size);
  }
  /// @brief Returns a pointer to the next @p size bytes and skips them (zero-copy bulk reads).
  /// Inline: the decoders read a few bytes at a time.
  const uint8_t* take(std::size_t size) {
    if (size > remaining()) failTruncated(size);
    const uint8_t* here = data_ + position_;
    position_ += size;
    return here;
  }
  /// @brief Reads a length-prefixed string of at most @p max_length bytes.
  std::string getString(std::size_t max_length = 1 << 20);
  /// @brief Reads a length-prefixed vector of at most @p max_count elements.
  template <typename T>
  std::vector<T> getVector(std::size_t max_count) {
    static_assert(std::is_trivially_copyable<T>::value,
                  "getVector() takes trivially copyable values");
    const auto count = get<uint64_t>();
    if (count > max_count || count > remaining() / sizeof(T)) {
      fail("vector of " + std::to_string(count) + " elements does not fit");
    }
    std::vector<T> values(static_cast<std::size_t>(count));
    getBytes(values.data(), values.size() * sizeof(T));
    return values;
  }
  std::size_t remaining() const { return size_ - position_; }
  std::size_t position() const { return position_; }
  /// @brief Throws FormatError("<what>: <message> (at byte N)").
  [[noreturn]] void fail(const std::string& message) const;

 private:
  [[noreturn]] void failTruncated(std::size_t size) const;

  const uint8_t* data_;
  std::size_t size_;
  std::size_t position_ = 0;
  std::string what_;
};

/// @brief Reads a whole file. Throws IoError when it cannot be opened or read.
std::vector<uint8_t> readFile(const std::string& path);

/// @brief Writes @p bytes to @p path atomically: a temporary file in the same directory is written,
/// flushed to disk (fsync), then renamed over @p path, so a reader sees the old or the new file,
/// never a partial one. Throws IoError.
void writeFileAtomic(const std::string& path, const std::vector<uint8_t>& bytes);

/// @brief Removes the temporary files that interrupted writeFileAtomic() calls for @p path left
/// beside it (`<path>.tmp.<pid>`: a process killed while writing). Only the one process that
/// writes @p path may call it (e.g. the holder of the database's lock).
/// @return the bytes removed; @p count, when not null, receives the number of files.
uint64_t removeUnfinishedWrites(const std::string& path, std::size_t* count = nullptr);

/// @brief The envelope of every file format: 8-byte magic, uint32 version, uint64 payload size,
/// payload, uint32 CRC-32 of the payload. Written atomically.
/// @param magic exactly 8 characters, e.g. "ILCHBST1".
void saveEnvelope(const std::string& path, const char (&magic)[9], uint32_t version,
                  const std::vector<uint8_t>& payload);

/// @brief The payload of an envelope file, after checking magic, version (1..max_version),
/// size and checksum. Throws FormatError naming the file and the problem, IoError on I/O failure.
/// @param version_out when not null, receives the file's version.
std::vector<uint8_t> loadEnvelope(const std::string& path, const char (&magic)[9],
                                  uint32_t max_version, uint32_t* version_out = nullptr);

/// @brief Where the payload of an envelope lies, checked in place (no copy).
struct EnvelopeView {
  const uint8_t* payload = nullptr;
  std::size_t size = 0;  ///< payload bytes
  uint32_t version = 0;
};

/// @brief Checks magic, version, size and checksum of the envelope at @p bytes without copying
/// its payload. With @p split > 0, also stores in @p split_crc the CRC-32 of the payload without
/// its last @p split bytes, from the same pass (for formats whose identity leaves out a
/// trailing field). Throws FormatError as loadEnvelope.
EnvelopeView viewEnvelope(const uint8_t* bytes, std::size_t size, const char (&magic)[9],
                          uint32_t max_version, const std::string& what, std::size_t split = 0,
                          uint32_t* split_crc = nullptr);

/// @brief A whole file mapped read-only into memory (the page cache, no copy onto the heap).
/// Throws IoError when it cannot be opened or mapped.
class MappedFile {
 public:
  explicit MappedFile(const std::string& path);
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  const uint8_t* data() const { return data_; }
  std::size_t size() const { return size_; }

 private:
  const uint8_t* data_ = nullptr;
  std::size_t size_ = 0;
};

/// @brief Same as loadEnvelope for bytes already in memory; @p what names them in errors.
std::vector<uint8_t> openEnvelope(const std::vector<uint8_t>& bytes, const char (&magic)[9],
                                  uint32_t max_version, const std::string& what,
                                  uint32_t* version_out = nullptr);

/// @brief The bytes of an envelope (what saveEnvelope writes), for callers that store it elsewhere.
std::vector<uint8_t> makeEnvelope(const char (&magic)[9], uint32_t version,
                                  const std::vector<uint8_t>& payload);

}  // namespace ilc
