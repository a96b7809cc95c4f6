#include "hdpv/pipeline/ego_vehicle.h"

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "hdpv/core/error.h"
#include "hdpv/core/logging.h"
#include "hdpv/core/progress.h"

namespace hdpv::pipeline {

EgoVehicle FindEgoVehicle(const io::DatasetOptions& selection, const features::EgoMaskOptions& options) {
  core::Stopwatch sw;
  // The whole recording, not just the frames a run selects: a short
  // selection moves too little for the scene to average out.
  io::DatasetOptions whole = selection;
  whole.first_frame = 0;
  whole.last_frame = -1;
  whole.frame_step = 1;
  const io::YutoDataset dataset = io::YutoDataset::Open(whole);
  features::EgoMaskEstimator estimator(options);
  const size_t n = dataset.size();
  const size_t want = std::min<size_t>(n, static_cast<size_t>(options.frames));
  cv::Mat last;
  for (size_t k = 0; k < want; ++k) {
    // The centre of each of `want` equal parts of the sequence, or the next
    // usable panorama in that part (a recording with gaps lists panoramas
    // that are missing; they are passed over without reading).
    const size_t centre = std::min(n - 1, (2 * k + 1) * n / (2 * want));
    const size_t part_end = std::min(n, (k + 1) * n / want + 1);
    cv::Mat image;
    for (size_t i = centre; i < part_end && image.empty(); ++i) {
      const std::filesystem::path path = dataset.image_path(i);
      if (!std::filesystem::is_regular_file(path)) continue;
      image = cv::imread(path.string(), cv::IMREAD_COLOR);
      if (!image.empty() && (image.cols != dataset.image_width() || image.rows != dataset.image_height())) {
        HDPV_LOG_WARN("ego mask: {} is {}x{}, not {}x{}; passed over", path.string(), image.cols, image.rows,
                      dataset.image_width(), dataset.image_height());
        image.release();
      }
    }
    if (image.empty()) {
      HDPV_LOG_WARN("ego mask: no readable panorama from frame {} to {}, passed over", centre, part_end - 1);
      continue;
    }
    estimator.Add(image);
    last = image;
  }
  HDPV_INPUT_CHECK(estimator.frames() >= 4, "ego mask: only " << estimator.frames()
                                                               << " readable panoramas to compare (need 4); set "
                                                                  "features.ego_mask.enabled=false or give "
                                                                  "features.mask_path");
  EgoVehicle out;
  out.mask = estimator.Estimate();
  cv::Mat tint(last.size(), CV_8UC3, cv::Scalar(40, 40, 220));
  cv::Mat blended;
  cv::addWeighted(last, 0.45, tint, 0.55, 0, blended);
  out.overlay = last.clone();
  blended.copyTo(out.overlay, out.mask.vehicle);
  out.seconds = sw.ElapsedMs() / 1000.0;
  return out;
}

std::string JpegBase64(const cv::Mat& image, int max_width) {
  cv::Mat scaled = image;
  if (image.cols > max_width) {
    cv::resize(image, scaled, cv::Size(max_width, image.rows * max_width / image.cols), 0, 0, cv::INTER_AREA);
  }
  std::vector<uchar> jpeg;
  HDPV_CHECK(cv::imencode(".jpg", scaled, jpeg, {cv::IMWRITE_JPEG_QUALITY, 85}), "JPEG encoding failed");
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((jpeg.size() + 2) / 3 * 4);
  for (size_t i = 0; i < jpeg.size(); i += 3) {
    const unsigned b0 = jpeg[i], b1 = i + 1 < jpeg.size() ? jpeg[i + 1] : 0, b2 = i + 2 < jpeg.size() ? jpeg[i + 2] : 0;
    const unsigned v = (b0 << 16) | (b1 << 8) | b2;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < jpeg.size() ? kAlphabet[(v >> 6) & 63] : '=';
    out += i + 2 < jpeg.size() ? kAlphabet[v & 63] : '=';
  }
  return out;
}

}  // namespace hdpv::pipeline
