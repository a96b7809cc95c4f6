#include "hdpv/mapping/local_ba.h"

#include <algorithm>
#include <limits>
#include <unordered_map>

namespace hdpv::mapping {

void LocalBAOptions::Check() const {
  core::CheckOption(max_window_keyframes >= 0, "max_window_keyframes", "must be >= 0");
  core::CheckOption(short_window_keyframes >= 1, "short_window_keyframes", "must be >= 1");
  core::CheckOption(max_window_keyframes == 0 || short_window_keyframes <= max_window_keyframes,
                    "short_window_keyframes", "must be <= max_window_keyframes");
  core::CheckOption(short_window_min_ranged >= 0, "short_window_min_ranged", "must be >= 0");
  core::CheckOption(min_shared >= 1, "min_shared", "must be >= 1");
  core::CheckOption(max_fixed_keyframes >= 0, "max_fixed_keyframes", "must be >= 0");
  core::CheckOption(max_landmark_range_m >= 0, "max_landmark_range_m", "must be >= 0");
  core::CheckSection("solver", solver);
}

namespace {

int RangedLandmarkFeatures(const Keyframe& kf) {
  int n = 0;
  for (size_t i = 0; i < kf.landmarks.size(); ++i) n += kf.landmarks[i].Valid() && kf.ranges[i] > 0;
  return n;
}

}  // namespace

LocalWindow SelectLocalWindow(const Map& map, KeyframeId kf_id, const LocalBAOptions& options) {
  // The keyframes are chosen first and the window's landmarks gathered once.
  const int others = options.max_window_keyframes > 0 ? options.max_window_keyframes - 1
                                                      : std::numeric_limits<int>::max();
  std::vector<KeyframeId> keyframes{kf_id};
  for (KeyframeId id : map.BestCovisible(kf_id, others, options.min_shared)) keyframes.push_back(id);
  if (options.short_window_min_ranged > 0 && static_cast<int>(keyframes.size()) > options.short_window_keyframes) {
    double ranged = 0;
    for (KeyframeId id : keyframes) ranged += RangedLandmarkFeatures(map.keyframe(id));
    if (ranged >= options.short_window_min_ranged * static_cast<double>(keyframes.size())) {
      keyframes.resize(static_cast<size_t>(options.short_window_keyframes));
    }
  }
  return map.WindowOf(std::move(keyframes));
}

LocalBAStats RunLocalBundleAdjustment(Map& map, KeyframeId kf_id, const LocalBAOptions& options) {
  LocalBAStats stats;
  const LocalWindow window = SelectLocalWindow(map, kf_id, options);
  for (KeyframeId id : window.keyframes) stats.window_ranged_features += RangedLandmarkFeatures(map.keyframe(id));
  std::vector<KeyframeId> fixed = window.fixed_keyframes;
  if (options.max_fixed_keyframes > 0 && static_cast<int>(fixed.size()) > options.max_fixed_keyframes) {
    // Keep the fixed keyframes that share most landmarks with the window.
    std::unordered_map<KeyframeId, int> shared;
    for (LandmarkId id : window.landmarks) {
      for (const Observation& o : map.landmark(id).observations) ++shared[o.keyframe];
    }
    std::stable_sort(fixed.begin(), fixed.end(),
                     [&](KeyframeId a, KeyframeId b) { return shared[a] > shared[b]; });
    fixed.resize(options.max_fixed_keyframes);
  }

  optim::BAProblem problem;
  std::unordered_map<KeyframeId, int> pose_index;
  std::vector<KeyframeId> pose_ids;
  const bool up_priors = options.use_up_priors && map.UpInWorld().has_value();
  if (up_priors) problem.up_in_world = *map.UpInWorld();
  auto add_pose = [&](KeyframeId id, bool is_fixed) {
    pose_index[id] = static_cast<int>(problem.poses.size());
    pose_ids.push_back(id);
    const Keyframe& kf = map.keyframe(id);
    optim::BAPose pose;
    pose.cam_from_world = kf.cam_from_world;
    pose.fixed = is_fixed;
    if (up_priors && kf.up_sigma_rad > 0) {
      pose.up_in_cam = kf.up_in_cam;
      pose.up_sigma_rad = kf.up_sigma_rad;
    }
    problem.poses.push_back(pose);
  };
  for (KeyframeId id : window.keyframes) add_pose(id, false);
  for (KeyframeId id : fixed) add_pose(id, true);
  // Without any fixed keyframe (a young map) the oldest window keyframe anchors the gauge.
  if (fixed.empty()) {
    const auto oldest = std::min_element(window.keyframes.begin(), window.keyframes.end());
    problem.poses[pose_index[*oldest]].fixed = true;
  }

  struct ObsRef {
    LandmarkId landmark;
    KeyframeId keyframe;
  };
  std::vector<ObsRef> refs;
  for (LandmarkId id : window.landmarks) {
    const Landmark& lm = map.landmark(id);
    const int point = static_cast<int>(problem.points.size());
    problem.points.push_back({lm.p_in_world, false});
    for (const Observation& o : lm.observations) {
      const auto it = pose_index.find(o.keyframe);
      if (it == pose_index.end()) continue;  // a fixed keyframe dropped by the cap
      const Keyframe& kf = map.keyframe(o.keyframe);
      optim::BAObservation ob;
      ob.pose = it->second;
      ob.point = point;
      ob.bearing = kf.Bearing(o.feature);
      ob.sigma_rad = map.BearingSigma(kf, o.feature);
      if (options.use_range_priors && kf.ranges[o.feature] > 0) {
        ob.range_m = kf.Range(o.feature);
        ++stats.range_priors;
      }
      problem.observations.push_back(ob);
      refs.push_back({id, o.keyframe});
    }
  }
  stats.window_keyframes = static_cast<int>(window.keyframes.size());
  stats.fixed_keyframes = static_cast<int>(problem.poses.size() - window.keyframes.size());
  stats.landmarks = static_cast<int>(problem.points.size());
  stats.observations = static_cast<int>(problem.observations.size());
  if (problem.observations.empty()) return stats;

  optim::BundleAdjuster::Options solver = options.solver;
  solver.use_range_priors = solver.use_range_priors && options.use_range_priors;
  const optim::BAResult result = optim::BundleAdjuster(solver).Solve(&problem);
  stats.usable = result.usable;
  stats.solve_s = result.solve_s;
  if (!result.usable) return stats;

  for (size_t i = 0; i < window.keyframes.size(); ++i) {
    if (!problem.poses[i].fixed) {
      map.MutableKeyframe(pose_ids[i]).cam_from_world = problem.poses[i].cam_from_world;
    }
  }
  for (size_t j = 0; j < window.landmarks.size(); ++j) {
    map.MutableLandmark(window.landmarks[j]).p_in_world = problem.points[j].p_in_world;
  }
  if (options.remove_outliers) {
    for (size_t i = 0; i < refs.size(); ++i) {
      if (!result.outliers[i]) continue;
      map.RemoveObservation(refs[i].landmark, refs[i].keyframe);
      ++stats.outliers_removed;
    }
  }
  for (LandmarkId id : window.landmarks) {
    const Landmark* lm = map.FindLandmark(id);
    bool too_far = false;
    if (lm && options.max_landmark_range_m > 0) {
      double nearest = std::numeric_limits<double>::infinity();
      for (const Observation& o : lm->observations) {
        nearest = std::min(nearest, (map.keyframe(o.keyframe).CentreInWorld() - lm->p_in_world).norm());
      }
      too_far = !lm->observations.empty() && nearest > options.max_landmark_range_m;
    }
    if (lm && (lm->observations.empty() || too_far)) {
      map.EraseLandmark(id);
      ++stats.landmarks_erased;
    } else if (lm) {
      map.UpdateNormalAndDistance(id);
    }
  }
  return stats;
}

}  // namespace hdpv::mapping
