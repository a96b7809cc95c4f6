#pragma once
// Bundle adjustment of keyframe poses and points from bearing observations
// (plus range priors where a LiDAR / densified range is known), on plain
// structs. Sparse Schur with SuiteSparse; Huber loss; after the robust stage,
// observations whose chi2 exceeds the threshold are flagged as outliers and
// (optionally) a refinement stage runs without them and without the loss.
#include <vector>

#include "hdpv/core/config.h"
#include "hdpv/geometry/rigid3.h"
#include "hdpv/optim/bearing_residual.h"

namespace hdpv::optim {

struct BAPose {
  geometry::Rigid3d cam_from_world;
  bool fixed = false;
  // A measured up direction (unit, camera frame; features::EstimateVertical)
  // and its angular sigma: a roll/pitch prior toward BAProblem::up_in_world.
  // up_sigma_rad <= 0: none.
  Eigen::Vector3d up_in_cam = Eigen::Vector3d::UnitZ();
  double up_sigma_rad = 0.0;
};

struct BAPoint {
  Eigen::Vector3d p_in_world = Eigen::Vector3d::Zero();
  bool fixed = false;
};

struct BAObservation {
  int pose = -1;   // index into BAProblem::poses
  int point = -1;  // index into BAProblem::points
  Eigen::Vector3d bearing = Eigen::Vector3d::UnitX();  // unit, camera frame
  double sigma_rad = 1e-3;
  double range_m = 0.0;  // <= 0: no range prior
};

struct BAProblem {
  Eigen::Vector3d up_in_world = Eigen::Vector3d::UnitZ();  // unit; for the poses' up priors
  std::vector<BAPose> poses;
  std::vector<BAPoint> points;
  std::vector<BAObservation> observations;
};

struct BAResult {
  bool usable = false;             // the solver returned a usable solution
  std::vector<char> outliers;      // per observation: bearing chi2 above threshold
  std::vector<char> range_outliers;  // per observation: range prior chi2 above threshold
  int num_outliers = 0;
  int iterations = 0;
  double initial_cost = 0.0;
  double final_cost = 0.0;
  double solve_s = 0.0;
};

class BundleAdjuster {
 public:
  struct Options {
    int max_iterations = 10;          // robust stage
    int refine_iterations = 10;       // stage without outliers; 0 = none
    // Per stage; 0 = none. A time limit makes the result depend on machine
    // load (a run must give the same trajectory on any machine), so it is off.
    double max_time_s = 0.0;
    double chi2_threshold = 5.991;    // bearing, 2 dof 95% (also the up priors' Huber threshold)
    double range_chi2_threshold = 3.841;  // range, 1 dof 95%
    bool use_range_priors = true;
    RangeNoise range_noise;
    int num_threads = 1;
    bool suitesparse = true;          // SPARSE_SCHUR with SuiteSparse (else Eigen sparse)

    template <class V>
    void VisitFields(V& v) {
      v.Field("max_iterations", max_iterations, "solver iterations of the robust stage");
      v.Field("refine_iterations", refine_iterations,
              "iterations after dropping outliers, without the robust loss; 0 = skip");
      v.Field("max_time_s", max_time_s, "time limit per stage (s); 0 = none (results then do not depend on load)");
      v.Field("chi2_threshold", chi2_threshold, "bearing outlier chi2 (2 dof)");
      v.Field("range_chi2_threshold", range_chi2_threshold, "range outlier chi2 (1 dof)");
      v.Field("use_range_priors", use_range_priors, "add range priors where range > 0");
      v.Field("range_sigma_a_m", range_noise.a_m, "range sigma = a + b * range: a (m)");
      v.Field("range_sigma_b", range_noise.b, "range sigma = a + b * range: b");
      v.Field("num_threads", num_threads, "solver threads");
      v.Field("suitesparse", suitesparse, "SuiteSparse for the Schur complement (else Eigen)");
    }
    void Check() const;
  };

  BundleAdjuster() = default;
  explicit BundleAdjuster(const Options& options);

  // Optimises problem's non-fixed poses and points in place. Throws
  // ContractError on out-of-range indices.
  BAResult Solve(BAProblem* problem) const;

 private:
  Options options_;
};

}  // namespace hdpv::optim
