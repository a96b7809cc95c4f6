#pragma once
#include <cstdint>
// ORB features on the equirectangular panorama, spread over a grid.
//
// Pyramid: n_levels levels, level l the grey image resized by scale_factor^-l
// (cv::resize, INTER_LINEAR_EXACT, each level from the one above, sizes
// rounded like cv::ORB), every level padded left and right by 32 wrapped
// columns (wrap_seam) so corners on the seam are detected, oriented and
// described from their true neighbourhood at every level; only corners whose
// centre lies in the original columns exist, so each corner is found once.
// Keypoints stay 31 level pixels (the ORB patch) off the top and bottom of
// every level, and off the left/right too without wrap_seam. Masked out: the
// top mask_top_fraction of rows (sky), the bottom mask_bottom_fraction
// (0 by default), and zero pixels of an optional mask PNG or of the
// ego-vehicle mask found from the sequence (SetMaskImage; resized to the
// frame with nearest neighbour); a corner is tested at its level-0 pixel.
// Also masked (sky.enabled): corners closer to the sky than sky.margin_px *
// scale^level (sky_mask.h), because skyline corners are not scene points.
//
// Detection and spreading (ORB-SLAM-like, one detection pass): cv::FAST
// (9/16, non-max suppression) runs once per level at min_fast_threshold.
// The FAST score of a corner is the largest threshold it passes, so the
// corners with score >= fast_threshold are exactly those a detection at
// fast_threshold would give. The image is cut into grid_cols x grid_rows
// cells (by level-0 position); a cell whose fast_threshold corners (all
// levels) are fewer than its share (n_features / usable cells) takes its
// min_fast_threshold corners too, the others only their fast_threshold ones.
// Per cell and level the best ceil(oversample * share * w_l) by FAST score
// are kept (w_l: ORB's geometric split of features over levels), scored by
// Harris response (7x7 block on the level image) and pooled over levels.
// Then features are dealt round-robin: every cell's best (Harris response),
// then every cell's second best, ... until n_features are taken; in the last
// round the strongest go first. Ties are broken by position and level, so
// the output is deterministic (and independent of `parallel`).
//
// Orientation: intensity centroid over a disc of radius 15 on the level
// image. Descriptors: cv::ORB::compute (its standard 31x31 rBRIEF pattern,
// on the Gaussian-blurred level image) on each padded level: the same
// descriptor as cv::ORB gives for the same corner, level and angle (our disc
// differs slightly from cv::ORB's, so angles may differ by a little).
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <string>
#include <vector>

#include "hdpv/core/config.h"
#include "hdpv/features/ego_mask.h"
#include "hdpv/features/sky_mask.h"
#include "hdpv/geometry/equirect_camera.h"

namespace hdpv::features {

// Config section "features".
struct FeatureExtractorOptions {
  int n_features = 2000;           // features per frame (fewer only when the image has fewer corners)
  double scale_factor = 1.2;       // pyramid scale between levels
  int n_levels = 8;                // pyramid levels
  int fast_threshold = 20;         // FAST threshold of the first pass
  int min_fast_threshold = 7;      // FAST threshold in cells the first pass left short
  int grid_cols = 32;              // grid cells across the image
  int grid_rows = 16;              // grid cells down the image
  double oversample = 3.0;         // FAST candidates kept per cell for Harris ranking, times its share
  double mask_top_fraction = 0.1;  // rows from the top that get no features (sky)
  // Rows from the bottom without features. 0: the ego vehicle is found from
  // the sequence instead (ego_mask.h), its outline being curved.
  double mask_bottom_fraction = 0.0;
  std::string mask_path;           // optional PNG, non-zero = usable; empty = none
  bool wrap_seam = true;           // detect across the left/right seam
  bool parallel = true;            // pyramid levels in parallel (cv::parallel_for_); same result either way
  SkyMaskOptions sky;              // no corners near the sky (sky_mask.h)
  EgoMaskOptions ego_mask;         // no corners on the ego vehicle (ego_mask.h; off when mask_path is set)
  // Standard deviation of a keypoint's position at octave 0 (px; times
  // scale_factor^octave above): the bearing sigma of every residual and gate
  // downstream. Matched keypoints of consecutive generated panoramas differ
  // from the ground-truth projection by 0.45 px rms per axis (measured at
  // commit 25b41e2); 1 px let 2.45 px errors in at full weight, and the
  // frame-to-frame rotation error was 1.5x what it is at 0.5 px.
  double keypoint_sigma_px = 0.5;

  template <class V>
  void VisitFields(V& v) {
    v.Field("n_features", n_features, "ORB features per frame");
    v.Field("scale_factor", scale_factor, "pyramid scale factor between levels");
    v.Field("n_levels", n_levels, "pyramid levels");
    v.Field("fast_threshold", fast_threshold, "FAST threshold, first pass");
    v.Field("min_fast_threshold", min_fast_threshold, "FAST threshold in cells the first pass left short");
    v.Field("grid_cols", grid_cols, "grid cells across the image (feature spreading)");
    v.Field("grid_rows", grid_rows, "grid cells down the image");
    v.Field("oversample", oversample, "FAST candidates kept per cell (Harris-ranked), times the cell's share");
    v.Field("mask_top_fraction", mask_top_fraction, "fraction of rows at the top without features (sky)");
    v.Field("mask_bottom_fraction", mask_bottom_fraction, "fraction of rows at the bottom without features (vehicle)");
    v.Field("mask_path", mask_path, "optional mask PNG (non-zero = usable); empty = none");
    v.Field("wrap_seam", wrap_seam, "detect and describe across the left/right seam");
    v.Field("parallel", parallel, "process pyramid levels in parallel (identical results)");
    v.Section("sky", sky);
    v.Section("ego_mask", ego_mask);
    v.Field("keypoint_sigma_px", keypoint_sigma_px,
            "keypoint position sigma at octave 0 (px, times scale_factor^octave): the bearing sigma of tracking and BA");
  }
  void Check() const;
};

struct FrameFeatures {
  geometry::EquirectCamera camera;
  std::vector<cv::KeyPoint> keypoints;    // OpenCV image coordinates, level-0 pixels; octave = level
  cv::Mat descriptors;                    // N x 32, CV_8U
  std::vector<Eigen::Vector2d> uv;        // EquirectCamera coordinates, u in [0, W)
  std::vector<Eigen::Vector3d> bearings;  // unit, camera frame: camera.Unproject(uv)
  std::vector<float> level_scale;         // scale of each pyramid level (1, s, s^2, ...)

  size_t size() const { return keypoints.size(); }
};

// Each keypoint's pyramid level as one byte (what keyframes keep of it).
// Throws ContractError on a level outside [0, 127].
std::vector<std::int8_t> Octaves(const std::vector<cv::KeyPoint>& keypoints);

class FeatureExtractor {
 public:
  using Options = FeatureExtractorOptions;
  // Reads the mask PNG now: InputError naming it when it cannot be read.
  explicit FeatureExtractor(const Options& options);

  // image: BGR (CV_8UC3) or grey (CV_8UC1) panorama of any size.
  FrameFeatures Extract(const cv::Mat& image) const;

  // The usable-pixel mask for a width x height frame (CV_8U, 255 = usable).
  // At the mask image's size it is the extractor's own copy: read, do not write.
  cv::Mat Mask(int width, int height) const;

  // Replaces the mask PNG's pixels (non-zero = usable; resized to each frame
  // with nearest neighbour): the ego-vehicle mask found from the sequence.
  void SetMaskImage(const cv::Mat& usable);
  bool HasMaskImage() const { return !mask_png_.empty(); }

  const Options& options() const { return options_; }

 private:
  Options options_;
  cv::Mat BuildMask(int width, int height) const;
  cv::Mat mask_png_;    // as read, CV_8U; empty when none
  cv::Mat mask_cache_;  // BuildMask at mask_png_'s size; empty when no mask image
};

}  // namespace hdpv::features
