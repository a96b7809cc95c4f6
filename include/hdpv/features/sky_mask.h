#pragma once
// Sky detection on the panorama, and the keypoints too close to it.
//
// Why: corners on the skyline are not points of the scene. Where a roofline
// crosses a cloud's edge, or a tree crown's outline meets the sky, the corner
// slides along the outline as the camera moves (a far edge behind a near one,
// or the contour of a round object), yet the feature gets the near object's
// depth. Measured on generated streets (docs/results.md): dropping the
// keypoints within a few pixels of the sky removes most of a systematic
// camera tilt in forward motion (~0.5 deg per 100 m).
//
// The sky: pixels above the horizon row (v < H/2) that are sky-coloured
// (blue: B >= R + blue_margin and B >= G; or bright, grey and not warm, as
// clouds and haze are: min(R,G,B) >= bright_min, max - min <= grey_spread,
// B >= R; a light pink or cream facade is warm), smooth
// (Sobel gradient of the 3x3-blurred grey image <= max_gradient, 8-bit
// levels) and connected to the top seed_fraction of the rows through such
// pixels. Large smooth sky-coloured surfaces connected to the sky (a glass
// facade reflecting it) may be included: their features reflect the sky
// and move with it too. blue_patches adds the blue smooth patches above the
// horizon that do not touch the sky (windows reflecting blue sky); bright grey
// ones are left out, as a pale wall looks the same.
#include <opencv2/core.hpp>
#include <vector>

#include "hdpv/core/config.h"

namespace hdpv::features {

// Section "features.sky".
struct SkyMaskOptions {
  bool enabled = true;          // no keypoints near the sky
  double margin_px = 3.0;       // no keypoints this close to a sky pixel (px at 1024 width), times scale^octave
  int blue_margin = 10;         // blue sky: B >= R + this (8-bit)
  int bright_min = 170;         // cloud/haze: min(R, G, B) >= this
  int grey_spread = 40;         // cloud/haze: max - min <= this
  double max_gradient = 24.0;   // smooth: Sobel magnitude / 8 (8-bit levels per pixel) <= this
  double seed_fraction = 0.05;  // sky must connect to the top rows of this fraction of the height
  bool connected = true;        // false: every sky-coloured smooth pixel above the horizon (reflections too)
  bool blue_patches = true;     // with connected: also blue smooth patches anywhere above the horizon

  template <class V>
  void VisitFields(V& v) {
    v.Field("enabled", enabled, "drop keypoints near the sky (skyline corners are not scene points)");
    v.Field("margin_px", margin_px, "distance to the sky that drops a keypoint (px at 1024 width, times scale^octave)");
    v.Field("blue_margin", blue_margin, "blue sky: B >= R + this (8-bit levels)");
    v.Field("bright_min", bright_min, "clouds/haze: min(R,G,B) >= this (8-bit)");
    v.Field("grey_spread", grey_spread, "clouds/haze: max(R,G,B) - min(R,G,B) <= this");
    v.Field("max_gradient", max_gradient, "sky is smooth: gradient (8-bit levels per px) <= this");
    v.Field("seed_fraction", seed_fraction, "sky connects to the top rows of this fraction of the height");
    v.Field("connected", connected, "sky must connect to the top rows; false: also sky-coloured smooth patches (reflections)");
    v.Field("blue_patches", blue_patches, "also blue smooth patches not connected to the sky (glass reflecting it)");
  }
  void Check() const;
};

// CV_8U, the image's size, 255 = sky. image: BGR CV_8UC3 (grey input: no sky).
cv::Mat SkyMask(const cv::Mat& image, const SkyMaskOptions& options);
// The same with the image's grey version (CV_8U, cv::COLOR_BGR2GRAY) at hand,
// so a caller that has one (the feature extractor) does not convert twice.
cv::Mat SkyMask(const cv::Mat& image, const cv::Mat& grey, const SkyMaskOptions& options);

// CV_32F, the mask's size: distance (px) of every pixel to the nearest sky
// pixel, across the left/right seam; exact up to max_distance, +inf where it
// is larger than that (and everywhere when there is no sky).
cv::Mat SkyDistance(const cv::Mat& sky, double max_distance);

}  // namespace hdpv::features
