#include "hdpv/features/sky_mask.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "hdpv/core/error.h"

namespace hdpv::features {

void SkyMaskOptions::Check() const {
  using core::CheckOption;
  CheckOption(margin_px >= 0 && margin_px <= 32, "margin_px", "must be in [0, 32]");
  CheckOption(blue_margin >= 0 && blue_margin <= 255, "blue_margin", "must be in [0, 255]");
  CheckOption(bright_min >= 0 && bright_min <= 255, "bright_min", "must be in [0, 255]");
  CheckOption(grey_spread >= 0 && grey_spread <= 255, "grey_spread", "must be in [0, 255]");
  CheckOption(max_gradient > 0, "max_gradient", "must be > 0");
  CheckOption(seed_fraction > 0 && seed_fraction <= 0.5, "seed_fraction", "must be in (0, 0.5]");
}

cv::Mat SkyMask(const cv::Mat& image, const SkyMaskOptions& o) {
  if (image.type() != CV_8UC3 || image.rows < 4) return cv::Mat(image.size(), CV_8U, cv::Scalar(0));
  cv::Mat grey;
  cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  return SkyMask(image, grey, o);
}

cv::Mat SkyMask(const cv::Mat& image, const cv::Mat& grey, const SkyMaskOptions& o) {
  cv::Mat sky(image.size(), CV_8U, cv::Scalar(0));
  if (image.type() != CV_8UC3 || image.rows < 4) return sky;
  HDPV_CHECK(grey.type() == CV_8U && grey.size() == image.size(), "SkyMask: grey must be CV_8U of the image's size");
  const int h = image.rows / 2;  // the sky is above the horizon
  const cv::Mat top = image.rowRange(0, h);
  cv::Mat blurred, gx, gy;
  // Isolated: the rows below the horizon do not enter the blur.
  cv::GaussianBlur(grey.rowRange(0, h), blurred, cv::Size(3, 3), 0, 0, cv::BORDER_DEFAULT | cv::BORDER_ISOLATED);
  cv::Sobel(blurred, gx, CV_32F, 1, 0, 3);
  cv::Sobel(blurred, gy, CV_32F, 0, 1, 3);
  // Sobel sums 8 pixel differences: / 8 gives levels per pixel.
  const float max_g2 = static_cast<float>(std::pow(8.0 * o.max_gradient, 2));
  cv::Mat cand(h, image.cols, CV_8U, cv::Scalar(0));
  for (int r = 0; r < h; ++r) {
    const cv::Vec3b* p = top.ptr<cv::Vec3b>(r);
    const float* px = gx.ptr<float>(r);
    const float* py = gy.ptr<float>(r);
    std::uint8_t* c = cand.ptr<std::uint8_t>(r);
    for (int x = 0; x < image.cols; ++x) {
      const int b = p[x][0], g = p[x][1], red = p[x][2];
      const int lo = std::min({b, g, red}), hi = std::max({b, g, red});
      const bool blue = b >= red + o.blue_margin && b >= g;
      const bool grey_bright = lo >= o.bright_min && hi - lo <= o.grey_spread && b >= red;  // not warm
      // 255: blue, 254: bright grey (both foreground for the components).
      if ((blue || grey_bright) && px[x] * px[x] + py[x] * py[x] <= max_g2) c[x] = blue ? 255 : 254;
    }
  }
  if (!o.connected) {
    cv::Mat(cand != 0).copyTo(sky.rowRange(0, h));
    return sky;
  }
  cv::Mat labels;
  const int n = cv::connectedComponents(cand, labels, 8, CV_32S);
  std::vector<char> seeded(static_cast<size_t>(n), 0);
  const int seed_rows = std::max(1, static_cast<int>(std::lround(o.seed_fraction * image.rows)));
  for (int r = 0; r < std::min(seed_rows, h); ++r) {
    const int* l = labels.ptr<int>(r);
    for (int x = 0; x < image.cols; ++x) seeded[static_cast<size_t>(l[x])] = 1;
  }
  seeded[0] = 0;  // background label
  // Components that meet across the seam are one sky: a label seeded on one
  // side seeds its neighbour across u = 0 == W.
  for (bool changed = true; changed;) {
    changed = false;
    for (int r = 0; r < h; ++r) {
      const int a = labels.at<int>(r, 0), b = labels.at<int>(r, image.cols - 1);
      if (a == 0 || b == 0 || seeded[static_cast<size_t>(a)] == seeded[static_cast<size_t>(b)]) continue;
      seeded[static_cast<size_t>(a)] = seeded[static_cast<size_t>(b)] = 1;
      changed = true;
    }
  }
  for (int r = 0; r < h; ++r) {
    const int* l = labels.ptr<int>(r);
    const std::uint8_t* c = cand.ptr<std::uint8_t>(r);
    std::uint8_t* s = sky.ptr<std::uint8_t>(r);
    for (int x = 0; x < image.cols; ++x)
      s[x] = seeded[static_cast<size_t>(l[x])] || (o.blue_patches && c[x] == 255) ? 255 : 0;
  }
  return sky;
}

cv::Mat SkyDistance(const cv::Mat& sky, double max_distance) {
  HDPV_CHECK(sky.type() == CV_8U && !sky.empty(), "sky mask must be CV_8U");
  cv::Mat out(sky.size(), CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  int last = -1;  // lowest row with sky
  for (int r = sky.rows - 1; r >= 0 && last < 0; --r)
    if (cv::countNonZero(sky.row(r)) > 0) last = r;
  if (last < 0) return out;
  // Only the rows that can lie within max_distance of the sky, and wrapped
  // columns on both sides so that distances cross u = 0 == W.
  const int rows = std::min(sky.rows, last + 2 + static_cast<int>(std::ceil(std::max(0.0, max_distance))));
  const int pad = std::min(sky.cols, 1 + static_cast<int>(std::ceil(std::max(0.0, max_distance))));
  cv::Mat padded, dist;
  cv::copyMakeBorder(sky.rowRange(0, rows), padded, 0, 0, pad, pad, cv::BORDER_WRAP);
  const cv::Mat not_sky = padded == 0;
  cv::distanceTransform(not_sky, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  dist.colRange(pad, pad + sky.cols).copyTo(out.rowRange(0, rows));
  return out;
}

}  // namespace hdpv::features
