#include "intensity_loop_closure/common/binary_io.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <fstream>

#include <zlib.h>

namespace ilc {
namespace {

std::string errnoText() { return std::strerror(errno); }

std::string dirName(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) {
    return ".";
  }
  return slash == 0 ? "/" : path.substr(0, slash);
}

constexpr std::size_t kEnvelopeHeader = 8 + 4 + 8;
constexpr std::size_t kEnvelopeTrailer = 4;

}  // namespace

uint32_t crc32(const void* data, std::size_t size, uint32_t crc) {
  // Nothing to add: the CRC so far. (zlib returns its initial value 0 for a null buffer, which
  // an empty std::vector's data() may be: a checksum over several parts would restart there.)
  if (size == 0) return crc;
  // zlib's CRC-32 is the same code (IEEE 802.3, reflected, pre- and post-inverted), so files
  // written before zlib took over keep their checksums (test_binary_io checks it bit by bit).
  return static_cast<uint32_t>(
      ::crc32_z(crc, static_cast<const Bytef*>(data), static_cast<z_size_t>(size)));
}

void BinaryWriter::putBytes(const void* data, std::size_t size) {
  if (size == 0) {
    return;
  }
  const auto* bytes = static_cast<const uint8_t*>(data);
  buffer_.insert(buffer_.end(), bytes, bytes + size);
}

void BinaryWriter::putString(const std::string& text) {
  put<uint32_t>(static_cast<uint32_t>(text.size()));
  putBytes(text.data(), text.size());
}

void BinaryReader::fail(const std::string& message) const {
  throw FormatError(what_ + ": " + message + " (at byte " + std::to_string(position_) + ")");
}

void BinaryReader::failTruncated(std::size_t size) const {
  fail("truncated: " + std::to_string(size) + " bytes needed, " + std::to_string(remaining()) +
       " left");
}

std::string BinaryReader::getString(std::size_t max_length) {
  const auto length = get<uint32_t>();
  if (length > max_length) {
    fail("string of " + std::to_string(length) + " bytes is longer than allowed");
  }
  const uint8_t* src = take(length);
  return std::string(reinterpret_cast<const char*>(src), length);
}

std::vector<uint8_t> readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) {
    throw IoError("cannot open '" + path + "': " + errnoText());
  }
  const std::streamoff size = in.tellg();
  if (size < 0) {
    throw IoError("cannot determine the size of '" + path + "'");
  }
  std::vector<uint8_t> bytes(static_cast<std::size_t>(size));
  in.seekg(0);
  if (size > 0 && !in.read(reinterpret_cast<char*>(bytes.data()), size)) {
    throw IoError("cannot read '" + path + "': " + errnoText());
  }
  return bytes;
}

void writeFileAtomic(const std::string& path, const std::vector<uint8_t>& bytes) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    throw IoError("cannot create '" + tmp + "': " + errnoText());
  }
  std::size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0) {
      if (errno == EINTR) {
        continue;
      }
      const std::string reason = errnoText();
      ::close(fd);
      ::unlink(tmp.c_str());
      throw IoError("cannot write '" + tmp + "': " + reason);
    }
    written += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const std::string reason = errnoText();
    ::unlink(tmp.c_str());
    throw IoError("cannot flush '" + tmp + "': " + reason);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string reason = errnoText();
    ::unlink(tmp.c_str());
    throw IoError("cannot rename '" + tmp + "' to '" + path + "': " + reason);
  }
  // Make the rename itself durable.
  const int dir = ::open(dirName(path).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir >= 0) {
    ::fsync(dir);
    ::close(dir);
  }
}

uint64_t removeUnfinishedWrites(const std::string& path, std::size_t* count) {
  const std::string dir = dirName(path);
  const std::string prefix = path.substr(path.find_last_of('/') + 1) + ".tmp.";
  std::size_t removed = 0;
  uint64_t bytes = 0;
  if (DIR* d = ::opendir(dir.c_str())) {
    while (const dirent* e = ::readdir(d)) {
      const std::string name = e->d_name;
      if (name.compare(0, prefix.size(), prefix) != 0) continue;
      const std::string file = dir + "/" + name;
      struct stat st {};
      const bool sized = ::lstat(file.c_str(), &st) == 0;
      if (::unlink(file.c_str()) == 0) {
        ++removed;
        if (sized && S_ISREG(st.st_mode)) bytes += static_cast<uint64_t>(st.st_size);
      }
    }
    ::closedir(d);
  }
  if (count != nullptr) *count = removed;
  return bytes;
}

std::vector<uint8_t> makeEnvelope(const char (&magic)[9], uint32_t version,
                                  const std::vector<uint8_t>& payload) {
  BinaryWriter out;
  out.reserve(kEnvelopeHeader + payload.size() + kEnvelopeTrailer);
  out.putBytes(magic, 8);
  out.put<uint32_t>(version);
  out.put<uint64_t>(payload.size());
  out.putBytes(payload.data(), payload.size());
  out.put<uint32_t>(crc32(payload.data(), payload.size()));
  return out.release();
}

void saveEnvelope(const std::string& path, const char (&magic)[9], uint32_t version,
                  const std::vector<uint8_t>& payload) {
  writeFileAtomic(path, makeEnvelope(magic, version, payload));
}

EnvelopeView viewEnvelope(const uint8_t* bytes, std::size_t size, const char (&magic)[9],
                          uint32_t max_version, const std::string& what, std::size_t split,
                          uint32_t* split_crc) {
  if (size < kEnvelopeHeader + kEnvelopeTrailer) {
    throw FormatError(what + ": file is too short (" + std::to_string(size) + " bytes) to be a " +
                      std::string(magic, 8) + " file");
  }
  if (std::memcmp(bytes, magic, 8) != 0) {
    throw FormatError(what + ": not a " + std::string(magic, 8) + " file (wrong magic number)");
  }
  BinaryReader in(bytes, size, what);
  in.take(8);
  EnvelopeView view;
  view.version = in.get<uint32_t>();
  if (view.version == 0 || view.version > max_version) {
    throw FormatError(what + ": unsupported version " + std::to_string(view.version) +
                      " (this build reads 1.." + std::to_string(max_version) + ")");
  }
  const auto payload_size = in.get<uint64_t>();
  if (payload_size != size - kEnvelopeHeader - kEnvelopeTrailer) {
    throw FormatError(what + ": truncated or padded: header says " + std::to_string(payload_size) +
                      " payload bytes, file holds " +
                      std::to_string(size - kEnvelopeHeader - kEnvelopeTrailer));
  }
  view.size = static_cast<std::size_t>(payload_size);
  view.payload = in.take(view.size);
  const auto stored = in.get<uint32_t>();
  if (split > view.size) {
    throw FormatError(what + ": payload of " + std::to_string(view.size) + " bytes is too short");
  }
  const uint32_t head = crc32(view.payload, view.size - split);
  if (crc32(view.payload + view.size - split, split, head) != stored) {
    throw FormatError(what + ": checksum mismatch (file is corrupted)");
  }
  if (split_crc != nullptr) *split_crc = head;
  return view;
}

std::vector<uint8_t> openEnvelope(const std::vector<uint8_t>& bytes, const char (&magic)[9],
                                  uint32_t max_version, const std::string& what,
                                  uint32_t* version_out) {
  const EnvelopeView view = viewEnvelope(bytes.data(), bytes.size(), magic, max_version, what);
  if (version_out != nullptr) {
    *version_out = view.version;
  }
  return std::vector<uint8_t>(view.payload, view.payload + view.size);
}

MappedFile::MappedFile(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    throw IoError("cannot open '" + path + "': " + errnoText());
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const std::string reason = errnoText();
    ::close(fd);
    throw IoError("cannot stat '" + path + "': " + reason);
  }
  size_ = static_cast<std::size_t>(st.st_size);
  if (size_ > 0) {
    int flags = MAP_PRIVATE;
#ifdef MAP_POPULATE
    flags |= MAP_POPULATE;  // one system call instead of a fault per page
#endif
    void* data = ::mmap(nullptr, size_, PROT_READ, flags, fd, 0);
    if (data == MAP_FAILED) {
      const std::string reason = errnoText();
      ::close(fd);
      throw IoError("cannot map '" + path + "': " + reason);
    }
    data_ = static_cast<const uint8_t*>(data);
  }
  ::close(fd);
}

MappedFile::~MappedFile() {
  if (data_ != nullptr) {
    ::munmap(const_cast<uint8_t*>(data_), size_);
  }
}

std::vector<uint8_t> loadEnvelope(const std::string& path, const char (&magic)[9],
                                  uint32_t max_version, uint32_t* version_out) {
  return openEnvelope(readFile(path), magic, max_version, "'" + path + "'", version_out);
}

}  // namespace ilc
