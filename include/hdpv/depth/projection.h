#pragma once
// LiDAR -> panorama projection: the sparse range image D^s of a frame.
//
// Every point of every scan paired with the frame is moved into the camera
// frame at the image time with that scan's own cam_from_lidar (scans may be
// taken at other times than the image), projected with the EquirectCamera and
// z-buffered: per pixel the nearest return (smallest range) wins; among equal
// ranges the first point (scan order, then point order) wins, so the result
// does not depend on threading.
//
// Depth everywhere in hdpv is range along the camera ray (metres), like depth_gt.
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>
#include <cstddef>
#include <opencv2/core.hpp>
#include <vector>

#include "hdpv/core/config.h"
#include "hdpv/geometry/equirect_camera.h"
#include "hdpv/geometry/rigid3.h"

namespace hdpv::depth {

// Config section "depth.projection".
struct ProjectionOptions {
  double min_range_m = 1.0;    // returns closer than this (camera-frame range) are dropped
  double max_range_m = 120.0;  // returns further than this are dropped
  // Self-occlusion box of the vehicle body, axis aligned in the LiDAR sensor
  // frame (the frame the scan points are in): points inside are dropped.
  // Both empty = no box; otherwise both hold 3 numbers with min < max.
  std::vector<double> self_box_min;
  std::vector<double> self_box_max;
  bool parallel = true;        // project points with cv::parallel_for_ (same result either way)
  // A pixel's range is the mean of its returns within this relative distance
  // of the nearest one (the same surface), at their mean position; farther
  // ones are occluded. 0: the nearest return alone. Why not the nearest: a
  // pixel spans a range of depths on a slanted surface (1.4 % per pixel on
  // the road at -23 deg elevation, 1024 px), and the nearest of several
  // returns in it sits at its near edge, so depth at features came out short
  // (docs/real_traits.md, "The z-buffer's near-edge bias").
  double surface_tolerance = 0.05;

  template <class V>
  void VisitFields(V& v) {
    v.Field("min_range_m", min_range_m, "drop returns closer than this (m, range in camera frame)");
    v.Field("max_range_m", max_range_m, "drop returns further than this (m)");
    v.Field("self_box_min", self_box_min, "vehicle-body box min corner [x, y, z] in the LiDAR frame; [] = none");
    v.Field("self_box_max", self_box_max, "vehicle-body box max corner [x, y, z] in the LiDAR frame; [] = none");
    v.Field("parallel", parallel, "project in parallel (cv::parallel_for_); results are identical");
    v.Field("surface_tolerance", surface_tolerance,
            "average a pixel's returns within this relative distance of its nearest (0: nearest only)");
  }
  void Check() const;
  bool has_self_box() const { return !self_box_min.empty(); }
};

// One scan paired with the frame and its transform into the image-time camera frame.
struct ScanInput {
  pcl::PointCloud<pcl::PointXYZI>::ConstPtr cloud;
  geometry::Rigid3d cam_from_lidar;
};

// One z-buffer winner.
struct DepthSample {
  int col = 0, row = 0;        // image-array pixel
  Eigen::Vector2f uv;          // exact continuous projection (inside the pixel)
  float range_m = 0;           // range along the camera ray
};

struct ProjectionStats {
  size_t points_in = 0;        // points offered (finite or not)
  size_t dropped_invalid = 0;  // non-finite, at the camera centre or on the pole axis
  size_t dropped_range = 0;    // outside [min_range_m, max_range_m]
  size_t dropped_self = 0;     // inside the self-occlusion box
  size_t occluded = 0;         // projected but lost the z-buffer to a nearer return
  size_t averaged = 0;         // returns averaged into a nearer one of the same surface (surface_tolerance)
};

struct SparseDepth {
  geometry::EquirectCamera camera;
  cv::Mat range;                     // CV_32F, height x width, metres; 0 = no return
  std::vector<DepthSample> samples;  // one per non-zero pixel, row-major order
  ProjectionStats stats;
};

SparseDepth ProjectScans(const std::vector<ScanInput>& scans,
                         const geometry::EquirectCamera& camera,
                         const ProjectionOptions& options);

// Rebuilds range/samples from a given sparse range image (CV_32F, 0 = none);
// sample uv is the pixel centre. For tests and for tools that read D^s from disk.
SparseDepth SparseFromImage(const cv::Mat& range, const geometry::EquirectCamera& camera);

// Removes the samples on pixels where `usable` (CV_8U, the image's size) is
// 0: returns that project onto the ego vehicle are not what the image shows
// there (the scanner sees past the body's edge where the camera does not),
// and densifying them would give the road beside the body the depth of the
// road under it. Returns how many were removed.
size_t DropMaskedSamples(const cv::Mat& usable, SparseDepth* sparse);

}  // namespace hdpv::depth
