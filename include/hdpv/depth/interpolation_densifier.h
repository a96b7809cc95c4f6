#pragma once
// The RPV-SLAM baseline: "bi-interpolation" between neighbouring LiDAR
// returns in the panorama. What it does, exactly:
//
// 1. Neighbours. For pixel p = (x, y) the four quadrants around it are the
//    half-open sets of pixel offsets (dx, dy) (dy grows downwards)
//      Q0: dx > 0, dy >= 0    Q1: dx <= 0, dy > 0
//      Q2: dx < 0, dy <= 0    Q3: dx >= 0, dy < 0
//    (each offset other than (0, 0) lies in exactly one). In each quadrant the
//    nearest sparse return (Euclidean pixel distance, sample at its pixel
//    centre) within radius_px is taken. Columns wrap across the left/right
//    seam; rows do not wrap over the poles.
// 2. Value. With >= 3 neighbours (not collinear) D̂(p) is the weighted
//    least-squares plane z = a + b dx + c dy through them, weights 1 / dist^2,
//    evaluated at p (z = a), clamped to [min, max] of the neighbours' ranges.
//    This reproduces a range field that is linear in pixel coordinates
//    exactly; a planar surface has a second-order error, see the test: its
//    range is convex across the image, so the plane through the neighbours
//    lies above it (about +0.2-0.3 % at ORB features on the generated
//    streets, docs/real_traits.md). With inverse_range, 1 / range is fitted
//    as a linear function of the neighbours' 3-D bearings instead: on a
//    plane n.p = d it is n.b / d, so any plane is reproduced exactly. With
//    1-2 neighbours (or collinear ones) it is their inverse-distance average
//    (of 1 / range with inverse_range). The value is clamped to [min, max]
//    of the neighbours' ranges. A pixel holding a return keeps that return's range.
// 3. Trust (OR_t). p is in OR_t iff all four quadrants have a neighbour and
//    (max - min) / min of the four ranges (and p's own return, if any) is at
//    most max_relative_spread: no trust across a depth discontinuity, nor
//    far from returns. Pixels with some but not all neighbours, or failing
//    the spread test, still get an (untrusted) D̂; pixels with none get 0.
//
// Cost: per-row nearest-left/right tables (two sweeps per row), then at most
// 4 (radius_px + 1) table look-ups per pixel; rows without any return within
// radius_px are skipped. Rows run in parallel (cv::parallel_for_); every
// pixel is computed independently, so the result does not depend on threads.
// Frame-sized scratch is thread_local and reused between frames.
#include <string>

#include "hdpv/core/config.h"
#include "hdpv/depth/densifier.h"

namespace hdpv::depth {

struct InterpolationOptions {
  int radius_px = 8;                 // max distance to a quadrant neighbour (pixels of this image)
  double max_relative_spread = 0.1;  // (max - min) / min of the neighbours' ranges inside OR_t
  bool parallel = true;              // rows in parallel; same result either way
  bool inverse_range = false;        // fit 1 / range, linear in the 3-D bearing: exact on planes

  template <class V>
  void VisitFields(V& v) {
    v.Field("radius_px", radius_px, "max pixel distance to a LiDAR return in each quadrant; scale with image width");
    v.Field("max_relative_spread", max_relative_spread, "OR_t only where (max-min)/min of the 4 neighbours' ranges <= this");
    v.Field("parallel", parallel, "interpolate rows in parallel (identical results)");
    v.Field("inverse_range", inverse_range, "fit 1 / range as linear in the bearing (exact on planes) instead of range in pixels");
  }
  void Check() const {
    core::CheckOption(radius_px >= 1 && radius_px <= 255, "radius_px", "must be in [1, 255]");
    core::CheckOption(max_relative_spread >= 0 && max_relative_spread < 10, "max_relative_spread",
                      "must be in [0, 10)");
  }
};

class InterpolationDensifier final : public Densifier {
 public:
  using Options = InterpolationOptions;
  explicit InterpolationDensifier(const Options& options);
  std::string name() const override { return "interp"; }
  DenseDepth Densify(const cv::Mat& image_bgr, const SparseDepth& sparse) override;
  // The same without an image (the baseline does not look at pixels).
  DenseDepth Densify(const SparseDepth& sparse) const;

 private:
  Options options_;
};

}  // namespace hdpv::depth
