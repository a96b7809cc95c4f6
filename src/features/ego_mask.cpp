#include "hdpv/features/ego_mask.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "hdpv/core/error.h"

namespace hdpv::features {

using core::CheckOption;

void EgoMaskOptions::Check() const {
  CheckOption(frames >= 4 && frames <= 500, "frames", "must be in [4, 500]");
  CheckOption(min_coherence > 0 && min_coherence < 1, "min_coherence", "must be in (0, 1)");
  CheckOption(min_gradient > 0, "min_gradient", "must be > 0");
  CheckOption(dark_max >= 0 && dark_max < 255, "dark_max", "must be in [0, 255)");
  CheckOption(close_px >= 0 && close_px <= 100, "close_px", "must be in [0, 100]");
  CheckOption(margin_px >= 0 && margin_px <= 200, "margin_px", "must be in [0, 200]");
}

void EgoMaskEstimator::Add(const cv::Mat& image) {
  HDPV_CHECK(!image.empty(), "EgoMaskEstimator::Add: empty image");
  cv::Mat grey;
  if (image.channels() == 3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  } else {
    grey = image;
  }
  if (frames_ == 0) {
    sum_gx_ = cv::Mat::zeros(grey.size(), CV_32F);
    sum_gy_ = cv::Mat::zeros(grey.size(), CV_32F);
    sum_mag_ = cv::Mat::zeros(grey.size(), CV_32F);
    max_grey_ = cv::Mat::zeros(grey.size(), CV_8U);
  }
  HDPV_CHECK(grey.size() == sum_gx_.size(), "EgoMaskEstimator::Add: frames of different sizes");
  cv::Mat smooth, gx, gy, mag;
  cv::GaussianBlur(grey, smooth, cv::Size(5, 5), 1.0);
  // Sobel / 8: levels per pixel.
  cv::Sobel(smooth, gx, CV_32F, 1, 0, 3, 0.125);
  cv::Sobel(smooth, gy, CV_32F, 0, 1, 3, 0.125);
  cv::magnitude(gx, gy, mag);
  // Double-angle vector (|g| long, twice g's angle): an edge keeps it whichever
  // side is the brighter, as a dark post does against sky and facades alike.
  const cv::Mat inv = 1.0f / cv::max(mag, 1e-6f);
  sum_gx_ += (gx.mul(gx) - gy.mul(gy)).mul(inv);
  sum_gy_ += 2 * gx.mul(gy).mul(inv);
  sum_mag_ += mag;
  max_grey_ = cv::max(max_grey_, grey);
  ++frames_;
}

EgoMask EgoMaskEstimator::Estimate() const {
  HDPV_CHECK(frames_ >= 2, "EgoMaskEstimator: needs at least 2 frames, got " << frames_);
  const int w = sum_gx_.cols, h = sum_gx_.rows;
  const double px = w / 1024.0;
  cv::Mat sum_vec;
  cv::magnitude(sum_gx_, sum_gy_, sum_vec);
  const cv::Mat textured = sum_mag_ >= options_.min_gradient * frames_;
  const cv::Mat coherent = sum_vec >= options_.min_coherence * sum_mag_;
  EgoMask out;
  cv::Mat candidate = textured & coherent;
  out.static_pixels = cv::countNonZero(candidate);
  candidate |= (max_grey_ <= options_.dark_max);
  const int close = static_cast<int>(std::lround(options_.close_px * px));
  if (close > 0) {
    const cv::Mat k = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * close + 1, 2 * close + 1));
    cv::morphologyEx(candidate, candidate, cv::MORPH_CLOSE, k, cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
  }
  // Keep what is connected to the bottom row.
  cv::Mat labels;
  const int n_labels = cv::connectedComponents(candidate, labels, 8, CV_32S);
  std::vector<std::uint8_t> keep(static_cast<size_t>(n_labels), 0);
  const int* bottom = labels.ptr<int>(h - 1);
  for (int x = 0; x < w; ++x) {
    if (bottom[x] > 0) keep[bottom[x]] = 1;
  }
  cv::Mat vehicle(h, w, CV_8U);
  for (int y = 0; y < h; ++y) {
    const int* l = labels.ptr<int>(y);
    auto* v = vehicle.ptr<std::uint8_t>(y);
    for (int x = 0; x < w; ++x) v[x] = (l[x] > 0 && keep[l[x]]) ? 255 : 0;
  }
  // Fill what the vehicle encloses (the smooth paint between its outline and
  // the band): every pixel that cannot reach the top row without crossing
  // the vehicle. The panorama wraps left-right.
  cv::Mat reach = cv::Mat::zeros(h, w, CV_8U);
  std::vector<int> stack;
  for (int x = 0; x < w; ++x) {
    if (!vehicle.at<std::uint8_t>(0, x)) reach.at<std::uint8_t>(0, x) = 1, stack.push_back(x);
  }
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    const int y = i / w, x = i % w;
    const int nb[4][2] = {{y - 1, x}, {y + 1, x}, {y, (x + 1) % w}, {y, (x + w - 1) % w}};
    for (const auto& n : nb) {
      if (n[0] < 0 || n[0] >= h) continue;
      auto& r = reach.at<std::uint8_t>(n[0], n[1]);
      if (r || vehicle.at<std::uint8_t>(n[0], n[1])) continue;
      r = 1;
      stack.push_back(n[0] * w + n[1]);
    }
  }
  vehicle.setTo(255, reach == 0);
  const int margin = static_cast<int>(std::lround(options_.margin_px * px));
  if (margin > 0 && cv::countNonZero(vehicle) > 0) {
    // The panorama wraps left-right: pad with the other side before dilating.
    cv::Mat padded;
    cv::copyMakeBorder(vehicle, padded, margin, margin, margin, margin, cv::BORDER_WRAP);
    const cv::Mat k = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * margin + 1, 2 * margin + 1));
    cv::dilate(padded, padded, k);
    vehicle = padded(cv::Rect(margin, margin, w, h)).clone();
  }
  out.vehicle = vehicle;
  out.fraction = static_cast<double>(cv::countNonZero(vehicle)) / (static_cast<double>(w) * h);
  out.frames_used = frames_;
  return out;
}

}  // namespace hdpv::features
