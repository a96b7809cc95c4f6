#pragma once
// No static point lies under the road: a landmark there is moved onto it.
//
// Two things put landmarks under the road (docs/real_traits.md, "Landmarks
// under the road"):
// - A car ahead driving the same way at nearly our speed gives, frame after
//   frame, the bearings of a static point farther along the same rays (for a
//   car at relative speed v - u, a point v / (v - u) times as far), so
//   triangulation puts it far away and, the car being below the camera,
//   under the road. Tracking takes it for a distant landmark: its bearing
//   turns with the car on a bend, not with the street, and the estimated yaw
//   and speed follow the car.
// - Repeated road paint (lane dashes, crosswalk stripes, kerb lines along
//   the way) matched one period off slides along the epipolar line the same
//   way.
// A landmark found there is moved along the keyframe's ray onto the road:
// the paint lands where it is, and a car's twin where the car meets the road,
// which the car leaves. action "erase" erases them instead: better where cars
// ahead are many, worse on the development routes and the sample, where most
// are paint (docs/real_traits.md, "Landmarks under the road"). "Under"
// allows the road ahead to climb or fall by `grade` against the camera's
// horizon.
#include <Eigen/Core>
#include <string>

#include "hdpv/core/config.h"
#include "hdpv/mapping/map.h"

namespace hdpv::mapping {

// Config section "mapping.below_road".
struct BelowRoadOptions {
  bool enabled = true;
  // Road depth below the camera (m); 0: measured from the LiDAR over the
  // first `road_frames` frames with returns (depth::RoadBelowCamera, options
  // in section "depth.road").
  double camera_height_m = 0.0;
  int road_frames = 15;
  double grade = 0.10;    // road slope tolerated against the camera's horizon (10 %: steep streets)
  double margin_m = 0.5;  // plus this much
  // Only landmarks observed by at least this many keyframes are tested.
  int min_observations = 2;
  // What becomes of one: "road": moved along the keyframe's ray onto the
  // road (erased when the ray does not meet the road in front); "erase".
  std::string action = "road";

  template <class V>
  void VisitFields(V& v) {
    v.Field("enabled", enabled, "resolve landmarks that lie under the road (cars ahead and repeated road paint seen as far points)");
    v.Field("camera_height_m", camera_height_m, "road depth below the camera (m); 0 = measure it from the LiDAR");
    v.Field("road_frames", road_frames, "frames with LiDAR whose road depths are averaged (median)");
    v.Field("grade", grade, "road slope tolerated against the camera's horizon");
    v.Field("margin_m", margin_m, "extra depth tolerated below the road (m)");
    v.Field("min_observations", min_observations, "test only landmarks with at least this many observations");
    v.Field("action", action, "road | erase: move a landmark under the road onto it along its ray, or drop it");
  }
  void Check() const;
};

// Whether p_in_cam lies more than road_below_camera_m + margin_m + grade *
// (its horizontal distance) below the camera along -up_in_cam.
bool BelowRoad(const Eigen::Vector3d& p_in_cam, const Eigen::Vector3d& up_in_cam, double road_below_camera_m,
               const BelowRoadOptions& options);

// The landmarks keyframe kf observes (with >= min_observations) that lie
// under the road seen from kf (its up_in_cam where measured, else the
// camera's z) are moved onto the road along kf's ray to them, or erased
// (action "erase", or a ray that meets the road behind or more than 50
// times the road's depth away). Returns how many were found.
int ResolveLandmarksBelowRoad(Map& map, KeyframeId kf, double road_below_camera_m, const BelowRoadOptions& options);

}  // namespace hdpv::mapping
