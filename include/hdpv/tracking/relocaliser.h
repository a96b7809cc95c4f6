#pragma once
// Relocalisation after tracking is lost: the frame's features are matched by
// descriptor alone (no pose guess) against the landmarks of candidate
// keyframes, an absolute pose is found by RANSAC over minimal P3P samples of
// bearing vectors, and the frame is then tracked from that pose as usual
// (Tracker::Track, so the same inlier test, plus a stricter count). This is
// ORB-SLAM's Relocalization() on the panorama's bearing-vector camera.
//
// Why descriptor matching and P3P rather than a wider projection search:
// after dropped panoramas in a turn, or a stretch of frames nothing could be
// matched in, the motion model's guess is metres and tens of degrees off; no
// window around a projection from it holds the right feature
// (docs/real_traits.md, "Tracking loss").
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "hdpv/core/config.h"
#include "hdpv/geometry/rigid3.h"
#include "hdpv/mapping/map.h"
#include "hdpv/tracking/tracker.h"

namespace hdpv::tracking {

struct AbsolutePoseResult {
  bool ok = false;
  geometry::Rigid3d cam_from_world;
  std::vector<char> inliers;  // per correspondence
  int num_inliers = 0;
  int iterations = 0;
};

// RANSAC over minimal samples of three bearing <-> world point pairs, each
// solved by OpenCV's P3P (cv::solveP3P, AP3P) on a virtual pinhole turned
// toward the sample's mean bearing, so the panorama's full sphere is usable.
// A pair is an inlier when the angle between its bearing and the posed
// point's direction is below inlier_angle_rad. Deterministic for a seed.
// ok when the best hypothesis has >= min_inliers; its pose is then refined
// over its inliers by optim::PoseOptimizer (kept when it loses no inlier).
AbsolutePoseResult EstimateAbsolutePoseRansac(const std::vector<Eigen::Vector3d>& bearings,
                                              const std::vector<Eigen::Vector3d>& p_in_world,
                                              double inlier_angle_rad, int max_iterations, int min_inliers,
                                              std::uint64_t seed);

struct RelocalisationResult {
  bool ok = false;
  KeyframeId keyframe;    // the candidate it relocalised against (failed: the last one tried)
  int candidates_tried = 0;
  int matches = 0;        // descriptor matches with that candidate
  int ransac_inliers = 0;
  TrackResult track;      // of the accepted pose
};

// Tries candidates in the order given. On success *frame is tracked (pose,
// landmarks, as Tracker::Track leaves them, with the candidate as the local
// map's reference; frames_since_keyframe feeds its keyframe decision); on
// failure its pose is restored and it has no landmarks. seed: the run's seed
// and the frame, so that a run is deterministic.
RelocalisationResult Relocalise(mapping::Map* map, const std::vector<KeyframeId>& candidates,
                                const Tracker& tracker, const RelocalisationOptions& options,
                                std::uint64_t seed, int frames_since_keyframe, mapping::Keyframe* frame);

// A map segment that has only its first keyframe: where few features have
// depth (LiDAR on one side) its landmarks can be too few for tracking's
// min_inliers from one frame to the next, and each new segment would fail
// the same way. The frame is matched by descriptor with the keyframe's
// landmarks, posed by P3P RANSAC and the pose optimiser, and accepted with
// options.bootstrap_min_inliers inliers; need_keyframe is set, so that
// triangulation with the first keyframe grows the map. On failure *frame
// is left as it was.
TrackResult Bootstrap(const mapping::Map& map, KeyframeId kf, const RelocalisationOptions& options,
                      std::uint64_t seed, mapping::Keyframe* frame);

}  // namespace hdpv::tracking
