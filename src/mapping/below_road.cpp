#include "hdpv/mapping/below_road.h"

#include <cmath>

namespace hdpv::mapping {

void BelowRoadOptions::Check() const {
  core::CheckOption(camera_height_m >= 0, "camera_height_m", "must be >= 0 (0: measured)");
  core::CheckOption(road_frames >= 1, "road_frames", "must be >= 1");
  core::CheckOption(grade >= 0, "grade", "must be >= 0");
  core::CheckOption(margin_m >= 0, "margin_m", "must be >= 0");
  core::CheckOption(min_observations >= 1, "min_observations", "must be >= 1");
  core::CheckOption(action == "erase" || action == "road", "action", "must be erase or road");
}

bool BelowRoad(const Eigen::Vector3d& p_in_cam, const Eigen::Vector3d& up_in_cam, double road_below_camera_m,
               const BelowRoadOptions& options) {
  const Eigen::Vector3d up = up_in_cam.normalized();
  const double height = up.dot(p_in_cam);
  const double horizontal = (p_in_cam - height * up).norm();
  return -height > road_below_camera_m + options.margin_m + options.grade * horizontal;
}

int ResolveLandmarksBelowRoad(Map& map, KeyframeId kf, double road_below_camera_m, const BelowRoadOptions& options) {
  const Keyframe& k = map.keyframe(kf);
  const Eigen::Vector3d up = k.up_sigma_rad > 0 ? k.up_in_cam : Eigen::Vector3d::UnitZ();
  std::vector<LandmarkId> below;
  for (const LandmarkId id : k.landmarks) {
    if (!id.Valid()) continue;
    if (static_cast<int>(map.landmark(id).observations.size()) < options.min_observations) continue;
    if (BelowRoad(k.cam_from_world * map.landmark(id).p_in_world, up, road_below_camera_m, options))
      below.push_back(id);
  }
  const Eigen::Vector3d up_unit = up.normalized();
  for (const LandmarkId id : below) {
    if (options.action == "road") {
      const Eigen::Vector3d b = (k.cam_from_world * map.landmark(id).p_in_world).normalized();
      const double down = -up_unit.dot(b);
      if (down > 0.02) {  // the ray meets the road within 50x its depth
        map.MutableLandmark(id).p_in_world = k.WorldFromCam() * (b * (road_below_camera_m / down));
        map.UpdateNormalAndDistance(id);
        continue;
      }
    }
    map.EraseLandmark(id);
  }
  return static_cast<int>(below.size());
}

}  // namespace hdpv::mapping
