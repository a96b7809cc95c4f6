#pragma once
// Depth accuracy of D̂ against depth_gt (both range along the ray, metres),
// inside OR_t and in a band of pixels just outside it; and depth at a feature.
#include <Eigen/Core>
#include <cstddef>
#include <opencv2/core.hpp>

#include "hdpv/depth/densifier.h"

namespace hdpv::depth {

struct DepthErrorStats {
  size_t pixels = 0;  // pixels with both an estimate and ground truth
  double mae_m = 0;
  double rmse_m = 0;
  double absrel = 0;  // mean |est - gt| / gt
  // mean (est - gt) / gt: a depth bias, which the map inherits as a scale error
  double relbias = 0;
  double delta1 = 0;  // fraction with max(est/gt, gt/est) < 1.25
};

// Running sums, so a tool can pool pixels over many frames.
class DepthErrorSums {
 public:
  void Add(double est_m, double gt_m);
  void Merge(const DepthErrorSums& other);
  DepthErrorStats Stats() const;  // zeros when empty
  size_t count() const { return n_; }

 private:
  size_t n_ = 0;
  double abs_ = 0, sq_ = 0, rel_ = 0, signed_rel_ = 0;
  size_t d1_ = 0;
};

struct DepthAccuracy {
  DepthErrorSums in_or;       // pixels in OR_t with gt > 0 (and est > 0)
  DepthErrorSums band;        // pixels outside OR_t within band_px of it with gt > 0 and est > 0
  size_t or_pixels = 0;       // size of OR_t
  size_t or_gt_pixels = 0;    // OR_t pixels with gt > 0
  size_t band_gt_pixels = 0;  // band pixels with gt > 0 (with or without an estimate)
};

// depth_gt: CV_32F of D̂'s size, 0 = no ground truth. The band is the
// dilation of OR_t by a (2 band_px + 1)^2 square, wrapping across the seam,
// minus OR_t.
DepthAccuracy EvaluateDepth(const DenseDepth& estimate, const cv::Mat& depth_gt, int band_px);

// Depth at continuous (u, v) (EquirectCamera coordinates). 0 when the nearest
// pixel is outside OR_t; bilinear over the 4 surrounding pixel centres when
// all 4 are in OR_t (columns wrap), else the nearest pixel's value.
float SampleDepth(const DenseDepth& depth, const Eigen::Vector2d& uv);

}  // namespace hdpv::depth
