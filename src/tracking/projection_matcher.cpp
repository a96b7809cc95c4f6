#include "hdpv/tracking/projection_matcher.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace hdpv::tracking {

features::FeatureGrid MakeFeatureGrid(const mapping::Keyframe& frame) {
  return features::FeatureGrid(frame.camera, frame.Uvs(), frame.octaves);
}

ProjectionMatchStats MatchByProjection(const mapping::Map& map, const std::vector<LandmarkId>& landmarks,
                                       const geometry::Rigid3d& cam_from_world, const features::FeatureGrid& grid,
                                       const ProjectionMatchOptions& options, mapping::Keyframe* frame,
                                       std::vector<int>* dist, std::vector<LandmarkId>* visible) {
  ProjectionMatchStats stats;
  dist->resize(frame->NumFeatures(), -1);
  const double scale = map.options().orb_scale_factor;
  std::vector<int> candidates;
  // Landmarks already matched in this frame are skipped.
  std::vector<LandmarkId> matched_ids;
  for (const LandmarkId id : frame->landmarks)
    if (id.Valid()) matched_ids.push_back(id);
  std::sort(matched_ids.begin(), matched_ids.end());
  for (const LandmarkId id : landmarks) {
    if (std::binary_search(matched_ids.begin(), matched_ids.end(), id)) continue;
    const mapping::Landmark* lm = map.FindLandmark(id);
    if (!lm) continue;
    const Eigen::Vector3d p_in_cam = cam_from_world * lm->p_in_world;
    const double range = p_in_cam.norm();
    if (range < options.min_range_m) continue;
    if (lm->max_distance_m > 0 && (range < 0.8 * lm->min_distance_m || range > 1.2 * lm->max_distance_m)) continue;
    Eigen::Vector2d uv;
    if (!frame->camera.Project(p_in_cam, &uv)) continue;
    ++stats.projected;
    if (visible) visible->push_back(id);
    // Predicted octave from the distance (ORB-SLAM's PredictScale).
    int octave = 0;
    if (lm->max_distance_m > 0) {
      octave = static_cast<int>(std::ceil(std::log(lm->max_distance_m / range) / std::log(scale)));
      octave = std::clamp(octave, 0, map.options().orb_levels - 1);
    }
    const double radius = options.radius_px * std::pow(scale, octave);
    const bool by_level = lm->max_distance_m > 0;
    candidates = grid.InRadius(uv, radius, by_level ? std::max(0, octave - 1) : -1, by_level ? octave + 1 : -1);
    int best = std::numeric_limits<int>::max(), second = std::numeric_limits<int>::max(), best_i = -1;
    int best_oct = -1, second_oct = -1;
    for (int i : candidates) {
      const int o = frame->octaves[i];
      const int d = mapping::HammingDistance(lm->descriptor, frame->descriptors.row(i));
      if (d < best) {
        second = best;
        second_oct = best_oct;
        best = d;
        best_i = i;
        best_oct = o;
      } else if (d < second) {
        second = d;
        second_oct = o;
      }
    }
    if (best_i < 0 || best > options.max_hamming) continue;
    if (best_oct == second_oct && best > options.ratio * second) continue;
    if ((*dist)[best_i] >= 0 && (*dist)[best_i] <= best) continue;  // the feature keeps the better match
    if ((*dist)[best_i] < 0) ++stats.matched;
    frame->landmarks[best_i] = id;
    (*dist)[best_i] = best;
  }
  return stats;
}

int SearchAndOptimizePose(const mapping::Map& map, const std::vector<LandmarkId>& landmarks,
                          const geometry::Rigid3d& guess, const ProjectionMatchOptions& match,
                          const optim::PoseOptimizer& optimizer, mapping::Keyframe* frame, int* matches) {
  const features::FeatureGrid grid = MakeFeatureGrid(*frame);
  std::vector<int> dist;
  MatchByProjection(map, landmarks, guess, grid, match, frame, &dist);

  std::vector<optim::PoseObservation> obs;
  std::vector<int> feature_of;
  for (int i = 0; i < frame->NumFeatures(); ++i) {
    const LandmarkId id = frame->landmarks[i];
    if (!id.Valid()) continue;
    optim::PoseObservation o;
    o.p_in_world = map.landmark(id).p_in_world;
    o.bearing = frame->Bearing(i);
    o.sigma_rad = map.BearingSigma(*frame, i);
    o.range_m = frame->Range(i);
    obs.push_back(o);
    feature_of.push_back(i);
  }
  *matches = static_cast<int>(obs.size());
  const optim::PoseResult r = optimizer.Optimize(guess, obs);
  if (!r.ok()) {
    std::fill(frame->landmarks.begin(), frame->landmarks.end(), LandmarkId());
    return r.num_inliers;
  }
  frame->cam_from_world = r.cam_from_world;
  for (size_t k = 0; k < obs.size(); ++k) {
    if (!r.inliers[k]) frame->landmarks[feature_of[k]] = LandmarkId();
  }
  return r.num_inliers;
}

}  // namespace hdpv::tracking
