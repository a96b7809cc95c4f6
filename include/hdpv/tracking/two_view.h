#pragma once
// Two-view geometry of panoramas from bearing matches alone, for a map
// segment whose only keyframe holds too few landmarks to track or to pose a
// frame by P3P (one-sided LiDAR over a stretch with little texture on that
// side: tens of depth landmarks, of which the next frame finds a handful).
// The features without depth still match by the hundred, so:
//   1. the essential matrix by RANSAC over the linear eight-point solution on
//      bearing vectors (b2^T E b1 = 0; any direction of the sphere, no image
//      plane), inliers by their angle to the epipolar planes;
//   2. its decomposition, the rotation and translation direction that put
//      most inliers in front of both cameras;
//   3. the translation's length from the matches that have a LiDAR range in
//      either view: the median ratio of that range to the point's range
//      triangulated with a unit baseline.
// This is the monocular two-view start of ORB-SLAM with the scale read from
// the depth a one-frame start lacked in numbers, not in kind.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "hdpv/geometry/rigid3.h"
#include "hdpv/mapping/map.h"
#include "hdpv/tracking/tracker.h"

namespace hdpv::tracking {

struct RelativePoseResult {
  bool ok = false;
  geometry::Rigid3d cam2_from_cam1;  // unit translation
  std::vector<char> inliers;         // per pair: epipolar inlier in front of both cameras
  int num_inliers = 0;
  int iterations = 0;
};

// E with b2^T E b1 = 0 from n >= 8 pairs (least squares, then projected onto
// the essential manifold: singular values 1, 1, 0). Zero when degenerate.
Eigen::Matrix3d EssentialFromBearings(const std::vector<Eigen::Vector3d>& b1,
                                      const std::vector<Eigen::Vector3d>& b2,
                                      const std::vector<std::size_t>& use);

// RANSAC over eight-pair samples, then E refitted on the inliers and
// decomposed (cheirality). A pair is an inlier when both bearings lie within
// inlier_angle_rad of the other's epipolar plane. ok when >= min_inliers are
// inliers in front of both cameras. Deterministic for a seed.
RelativePoseResult EstimateRelativePoseRansac(const std::vector<Eigen::Vector3d>& b1,
                                              const std::vector<Eigen::Vector3d>& b2, double inlier_angle_rad,
                                              int max_iterations, int min_inliers, std::uint64_t seed);

// Range along b1 (camera 1) of the midpoint triangulation of b1 and b2 given
// cam2_from_cam1; *range2 receives the range from camera 2, *parallax_rad the
// angle between the two rays. Negative when a ray points away from the point.
double TriangulateRange(const geometry::Rigid3d& cam2_from_cam1, const Eigen::Vector3d& b1,
                        const Eigen::Vector3d& b2, double* range2, double* parallax_rad);

// The frame against the segment's only keyframe kf by the steps above
// (options: relocalisation's matching bounds, inlier_px and
// ransac_iterations; two_view_* for acceptance). On success *frame is posed,
// its inlier features that match a landmark of kf are linked to it, and
// need_keyframe is set (triangulation with kf makes the map). On failure
// *frame is left as it was.
TrackResult TwoViewBootstrap(const mapping::Map& map, KeyframeId kf, const RelocalisationOptions& options,
                             std::uint64_t seed, mapping::Keyframe* frame);

}  // namespace hdpv::tracking
