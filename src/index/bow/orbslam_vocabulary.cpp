#include "intensity_loop_closure/index/bow/orbslam_vocabulary.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <vector>
#if !defined(__cpp_lib_to_chars)
#include <locale>
#include <sstream>
#endif

#include "intensity_loop_closure/common/binary_io.h"

namespace ilc {
namespace {

constexpr uint32_t kNone = std::numeric_limits<uint32_t>::max();

/// Parses the number at the start of [begin, end) as std::from_chars does; @p next is where the
/// number ends. False when there is none or it is out of range.
bool parseReal(const char* begin, const char* end, double& value, const char*& next) {
#if defined(__cpp_lib_to_chars)
  const auto [stop, error] = std::from_chars(begin, end, value);
  next = stop;
  return error == std::errc();
#else
  // libstdc++ before GCC 11 (GCC 9 on Ubuntu 20.04, ROS Noetic) has no floating-point
  // from_chars: a stream in the classic locale on the token (slower; also takes a leading '+').
  const char* stop = begin;
  while (stop != end && *stop != ' ' && *stop != '\t' && *stop != '\r') ++stop;
  std::istringstream in(std::string(begin, stop));
  in.imbue(std::locale::classic());
  in >> std::noskipws >> value;
  if (in.fail()) return false;
  const std::streamoff used = in.eof() ? stop - begin : static_cast<std::streamoff>(in.tellg());
  next = begin + used;
  return true;
#endif
}

/// Splits one line into whitespace-separated fields and parses them, with the line number in
/// every error.
class LineParser {
 public:
  LineParser(const char* begin, const char* end, std::size_t line, const std::string& what)
      : p_(begin), end_(end), line_(line), what_(what) {}

  [[noreturn]] void fail(const std::string& message) const {
    throw FormatError(what_ + " line " + std::to_string(line_) + ": " + message);
  }

  bool atEnd() {
    skipSpace();
    return p_ == end_;
  }

  std::size_t countFields() const {
    std::size_t fields = 0;
    const char* p = p_;
    while (p != end_) {
      while (p != end_ && isSpace(*p)) {
        ++p;
      }
      if (p == end_) {
        break;
      }
      ++fields;
      while (p != end_ && !isSpace(*p)) {
        ++p;
      }
    }
    return fields;
  }

  template <typename Int>
  Int integer(const char* name) {
    skipSpace();
    Int value{};
    const auto [next, error] = std::from_chars(p_, end_, value);
    if (error != std::errc() || (next != end_ && !isSpace(*next))) {
      fail(std::string(name) + " '" + token() + "' is not an integer in range");
    }
    p_ = next;
    return value;
  }

  double real(const char* name) {
    skipSpace();
    double value = 0.0;
    const char* next = p_;
    if (!parseReal(p_, end_, value, next) || (next != end_ && !isSpace(*next)) ||
        !std::isfinite(value)) {
      fail(std::string(name) + " '" + token() + "' is not a finite number");
    }
    p_ = next;
    return value;
  }

 private:
  static bool isSpace(char c) { return c == ' ' || c == '\t' || c == '\r'; }
  void skipSpace() {
    while (p_ != end_ && isSpace(*p_)) {
      ++p_;
    }
  }
  std::string token() const {
    const char* q = p_;
    while (q != end_ && !isSpace(*q)) {
      ++q;
    }
    return std::string(p_, static_cast<std::size_t>(std::min<std::ptrdiff_t>(q - p_, 40)));
  }

  const char* p_;
  const char* end_;
  std::size_t line_;
  const std::string& what_;
};

}  // namespace

BowVocabulary parseOrbSlamVocabulary(const char* text, std::size_t size, const std::string& what) {
  const char* p = text;
  const char* const end = text + size;
  std::size_t line = 0;
  // Returns the next non-blank line as [begin, end), or false at the end of the text.
  auto next_line = [&](const char** begin, const char** stop) {
    while (p < end) {
      ++line;
      const char* nl =
          static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(end - p)));
      const char* line_end = nl != nullptr ? nl : end;
      const char* b = p;
      p = nl != nullptr ? nl + 1 : end;
      const char* q = b;
      while (q != line_end && (*q == ' ' || *q == '\t' || *q == '\r')) {
        ++q;
      }
      if (q != line_end) {
        *begin = b;
        *stop = line_end;
        return true;
      }
    }
    return false;
  };

  const char* b = nullptr;
  const char* e = nullptr;
  if (!next_line(&b, &e)) {
    throw FormatError(what + ": empty file, expected the header line 'k L scoring weighting'");
  }
  LineParser header(b, e, line, what);
  if (header.countFields() != 4) {
    header.fail("expected the header 'k L scoring weighting' (4 integers), found " +
                std::to_string(header.countFields()) + " fields");
  }
  const int k = header.integer<int>("k");
  const int levels = header.integer<int>("L");
  const int scoring = header.integer<int>("scoring");
  const int weighting = header.integer<int>("weighting");
  if (k < 2 || k > (1 << 20)) {
    header.fail("k = " + std::to_string(k) + " must be >= 2");
  }
  if (levels < 1 || levels > 255) {
    header.fail("L = " + std::to_string(levels) + " is outside 1..255");
  }
  if (scoring != 0) {
    header.fail("scoring type " + std::to_string(scoring) +
                " is not supported (only 0, L1 norm, which this package scores with)");
  }
  if (weighting != 0) {
    header.fail("weighting type " + std::to_string(weighting) +
                " is not supported (only 0, TF-IDF, which this package weights with)");
  }

  // Nodes in file order; node 0 is the implicit root.
  std::vector<uint32_t> parent{kNone};
  std::vector<uint8_t> is_leaf{0};
  std::vector<uint32_t> children{0};
  std::vector<uint8_t> depth{0};
  std::vector<std::size_t> line_of{0};
  std::vector<uint8_t> descriptors;
  std::vector<float> node_weight{0.0F};
  std::size_t bytes = 0;
  while (next_line(&b, &e)) {
    LineParser fields(b, e, line, what);
    const std::size_t count = fields.countFields();
    if (bytes == 0) {
      if (count < 4) {
        fields.fail("expected 'parent is_leaf <descriptor bytes> weight', found " +
                    std::to_string(count) + " fields");
      }
      bytes = count - 3;
      if (bytes > static_cast<std::size_t>(DescriptorFormat::kMaxSize)) {
        fields.fail(std::to_string(bytes) + " descriptor bytes are more than allowed");
      }
      descriptors.assign(bytes, 0);  // the root's
    } else if (count != bytes + 3) {
      fields.fail("expected " + std::to_string(bytes + 3) + " fields (parent, is_leaf, " +
                  std::to_string(bytes) + " descriptor bytes, weight), found " +
                  std::to_string(count));
    }
    const auto id = static_cast<uint32_t>(parent.size());
    if (id == kNone - 1) {
      fields.fail("too many nodes");
    }
    const auto p_id = fields.integer<uint32_t>("parent");
    if (p_id >= id) {
      fields.fail("node " + std::to_string(id) + " has parent " + std::to_string(p_id) +
                  ", which is not an earlier node");
    }
    if (is_leaf[p_id] != 0) {
      fields.fail("node " + std::to_string(id) + " has parent " + std::to_string(p_id) +
                  ", which is a leaf (line " + std::to_string(line_of[p_id]) + ")");
    }
    if (children[p_id] >= static_cast<uint32_t>(k)) {
      fields.fail("node " + std::to_string(p_id) + " gets more than k = " + std::to_string(k) +
                  " children");
    }
    if (depth[p_id] >= levels) {
      fields.fail("node " + std::to_string(id) + " is deeper than L = " + std::to_string(levels));
    }
    const auto leaf = fields.integer<int>("is_leaf");
    if (leaf != 0 && leaf != 1) {
      fields.fail("is_leaf must be 0 or 1, found " + std::to_string(leaf));
    }
    for (std::size_t j = 0; j < bytes; ++j) {
      const auto value = fields.integer<int>("descriptor byte");
      if (value < 0 || value > 255) {
        fields.fail("descriptor byte " + std::to_string(j) + " = " + std::to_string(value) +
                    " is outside 0..255");
      }
      descriptors.push_back(static_cast<uint8_t>(value));
    }
    const double weight = fields.real("weight");
    if (weight < 0.0) {
      fields.fail("weight " + std::to_string(weight) + " is negative");
    }
    ++children[p_id];
    parent.push_back(p_id);
    is_leaf.push_back(static_cast<uint8_t>(leaf));
    children.push_back(0);
    depth.push_back(static_cast<uint8_t>(depth[p_id] + 1));
    line_of.push_back(line);
    node_weight.push_back(static_cast<float>(weight));
  }
  const std::size_t n = parent.size();
  if (n < 2) {
    throw FormatError(what + ": no node lines after the header");
  }
  for (std::size_t i = 1; i < n; ++i) {
    if (is_leaf[i] == 0 && children[i] == 0) {
      throw FormatError(what + " line " + std::to_string(line_of[i]) + ": node " +
                        std::to_string(i) + " is not a leaf but has no children");
    }
  }

  // Children of each node in file order (counting sort by parent), then breadth-first numbering.
  std::vector<uint32_t> start(n + 1, 0);
  for (std::size_t i = 1; i < n; ++i) {
    ++start[parent[i] + 1];
  }
  for (std::size_t i = 0; i < n; ++i) {
    start[i + 1] += start[i];
  }
  std::vector<uint32_t> child_list(n > 0 ? n - 1 : 0);
  {
    std::vector<uint32_t> cursor(start.begin(), start.end() - 1);
    for (std::size_t i = 1; i < n; ++i) {
      child_list[cursor[parent[i]]++] = static_cast<uint32_t>(i);
    }
  }
  std::vector<uint32_t> word_of(n, VocabularyTree::kNoWord);
  uint32_t words = 0;
  for (std::size_t i = 1; i < n; ++i) {
    if (is_leaf[i] != 0) {
      word_of[i] = words++;
    }
  }

  VocabularyTree tree;
  tree.format.kind = DescriptorKind::kBinary;
  tree.format.size = static_cast<int>(bytes);
  tree.branching = k;
  tree.levels = levels;
  tree.training_images = 0;
  tree.first_child.assign(n, 0);
  tree.child_count.assign(n, 0);
  tree.node_word.assign(n, VocabularyTree::kNoWord);
  tree.binary_descriptors.resize(n * bytes);
  tree.weights.assign(words, 0.0F);
  std::vector<uint32_t> order{0};  // file id of each breadth-first node
  order.reserve(n);
  for (std::size_t b_id = 0; b_id < order.size(); ++b_id) {
    const uint32_t f = order[b_id];
    const uint32_t c0 = start[f];
    const uint32_t c1 = start[f + 1];
    if (c1 > c0) {
      tree.first_child[b_id] = static_cast<uint32_t>(order.size());
      tree.child_count[b_id] = c1 - c0;
      order.insert(order.end(), child_list.begin() + c0, child_list.begin() + c1);
    } else {
      tree.node_word[b_id] = word_of[f];
      tree.weights[word_of[f]] = node_weight[f];
    }
    std::memcpy(tree.binary_descriptors.data() + b_id * bytes, descriptors.data() + f * bytes,
                bytes);
  }
  try {
    return BowVocabulary::fromTree(std::move(tree));
  } catch (const FormatError& error) {
    throw FormatError(what + ": " + error.what());
  }
}

BowVocabulary importOrbSlamVocabulary(const std::string& path) {
  const std::vector<uint8_t> bytes = readFile(path);
  return parseOrbSlamVocabulary(reinterpret_cast<const char*>(bytes.data()), bytes.size(),
                                "'" + path + "'");
}

std::string orbSlamVocabularyText(const BowVocabulary& vocabulary) {
  if (vocabulary.empty()) {
    throw std::invalid_argument("orbSlamVocabularyText: the vocabulary is empty");
  }
  if (vocabulary.format().kind != DescriptorKind::kBinary) {
    throw std::invalid_argument(
        "orbSlamVocabularyText: the ORB-SLAM text format holds binary descriptors only, this "
        "vocabulary has " +
        vocabulary.format().toString());
  }
  const VocabularyTree& t = vocabulary.tree();
  const std::size_t n = t.nodeCount();
  const auto bytes = static_cast<std::size_t>(t.format.size);
  std::vector<uint32_t> parent(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    for (uint32_t c = 0; c < t.child_count[i]; ++c) {
      parent[t.first_child[i] + c] = static_cast<uint32_t>(i);
    }
  }
  std::string out;
  out.reserve(n * (bytes * 4 + 24));
  out += std::to_string(t.branching) + " " + std::to_string(t.levels) + " 0 0\n";
  char number[32];
  // Breadth-first order keeps every parent before its children, as the format needs.
  for (std::size_t i = 1; i < n; ++i) {
    const bool leaf = t.child_count[i] == 0;
    out += std::to_string(parent[i]);
    out += leaf ? " 1" : " 0";
    const uint8_t* d = t.binary_descriptors.data() + i * bytes;
    for (std::size_t j = 0; j < bytes; ++j) {
      out += ' ';
      out += std::to_string(static_cast<unsigned>(d[j]));
    }
    const double weight = leaf ? static_cast<double>(t.weights[t.node_word[i]]) : 0.0;
    std::snprintf(number, sizeof(number), " %.9g\n", weight);
    out += number;
  }
  return out;
}

void exportOrbSlamVocabulary(const BowVocabulary& vocabulary, const std::string& path) {
  const std::string text = orbSlamVocabularyText(vocabulary);
  writeFileAtomic(path, std::vector<uint8_t>(text.begin(), text.end()));
}

BowVocabulary openVocabulary(const std::string& path) {
  char magic[8] = {};
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) {
      throw IoError("cannot open '" + path + "'");
    }
    in.read(magic, sizeof(magic));
  }
  if (std::memcmp(magic, BowVocabulary::kMagic, 8) == 0) {
    return BowVocabulary::load(path);
  }
  return importOrbSlamVocabulary(path);
}

}  // namespace ilc
