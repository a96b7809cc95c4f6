#pragma once
// The vehicle's motion along the route: a curvature-bounded driving line in the right
// lane, a speed profile (cruise 3-8 m/s per street, slower in curves, full
// stops at some intersections, limited acceleration) and small roll/pitch.
//
// Vehicle frame = the IMU frame of the calibration: x forward, y right,
// z down (the YUTO calibrations map the camera's z axis to IMU -z, so the IMU
// must be z-down for an upright panorama). World = local ENU, road at z = 0.
#include <Eigen/Core>
#include <vector>

#include "hdpv/geometry/rigid3.h"
#include "hdpv/sim/options.h"

namespace hdpv::sim {

class VehicleTrajectory {
 public:
  // centre: route centre line (~0.5 m apart); node_arclength: where the route
  // passes intersections (stop candidates).
  VehicleTrajectory(const std::vector<Eigen::Vector2d>& centre, const std::vector<double>& node_arclength,
                    const RouteOptions& options, std::uint64_t seed);

  double duration() const { return knot_t_.back(); }
  double length() const { return s_.back(); }
  // Distance driven at time t (clamped to [0, duration]).
  double DistanceAt(double t) const;
  // First time the vehicle reaches distance s.
  double TimeAtDistance(double s) const;
  double SpeedAt(double t) const;
  // world_from_imu at time t.
  geometry::Rigid3d WorldFromVehicle(double t) const;
  // Driving line position (z = 0) at distance s.
  Eigen::Vector2d PositionAtDistance(double s) const;

 private:
  double Interp(const std::vector<double>& v, double s) const;

  RouteOptions options_;
  std::uint64_t seed_;
  double ds_ = 0.25;
  std::vector<double> s_, x_, y_, heading_, speed_, accel_, curvature_;
  std::vector<double> knot_t_, knot_s_;  // monotone time -> distance (stops repeat s)
};

}  // namespace hdpv::sim
