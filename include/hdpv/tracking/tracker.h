#pragma once
// Frame-to-map tracking: match the local map (the reference keyframe and its
// covisible keyframes) into the frame by projection from a pose guess,
// optimise the pose (optim::PoseOptimizer, with range priors from D̂), then
// search again from the optimised pose and re-optimise. Decides keyframes.
//
// The current frame is represented as a mapping::Keyframe that is not (yet)
// in the map: the same per-feature arrays, pose and feature -> landmark
// association; if it becomes a keyframe it is handed to Map::AddKeyframe.
#include <cmath>
#include <vector>

#include "hdpv/core/config.h"
#include "hdpv/features/matcher.h"
#include "hdpv/mapping/map.h"
#include "hdpv/optim/pose_optimizer.h"
#include "hdpv/tracking/lidar_bridge.h"
#include "hdpv/tracking/projection_matcher.h"

namespace hdpv::tracking {

// Relocalisation of a lost frame: tracking/relocaliser.h.
// Config section "tracking.relocalisation".
struct RelocalisationOptions {
  bool enabled = true;
  // Consecutive lost frames that keep trying to relocalise in the map before
  // a new map segment starts at the motion model's prediction (the frames in
  // between have no pose). 0: a new segment starts at the first lost frame;
  // rejoin_frames then tries the old map (docs/real_traits.md, "Tracking loss").
  int max_lost_frames = 0;
  // Frames after a new segment started that are also tracked (and
  // relocalised) in the map it left, from the motion model's guess; the
  // first that succeeds moves the new segment onto that map (a change of
  // world frame from the two poses of that frame) and tracking goes on in it.
  int rejoin_frames = 5;
  int covisible_candidates = 5;  // the last reference keyframe's covisible keyframes tried
  int place_candidates = 5;      // place-recognition candidates tried (needs loop closing's vocabulary)
  int max_hamming = 64;          // descriptor match bound
  double ratio = 0.8;            // best < ratio * second best
  int min_matches = 20;          // fewer descriptor matches with a keyframe: the keyframe is passed over
  int ransac_iterations = 500;   // at most; fewer once the inlier ratio is known (p = 0.999)
  double inlier_px = 3.0;        // bearing angle of an inlier, in pixels at 1024 px width
  int min_ransac_inliers = 15;
  int min_inliers = 50;          // tracked inliers from the RANSAC pose to accept the frame
  // A segment's second frame, when tracking against its only keyframe fails
  // (tracking/relocaliser.h, Bootstrap): RANSAC inliers to accept it. Wrong
  // places gather 3-7 at the 3 px gate (154 failed relocalisations in the
  // sample's and the CI sequence's gap runs, docs/real_traits.md).
  int bootstrap_min_inliers = 12;
  // When that fails too, the frame is posed against the keyframe from all
  // their feature matches (tracking/two_view.h, TwoViewBootstrap): the
  // essential matrix's inliers needed (0: off), its RANSAC samples at most,
  // ranges (LiDAR, either view) of inliers triangulated with at least this
  // parallax needed for the baseline's length, and the largest median
  // relative deviation of their ratios from the median.
  int two_view_min_inliers = 100;
  int two_view_ransac_iterations = 1000;
  int two_view_min_depth_points = 10;
  double two_view_min_parallax_deg = 1.0;
  double two_view_max_scale_spread = 0.1;

  template <class V>
  void VisitFields(V& v) {
    v.Field("enabled", enabled, "try to relocalise a lost frame in the map before starting a new segment");
    v.Field("max_lost_frames", max_lost_frames,
            "consecutive lost frames that keep trying to relocalise before a new map segment starts");
    v.Field("rejoin_frames", rejoin_frames,
            "frames after a new segment started that also try the map it left; success joins the segment to it");
    v.Field("covisible_candidates", covisible_candidates,
            "covisible keyframes of the last reference keyframe tried as candidates");
    v.Field("place_candidates", place_candidates, "place-recognition candidates tried (loop closing on)");
    v.Field("max_hamming", max_hamming, "maximum descriptor distance of a match");
    v.Field("ratio", ratio, "best/second-best descriptor distance ratio");
    v.Field("min_matches", min_matches, "descriptor matches needed before RANSAC");
    v.Field("ransac_iterations", ransac_iterations, "largest number of P3P RANSAC samples");
    v.Field("inlier_px", inlier_px, "bearing error of a RANSAC inlier (px at 1024 width)");
    v.Field("min_ransac_inliers", min_ransac_inliers, "RANSAC inliers needed to track from its pose");
    v.Field("min_inliers", min_inliers, "tracked inliers needed to accept the relocalisation");
    v.Field("bootstrap_min_inliers", bootstrap_min_inliers,
            "RANSAC inliers that accept a segment's second frame against its only keyframe (0: off)");
    v.Field("two_view_min_inliers", two_view_min_inliers,
            "essential-matrix inliers that pose a segment's second frame from all its feature matches with "
            "the only keyframe when P3P fails (0: off)");
    v.Field("two_view_ransac_iterations", two_view_ransac_iterations,
            "largest number of eight-point RANSAC samples");
    v.Field("two_view_min_depth_points", two_view_min_depth_points,
            "inlier ranges (LiDAR, either view) needed for the two-view baseline's length");
    v.Field("two_view_min_parallax_deg", two_view_min_parallax_deg,
            "parallax of an inlier whose range counts for the baseline's length (deg)");
    v.Field("two_view_max_scale_spread", two_view_max_scale_spread,
            "largest median relative deviation of the baseline-length ratios");
  }
  void Check() const;

  // The descriptor matching shared by relocalisation and the two-view
  // bootstrap: keyframes keep no keypoint angles, so no orientation check.
  features::MatchOptions DescriptorMatch() const {
    features::MatchOptions mo;
    mo.max_distance = max_hamming;
    mo.ratio = ratio;
    mo.check_orientation = false;
    return mo;
  }
  // inlier_px as a bearing angle (rad); the pixel is one of a 1024 px wide panorama.
  double InlierRad() const { return inlier_px * 2.0 * M_PI / 1024.0; }
};

// Config section "tracking".
struct TrackerOptions {
  double search_radius_px = 10.0;       // first search window (octave 0), at 1024 px width
  double search_radius_wide_px = 30.0;  // retry window when the first search fails
  double refine_radius_px = 5.0;        // second search from the optimised pose
  int max_hamming = 64;
  double ratio = 0.9;
  int local_map_keyframes = 20;         // reference + covisible keyframes searched
  int min_inliers = 25;                 // fewer: the frame is lost
  // When both searches fail, guesses yawed about the camera's up axis by
  // +-step, +-2 step, ... up to max are tried (wide window): a turn sharper
  // than the constant-velocity model predicted shifts a panorama sideways.
  double recovery_yaw_step_deg = 10.0;  // 0: no yaw recovery
  double recovery_yaw_max_deg = 60.0;
  // An extra guess whose camera centre is this far from the frame's own
  // guess is tracked as well even when the own guess succeeds, and the one
  // with more inliers is kept: after a stop the constant-velocity guess
  // overshoots by metres, and in a parking lot's rows of identical cars a
  // pose that far off can still gather min_inliers wrong matches.
  double competing_guess_min_m = 0.3;  // 0: extra guesses only on failure
  // Keyframe decision (ORB-SLAM-like).
  int max_frames_between_keyframes = 8;   // a keyframe at least this often
  // The tracked-ratio test waits this many frames after a keyframe (the
  // min_inliers test does not): ORB-SLAM gets the same from its mapping
  // thread being busy. Without it, where few features have depth (LiDAR on
  // one side, the ego vehicle over the near road) every frame became a
  // keyframe (docs/real_traits.md).
  int min_frames_between_keyframes = 2;
  double keyframe_tracked_ratio = 0.6;    // inliers < ratio * reference keyframe's established landmarks
  int keyframe_min_inliers = 100;         // fewer inliers: keyframe
  optim::PoseOptimizer::Options pose;
  RelocalisationOptions relocalisation;
  LidarBridgeOptions lidar_bridge;  // the pose guess after a gap in the panoramas

  template <class V>
  void VisitFields(V& v) {
    v.Field("search_radius_px", search_radius_px, "projection search radius (px at 1024 width, octave 0)");
    v.Field("search_radius_wide_px", search_radius_wide_px, "radius of the retry search (px)");
    v.Field("refine_radius_px", refine_radius_px, "radius of the search from the optimised pose (px)");
    v.Field("max_hamming", max_hamming, "maximum descriptor distance of a match");
    v.Field("ratio", ratio, "best/second-best descriptor distance ratio");
    v.Field("local_map_keyframes", local_map_keyframes, "keyframes of the local map");
    v.Field("min_inliers", min_inliers, "fewer inliers and the frame is lost");
    v.Field("recovery_yaw_step_deg", recovery_yaw_step_deg, "yaw step of the recovery guesses (0: off)");
    v.Field("recovery_yaw_max_deg", recovery_yaw_max_deg, "largest yaw offset tried by the recovery");
    v.Field("competing_guess_min_m", competing_guess_min_m,
            "an extra guess this far (m) from the own guess is tracked too, the one with more inliers kept (0: off)");
    v.Field("max_frames_between_keyframes", max_frames_between_keyframes, "insert a keyframe at least this often");
    v.Field("min_frames_between_keyframes", min_frames_between_keyframes,
            "frames after a keyframe before the tracked-ratio test may ask for another (keyframe_min_inliers always may)");
    v.Field("keyframe_tracked_ratio", keyframe_tracked_ratio,
            "keyframe when inliers < ratio * landmarks of the reference keyframe");
    v.Field("keyframe_min_inliers", keyframe_min_inliers, "keyframe when inliers fall below this");
    v.Section("pose", pose);
    v.Section("relocalisation", relocalisation);
    v.Section("lidar_bridge", lidar_bridge);
  }
  void Check() const;
};

struct TrackResult {
  bool ok = false;
  int matches = 0;   // before pose optimisation (last round)
  int inliers = 0;
  bool used_wide_search = false;
  double recovery_yaw_deg = 0;  // != 0: tracked from a yawed guess
  int extra_guess = 0;          // > 0: tracked from extra_guesses[extra_guess - 1]
  bool competing_guess_won = false;  // ... although the own guess had succeeded too
  bool need_keyframe = false;
};

class Tracker {
 public:
  explicit Tracker(const TrackerOptions& options);

  // Tracks *frame (features filled, landmarks all invalid) against the map
  // around `reference`, starting from frame->cam_from_world as the guess.
  // On success frame->cam_from_world and frame->landmarks (inliers only) are
  // set, and the landmarks' visible/found counters are updated in *map.
  // frames_since_keyframe feeds the keyframe decision.
  // extra_guesses (another motion model's prediction, say) are tried when
  // both searches from the frame's own guess fail, before the yaw recovery;
  // and an extra guess farther than competing_guess_min_m from the own guess
  // is tracked in any case, the result with more inliers kept.
  TrackResult Track(mapping::Map* map, KeyframeId reference, int frames_since_keyframe,
                    mapping::Keyframe* frame, const std::vector<geometry::Rigid3d>& extra_guesses = {}) const;

 private:
  // One search + optimisation from `guess`; returns inliers.
  int SearchAndOptimize(const mapping::Map& map, const std::vector<LandmarkId>& local,
                        const geometry::Rigid3d& guess, double radius_px, mapping::Keyframe* frame,
                        int* matches) const;

  TrackerOptions options_;
  optim::PoseOptimizer pose_optimizer_;
};

}  // namespace hdpv::tracking
