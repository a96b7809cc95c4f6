#pragma once
// Local bundle adjustment over the covisible window of a keyframe, through
// optim::BundleAdjuster: the window's keyframes and landmarks move, keyframes
// outside the window that see those landmarks are fixed (they anchor the
// gauge), and observations with a range inside OR_t add a range prior.
// Outlier observations are removed from the map afterwards.
#include "hdpv/core/config.h"
#include "hdpv/mapping/map.h"
#include "hdpv/optim/bundle_adjuster.h"

namespace hdpv::mapping {

struct LocalBAOptions {
  // The window follows the rig's LiDAR cover. With one-sided LiDAR behind the
  // ego mask ~40-55 features of a keyframe see a landmark with a range, and
  // 12 keyframes cut ATE / RTE by ~20 % against 6 on the development yuto
  // seed 11; with the LiDAR all round (~200-260 per keyframe) 12 made the
  // 8.8 km seqC's scale short and doubled its ATE against 6. So where the
  // max_window_keyframes candidates average at least short_window_min_ranged
  // such features per keyframe, only their short_window_keyframes most
  // covisible are optimised. 115 is the geometric mean of 50 and 265 per
  // keyframe (the sample; seqB and seqC), counts of the two kinds of rig,
  // not accuracy figures; the development routes alone (45 and 225) would
  // put it at 100 (docs/real_traits.md, "The window follows the LiDAR's
  // cover").
  int max_window_keyframes = 12;  // the keyframe + its best covisible (0: all covisible)
  int short_window_keyframes = 6;
  double short_window_min_ranged = 115;  // per keyframe (0: never the short window)
  int min_shared = 1;             // covisibility weight to join the window
  int max_fixed_keyframes = 0;    // cap on fixed keyframes, most covisible first (0: all)
  bool use_range_priors = true;   // range priors from Keyframe::ranges
  bool use_up_priors = true;      // roll/pitch priors from Keyframe::up_in_cam (where measured)
  bool remove_outliers = true;    // unlink outlier observations afterwards
  // Window landmarks farther than this from every keyframe observing them are
  // erased after the solve (0: keep). Features on clouds and the far skyline
  // triangulate with almost no parallax and drift outwards in BA; such a
  // point carries no depth, yet it is matched along the whole drive and would
  // make every keyframe covisible with every other (local windows, loop
  // candidate exclusion). LiDAR reaches 100 m; 300 m leaves far facades.
  double max_landmark_range_m = 300.0;
  optim::BundleAdjuster::Options solver;

  // Local BA skips the solver's non-robust refinement stage: it cost a third
  // of local BA's time and did not change the accuracy (commit 25b41e2).
  LocalBAOptions() { solver.refine_iterations = 0; }

  template <class V>
  void VisitFields(V& v) {
    v.Field("max_window_keyframes", max_window_keyframes, "keyframes optimised (0: all covisible)");
    v.Field("short_window_keyframes", short_window_keyframes,
            "keyframes optimised where the LiDAR covers the scene (short_window_min_ranged)");
    v.Field("short_window_min_ranged", short_window_min_ranged,
            "mean features on ranged landmarks per candidate keyframe for the short window (0: never)");
    v.Field("min_shared", min_shared, "shared landmarks to join the window");
    v.Field("max_fixed_keyframes", max_fixed_keyframes, "fixed keyframes kept (0: all)");
    v.Field("use_range_priors", use_range_priors, "range priors where a feature has a range");
    v.Field("use_up_priors", use_up_priors, "roll/pitch priors where a keyframe has a measured up direction");
    v.Field("remove_outliers", remove_outliers, "unlink outlier observations after BA");
    v.Field("max_landmark_range_m", max_landmark_range_m,
            "erase window landmarks farther than this from all their observers (m, 0: keep)");
    v.Section("solver", solver);
  }
  void Check() const;
};

struct LocalBAStats {
  bool usable = false;
  int window_keyframes = 0;
  int window_ranged_features = 0;  // the window keyframes' features on a landmark with a range
  int fixed_keyframes = 0;
  int landmarks = 0;
  int observations = 0;
  int range_priors = 0;
  int outliers_removed = 0;
  int landmarks_erased = 0;  // left without observations by outlier removal, or beyond max_landmark_range_m
  double solve_s = 0.0;
};

// The keyframes local BA of keyframe optimises (see LocalBAOptions), with
// their landmarks and the fixed keyframes that see them.
LocalWindow SelectLocalWindow(const Map& map, KeyframeId keyframe, const LocalBAOptions& options);

LocalBAStats RunLocalBundleAdjustment(Map& map, KeyframeId keyframe, const LocalBAOptions& options);

}  // namespace hdpv::mapping
