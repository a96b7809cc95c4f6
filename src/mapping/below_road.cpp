#include "hdpv/mapping/below_road.h"

#include <cmath>
#include <utility>
#include <vector>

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
  const Eigen::Vector3d up = (k.up_sigma_rad > 0 ? k.up_in_cam : Eigen::Vector3d::UnitZ()).normalized();
  std::vector<std::pair<LandmarkId, Eigen::Vector3d>> below;  // with its position in kf's camera
  for (const LandmarkId id : k.landmarks) {
    if (!id.Valid()) continue;
    const Landmark& lm = map.landmark(id);
    if (static_cast<int>(lm.observations.size()) < options.min_observations) continue;
    const Eigen::Vector3d p_in_cam = k.cam_from_world * lm.p_in_world;
    if (BelowRoad(p_in_cam, up, road_below_camera_m, options)) below.emplace_back(id, p_in_cam);
  }
  for (const auto& [id, p_in_cam] : below) {
    if (options.action == "road") {
      const Eigen::Vector3d b = p_in_cam.normalized();
      const double down = -up.dot(b);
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
