#pragma once
// What the report shows of single frames: where each feature's depth came
// from, and for a few frames the panorama with its features, D^s, D̂, OR_t and
// the features' mask as small JPEGs. Recording only: nothing here feeds back
// into tracking or mapping.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "hdpv/depth/densifier.h"

namespace hdpv::pipeline {

// Where a feature's depth comes from. A feature has a range when it lies in
// OR_t (D̂ sampled there, depth::SampleDepth); that range is kLidar when a
// LiDAR return of D^s (after the ego-vehicle drop) falls in the feature's own
// pixel, kDensified when none does (D̂'s value between returns). A feature
// without a range is kTriangulated when tracking matched it to a map point
// created by triangulation; otherwise kNone (no depth, or only the depth of
// an earlier frame through its map point).
enum class FeatureDepth : std::uint8_t { kNone, kLidar, kDensified, kTriangulated };

struct FeatureDepthCounts {
  int lidar = 0, densified = 0, triangulated = 0;
};

// The frame's D^s and D̂ kept past MakeFrame for the record (shared cv::Mat
// headers, no copies).
struct FrameDepthImages {
  cv::Mat sparse_range;  // CV_32F, 0 = no return
  depth::DenseDepth dense;
};

// JPEGs (base64) at most kSnapshotWidth pixels wide.
struct FrameSnapshot {
  int frame = 0;
  double timestamp_s = 0;
  int features = 0, tracked = 0;
  FeatureDepthCounts counts;
  int lidar_returns = 0;   // pixels of D^s with a return
  double or_fraction = 0;  // share of the panorama inside OR_t
  std::string panorama;    // features drawn, coloured by FeatureDepth; tracked ones filled
  std::string sparse;      // D^s, each return dilated so it shows at this size
  std::string dense;       // D̂, darkened outside OR_t
  std::string or_region;   // OR_t tinted green over the grey panorama
  std::string mask;        // pixels where no feature may be taken, tinted red
};

constexpr int kSnapshotWidth = 1024;
// The depth colour scale of the snapshots: log range from kDepthMinM to kDepthMaxM.
constexpr double kDepthMinM = 1.0, kDepthMaxM = 100.0;
// RGB of range r (m) on that scale.
std::array<std::uint8_t, 3> DepthColour(double range_m);

// Classifies the features of a frame (uv, ranges as in mapping::Keyframe;
// triangulated[i]: tracked to a triangulated map point).
std::vector<FeatureDepth> ClassifyFeatureDepth(const std::vector<Eigen::Vector2d>& uv,
                                               const std::vector<float>& ranges,
                                               const std::vector<bool>& triangulated,
                                               const cv::Mat& sparse_range);
FeatureDepthCounts CountFeatureDepth(const std::vector<FeatureDepth>& kinds);

// usable_mask: CV_8U, 255 = features may be taken (the extractor's mask).
FrameSnapshot MakeFrameSnapshot(const cv::Mat& image_bgr, const FrameDepthImages& depth,
                                const cv::Mat& usable_mask, const std::vector<Eigen::Vector2d>& uv,
                                const std::vector<FeatureDepth>& kinds, const std::vector<bool>& tracked);

// Frame indices of `count` snapshots spread over a run of `frames` frames
// (the middles of equal parts).
std::vector<size_t> SnapshotFrames(size_t frames, int count = 3);

}  // namespace hdpv::pipeline
