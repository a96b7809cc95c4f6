#pragma once
// Embree ray casting of the town: equirectangular panoramas (colour + depth
// along the ray), pinhole views (colour + z-depth) and spinning-LiDAR scans.
// Every pixel and every LiDAR ray is computed independently (TBB over rows /
// azimuths) and noise is a hash of (seed, frame, pixel), so the output does
// not depend on the thread schedule.
#include <Eigen/Core>
#include <array>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "hdpv/geometry/rigid3.h"
#include "hdpv/sim/options.h"
#include "hdpv/sim/town.h"

namespace hdpv::sim {

class Traffic;
class VehicleTrajectory;

// Lighting and camera response of one frame.
struct FrameLook {
  std::uint64_t frame_seed = 0;  // noise stream of this frame
  double gain = 1.0;             // exposure x gain
  double time_s = 0.0;           // the frame's time (the clouds drift)
  // Camera artefacts (options.artefacts; the defaults change nothing).
  std::uint64_t frame_index = 0;                   // per-frame wobble of the Ladybug sensor gains
  std::array<double, 3> channel_gain = {1, 1, 1};  // white balance (R G B), on top of gain
  // Poses of the camera at shutter open and close in the frame's camera
  // (cam_at_open_from_cam); the shutter is centred on time_s. Identity: no
  // motion blur.
  geometry::Rigid3d cam_at_open_from_cam, cam_at_close_from_cam;
};

struct LidarPoint {
  float x, y, z, intensity;  // LiDAR sensor frame; intensity 0..255
};

// HDL-32E-like beam elevations: -30.67 .. +10.67 deg in 32 steps of 4/3 deg.
std::vector<double> Hdl32ElevationsDeg();

class Renderer {
 public:
  // town must outlive the renderer. Loads the photo textures (InputError
  // naming a missing file). With options.traffic on, the moving agents are
  // built along the route and keep clear of ego, the vehicle's motion (then
  // required; it must outlive the renderer).
  Renderer(const Town& town, const SimOptions& options, const VehicleTrajectory* ego = nullptr);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // With ego.enabled, the vehicle carrying the rig is drawn into every
  // panorama (body, rack, LiDAR head at its calibrated place, black band);
  // call once before RenderPanorama. Transforms from the calibration.
  void SetRig(const geometry::Rigid3d& imu_from_cam, const geometry::Rigid3d& imu_from_lidar);

  // bgr: CV_8UC3 (width x height from options.camera), depth: CV_32F metres
  // along the ray through each pixel centre (0 = sky and ego vehicle),
  // moving: CV_8U, 255 where that ray's first hit is a moving car or
  // pedestrian (traffic), else 0. Any may be null.
  void RenderPanorama(const geometry::Rigid3d& world_from_cam, const FrameLook& look, cv::Mat* bgr,
                      cv::Mat* depth, cv::Mat* moving = nullptr) const;

  // Pinhole camera with OpenCV axes (x right, y down, z forward); depth is z.
  void RenderPinhole(const geometry::Rigid3d& world_from_cam, double fx, double fy, double cx, double cy,
                     int width, int height, const FrameLook& look, cv::Mat* bgr, cv::Mat* depth) const;

  // One revolution. world_from_lidar(fraction) gives the sensor pose at each
  // fraction [0, 1) of the revolution (constant for an instantaneous scan),
  // firing_time(fraction) the time (s) the azimuth fires: where the moving
  // agents are. Points are in the sensor frame of their own firing; no-return
  // rays are left out. Order: azimuth-major, then beam.
  template <class PoseFn, class TimeFn>
  std::vector<LidarPoint> Scan(const PoseFn& world_from_lidar, const TimeFn& firing_time,
                               std::uint64_t scan_seed) const {
    const int n = options_.lidar.azimuth_steps;
    std::vector<geometry::Rigid3d> poses(n);
    std::vector<double> times(n);
    for (int j = 0; j < n; ++j) {
      const double fraction = static_cast<double>(j) / n;
      poses[j] = world_from_lidar(fraction);
      times[j] = firing_time(fraction);
    }
    return ScanWithPoses(poses, times, scan_seed);
  }
  std::vector<LidarPoint> ScanWithPoses(const std::vector<geometry::Rigid3d>& world_from_lidar_per_azimuth,
                                        const std::vector<double>& time_per_azimuth, std::uint64_t scan_seed) const;

  // The moving agents (null when options.traffic has none).
  const Traffic* traffic() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
  SimOptions options_;
};

}  // namespace hdpv::sim
