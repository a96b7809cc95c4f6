#pragma once
// Trajectory error metrics on already associated pose lists (gt[i] <-> est[i]).
//
// ATE: RMSE (and mean/median/min/max) of position differences after aligning
//   the estimate to the ground truth with Umeyama's method (Eigen::umeyama):
//   gt_from_est = argmin sum |p_gt_i - S p_est_i|^2 over SE(3), Sim(3) or none.
// RTE / RRE: the KITTI odometry devkit (evaluate_odometry.cpp) definition:
//   for first frames a = 0, step, 2 step, ... and each length L, the end frame
//   b is the first whose ground-truth path distance exceeds dist[a] + L;
//   E = inv(inv(P_a) P_b) * inv(G_a) G_b; t_err = |trans(E)| / L,
//   r_err = acos(clamp((trace(R_E) - 1) / 2, -1, 1)) / L; both averaged over
//   every (a, L) pair. RTE is reported in percent, RRE in deg/m.
#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "hdpv/core/config.h"
#include "hdpv/geometry/rigid3.h"
#include "hdpv/geometry/sim3.h"

namespace hdpv::eval {

enum class Alignment { kNone, kSE3, kSim3 };

// "none" | "se3" | "sim3"
std::string ToString(Alignment a);
// Throws InputError naming the accepted values.
Alignment ParseAlignment(const std::string& s);

struct Stats {
  std::size_t n = 0;
  double rmse = 0, mean = 0, median = 0, min = 0, max = 0;
};
// Stats of values; all zero for an empty list.
Stats ComputeStats(const std::vector<double>& values);

struct AteResult {
  Alignment alignment = Alignment::kSE3;
  geometry::Sim3d gt_from_est;  // the alignment applied to the estimate
  std::vector<double> errors;   // per pose |p_gt - gt_from_est * p_est| (m)
  Stats stats;
};

// Requires gt.size() == est.size() >= 3 for se3/sim3 (>= 1 for none).
AteResult ComputeAte(const std::vector<Eigen::Vector3d>& gt_positions,
                     const std::vector<Eigen::Vector3d>& est_positions, Alignment alignment);

struct KittiOptions {
  // Sub-trajectory lengths in metres of ground-truth path. The devkit's 100..800
  // suits km-long drives; short simulated sequences use e.g. 10..80.
  std::vector<double> lengths = {100, 200, 300, 400, 500, 600, 700, 800};
  int step_frames = 10;  // first frames every step_frames frames (devkit: 10)

  template <class V>
  void VisitFields(V& v) {
    v.Field("lengths", lengths, "sub-trajectory lengths along the ground-truth path (m)");
    v.Field("step_frames", step_frames, "a sub-trajectory starts every step_frames frames");
  }
  void Check() const;
};

struct KittiSegment {
  std::size_t first = 0, last = 0;  // frame indices
  double length = 0;                // nominal length L (m)
  double t_err = 0;                 // |trans(E)| / L (m/m)
  double r_err = 0;                 // angle(E) / L (rad/m)
};

struct KittiLengthSummary {
  double length = 0;
  std::size_t n = 0;
  double rte_percent = 0, rre_deg_per_m = 0;
};

struct KittiResult {
  std::vector<double> lengths;  // the lengths that were asked for
  std::vector<KittiSegment> segments;
  std::vector<KittiLengthSummary> per_length;  // one entry per asked length (n may be 0)
  std::size_t n_pairs = 0;                     // == segments.size()
  double rte_percent = 0;    // mean t_err * 100; NaN when n_pairs == 0
  double rre_deg_per_m = 0;  // mean r_err * 180 / pi; NaN when n_pairs == 0
};

// Cumulative ground-truth path distance per frame (dist[0] = 0), as the devkit.
std::vector<double> PathDistances(const std::vector<geometry::Rigid3d>& poses);

// Local scale error: for each frame i, the frame j where the ground-truth
// path from i first reaches window_m; ratio = |est_j - est_i| / |gt_j - gt_i|
// (straight-line displacements, so it needs no alignment). Median of the
// ratios minus 1 (+0.01: the estimate 1 % too long); NaN when the path is
// shorter than the window. count: windows used.
struct ScaleError {
  double window_m = 50;
  double median = 0;
  std::size_t count = 0;
};
ScaleError ComputeScaleError(const std::vector<geometry::Rigid3d>& gt, const std::vector<geometry::Rigid3d>& est,
                             double window_m = 50);

// gt and est are world_from_cam poses of the same frames (same size).
KittiResult ComputeKittiErrors(const std::vector<geometry::Rigid3d>& gt,
                               const std::vector<geometry::Rigid3d>& est,
                               const KittiOptions& options);

}  // namespace hdpv::eval
