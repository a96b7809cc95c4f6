#pragma once
// Private to src/sim: the ego vehicle as its own panoramic camera sees it.
// The vehicle is rigid with the camera, so which pixels it covers, and at
// what distance and normal, is computed once per panorama size; only its
// shading (sun, shadows of the town, reflections) changes from frame to frame.
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

#include "hdpv/geometry/rigid3.h"
#include "hdpv/sim/options.h"

namespace hdpv::sim::detail {

enum class EgoPart : std::uint8_t { kNone = 0, kBand, kBody, kRack, kSensor };

// One part: an axis-aligned box in the vehicle frame (x forward, y right,
// z down), or a capped cylinder (axis a through c).
struct EgoShape {
  EgoPart part = EgoPart::kBody;
  bool cylinder = false;
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();  // box corners
  Eigen::Vector3d c = Eigen::Vector3d::Zero(), a = Eigen::Vector3d::UnitZ();  // cylinder centre and unit axis
  double radius = 0, half_length = 0;
};

// Nearest hit of the ray o + t d (t > 0) with the shape; normal faces the ray.
bool IntersectEgoShape(const EgoShape& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double* t,
                       Eigen::Vector3d* normal);

// The vehicle's parts from the options (heights above the road become z of
// the vehicle frame with the IMU imu_height_m above the road) plus the LiDAR
// head at its calibrated place, on a post down to the roof rack.
std::vector<EgoShape> BuildEgoShapes(const EgoOptions& o, double imu_height_m,
                                     const geometry::Rigid3d& imu_from_lidar);

// Per pixel of a w x h panorama: part (CV_8U, EgoPart) and, where a part is
// hit, distance from the camera centre and unit normal in the camera frame
// (CV_32FC4: nx ny nz t). Rows whose centre lies below black_band_fraction * h
// are kBand.
struct EgoImage {
  cv::Mat part;
  cv::Mat hit;
  int width = 0, height = 0;
};
EgoImage RenderEgoImage(const std::vector<EgoShape>& shapes, const geometry::Rigid3d& imu_from_cam, int w, int h,
                        double black_band_fraction);

}  // namespace hdpv::sim::detail
