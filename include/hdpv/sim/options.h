#pragma once
// Options of the town simulator (`hdpv_sim`). A preset fills these; `--set
// section.key=value` overrides any field afterwards (strict: unknown keys are
// errors). Lengths in metres, angles in degrees, times in seconds.
#include <cstdint>
#include <string>
#include <vector>

#include "hdpv/core/config.h"

namespace hdpv::sim {

// The procedural town: a jittered street grid with some curved streets,
// dressed with buildings, sidewalks, curbs, trees, poles and parked cars.
struct TownOptions {
  std::string style = "urban";          // urban | residential | parking
  double block_x_m = 70;                // mean street spacing east-west
  double block_y_m = 55;                // mean street spacing north-south
  double node_jitter_m = 5;             // random shift of each intersection
  double curve_probability = 0.35;      // fraction of streets bent sideways
  double curve_offset_m = 7;            // max sideways bend of a curved street
  double road_half_width_m = 5.5;       // centre line to curb (2 lanes + parking)
  double sidewalk_width_m = 2.5;
  double building_fill = 0.85;          // probability a frontage slot gets a building
  double building_min_height_m = 5;
  double building_max_height_m = 18;
  double tree_spacing_m = 13;           // mean spacing of street trees (0: none)
  double pole_spacing_m = 27;           // mean spacing of lamp poles (0: none)
  double parked_car_probability = 0.3;  // per 7 m parking slot
  double dress_radius_m = 110;          // only streets this close to the route get objects
  // The cloud layer: a textured plane this high above the road, seen with
  // parallax from the camera's position and drifting with the wind (seeded
  // direction). Clouds at infinity would be a rotation reference no real sky
  // gives; static ones a landmark no real sky gives.
  double cloud_height_m = 1000;
  double wind_mps = 8;                  // cloud drift speed (0: static)
  std::string texture_dir;              // empty: <repo>/data/textures

  template <class V>
  void VisitFields(V& v) {
    v.Field("style", style, "urban | residential | parking");
    v.Field("block_x_m", block_x_m, "mean street spacing east-west (m)");
    v.Field("block_y_m", block_y_m, "mean street spacing north-south (m)");
    v.Field("node_jitter_m", node_jitter_m, "random shift of each intersection (m)");
    v.Field("curve_probability", curve_probability, "fraction of streets bent sideways");
    v.Field("curve_offset_m", curve_offset_m, "largest sideways bend of a curved street (m)");
    v.Field("road_half_width_m", road_half_width_m, "centre line to curb (m)");
    v.Field("sidewalk_width_m", sidewalk_width_m, "sidewalk width (m)");
    v.Field("building_fill", building_fill, "probability that a frontage slot has a building");
    v.Field("building_min_height_m", building_min_height_m, "lowest building (m)");
    v.Field("building_max_height_m", building_max_height_m, "tallest building (m)");
    v.Field("tree_spacing_m", tree_spacing_m, "mean spacing of street trees (m, 0 = none)");
    v.Field("pole_spacing_m", pole_spacing_m, "mean spacing of lamp poles (m, 0 = none)");
    v.Field("parked_car_probability", parked_car_probability, "probability per 7 m parking slot");
    v.Field("dress_radius_m", dress_radius_m, "streets closer than this to the route get objects (m)");
    v.Field("cloud_height_m", cloud_height_m, "height of the cloud layer above the road (m)");
    v.Field("wind_mps", wind_mps, "drift speed of the clouds (m/s, seeded direction; 0 = static)");
    v.Field("texture_dir", texture_dir, "photo textures; empty = <repo>/data/textures");
  }
  void Check() const;
};

// The driven route and the vehicle's motion along it.
struct RouteOptions {
  std::string pattern = "sample";   // sample | lot | big_loop | random_loops
  double length_m = 250;            // route is cut at this length
  int grid_x = 6, grid_y = 5;       // intersections of the street grid
  int loops = 3;                    // random_loops: block loops inserted
  double loop_blocks = 1;           // random_loops: loop size in blocks (1 or 2)
  double min_speed_mps = 3;         // cruise speed range per street
  double max_speed_mps = 8;
  double lateral_acc_mps2 = 1.6;    // slows down in curves
  double accel_mps2 = 1.0;
  double decel_mps2 = 1.6;
  double stop_probability = 0.3;    // per intersection passed
  double stop_min_s = 1.0, stop_max_s = 4.0;
  double lane_offset_m = 1.8;       // right of the centre line
  double imu_height_m = 2.7;        // IMU above the road (camera ~0.1 m lower: the script's lever arm)
  double sway_deg = 0.35;           // small random roll/pitch on top of the dynamics

  template <class V>
  void VisitFields(V& v) {
    v.Field("pattern", pattern, "sample | lot | big_loop | random_loops");
    v.Field("length_m", length_m, "route length (m); the route is cut here");
    v.Field("grid_x", grid_x, "intersections east-west");
    v.Field("grid_y", grid_y, "intersections north-south");
    v.Field("loops", loops, "random_loops: number of block loops");
    v.Field("loop_blocks", loop_blocks, "random_loops: loop size in blocks (1 or 2)");
    v.Field("min_speed_mps", min_speed_mps, "slowest cruise speed (m/s)");
    v.Field("max_speed_mps", max_speed_mps, "fastest cruise speed (m/s)");
    v.Field("lateral_acc_mps2", lateral_acc_mps2, "lateral acceleration limit in curves (m/s^2)");
    v.Field("accel_mps2", accel_mps2, "acceleration (m/s^2)");
    v.Field("decel_mps2", decel_mps2, "braking (m/s^2)");
    v.Field("stop_probability", stop_probability, "probability of a stop at an intersection");
    v.Field("stop_min_s", stop_min_s, "shortest stop (s)");
    v.Field("stop_max_s", stop_max_s, "longest stop (s)");
    v.Field("lane_offset_m", lane_offset_m, "driving line right of the centre line (m)");
    v.Field("imu_height_m", imu_height_m, "IMU (vehicle frame) height above the road (m)");
    v.Field("sway_deg", sway_deg, "random roll/pitch amplitude (deg)");
  }
  void Check() const;
};

struct CameraOptions {
  int width = 1024, height = 512;   // panorama size
  double spacing_m = 0.8;           // one panorama per this much travel
  int jpeg_quality = 90;
  double noise_sigma = 1.5;         // sensor noise (8-bit levels)
  double exposure_variation = 0.2;  // +- relative gain change over the sequence
  double blur_sigma_px = 0.5;       // optics / stitching softness
  bool shadows = true;

  template <class V>
  void VisitFields(V& v) {
    v.Field("width", width, "panorama width (px)");
    v.Field("height", height, "panorama height (px), width / 2");
    v.Field("spacing_m", spacing_m, "distance between panoramas (m)");
    v.Field("jpeg_quality", jpeg_quality, "JPEG quality 1..100");
    v.Field("noise_sigma", noise_sigma, "Gaussian sensor noise (8-bit levels)");
    v.Field("exposure_variation", exposure_variation, "relative gain change amplitude");
    v.Field("blur_sigma_px", blur_sigma_px, "Gaussian blur of the rendered image (px, 0 = none)");
    v.Field("shadows", shadows, "cast sun shadows (one shadow ray per pixel)");
  }
  void Check() const;
};

struct LidarOptions {
  double rate_hz = 10;
  int azimuth_steps = 1800;         // firings per revolution per beam
  double range_noise_m = 0.02;      // Gaussian sigma
  double min_range_m = 1.0;
  double max_range_m = 100;
  double start_offset_s = 0.037;    // first scan time after the first panorama
  bool motion_distortion = false;   // true: each azimuth taken at its own firing time
  // Real YUTO: the tilted scanner's returns fall on one side of the panorama
  // only. Returns whose bearing in the camera frame has an azimuth
  // (atan2(y, x), the panorama's longitude) outside this sector are dropped.
  double sector_center_deg = 0;     // camera-frame azimuth of the sector's centre
  double sector_width_deg = 360;    // 360: the whole ring
  int beam_stride = 1;              // keep every n-th of the 32 beams (2: 16 beams)
  double range_noise_per_m = 0;     // extra range sigma per metre of range (noise grows with range)

  template <class V>
  void VisitFields(V& v) {
    v.Field("rate_hz", rate_hz, "revolutions per second");
    v.Field("azimuth_steps", azimuth_steps, "firings per revolution per beam");
    v.Field("range_noise_m", range_noise_m, "range noise sigma (m)");
    v.Field("min_range_m", min_range_m, "closer returns are dropped (m)");
    v.Field("max_range_m", max_range_m, "further returns are dropped (m)");
    v.Field("start_offset_s", start_offset_s, "first scan time after the first panorama (s)");
    v.Field("motion_distortion", motion_distortion,
            "false: whole scan at its timestamp; true: spin-time distortion, timestamp = mid-revolution");
    v.Field("sector_center_deg", sector_center_deg,
            "centre of the azimuth sector (camera frame, deg) whose returns are kept");
    v.Field("sector_width_deg", sector_width_deg, "width of that sector (deg; 360 = all returns)");
    v.Field("beam_stride", beam_stride, "keep every n-th beam (1 = all 32, 2 = 16)");
    v.Field("range_noise_per_m", range_noise_per_m, "range noise sigma added per metre of range (m/m)");
  }
  void Check() const;
};

// The ego vehicle seen by its own panoramic camera (real YUTO,
// ../shared/yuto/README.md): the white car body below the camera, the mast
// and the LiDAR head, and a black band below black_band_fraction * H where no
// sensor looks. Boxes in the vehicle (IMU) frame: x forward, y right, z down,
// z = 0 at the IMU; heights here are above the road. depth_gt is 0 there.
struct EgoOptions {
  bool enabled = false;
  double black_band_fraction = 0.8;  // rows below this fraction of the height are black (1 = none)
  double body_length_m = 4.9;        // lower body (bumper to bumper)
  double body_width_m = 1.9;
  double body_height_m = 1.0;        // top of the lower body (hood / trunk) above the road
  double cabin_length_m = 2.5;
  double cabin_width_m = 1.7;
  double cabin_height_m = 1.55;      // roof above the road
  double offset_forward_m = 0.4;     // body centre ahead of the IMU
  double rack_height_m = 1.75;       // top of the roof rack carrying the sensor mast

  template <class V>
  void VisitFields(V& v) {
    v.Field("enabled", enabled, "draw the ego vehicle (body, rack, mast, LiDAR head) and the black band");
    v.Field("black_band_fraction", black_band_fraction, "rows below this fraction of the height are black (1 = none)");
    v.Field("body_length_m", body_length_m, "lower body length (m)");
    v.Field("body_width_m", body_width_m, "lower body width (m)");
    v.Field("body_height_m", body_height_m, "top of the lower body above the road (m)");
    v.Field("cabin_length_m", cabin_length_m, "cabin length (m)");
    v.Field("cabin_width_m", cabin_width_m, "cabin width (m)");
    v.Field("cabin_height_m", cabin_height_m, "roof above the road (m)");
    v.Field("offset_forward_m", offset_forward_m, "body centre ahead of the IMU (m)");
    v.Field("rack_height_m", rack_height_m, "top of the roof rack above the road (m)");
  }
  void Check() const;
};

// Moving road users along the driven route: cars in the ego lane ahead and
// behind (leading / following) and in the opposite lane (oncoming), and
// pedestrians on the sidewalks. Each appears in the images, the LiDAR and
// depth_gt at that sensor's own time.
struct TrafficOptions {
  double cars_per_km = 0;            // moving cars per km of route in each direction (0: none)
  double pedestrians_per_km = 0;     // pedestrians per km of route, both sidewalks (0: none)
  double car_min_speed_mps = 3;
  double car_max_speed_mps = 10;
  double pedestrian_speed_mps = 1.4;

  template <class V>
  void VisitFields(V& v) {
    v.Field("cars_per_km", cars_per_km, "moving cars per km of route, each direction (0 = none)");
    v.Field("pedestrians_per_km", pedestrians_per_km, "walking pedestrians per km of route (0 = none)");
    v.Field("car_min_speed_mps", car_min_speed_mps, "slowest moving car (m/s)");
    v.Field("car_max_speed_mps", car_max_speed_mps, "fastest moving car (m/s)");
    v.Field("pedestrian_speed_mps", pedestrian_speed_mps, "walking speed (m/s)");
  }
  void Check() const;
};

// Camera artefacts of a real Ladybug-type panorama. They change pixels only:
// geometry, poses, LiDAR and depth_gt never depend on them.
struct ArtefactOptions {
  double exposure_jump_probability = 0;  // per frame: auto-exposure steps to a new level
  double exposure_jump_max = 0.5;        // largest relative step (log scale, +-)
  double white_balance_variation = 0;    // per-channel gain drift amplitude (relative)
  bool glare = false;                    // sun glare: halo, veiling and streak round the sun
  double seam_gain_variation = 0;        // per-sensor gain spread of the 5 side + 1 top sensors (relative)
  double vignetting = 0;                 // light fall-off at each sensor's field edge (0..1)
  double motion_blur_exposure_s = 0;     // shutter time of the motion blur from the true flow (0: none)

  template <class V>
  void VisitFields(V& v) {
    v.Field("exposure_jump_probability", exposure_jump_probability,
            "per-frame probability that auto-exposure steps to a new level");
    v.Field("exposure_jump_max", exposure_jump_max, "largest exposure step (relative, log scale)");
    v.Field("white_balance_variation", white_balance_variation, "per-channel gain drift amplitude (relative)");
    v.Field("glare", glare, "sun glare round the sun's image");
    v.Field("seam_gain_variation", seam_gain_variation,
            "gain spread of the Ladybug's sensors, seen as stitching seams (relative)");
    v.Field("vignetting", vignetting, "light fall-off towards each sensor's field edge (0..1)");
    v.Field("motion_blur_exposure_s", motion_blur_exposure_s,
            "shutter time of the motion blur along the true image flow (s, 0 = none)");
  }
  void Check() const;
};

// --mode perspective: pinhole RGB + depth pairs along the route.
struct PerspectiveOptions {
  int width = 640, height = 480;
  double hfov_deg = 90;
  double spacing_m = 4;             // one view position per this much travel
  int views_per_position = 2;       // random yaw directions per position
  double max_pitch_deg = 10;

  template <class V>
  void VisitFields(V& v) {
    v.Field("width", width, "image width (px)");
    v.Field("height", height, "image height (px)");
    v.Field("hfov_deg", hfov_deg, "horizontal field of view (deg)");
    v.Field("spacing_m", spacing_m, "distance between view positions (m)");
    v.Field("views_per_position", views_per_position, "random viewing directions per position");
    v.Field("max_pitch_deg", max_pitch_deg, "largest random pitch (deg)");
  }
  void Check() const;
};

struct SimOptions {
  std::string mode = "panorama";    // panorama | perspective
  std::uint64_t seed = 1;
  std::string calib_dir;            // empty: <repo>/data/calib/param_b
  double gps_start_s = 412345.0;    // GPSTime of the first panorama (s of week)
  double utm_east_m = 625000, utm_north_m = 4847000, utm_height_m = 190;  // local origin
  bool write_depth = true;
  TownOptions town;
  RouteOptions route;
  CameraOptions camera;
  LidarOptions lidar;
  EgoOptions ego;
  TrafficOptions traffic;
  ArtefactOptions artefacts;
  PerspectiveOptions perspective;

  template <class V>
  void VisitFields(V& v) {
    v.Field("mode", mode, "panorama | perspective");
    v.Field("seed", seed, "seed of every random choice");
    v.Field("calib_dir", calib_dir, "folder with lidar.lcp and camera.ccp; empty = data/calib/param_b");
    v.Field("gps_start_s", gps_start_s, "GPSTime of the first panorama (s)");
    v.Field("utm_east_m", utm_east_m, "UTM easting of the local origin (m)");
    v.Field("utm_north_m", utm_north_m, "UTM northing of the local origin (m)");
    v.Field("utm_height_m", utm_height_m, "height of the local origin (m)");
    v.Field("write_depth", write_depth, "write depth_gt/<stem>.png");
    v.Section("town", town);
    v.Section("route", route);
    v.Section("camera", camera);
    v.Section("lidar", lidar);
    v.Section("ego", ego);
    v.Section("traffic", traffic);
    v.Section("artefacts", artefacts);
    v.Section("perspective", perspective);
  }
  void Check() const;
};

// Valid preset names: sample, seqA, seqB, seqC, seqD, yuto, perspective.
std::vector<std::string> PresetNames();
// The options of a preset. InputError listing the valid names when unknown.
SimOptions PresetOptions(const std::string& name);

// Applies "section.key=value" overrides (strict; ConfigError naming the key)
// and runs Check().
void ApplyOverrides(const std::vector<std::string>& assignments, SimOptions* options);

}  // namespace hdpv::sim
