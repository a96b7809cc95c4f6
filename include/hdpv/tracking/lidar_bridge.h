#pragma once
// LiDAR odometry across a gap in the panoramas. When frames could not be
// read (a recording gap) or were lost (a camera dropout), the constant-
// velocity guess carries the pose across the gap straight on: after a
// 12-frame turn it is metres off, too far to track in the map again, and a
// new map segment starts there (docs/real_traits.md, "Tracking loss"). The
// LiDAR kept scanning: consecutive scans (10 Hz, ~0.4 m apart) overlap, so
// registering each scan onto the one before (PCL's generalized ICP, on
// voxel-filtered clouds) and chaining the steps measures the motion across
// the gap. Each step starts from the step before (the first from the motion
// model's), and any step whose alignment is poor refuses the whole bridge:
// then the frame keeps the motion model's guess.
#include <optional>
#include <string>
#include <vector>

#include "hdpv/core/config.h"
#include "hdpv/geometry/rigid3.h"
#include "hdpv/io/yuto_dataset.h"

namespace hdpv::tracking {

// Config section "tracking.lidar_bridge".
struct LidarBridgeOptions {
  bool enabled = true;
  // Frames with no pose (unreadable or lost) since the last posed frame
  // before a frame is bridged; one missing frame the motion model spans well.
  int min_missing_frames = 2;
  int max_scans = 200;             // longer gaps (~20 s at 10 Hz) are not bridged
  double voxel_m = 0.2;            // both clouds filtered to one point per voxel
  double min_range_m = 2.5;        // nearer returns (the vehicle itself) left out
  double max_range_m = 60.0;       // farther ones are sparse and noisy
  double max_correspondence_m = 0.5;
  int max_iterations = 40;
  // A step is accepted when, after alignment, this share of the source's
  // points has a target point within inlier_m, and their RMS distance to
  // the target's local plane (of its 6 nearest points) is at most max_rmse_m.
  double inlier_m = 0.5;
  double min_inlier_share = 0.5;
  double max_rmse_m = 0.25;
  // A step moving farther than this (m) or turning more (deg) is refused:
  // between scans 0.1 s apart it is no vehicle's motion.
  double max_step_m = 4.0;
  double max_step_deg = 15.0;
  // A step differing from the one before (the first: from the motion
  // model's) by more than this is refused: 0.2 m in 0.1 s is 20 m/s^2. The
  // road matches itself anywhere, so a wrong alignment can still find most
  // points near a surface; it cannot follow a vehicle's motion.
  double max_step_change_m = 0.2;
  double max_step_change_deg = 3.0;

  template <class V>
  void VisitFields(V& v) {
    v.Field("enabled", enabled, "bridge gaps in the panoramas by LiDAR odometry over the scans in between");
    v.Field("min_missing_frames", min_missing_frames,
            "frames with no pose since the last posed one before the next frame is bridged");
    v.Field("max_scans", max_scans, "longest gap bridged, in scans");
    v.Field("voxel_m", voxel_m, "voxel size the scans are filtered to (m)");
    v.Field("min_range_m", min_range_m, "returns nearer than this are left out (m)");
    v.Field("max_range_m", max_range_m, "returns farther than this are left out (m)");
    v.Field("max_correspondence_m", max_correspondence_m, "ICP correspondence distance (m)");
    v.Field("max_iterations", max_iterations, "ICP iterations per step");
    v.Field("inlier_m", inlier_m, "distance of an aligned point that counts as an inlier (m)");
    v.Field("min_inlier_share", min_inlier_share, "share of inliers a step needs");
    v.Field("max_rmse_m", max_rmse_m, "largest RMS distance of a step's inliers to the target's local plane (m)");
    v.Field("max_step_m", max_step_m, "largest translation of one step (m)");
    v.Field("max_step_deg", max_step_deg, "largest rotation of one step (deg)");
    v.Field("max_step_change_m", max_step_change_m, "largest change of a step's translation from the step before (m)");
    v.Field("max_step_change_deg", max_step_change_deg, "largest change of a step's rotation from the step before (deg)");
  }
  void Check() const;
};

// One scan onto the one before.
struct ScanAlignment {
  bool ok = false;
  geometry::Rigid3d target_from_source;
  double inlier_share = 0, rmse_m = 0;
  std::string why;  // when !ok
};

// Aligns `source` onto `target` (both in their LiDAR sensor frames) from the
// guess target_from_source.
ScanAlignment AlignScans(const io::Cloud& target, const io::Cloud& source,
                         const geometry::Rigid3d& target_from_source_guess, const LidarBridgeOptions& options);

struct BridgeResult {
  bool ok = false;
  geometry::Rigid3d first_from_last;     // LiDAR at the first scan <- LiDAR at the last
  geometry::Rigid3d last_step;           // the last pair's scan(k) <- scan(k + 1)
  int steps = 0;                         // pairs aligned
  double worst_inlier_share = 1, worst_rmse_m = 0;
  std::vector<ScanAlignment> alignments;  // each accepted step, in order
  std::string why;                       // when !ok: the step that failed and why
};

// Chains AlignScans over consecutive scans (in time order, at least two):
// scan k + 1 onto scan k, each step from the previous step's estimate, the
// first from first_step_guess (scan 0 <- scan 1); each step within
// max_step_change_m / _deg of the one before. `known`: a successful result of
// this call on the first scans of the same list, with the same guess and
// options (a gap bridged again one frame later): its steps are taken as they
// are, which gives the bits a full run would.
BridgeResult BridgeScans(const std::vector<const io::Cloud*>& scans, const geometry::Rigid3d& first_step_guess,
                         const LidarBridgeOptions& options, const BridgeResult* known = nullptr);

}  // namespace hdpv::tracking
