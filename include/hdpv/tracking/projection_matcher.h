#pragma once
// Matching map landmarks to the features of a frame by projecting them with a
// pose guess and searching a window around the prediction (ORB-SLAM's
// SearchByProjection, on the equirectangular image: the window wraps across
// the left/right seam).
#include <vector>

#include "hdpv/core/ids.h"
#include "hdpv/features/matcher.h"
#include "hdpv/mapping/keyframe.h"
#include "hdpv/mapping/map.h"
#include "hdpv/optim/pose_optimizer.h"

namespace hdpv::tracking {

// Window queries over a keyframe's features: features::FeatureGrid.
features::FeatureGrid MakeFeatureGrid(const mapping::Keyframe& frame);

struct ProjectionMatchOptions {
  double radius_px = 10.0;  // window radius at octave 0, grows with the scale factor^octave
  int max_hamming = 64;     // best match must be at most this
  double ratio = 0.9;       // best < ratio * second best (when both are at the same octave)
  double min_range_m = 0.3; // landmarks nearer than this to the camera are not projected
};

struct ProjectionMatchStats {
  int projected = 0;  // landmarks inside the view-distance range
  int matched = 0;
};

// For each landmark in `landmarks` not already matched in frame->landmarks,
// searches the frame's features around its projection with cam_from_world.
// Writes matches into frame->landmarks (a feature keeps the landmark with the
// smaller descriptor distance) and *dist (per feature, -1 = none).
// visible (optional) receives the landmarks that projected into the view.
ProjectionMatchStats MatchByProjection(const mapping::Map& map, const std::vector<LandmarkId>& landmarks,
                                       const geometry::Rigid3d& cam_from_world, const features::FeatureGrid& grid,
                                       const ProjectionMatchOptions& options, mapping::Keyframe* frame,
                                       std::vector<int>* dist, std::vector<LandmarkId>* visible = nullptr);

// One projection search from `guess` (MatchByProjection over frame's grid;
// matches already in frame->landmarks are kept and optimised with the new
// ones) followed by pose optimisation. On success
// frame->cam_from_world is the optimised pose and frame->landmarks keeps only
// the inliers; on failure frame->landmarks is cleared and the pose left as
// it was. Returns the inliers; *matches receives the matches optimised over.
// Shared by tracking (local map) and loop verification (the loop's map).
int SearchAndOptimizePose(const mapping::Map& map, const std::vector<LandmarkId>& landmarks,
                          const geometry::Rigid3d& guess, const ProjectionMatchOptions& match,
                          const optim::PoseOptimizer& optimizer, mapping::Keyframe* frame, int* matches);

}  // namespace hdpv::tracking
