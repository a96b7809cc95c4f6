#include "hdpv/pipeline/frame_snapshot.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "hdpv/pipeline/ego_vehicle.h"
#include "hdpv/pipeline/report_svg.h"

namespace hdpv::pipeline {
namespace {

// BGR, the report's colours for each FeatureDepth (report.cpp uses the same).
const cv::Scalar kKindColour[] = {cv::Scalar(200, 200, 200), cv::Scalar(208, 95, 31),
                                  cv::Scalar(240, 184, 95), cv::Scalar(20, 140, 240)};

// Near is red, far blue (the report's colour bar draws the same scale).
cv::Vec3b DepthBgr(double range_m) {
  const double t = std::log(std::max(range_m, kDepthMinM) / kDepthMinM) / std::log(kDepthMaxM / kDepthMinM);
  const std::array<std::uint8_t, 3> rgb = svg::Turbo(1.0 - std::clamp(t, 0.0, 1.0));
  return cv::Vec3b(rgb[2], rgb[1], rgb[0]);
}

cv::Mat Colourise(const cv::Mat& range, const cv::Mat& trusted) {
  cv::Mat out(range.size(), CV_8UC3, cv::Scalar(24, 24, 24));
  for (int r = 0; r < range.rows; ++r) {
    for (int c = 0; c < range.cols; ++c) {
      const float z = range.at<float>(r, c);
      if (!(z > 0)) continue;
      cv::Vec3b v = DepthBgr(z);
      if (!trusted.empty() && !trusted.at<std::uint8_t>(r, c)) v = v * 0.35;
      out.at<cv::Vec3b>(r, c) = v;
    }
  }
  return out;
}

cv::Mat Tint(const cv::Mat& image, const cv::Mat& where, const cv::Scalar& colour, double keep) {
  cv::Mat tint(image.size(), CV_8UC3, colour), blended;
  cv::addWeighted(image, keep, tint, 1 - keep, 0, blended);
  cv::Mat out = image.clone();
  blended.copyTo(out, where);
  return out;
}

int PixelOf(double x, int size) { return std::clamp(static_cast<int>(std::floor(x)), 0, size - 1); }

}  // namespace

std::array<std::uint8_t, 3> DepthColour(double range_m) {
  const cv::Vec3b v = DepthBgr(range_m);
  return {v[2], v[1], v[0]};
}

std::vector<FeatureDepth> ClassifyFeatureDepth(const std::vector<Eigen::Vector2d>& uv,
                                               const std::vector<float>& ranges,
                                               const std::vector<bool>& triangulated,
                                               const cv::Mat& sparse_range) {
  std::vector<FeatureDepth> kinds(uv.size(), FeatureDepth::kNone);
  for (size_t i = 0; i < uv.size(); ++i) {
    if (ranges[i] > 0) {
      const bool lidar = !sparse_range.empty() && std::isfinite(uv[i].x()) && std::isfinite(uv[i].y()) &&
                         sparse_range.at<float>(PixelOf(uv[i].y(), sparse_range.rows),
                                                PixelOf(uv[i].x(), sparse_range.cols)) > 0;
      kinds[i] = lidar ? FeatureDepth::kLidar : FeatureDepth::kDensified;
    } else if (triangulated[i]) {
      kinds[i] = FeatureDepth::kTriangulated;
    }
  }
  return kinds;
}

FeatureDepthCounts CountFeatureDepth(const std::vector<FeatureDepth>& kinds) {
  FeatureDepthCounts n;
  for (const FeatureDepth k : kinds) {
    n.lidar += k == FeatureDepth::kLidar;
    n.densified += k == FeatureDepth::kDensified;
    n.triangulated += k == FeatureDepth::kTriangulated;
  }
  return n;
}

FrameSnapshot MakeFrameSnapshot(const cv::Mat& image_bgr, const FrameDepthImages& depth,
                                const cv::Mat& usable_mask, const std::vector<Eigen::Vector2d>& uv,
                                const std::vector<FeatureDepth>& kinds, const std::vector<bool>& tracked) {
  FrameSnapshot s;
  s.features = static_cast<int>(uv.size());
  s.tracked = static_cast<int>(std::count(tracked.begin(), tracked.end(), true));
  s.counts = CountFeatureDepth(kinds);
  const double scale = std::min(1.0, static_cast<double>(kSnapshotWidth) / image_bgr.cols);
  const cv::Size size(static_cast<int>(std::lround(image_bgr.cols * scale)),
                      static_cast<int>(std::lround(image_bgr.rows * scale)));
  cv::Mat small;
  cv::resize(image_bgr, small, size, 0, 0, cv::INTER_AREA);

  cv::Mat features = small.clone();
  for (int pass = 0; pass < 2; ++pass) {  // tracked features on top
    for (size_t i = 0; i < uv.size(); ++i) {
      if (tracked[i] != (pass == 1) || !std::isfinite(uv[i].x()) || !std::isfinite(uv[i].y())) continue;
      const cv::Point p(static_cast<int>(uv[i].x() * scale), static_cast<int>(uv[i].y() * scale));
      cv::circle(features, p, pass == 1 ? 3 : 2, kKindColour[static_cast<int>(kinds[i])], pass == 1 ? -1 : 1,
                 cv::LINE_AA);
    }
  }
  s.panorama = JpegBase64(features, kSnapshotWidth);

  // Each return as a block of about 2 output pixels, the nearest winning, so
  // the scan lines stay visible after downscaling.
  const cv::Mat& sparse = depth.sparse_range;
  cv::Mat dots(size, CV_32F, cv::Scalar(0));
  const int block = std::max(2, static_cast<int>(std::ceil(scale * 2)));
  for (int r = 0; r < sparse.rows; ++r) {
    for (int c = 0; c < sparse.cols; ++c) {
      const float z = sparse.at<float>(r, c);
      if (!(z > 0)) continue;
      ++s.lidar_returns;
      const int r0 = std::min(static_cast<int>(r * scale), size.height - 1);
      const int c0 = std::min(static_cast<int>(c * scale), size.width - 1);
      for (int dr = 0; dr < block && r0 + dr < size.height; ++dr) {
        for (int dc = 0; dc < block && c0 + dc < size.width; ++dc) {
          float& d = dots.at<float>(r0 + dr, c0 + dc);
          if (d == 0 || z < d) d = z;
        }
      }
    }
  }
  s.sparse = JpegBase64(Colourise(dots, cv::Mat()), kSnapshotWidth);

  cv::Mat range, trusted;
  if (!depth.dense.range.empty()) {
    cv::resize(depth.dense.range, range, size, 0, 0, cv::INTER_NEAREST);
    cv::resize(depth.dense.or_mask, trusted, size, 0, 0, cv::INTER_NEAREST);
    s.or_fraction = static_cast<double>(cv::countNonZero(depth.dense.or_mask)) / depth.dense.or_mask.total();
  } else {
    range = cv::Mat(size, CV_32F, cv::Scalar(0));
    trusted = cv::Mat(size, CV_8U, cv::Scalar(0));
  }
  s.dense = JpegBase64(Colourise(range, trusted), kSnapshotWidth);

  cv::Mat grey, grey3;
  cv::cvtColor(small, grey, cv::COLOR_BGR2GRAY);
  cv::cvtColor(grey, grey3, cv::COLOR_GRAY2BGR);
  cv::Mat dim = grey3 * 0.6;
  s.or_region = JpegBase64(Tint(dim, trusted, cv::Scalar(60, 200, 60), 0.45), kSnapshotWidth);

  cv::Mat usable;
  if (usable_mask.empty()) {
    usable = cv::Mat(size, CV_8U, cv::Scalar(255));
  } else {
    cv::resize(usable_mask, usable, size, 0, 0, cv::INTER_NEAREST);
  }
  s.mask = JpegBase64(Tint(small, usable == 0, cv::Scalar(40, 40, 220), 0.45), kSnapshotWidth);
  return s;
}

std::vector<size_t> SnapshotFrames(size_t frames, int count) {
  std::vector<size_t> out;
  for (int k = 0; k < count && frames > 0; ++k) {
    const size_t f = frames * (2 * k + 1) / (2 * count);
    if (out.empty() || f != out.back()) out.push_back(f);
  }
  return out;
}

}  // namespace hdpv::pipeline
