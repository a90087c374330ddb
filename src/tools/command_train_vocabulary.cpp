#include <dirent.h>
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <limits>
#include <memory>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "commands.h"
#include "feature_options.h"
#include "input_loader.h"
#include "intensity_loop_closure/image/panorama_builder.h"
#include "intensity_loop_closure/index/bow/vocabulary_training.h"

namespace ilc {
namespace tools {
namespace {

struct TrainOptions {
  std::vector<std::string> inputs;
  std::string topic;
  std::string sensor;
  FeatureOptions features;
  int k = 10;
  int levels = 5;
  std::size_t max_images = 3000;
  std::size_t max_descriptors = 0;
  std::size_t min_split = 50;
  uint64_t seed = 1;
  std::string out;
  bool json = false;
  bool quiet = false;
};

/// PNG/JPEG panoramas of an image folder, sorted by name ("" when the folder has none).
std::vector<std::string> imageFiles(const std::string& dir) {
  std::vector<std::string> files;
  if (DIR* d = ::opendir(dir.c_str())) {
    while (const dirent* e = ::readdir(d)) {
      const std::string name = e->d_name;
      const auto dot = name.find_last_of('.');
      const std::string ext = dot == std::string::npos ? "" : name.substr(dot);
      if (ext == ".png" || ext == ".jpg" || ext == ".pgm") files.push_back(dir + "/" + name);
    }
    ::closedir(d);
  }
  std::sort(files.begin(), files.end());
  return files;
}

void runTrain(const TrainOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::unique_ptr<FeatureExtractor> extractor =
      createFeatureExtractor(featureConfigOf(o.features));
  std::vector<cv::Mat> descriptors;
  std::size_t total = 0;
  Progress extracting("extracting features", !o.quiet);
  auto add = [&](const Features& f) {
    descriptors.push_back(f.descriptors);
    total += static_cast<std::size_t>(f.descriptors.rows);
    extracting.update(
        static_cast<double>(descriptors.size()) / static_cast<double>(o.max_images),
        std::to_string(descriptors.size()) + " images, " + std::to_string(total) + " descriptors");
  };
  for (const std::string& input : o.inputs) {
    if (descriptors.size() >= o.max_images) break;
    const std::vector<std::string> images = imageFiles(input);
    if (!images.empty()) {  // a folder of panoramas: every pixel valid, no 3D points
      for (const std::string& file : images) {
        if (descriptors.size() >= o.max_images) break;
        const cv::Mat image = cv::imread(file, cv::IMREAD_GRAYSCALE);
        if (image.empty()) throw std::runtime_error("cannot read image '" + file + "'");
        add(extractor->extract(image));
      }
      continue;
    }
    forEachScan(input, o.topic, o.sensor, o.max_images - descriptors.size(),
                [&](LoadedScan& scan, std::size_t) {
                  const Panorama pano =
                      PanoramaBuilder(scan.preset.projection).build(scan.points.view());
                  add(extractor->extract(pano));
                });
  }
  extracting.finish();
  if (total == 0) throw std::runtime_error("the inputs gave no descriptors to train on");
  VocabularyTrainingConfig config;
  config.branching = o.k;
  config.levels = o.levels;
  config.seed = o.seed;
  config.max_descriptors = o.max_descriptors;
  config.min_split = o.min_split;
  Progress training("training", !o.quiet);
  const auto t1 = std::chrono::steady_clock::now();
  const BowVocabulary vocabulary =
      trainVocabulary(descriptors, config, [&](double f) { training.update(f); });
  training.finish();
  const double train_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  vocabulary.save(o.out);
  struct stat st {};
  ::stat(o.out.c_str(), &st);
  const double all_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (o.json) {
    nlohmann::json j;
    j["out"] = o.out;
    j["extractor"] = extractor->name();
    j["descriptor"] = extractor->descriptorFormat().toString();
    j["images"] = descriptors.size();
    j["descriptors"] = total;
    j["k"] = o.k;
    j["levels"] = o.levels;
    j["min_split"] = o.min_split;
    j["words"] = vocabulary.wordCount();
    j["training_s"] = train_s;
    j["total_s"] = all_s;
    j["file_bytes"] = static_cast<int64_t>(st.st_size);
    std::cout << j.dump() << "\n";
  } else {
    std::cout << "vocabulary: " << vocabulary.wordCount() << " words (k " << o.k << ", L "
              << o.levels << ") from " << descriptors.size() << " images, " << total << " "
              << extractor->name() << " descriptors; training " << train_s << " s; " << o.out << " "
              << static_cast<double>(st.st_size) / 1048576.0 << " MiB\n";
  }
}

}  // namespace

void addTrainVocabularyCommand(CLI::App& app) {
  auto o = std::make_shared<TrainOptions>();
  CLI::App* cmd = app.add_subcommand(
      "train-vocabulary", "Train a bag-of-words vocabulary (hierarchical k-means) on scans");
  cmd->add_option("inputs", o->inputs,
                  "Bags (every PointCloud2 message of --topic), KITTI sequence folders "
                  "(velodyne/*.bin), folders of panorama images, or single scans")
      ->required();
  cmd->add_option("--topic", o->topic, "Bag topic (default: the bag's PointCloud2 topic)");
  cmd->add_option("--sensor", o->sensor, "Sensor preset or YAML file (default: guessed)");
  addFeatureOptions(cmd, o->features);
  cmd->add_option("--k", o->k, "Branching factor")->default_val(10)->check(CLI::Range(2, 1024));
  cmd->add_option("--levels,-L", o->levels, "Depth")->default_val(5)->check(CLI::Range(1, 16));
  cmd->add_option("--max-images", o->max_images, "Use at most this many scans (the first ones)")
      ->default_val(3000);
  cmd->add_option("--max-descriptors", o->max_descriptors,
                  "Cluster a random subset of this many descriptors (0 = all)")
      ->default_val(0);
  cmd->add_option("--min-split", o->min_split,
                  "Split a node (below the root) only when it holds at least this many training "
                  "descriptors; smaller ones are words (2: DBoW2's rule)")
      ->default_val(50)
      ->check(CLI::Range(std::size_t{2}, std::numeric_limits<std::size_t>::max()));
  cmd->add_option("--seed", o->seed, "Seed of the k-means++ seeding")->default_val(1);
  cmd->add_option("--out,-o", o->out, "Vocabulary file to write")->required();
  cmd->add_flag("--json", o->json, "Print one JSON object");
  cmd->add_flag("--quiet,-q", o->quiet, "No progress on stderr");
  cmd->callback([o]() { runTrain(*o); });
}

}  // namespace tools
}  // namespace ilc
