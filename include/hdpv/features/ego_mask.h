#pragma once
// The ego vehicle's pixels, found from the sequence itself.
//
// Why: a mobile mapping camera sees the car that carries it (real YUTO: the
// white body above a black band below ~0.8 H, ../shared/yuto/README.md).
// Corners on the body do not move with the scene, so a tracker that keeps
// them estimates zero motion; the body's outline is curved, so no fixed
// bottom fraction masks it without throwing away good road features.
//
// What is static in the image while the vehicle moves: over K frames spread
// along the sequence (distance-triggered panoramas, so every pair is metres
// apart), a pixel's image gradient g_k keeps its direction where the image
// content is fixed to the camera, and averages out where the scene moves past.
// Coherence |sum v_k| / sum |v_k| of the double-angle vectors v_k (|g_k|
// long, at twice g_k's angle, so that an edge counts the same whichever side
// is brighter: a dark post against sky and facades) is 1 for a static edge
// whatever the exposure of each frame, and ~1/sqrt(K) for the moving scene. A pixel is
//  - static: mean |g| >= min_gradient (above the sensor noise) and coherence
//    >= min_coherence;
//  - dark: never brighter than dark_max in any frame (the black band, where
//    no sensor looks).
// The vehicle is the static-or-dark pixels connected (after a closing of
// close_px) to the bottom row, plus whatever they enclose (the body's smooth
// paint between its outline and the band has no gradient to test: it is
// every pixel that cannot reach the top row without crossing the vehicle),
// dilated by margin_px so that no corner or descriptor patch straddles the
// outline. Static pixels elsewhere (a car driven ahead at the same speed) do
// not touch the bottom row and are left alone. Road edge lines are nearly
// static while driving straight (min_coherence is set above what they reach
// over frames spread along a route with turns); where they do pass, they are
// lines without corners and lose nothing.
#include <opencv2/core.hpp>
#include <vector>

#include "hdpv/core/config.h"

namespace hdpv::features {

// Section "features.ego_mask".
struct EgoMaskOptions {
  bool enabled = true;          // find the vehicle before tracking (ignored when features.mask_path is set)
  int frames = 30;              // frames spread over the sequence that are compared
  double min_coherence = 0.85;  // static: |sum g| / sum |g| over the frames >= this (moving scene: ~1/sqrt(frames))
  double min_gradient = 3.0;    // static: mean gradient >= this (8-bit levels per px; sensor noise gives ~1)
  int dark_max = 20;            // dark: no frame brighter than this (8-bit) at the pixel
  double close_px = 6.0;        // closing that joins the static outline (px at 1024 width)
  double margin_px = 12.0;      // dilation of the vehicle (px at 1024 width): about half an ORB patch

  template <class V>
  void VisitFields(V& v) {
    v.Field("enabled", enabled, "find the ego vehicle's pixels from the sequence (no effect when mask_path is set)");
    v.Field("frames", frames, "frames spread over the sequence compared for static content");
    v.Field("min_coherence", min_coherence, "static pixel: |sum of gradients| / sum of |gradients| >= this");
    v.Field("min_gradient", min_gradient, "static pixel: mean gradient >= this (8-bit levels per px)");
    v.Field("dark_max", dark_max, "dark pixel: never brighter than this (8-bit) in any compared frame");
    v.Field("close_px", close_px, "closing radius joining the vehicle's outline (px at 1024 width)");
    v.Field("margin_px", margin_px, "dilation of the vehicle mask (px at 1024 width)");
  }
  void Check() const;
};

struct EgoMask {
  cv::Mat vehicle;        // CV_8U, 255 = ego vehicle (or black band), the frames' size
  double fraction = 0;    // of the image's pixels
  int frames_used = 0;
  int static_pixels = 0;  // before connection / filling
};

// Accumulates frames (BGR or grey, all of one size) and estimates the mask.
class EgoMaskEstimator {
 public:
  explicit EgoMaskEstimator(const EgoMaskOptions& options) : options_(options) {}
  void Add(const cv::Mat& image);
  int frames() const { return frames_; }
  // Needs >= 2 frames; throws otherwise.
  EgoMask Estimate() const;

 private:
  EgoMaskOptions options_;
  cv::Mat sum_gx_, sum_gy_, sum_mag_;  // CV_32F
  cv::Mat max_grey_;                   // CV_8U
  int frames_ = 0;
};

}  // namespace hdpv::features
