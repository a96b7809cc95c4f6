#include "hdpv/depth/depth_accuracy.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace hdpv::depth {

void DepthErrorSums::Add(double est_m, double gt_m) {
  const double e = std::abs(est_m - gt_m);
  ++n_;
  abs_ += e;
  sq_ += e * e;
  rel_ += e / gt_m;
  signed_rel_ += (est_m - gt_m) / gt_m;
  if (std::max(est_m / gt_m, gt_m / est_m) < 1.25) ++d1_;
}

void DepthErrorSums::Merge(const DepthErrorSums& o) {
  n_ += o.n_;
  abs_ += o.abs_;
  sq_ += o.sq_;
  rel_ += o.rel_;
  signed_rel_ += o.signed_rel_;
  d1_ += o.d1_;
}

DepthErrorStats DepthErrorSums::Stats() const {
  DepthErrorStats s;
  s.pixels = n_;
  if (n_ == 0) return s;
  const double n = static_cast<double>(n_);
  s.mae_m = abs_ / n;
  s.rmse_m = std::sqrt(sq_ / n);
  s.absrel = rel_ / n;
  s.relbias = signed_rel_ / n;
  s.delta1 = static_cast<double>(d1_) / n;
  return s;
}

DepthAccuracy EvaluateDepth(const DenseDepth& est, const cv::Mat& gt, int band_px) {
  HDPV_CHECK(est.range.type() == CV_32F && est.or_mask.type() == CV_8U &&
                 est.or_mask.size() == est.range.size(),
             "estimate must be CV_32F range with a CV_8U OR_t mask of the same size");
  HDPV_CHECK(gt.type() == CV_32F && gt.size() == est.range.size(),
             "depth_gt must be CV_32F of the estimate's size");
  HDPV_CHECK(band_px >= 0, "band_px must be >= 0");
  const int w = est.range.cols, h = est.range.rows;
  cv::Mat band;
  if (band_px > 0) {
    // Dilate on a horizontally wrapped copy so the band crosses the seam.
    const int pad = std::min(band_px, w);
    cv::Mat padded, dilated;
    cv::copyMakeBorder(est.or_mask, padded, 0, 0, pad, pad, cv::BORDER_WRAP);
    cv::dilate(padded, dilated,
               cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * band_px + 1, 2 * band_px + 1)),
               cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
    band = dilated(cv::Rect(pad, 0, w, h)).clone();
  } else {
    band = cv::Mat::zeros(h, w, CV_8U);
  }
  DepthAccuracy acc;
  for (int y = 0; y < h; ++y) {
    const float* e = est.range.ptr<float>(y);
    const float* g = gt.ptr<float>(y);
    const std::uint8_t* m = est.or_mask.ptr<std::uint8_t>(y);
    const std::uint8_t* b = band.ptr<std::uint8_t>(y);
    for (int x = 0; x < w; ++x) {
      const bool has_gt = g[x] > 0 && std::isfinite(g[x]);
      if (m[x]) {
        ++acc.or_pixels;
        if (!has_gt) continue;
        ++acc.or_gt_pixels;
        if (e[x] > 0) acc.in_or.Add(e[x], g[x]);
      } else if (b[x] && has_gt) {
        ++acc.band_gt_pixels;
        if (e[x] > 0) acc.band.Add(e[x], g[x]);
      }
    }
  }
  return acc;
}

float SampleDepth(const DenseDepth& depth, const Eigen::Vector2d& uv) {
  const auto& cam = depth.camera;
  const int w = cam.width(), h = cam.height();
  HDPV_CHECK(depth.range.cols == w && depth.range.rows == h, "depth does not match its camera");
  if (!std::isfinite(uv.x()) || !std::isfinite(uv.y())) return 0.f;
  const int c = cam.Col(uv.x()), r = cam.Row(uv.y());
  if (!depth.or_mask.at<std::uint8_t>(r, c)) return 0.f;
  const float nearest = depth.range.at<float>(r, c);
  // Pixel centres sit at col + 0.5: bilinear between the 4 centres around uv.
  const double x = uv.x() - 0.5, y = uv.y() - 0.5;
  const double fx = std::floor(x), fy = std::floor(y);
  const int y0 = static_cast<int>(fy), y1 = y0 + 1;
  if (y0 < 0 || y1 >= h) return nearest;
  const int x0 = cam.Col(fx + 0.5), x1 = cam.Col(fx + 1.5);
  const int xs[4] = {x0, x1, x0, x1}, ys[4] = {y0, y0, y1, y1};
  float z[4];
  for (int i = 0; i < 4; ++i) {
    if (!depth.or_mask.at<std::uint8_t>(ys[i], xs[i])) return nearest;
    z[i] = depth.range.at<float>(ys[i], xs[i]);
    if (!(z[i] > 0)) return nearest;
  }
  const double ax = x - fx, ay = y - fy;
  return static_cast<float>((1 - ay) * ((1 - ax) * z[0] + ax * z[1]) + ay * ((1 - ax) * z[2] + ax * z[3]));
}

}  // namespace hdpv::depth
