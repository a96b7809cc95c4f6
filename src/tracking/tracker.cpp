#include "hdpv/tracking/tracker.h"

#include <algorithm>
#include <cmath>

namespace hdpv::tracking {

void TrackerOptions::Check() const {
  using core::CheckOption;
  CheckOption(search_radius_px > 0, "search_radius_px", "must be > 0");
  CheckOption(search_radius_wide_px >= search_radius_px, "search_radius_wide_px", "must be >= search_radius_px");
  CheckOption(refine_radius_px > 0, "refine_radius_px", "must be > 0");
  CheckOption(max_hamming > 0 && max_hamming <= 256, "max_hamming", "must be in (0, 256]");
  CheckOption(ratio > 0 && ratio <= 1, "ratio", "must be in (0, 1]");
  CheckOption(local_map_keyframes >= 1, "local_map_keyframes", "must be >= 1");
  CheckOption(min_inliers >= 6, "min_inliers", "must be >= 6");
  CheckOption(recovery_yaw_step_deg >= 0 && recovery_yaw_step_deg <= 180, "recovery_yaw_step_deg",
              "must be in [0, 180]");
  CheckOption(competing_guess_min_m >= 0, "competing_guess_min_m", "must be >= 0");
  CheckOption(recovery_yaw_max_deg >= 0 && recovery_yaw_max_deg <= 180, "recovery_yaw_max_deg",
              "must be in [0, 180]");
  CheckOption(max_frames_between_keyframes >= 1, "max_frames_between_keyframes", "must be >= 1");
  CheckOption(keyframe_tracked_ratio > 0 && keyframe_tracked_ratio <= 1, "keyframe_tracked_ratio",
              "must be in (0, 1]");
  CheckOption(keyframe_min_inliers >= 0, "keyframe_min_inliers", "must be >= 0");
  CheckOption(min_frames_between_keyframes >= 1 && min_frames_between_keyframes <= max_frames_between_keyframes,
              "min_frames_between_keyframes", "must be in [1, max_frames_between_keyframes]");
  core::CheckSection("pose", pose);
  core::CheckSection("relocalisation", relocalisation);
  core::CheckSection("lidar_bridge", lidar_bridge);
}

Tracker::Tracker(const TrackerOptions& options) : options_(options), pose_optimizer_(options.pose) {
  options_.Check();
}

int Tracker::SearchAndOptimize(const mapping::Map& map, const std::vector<LandmarkId>& local,
                               const geometry::Rigid3d& guess, double radius_px, mapping::Keyframe* frame,
                               int* matches) const {
  ProjectionMatchOptions mo;
  // Radii are given for a 1024-px-wide panorama; scale to this one.
  mo.radius_px = radius_px * frame->camera.width() / 1024.0;
  mo.max_hamming = options_.max_hamming;
  mo.ratio = options_.ratio;
  return SearchAndOptimizePose(map, local, guess, mo, pose_optimizer_, frame, matches);
}

TrackResult Tracker::Track(mapping::Map* map, KeyframeId reference, int frames_since_keyframe,
                           mapping::Keyframe* frame, const std::vector<geometry::Rigid3d>& extra_guesses) const {
  TrackResult result;
  const mapping::LocalWindow window = map->GetLocalWindow(reference, options_.local_map_keyframes);
  const geometry::Rigid3d guess = frame->cam_from_world;

  int matches = 0, inliers = 0;
  // Every attempt starts afresh from its guess. wide_from searches the wide
  // window (the retries); track_from the normal one, then the wide one if
  // that fails (returns whether it had to).
  auto search_from = [&](const geometry::Rigid3d& g, double radius_px) {
    std::fill(frame->landmarks.begin(), frame->landmarks.end(), LandmarkId());
    frame->cam_from_world = g;
    inliers = SearchAndOptimize(*map, window.landmarks, g, radius_px, frame, &matches);
    return inliers >= options_.min_inliers;
  };
  auto wide_from = [&](const geometry::Rigid3d& g) { return search_from(g, options_.search_radius_wide_px); };
  auto track_from = [&](const geometry::Rigid3d& g) {
    if (search_from(g, options_.search_radius_px)) return false;
    wide_from(g);
    return true;
  };
  result.used_wide_search = track_from(guess);
  for (size_t k = 0; k < extra_guesses.size(); ++k) {
    const geometry::Rigid3d& g = extra_guesses[k];
    if (inliers < options_.min_inliers) {
      if (wide_from(g)) result.extra_guess = static_cast<int>(k) + 1;
      continue;
    }
    const double apart = (g.Inverse().translation - guess.Inverse().translation).norm();
    if (options_.competing_guess_min_m <= 0 || apart < options_.competing_guess_min_m) continue;
    // Both tracked: keep the better (ties: the own guess).
    const geometry::Rigid3d kept_pose = frame->cam_from_world;
    const std::vector<LandmarkId> kept_landmarks = frame->landmarks;
    const int kept_inliers = inliers, kept_matches = matches;
    track_from(g);
    if (inliers > kept_inliers) {
      result.extra_guess = static_cast<int>(k) + 1;
      result.competing_guess_won = true;
    } else {
      frame->cam_from_world = kept_pose;
      frame->landmarks = kept_landmarks;
      inliers = kept_inliers;
      matches = kept_matches;
    }
  }
  for (double yaw = options_.recovery_yaw_step_deg;
       inliers < options_.min_inliers && options_.recovery_yaw_step_deg > 0 && yaw <= options_.recovery_yaw_max_deg + 1e-9;
       yaw += options_.recovery_yaw_step_deg) {
    for (const double signed_yaw : {yaw, -yaw}) {
      const geometry::Rigid3d yawed(
          Eigen::Quaterniond(Eigen::AngleAxisd(signed_yaw * M_PI / 180.0, Eigen::Vector3d::UnitZ())),
          Eigen::Vector3d::Zero());
      if (wide_from(yawed * guess)) {
        result.recovery_yaw_deg = signed_yaw;
        break;
      }
    }
  }
  if (inliers < options_.min_inliers) {
    frame->cam_from_world = guess;
    std::fill(frame->landmarks.begin(), frame->landmarks.end(), LandmarkId());
    result.matches = matches;
    result.inliers = inliers;
    return result;
  }
  // Second search from the optimised pose: keeps the inliers, adds landmarks
  // that the first guess put too far from their features.
  const geometry::Rigid3d refined = frame->cam_from_world;
  const int second = SearchAndOptimize(*map, window.landmarks, refined, options_.refine_radius_px, frame, &matches);
  if (second >= options_.min_inliers) {
    inliers = second;
  }
  result.ok = inliers >= options_.min_inliers;
  result.matches = matches;
  result.inliers = inliers;
  if (!result.ok) return result;

  // Culling counters: every local landmark that projects into the view was
  // "visible"; the matched inliers were "found".
  for (const LandmarkId id : window.landmarks) {
    mapping::Landmark* lm = map->FindMutableLandmark(id);
    if (!lm) continue;
    Eigen::Vector2d uv;
    if (frame->camera.Project(Eigen::Vector3d(frame->cam_from_world * lm->p_in_world), &uv)) ++lm->visible;
  }
  for (const LandmarkId id : frame->landmarks) {
    if (!id.Valid()) continue;
    if (mapping::Landmark* lm = map->FindMutableLandmark(id)) ++lm->found;
  }

  // ORB-SLAM's reference count: landmarks of the reference keyframe that are
  // well established (seen by >= 2 keyframes once the map has a few).
  const int min_obs = map->NumKeyframes() >= 3 ? 2 : 1;
  int ref_landmarks = 0;
  for (const LandmarkId id : map->keyframe(reference).landmarks) {
    if (!id.Valid()) continue;
    if (const mapping::Landmark* lm = map->FindLandmark(id); lm && lm->NumObservations() >= min_obs) ++ref_landmarks;
  }
  result.need_keyframe = frames_since_keyframe >= options_.max_frames_between_keyframes ||
                         (frames_since_keyframe + 1 >= options_.min_frames_between_keyframes &&
                          inliers < options_.keyframe_tracked_ratio * ref_landmarks) ||
                         inliers < options_.keyframe_min_inliers;
  return result;
}

}  // namespace hdpv::tracking
