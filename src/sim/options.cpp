#include "hdpv/sim/options.h"

#include <cmath>
#include <sstream>

namespace hdpv::sim {

using core::CheckOption;

// Camera-frame azimuth (deg) of the vehicle's right-hand side with the YUTO
// calibration (param_b): camera x looks backwards, so the right is at +90.
constexpr double kRightSideAzimuthDeg = 90;

void TownOptions::Check() const {
  CheckOption(style == "urban" || style == "residential" || style == "parking", "style",
              "must be urban, residential or parking");
  CheckOption(block_x_m >= 25 && block_y_m >= 25, "block_x_m", "blocks must be >= 25 m");
  CheckOption(cloud_height_m >= 100 && cloud_height_m <= 20000, "cloud_height_m", "must be in [100, 20000]");
  CheckOption(wind_mps >= 0 && wind_mps <= 100, "wind_mps", "must be in [0, 100]");
  CheckOption(node_jitter_m >= 0 && node_jitter_m < 0.2 * std::min(block_x_m, block_y_m),
              "node_jitter_m", "must be in [0, block/5)");
  CheckOption(curve_probability >= 0 && curve_probability <= 1, "curve_probability", "must be in [0, 1]");
  CheckOption(curve_offset_m >= 0 && curve_offset_m < 0.25 * std::min(block_x_m, block_y_m),
              "curve_offset_m", "must be in [0, block/4)");
  CheckOption(road_half_width_m >= 3 && road_half_width_m <= 12, "road_half_width_m", "must be in [3, 12]");
  CheckOption(sidewalk_width_m >= 0.5 && sidewalk_width_m <= 6, "sidewalk_width_m", "must be in [0.5, 6]");
  CheckOption(building_fill >= 0 && building_fill <= 1, "building_fill", "must be in [0, 1]");
  CheckOption(building_min_height_m >= 2.5, "building_min_height_m", "must be >= 2.5");
  CheckOption(building_max_height_m >= building_min_height_m, "building_max_height_m",
              "must be >= building_min_height_m");
  CheckOption(tree_spacing_m == 0 || tree_spacing_m >= 4, "tree_spacing_m", "must be 0 or >= 4");
  CheckOption(pole_spacing_m == 0 || pole_spacing_m >= 5, "pole_spacing_m", "must be 0 or >= 5");
  CheckOption(parked_car_probability >= 0 && parked_car_probability <= 1, "parked_car_probability",
              "must be in [0, 1]");
  CheckOption(dress_radius_m >= 20, "dress_radius_m", "must be >= 20");
}

void RouteOptions::Check() const {
  CheckOption(pattern == "sample" || pattern == "lot" || pattern == "big_loop" ||
                  pattern == "random_loops",
              "pattern", "must be sample, lot, big_loop or random_loops");
  CheckOption(length_m >= 2, "length_m", "must be >= 2");
  CheckOption(grid_x >= 3 && grid_y >= 3 && grid_x <= 60 && grid_y <= 60, "grid_x",
              "grid must be 3..60 x 3..60");
  CheckOption(loops >= 0, "loops", "must be >= 0");
  CheckOption(loop_blocks == 1 || loop_blocks == 2, "loop_blocks", "must be 1 or 2");
  CheckOption(min_speed_mps > 0.5 && max_speed_mps >= min_speed_mps && max_speed_mps <= 25,
              "max_speed_mps", "need 0.5 < min_speed_mps <= max_speed_mps <= 25");
  CheckOption(lateral_acc_mps2 > 0.1, "lateral_acc_mps2", "must be > 0.1");
  CheckOption(accel_mps2 > 0.1, "accel_mps2", "must be > 0.1");
  CheckOption(decel_mps2 > 0.1, "decel_mps2", "must be > 0.1");
  CheckOption(stop_probability >= 0 && stop_probability <= 1, "stop_probability", "must be in [0, 1]");
  CheckOption(stop_min_s >= 0 && stop_max_s >= stop_min_s, "stop_max_s", "need 0 <= stop_min_s <= stop_max_s");
  CheckOption(lane_offset_m >= 0 && lane_offset_m <= 5, "lane_offset_m", "must be in [0, 5]");
  CheckOption(imu_height_m >= 0.5 && imu_height_m <= 5, "imu_height_m", "must be in [0.5, 5]");
  CheckOption(sway_deg >= 0 && sway_deg <= 5, "sway_deg", "must be in [0, 5]");
}

void CameraOptions::Check() const {
  CheckOption(width >= 16 && width <= 8192, "width", "must be in [16, 8192]");
  CheckOption(height * 2 == width, "height", "must be width / 2 (equirectangular)");
  CheckOption(spacing_m >= 0.05, "spacing_m", "must be >= 0.05");
  CheckOption(jpeg_quality >= 1 && jpeg_quality <= 100, "jpeg_quality", "must be in [1, 100]");
  CheckOption(noise_sigma >= 0 && noise_sigma <= 30, "noise_sigma", "must be in [0, 30]");
  CheckOption(exposure_variation >= 0 && exposure_variation < 0.9, "exposure_variation", "must be in [0, 0.9)");
  CheckOption(blur_sigma_px >= 0 && blur_sigma_px <= 5, "blur_sigma_px", "must be in [0, 5]");
}

void LidarOptions::Check() const {
  CheckOption(rate_hz >= 1 && rate_hz <= 50, "rate_hz", "must be in [1, 50]");
  CheckOption(azimuth_steps >= 36 && azimuth_steps <= 10000, "azimuth_steps", "must be in [36, 10000]");
  CheckOption(range_noise_m >= 0 && range_noise_m <= 1, "range_noise_m", "must be in [0, 1]");
  CheckOption(min_range_m >= 0 && max_range_m > min_range_m, "max_range_m", "need 0 <= min_range_m < max_range_m");
  CheckOption(start_offset_s >= 0 && start_offset_s < 1.0 / rate_hz, "start_offset_s",
              "must be in [0, 1 / rate_hz)");
  CheckOption(sector_center_deg >= -360 && sector_center_deg <= 360, "sector_center_deg", "must be in [-360, 360]");
  CheckOption(sector_width_deg > 0 && sector_width_deg <= 360, "sector_width_deg", "must be in (0, 360]");
  CheckOption(beam_stride >= 1 && beam_stride <= 8, "beam_stride", "must be in [1, 8]");
  CheckOption(range_noise_per_m >= 0 && range_noise_per_m <= 0.05, "range_noise_per_m", "must be in [0, 0.05]");
}

void EgoOptions::Check() const {
  CheckOption(black_band_fraction > 0.5 && black_band_fraction <= 1, "black_band_fraction", "must be in (0.5, 1]");
  CheckOption(body_length_m > 1 && body_length_m < 12, "body_length_m", "must be in (1, 12)");
  CheckOption(body_width_m > 0.5 && body_width_m < 4, "body_width_m", "must be in (0.5, 4)");
  CheckOption(body_height_m > 0.2 && body_height_m < cabin_height_m, "body_height_m",
              "must be in (0.2, cabin_height_m)");
  CheckOption(cabin_length_m > 0.5 && cabin_length_m <= body_length_m, "cabin_length_m",
              "must be in (0.5, body_length_m]");
  CheckOption(cabin_width_m > 0.5 && cabin_width_m <= body_width_m, "cabin_width_m", "must be in (0.5, body_width_m]");
  CheckOption(cabin_height_m < rack_height_m, "cabin_height_m", "must be below rack_height_m");
  CheckOption(std::fabs(offset_forward_m) < 0.5 * body_length_m, "offset_forward_m",
              "must be within half the body length");
  CheckOption(rack_height_m < 3.5, "rack_height_m", "must be < 3.5");
}

void TrafficOptions::Check() const {
  CheckOption(cars_per_km >= 0 && cars_per_km <= 100, "cars_per_km", "must be in [0, 100]");
  CheckOption(pedestrians_per_km >= 0 && pedestrians_per_km <= 500, "pedestrians_per_km", "must be in [0, 500]");
  CheckOption(car_min_speed_mps > 0 && car_max_speed_mps >= car_min_speed_mps && car_max_speed_mps <= 30,
              "car_max_speed_mps", "need 0 < car_min_speed_mps <= car_max_speed_mps <= 30");
  CheckOption(pedestrian_speed_mps > 0 && pedestrian_speed_mps <= 4, "pedestrian_speed_mps", "must be in (0, 4]");
}

void ArtefactOptions::Check() const {
  CheckOption(exposure_jump_probability >= 0 && exposure_jump_probability <= 1, "exposure_jump_probability",
              "must be in [0, 1]");
  CheckOption(exposure_jump_max >= 0 && exposure_jump_max <= 2, "exposure_jump_max", "must be in [0, 2]");
  CheckOption(white_balance_variation >= 0 && white_balance_variation < 0.5, "white_balance_variation",
              "must be in [0, 0.5)");
  CheckOption(seam_gain_variation >= 0 && seam_gain_variation < 0.5, "seam_gain_variation", "must be in [0, 0.5)");
  CheckOption(vignetting >= 0 && vignetting <= 1, "vignetting", "must be in [0, 1]");
  CheckOption(motion_blur_exposure_s >= 0 && motion_blur_exposure_s <= 0.1, "motion_blur_exposure_s",
              "must be in [0, 0.1]");
}

void PerspectiveOptions::Check() const {
  CheckOption(width >= 16 && width <= 4096 && height >= 16 && height <= 4096, "width",
              "image must be 16..4096 px each side");
  CheckOption(hfov_deg >= 20 && hfov_deg <= 150, "hfov_deg", "must be in [20, 150]");
  CheckOption(spacing_m >= 0.1, "spacing_m", "must be >= 0.1");
  CheckOption(views_per_position >= 1 && views_per_position <= 16, "views_per_position", "must be in [1, 16]");
  CheckOption(max_pitch_deg >= 0 && max_pitch_deg <= 45, "max_pitch_deg", "must be in [0, 45]");
}

void SimOptions::Check() const {
  CheckOption(mode == "panorama" || mode == "perspective", "mode", "must be panorama or perspective");
  auto section = [](const char* name, const auto& o) {
    try {
      o.Check();
    } catch (const core::OptionError& e) {
      throw core::OptionError(std::string(name) + "." + e.key(), e.reason());
    }
  };
  section("town", town);
  section("route", route);
  section("camera", camera);
  section("lidar", lidar);
  section("ego", ego);
  section("traffic", traffic);
  section("artefacts", artefacts);
  section("perspective", perspective);
}

std::vector<std::string> PresetNames() { return {"sample", "seqA", "seqB", "seqC", "seqD", "yuto", "perspective"}; }

namespace {

// The rig traits every real YUTO sequence has: the ego car in view and the
// LiDAR on one side of the panorama only (../shared/yuto/README.md).
void RealRig(SimOptions* o) {
  o->ego.enabled = true;
  o->lidar.sector_center_deg = kRightSideAzimuthDeg;
  o->lidar.sector_width_deg = 160;
}

// What a real street adds: traffic, camera artefacts, a sparser and noisier
// LiDAR at range.
void RealStreet(SimOptions* o) {
  o->traffic.cars_per_km = 12;
  o->traffic.pedestrians_per_km = 25;
  o->artefacts.exposure_jump_probability = 0.03;
  o->artefacts.exposure_jump_max = 0.5;
  o->artefacts.white_balance_variation = 0.06;
  o->artefacts.glare = true;
  o->artefacts.seam_gain_variation = 0.08;
  o->artefacts.vignetting = 0.35;
  o->artefacts.motion_blur_exposure_s = 0.008;
  o->lidar.range_noise_per_m = 0.001;
}

}  // namespace

SimOptions PresetOptions(const std::string& name) {
  SimOptions o;
  if (name == "sample") {
    RealRig(&o);
    // A block loop driven once and its first street driven again: the
    // revisit a loop closer must find (same road, same direction).
    o.route.pattern = "sample";
    o.route.length_m = 250;
    o.town.block_x_m = 50;  // loop of 180 m, then its first street again
    o.town.block_y_m = 40;
  } else if (name == "seqA") {
    // Parking lot: narrow aisles, many parked cars, low buildings around.
    o.town.style = "parking";
    o.town.block_x_m = 42;
    o.town.block_y_m = 30;
    o.town.node_jitter_m = 1.5;
    o.town.curve_probability = 0.1;
    o.town.curve_offset_m = 3;
    o.town.road_half_width_m = 4.0;
    o.town.parked_car_probability = 0.85;
    o.town.building_max_height_m = 9;
    o.town.tree_spacing_m = 20;
    o.route.pattern = "lot";
    o.route.length_m = 324;
    o.route.max_speed_mps = 5;
    o.route.lane_offset_m = 1.2;
    o.route.grid_x = 5;
    o.route.grid_y = 4;
  } else if (name == "seqB") {
    o.route.pattern = "big_loop";
    o.route.length_m = 7000;
    o.route.grid_x = 16;
    o.route.grid_y = 12;
    o.route.loops = 3;
    o.town.block_x_m = 90;
    o.town.block_y_m = 70;
  } else if (name == "seqC") {
    o.town.style = "residential";
    o.town.building_min_height_m = 5;
    o.town.building_max_height_m = 9;
    o.town.tree_spacing_m = 9;
    o.town.block_x_m = 80;
    o.town.block_y_m = 60;
    o.town.road_half_width_m = 4.5;
    o.route.pattern = "random_loops";
    o.route.length_m = 9000;
    o.route.grid_x = 14;
    o.route.grid_y = 12;
    o.route.loops = 14;
    o.route.loop_blocks = 2;
    o.route.max_speed_mps = 7;
  } else if (name == "seqD") {
    o.route.pattern = "random_loops";
    o.route.length_m = 3600;
    o.route.grid_x = 10;
    o.route.grid_y = 8;
    o.route.loops = 4;
  } else if (name == "yuto") {
    // Every real trait on, in a town and route of its own: 2 km of random
    // driving with block loops, the ego car, one-sided and sparser LiDAR,
    // traffic, pedestrians and the camera's artefacts.
    RealRig(&o);
    RealStreet(&o);
    o.town.block_x_m = 75;
    o.town.block_y_m = 60;
    o.route.pattern = "random_loops";
    o.route.length_m = 2000;
    o.route.grid_x = 10;
    o.route.grid_y = 8;
    o.route.loops = 3;
  } else if (name == "perspective") {
    o.mode = "perspective";
    o.route.pattern = "random_loops";
    o.route.length_m = 400;
    o.route.loops = 1;
  } else {
    std::ostringstream os;
    os << "unknown preset '" << name << "'; valid presets:";
    for (const auto& n : PresetNames()) os << ' ' << n;
    throw InputError(os.str());
  }
  return o;
}

void ApplyOverrides(const std::vector<std::string>& assignments, SimOptions* options) {
  YAML::Node root(YAML::NodeType::Map);
  for (const auto& a : assignments) core::ApplyOverride(root, a);
  core::ReadOptions(root, "--set", *options);
}

}  // namespace hdpv::sim
