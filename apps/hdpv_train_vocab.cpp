// hdpv_train_vocab: train the bag-of-binary-words vocabulary on ORB features
// of a folder of images (or a YUTO-layout sequence's PanoramicImages/).
#include <CLI/CLI.hpp>

#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <vector>

#include "hdpv/core/error.h"
#include "hdpv/core/fs.h"
#include "hdpv/core/memory.h"
#include "hdpv/loop/vocabulary.h"

namespace fs = std::filesystem;

namespace {

bool IsImage(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e == ".jpg" || e == ".jpeg" || e == ".png" || e == ".tif" || e == ".tiff" || e == ".bmp";
}

// Sorted image files of dir, thinned evenly to at most max_images.
std::vector<fs::path> ListImages(const fs::path& dir, int max_images) {
  hdpv::core::RequireDirectory(dir, "image folder");
  std::vector<fs::path> all;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.is_regular_file() && IsImage(e.path())) all.push_back(e.path());
  }
  std::sort(all.begin(), all.end());
  if (all.empty()) throw hdpv::InputError(dir.string() + ": no images (.jpg .jpeg .png .tif .bmp)");
  if (max_images <= 0 || static_cast<int>(all.size()) <= max_images) return all;
  std::vector<fs::path> picked;
  for (int i = 0; i < max_images; ++i) {
    picked.push_back(all[static_cast<size_t>(i) * all.size() / max_images]);
  }
  return picked;
}

}  // namespace

int main(int argc, char** argv) {
  hdpv::core::KeepFreedMemory();
  CLI::App app{
      "Train the loop-closing vocabulary: ORB (cv::ORB) on each image, then a k-majority "
      "vocabulary tree with TF-IDF weights, written to --out (binary, atomically). Training is "
      "deterministic for a given seed and image set.",
      "hdpv_train_vocab"};
  std::string images, sequence, out;
  hdpv::loop::VocabularyOptions options;
  int max_images = 200, features = 1000;
  auto* images_opt = app.add_option("--images", images, "folder of images");
  auto* seq_opt = app.add_option("--sequence", sequence, "YUTO-layout sequence folder (uses its PanoramicImages/)");
  images_opt->excludes(seq_opt);
  app.add_option("--out", out, "output vocabulary file")->required();
  app.add_option("--k", options.branching, "branching factor")->capture_default_str();
  app.add_option("--levels", options.levels, "depth of the tree")->capture_default_str();
  app.add_option("--seed", options.seed, "training seed")->capture_default_str();
  app.add_option("--max-images", max_images, "images used at most, evenly spaced (0 = all)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--features", features, "ORB features per image")
      ->capture_default_str()->check(CLI::PositiveNumber);
  try {
    app.parse(argc, argv);
    if (images.empty() && sequence.empty()) throw CLI::RequiredError("--images or --sequence");
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }

  try {
    try {
      options.Check();
    } catch (const hdpv::core::OptionError& e) {
      throw hdpv::InputError("--" + std::string(e.key() == "branching" ? "k" : e.key()) + ": " + e.reason());
    }
    const fs::path dir = images.empty() ? fs::path(sequence) / "PanoramicImages" : fs::path(images);
    const std::vector<fs::path> files = ListImages(dir, max_images);
    const auto t0 = std::chrono::steady_clock::now();
    cv::Ptr<cv::ORB> orb = cv::ORB::create(features);
    std::vector<std::vector<hdpv::loop::Descriptor>> per_image;
    size_t total = 0;
    for (const fs::path& f : files) {
      const cv::Mat img = cv::imread(f.string(), cv::IMREAD_GRAYSCALE);
      if (img.empty()) throw hdpv::InputError(f.string() + ": cannot read image");
      std::vector<cv::KeyPoint> kps;
      cv::Mat desc;
      orb->detectAndCompute(img, cv::noArray(), kps, desc);
      per_image.push_back(hdpv::loop::DescriptorsFromMat(desc));
      total += per_image.back().size();
    }
    if (total == 0) throw hdpv::InputError(dir.string() + ": no ORB features in any image");
    const auto t1 = std::chrono::steady_clock::now();
    const hdpv::loop::Vocabulary voc = hdpv::loop::Vocabulary::Train(per_image, options);
    const auto t2 = std::chrono::steady_clock::now();
    voc.Save(out);
    std::cerr << "hdpv_train_vocab: " << files.size() << " images, " << total << " descriptors ("
              << std::chrono::duration<double>(t1 - t0).count() << " s), " << voc.NumWords()
              << " words, k=" << options.branching << " L=" << options.levels << " seed=" << options.seed
              << " (" << std::chrono::duration<double>(t2 - t1).count() << " s) -> " << out << "\n";
  } catch (const hdpv::Error& e) {
    std::cerr << "hdpv_train_vocab: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "hdpv_train_vocab: internal error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
