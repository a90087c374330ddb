// The learned extractor: ALIKE-t (dense convention) on real panoramas, the SuperPoint convention
// on a tiny ONNX model written here byte by byte, and clear errors for missing or malformed
// models.

#include <gtest/gtest.h>

#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "intensity_loop_closure/core/learned_extractor.h"
#include "intensity_loop_closure/core/panorama_builder.h"
#include "test_data.h"

namespace ilc {
namespace {

// ---------------------------------------------------------------------------------------------
// A minimal ONNX (protobuf) writer: enough for a graph of Conv nodes with float initializers.
// Field numbers from onnx.proto (ModelProto, GraphProto, NodeProto, AttributeProto,
// TensorProto, ValueInfoProto, TypeProto, TensorShapeProto).
// ---------------------------------------------------------------------------------------------

class Proto {
 public:
  Proto& varint(int field, uint64_t value) {
    key(field, 0);
    raw(value);
    return *this;
  }
  Proto& bytes(int field, const std::string& data) {
    key(field, 2);
    raw(data.size());
    out_ += data;
    return *this;
  }
  Proto& message(int field, const Proto& m) { return bytes(field, m.out_); }
  const std::string& str() const { return out_; }

 private:
  void key(int field, int wire) {
    raw((static_cast<uint64_t>(field) << 3) | static_cast<uint64_t>(wire));
  }
  void raw(uint64_t v) {
    while (v >= 0x80) {
      out_.push_back(static_cast<char>((v & 0x7F) | 0x80));
      v >>= 7;
    }
    out_.push_back(static_cast<char>(v));
  }
  std::string out_;
};

Proto tensor(const std::string& name, const std::vector<int64_t>& dims,
             const std::vector<float>& values) {
  Proto t;
  for (int64_t d : dims) t.varint(1, static_cast<uint64_t>(d));
  t.varint(2, 1);  // FLOAT
  t.bytes(8, name);
  t.bytes(9,
          std::string(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(float)));
  return t;
}

Proto intsAttribute(const std::string& name, const std::vector<int64_t>& values) {
  Proto a;
  a.bytes(1, name);
  for (int64_t v : values) a.varint(8, static_cast<uint64_t>(v));
  a.varint(20, 7);  // INTS
  return a;
}

Proto conv(const std::string& input, const std::string& weight, const std::string& bias,
           const std::string& output, int kernel) {
  Proto n;
  n.bytes(1, input).bytes(1, weight).bytes(1, bias).bytes(2, output).bytes(3, output + "_conv");
  n.bytes(4, "Conv");
  n.message(5, intsAttribute("kernel_shape", {kernel, kernel}));
  n.message(5, intsAttribute("strides", {kernel, kernel}));
  return n;
}

// A 1 x channels x H x W float tensor with symbolic H and W.
Proto valueInfo(const std::string& name, int64_t channels) {
  Proto shape;
  shape.message(1, Proto().varint(1, 1));
  shape.message(1, Proto().varint(1, static_cast<uint64_t>(channels)));
  shape.message(1, Proto().bytes(2, "H"));
  shape.message(1, Proto().bytes(2, "W"));
  Proto tensor_type;
  tensor_type.varint(1, 1).message(2, shape);
  Proto type;
  type.message(1, tensor_type);
  Proto v;
  v.bytes(1, name).message(2, type);
  return v;
}

struct ConvOutput {
  std::string name;
  int channels;
  std::vector<float> weights;  // channels x 1 x cell x cell
  std::vector<float> bias;     // channels
};

// image (1x1xHxW) -> one stride-cell Conv per output.
std::string convModel(const std::vector<ConvOutput>& outputs, int cell) {
  Proto graph;
  for (const ConvOutput& o : outputs) {
    graph.message(1, conv("image", o.name + "_w", o.name + "_b", o.name, cell));
  }
  graph.bytes(2, "test_graph");
  for (const ConvOutput& o : outputs) {
    graph.message(5, tensor(o.name + "_w", {o.channels, 1, cell, cell}, o.weights));
    graph.message(5, tensor(o.name + "_b", {o.channels}, o.bias));
  }
  graph.message(11, valueInfo("image", 1));
  for (const ConvOutput& o : outputs) graph.message(12, valueInfo(o.name, o.channels));
  Proto model;
  model.varint(1, 7);  // ir_version
  model.bytes(2, "ilc-test");
  model.message(7, graph);
  model.message(8, Proto().bytes(1, "").varint(2, 11));  // opset 11
  return model.str();
}

constexpr int kCell = 8;
constexpr int kDims = 4;

// SuperPoint-like: logit of position k of a cell = 20 x its pixel (0..1), dustbin = 10, so a
// pixel brighter than half of full scale is a keypoint with probability ~1 and others ~0.
// Descriptors: kDims channels, each a fixed weighting of the cell's pixels plus a bias.
std::vector<ConvOutput> superPointOutputs() {
  ConvOutput semi{"semi", kCell * kCell + 1, {}, {}};
  semi.weights.assign(static_cast<std::size_t>(semi.channels * kCell * kCell), 0.0f);
  semi.bias.assign(static_cast<std::size_t>(semi.channels), 0.0f);
  for (int k = 0; k < kCell * kCell; ++k) {
    semi.weights[static_cast<std::size_t>(k * kCell * kCell + k)] = 20.0f;
  }
  semi.bias.back() = 10.0f;
  ConvOutput desc{"desc", kDims, {}, {}};
  for (int d = 0; d < kDims; ++d) {
    for (int i = 0; i < kCell * kCell; ++i) {
      desc.weights.push_back(std::sin(0.37f * static_cast<float>(i + 17 * d)));
    }
    desc.bias.push_back(0.5f * static_cast<float>(d + 1));
  }
  return {semi, desc};
}

class TempDir {
 public:
  TempDir() {
    std::string pattern = ::testing::TempDir() + "ilc_learned_XXXXXX";
    std::vector<char> buf(pattern.begin(), pattern.end());
    buf.push_back('\0');
    if (mkdtemp(buf.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = buf.data();
  }
  ~TempDir() {
    for (const std::string& f : files_) std::remove(f.c_str());
    ::rmdir(path_.c_str());
  }
  std::string write(const std::string& name, const std::string& content) {
    const std::string file = path_ + "/" + name;
    std::ofstream(file, std::ios::binary) << content;
    files_.push_back(file);
    return file;
  }

 private:
  std::string path_;
  std::vector<std::string> files_;
};

FeatureConfig learnedConfig(const std::string& model) {
  FeatureConfig c = FeatureConfig::paperPreset(ExtractorType::kLearned);
  c.learned.model_path = model;
  return c;
}

std::string alikeModel() {
  const std::string dir = test::sharedModelsDir();
  return dir.empty() ? std::string() : dir + "/alike_t/alike_t.onnx";
}

// ---------------------------------------------------------------------------------------------
// Errors at construction
// ---------------------------------------------------------------------------------------------

std::string constructionError(const FeatureConfig& c) {
  try {
    LearnedExtractor e(c);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(LearnedExtractor, MissingModelIsAClearStartupError) {
  const std::string error = constructionError(learnedConfig("/nonexistent/model.onnx"));
  EXPECT_NE(error.find("/nonexistent/model.onnx"), std::string::npos) << error;
  EXPECT_NE(error.find("cannot open"), std::string::npos) << error;
  EXPECT_NE(constructionError(learnedConfig("")).find("learned.model_path"), std::string::npos);
}

TEST(LearnedExtractor, MalformedModelIsAClearStartupError) {
  TempDir dir;
  const std::string garbage = dir.write("garbage.onnx", std::string(1000, '\x07') + "not onnx");
  const std::string error = constructionError(learnedConfig(garbage));
  EXPECT_NE(error.find(garbage), std::string::npos) << error;
  EXPECT_NE(error.find("ONNX"), std::string::npos) << error;
  // A valid network with a single output.
  const std::string one = dir.write("one.onnx", convModel({superPointOutputs()[0]}, kCell));
  const std::string e1 = constructionError(learnedConfig(one));
  EXPECT_NE(e1.find("1 output"), std::string::npos) << e1;
  // Two outputs that fit neither convention (10 score channels at 1/8).
  std::vector<ConvOutput> wrong = superPointOutputs();
  wrong[0].channels = 10;
  wrong[0].weights.resize(10 * kCell * kCell);
  wrong[0].bias.resize(10);
  const std::string bad = dir.write("bad.onnx", convModel(wrong, kCell));
  const std::string e2 = constructionError(learnedConfig(bad));
  EXPECT_NE(e2.find("semi 1x10x8x16"), std::string::npos) << e2;
  EXPECT_NE(e2.find("SuperPoint"), std::string::npos) << e2;
  // A SuperPoint model forced to the dense convention.
  FeatureConfig forced = learnedConfig(dir.write("sp.onnx", convModel(superPointOutputs(), kCell)));
  forced.learned.convention = LearnedConvention::kDense;
  EXPECT_NE(constructionError(forced).find("convention dense"), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// The SuperPoint convention, end to end through cv::dnn
// ---------------------------------------------------------------------------------------------

TEST(LearnedExtractor, SuperPointConventionFindsTheBrightPixelsAndSamplesTheirCells) {
  TempDir dir;
  const std::vector<ConvOutput> outputs = superPointOutputs();
  const std::string model = dir.write("superpoint_like.onnx", convModel(outputs, kCell));
  // The expected descriptors are sampled on the image's own 8-pixel cells: no column roll.
  FeatureConfig c = learnedConfig(model);
  c.learned.align_columns = false;
  const LearnedExtractor extractor(c);
  EXPECT_EQ(extractor.convention(), LearnedConvention::kSuperPoint);
  EXPECT_EQ(extractor.descriptorFormat(), (DescriptorFormat{DescriptorKind::kFloat, kDims}));

  // Bright pixels in distinct cells, one next to the seam, on a faint texture.
  cv::Mat image(64, 256, CV_8UC1);
  for (int r = 0; r < 64; ++r) {
    for (int c = 0; c < 256; ++c)
      image.at<uint8_t>(r, c) = static_cast<uint8_t>((r * 7 + c * 3) % 50);
  }
  const std::vector<cv::Point> bright = {{13, 21}, {100, 2}, {255, 40}, {0, 30}, {171, 61}};
  for (const cv::Point& p : bright) image.at<uint8_t>(p) = 255;
  const Features f = extractor.extract(image);
  // (100, 2) and (171, 61) are inside the 4-row borders: not keypoints.
  ASSERT_EQ(f.size(), 3U);
  for (const Keypoint& k : f.keypoints) {
    const cv::Point p(static_cast<int>(k.pixel.x), static_cast<int>(k.pixel.y));
    EXPECT_TRUE(p == bright[0] || p == bright[2] || p == bright[3]) << p;
    EXPECT_GT(k.response, 0.99f);
  }
  // Descriptors: the coarse map sampled bilinearly at (x + 0.5) / 8 - 0.5, normalised. The
  // coarse map is computed here from the weights, the seam wrapping as the extractor pads it.
  auto coarse = [&](int d, int cy, int cx) {
    const int cols = image.cols / kCell;
    cx = ((cx % cols) + cols) % cols;
    cy = std::clamp(cy, 0, image.rows / kCell - 1);
    float v = outputs[1].bias[static_cast<std::size_t>(d)];
    for (int i = 0; i < kCell * kCell; ++i) {
      v += outputs[1].weights[static_cast<std::size_t>(d * kCell * kCell + i)] *
           static_cast<float>(image.at<uint8_t>(cy * kCell + i / kCell, cx * kCell + i % kCell)) /
           255.0f;
    }
    return v;
  };
  for (std::size_t n = 0; n < f.size(); ++n) {
    const float x = (f.keypoints[n].pixel.x + 0.5f) / kCell - 0.5f;
    const float y = std::clamp((f.keypoints[n].pixel.y + 0.5f) / kCell - 0.5f, 0.0f, 7.0f);
    const int x0 = static_cast<int>(std::floor(x));
    const int y0 = static_cast<int>(std::floor(y));
    const float fx = x - static_cast<float>(x0);
    const float fy = y - static_cast<float>(y0);
    std::vector<float> expected(kDims);
    float norm = 0.0f;
    for (int d = 0; d < kDims; ++d) {
      const float top = coarse(d, y0, x0) * (1 - fx) + coarse(d, y0, x0 + 1) * fx;
      const float bottom = coarse(d, y0 + 1, x0) * (1 - fx) + coarse(d, y0 + 1, x0 + 1) * fx;
      expected[static_cast<std::size_t>(d)] = top * (1 - fy) + bottom * fy;
      norm += expected[static_cast<std::size_t>(d)] * expected[static_cast<std::size_t>(d)];
    }
    for (int d = 0; d < kDims; ++d) {
      EXPECT_NEAR(f.descriptors.at<float>(static_cast<int>(n), d),
                  expected[static_cast<std::size_t>(d)] / std::sqrt(norm), 1e-4)
          << "keypoint " << f.keypoints[n].pixel << " value " << d;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// ALIKE-t (dense convention) on real panoramas
// ---------------------------------------------------------------------------------------------

TEST(LearnedExtractor, AlikeOnRealPanoramas) {
  ILC_SHARED_DATA_OR_SKIP(data);
  if (alikeModel().empty()) GTEST_SKIP() << "shared models not found";
  const LearnedExtractor extractor(learnedConfig(alikeModel()));
  EXPECT_EQ(extractor.convention(), LearnedConvention::kDense);
  EXPECT_EQ(extractor.descriptorFormat(), (DescriptorFormat{DescriptorKind::kFloat, 64}));
  const PanoramaBuilder builder(test::sensorPreset("hdl64e"));
  const Panorama p = builder.build(test::loadKittiScan(0).view());
  const Features f = extractor.extract(p);
  ASSERT_EQ(f.size(), 300U);  // Table I: 300 features; far more pixels pass 0.05
  for (const Keypoint& k : f.keypoints) {
    EXPECT_GE(k.response, 0.05f);
    EXPECT_GE(k.pixel.y, 4.0f);  // border rows
    EXPECT_LE(k.pixel.y, 59.0f);
  }
  // Without the 300 limit: fewer keypoints as the minimum probability rises.
  std::size_t previous = 1000000;
  for (float min_probability : {0.05f, 0.5f, 0.9f}) {
    FeatureConfig c = learnedConfig(alikeModel());
    c.learned.min_probability = min_probability;
    c.learned.max_features = 0;
    const Features g = LearnedExtractor(c).extract(p);
    std::printf("ALIKE-t on KITTI frame 0: %zu keypoints at probability >= %.2f\n", g.size(),
                static_cast<double>(min_probability));
    EXPECT_LT(g.size(), previous);
    if (min_probability == 0.05f) {
      EXPECT_GT(g.size(), 600U);
    }
    for (const Keypoint& k : g.keypoints) EXPECT_GE(k.response, min_probability);
    previous = g.size();
  }
  // A panorama whose height is not a multiple of 32 is padded below, and still works.
  const Features h = extractor.extract(p.intensity.rowRange(0, 50), p.mask.rowRange(0, 50));
  EXPECT_EQ(h.size(), 300U);
  for (const Keypoint& k : h.keypoints) EXPECT_LE(k.pixel.y, 45.0f);
}

}  // namespace
}  // namespace ilc
