#pragma once
// Whole-trajectory evaluation: association, ATE, KITTI RTE/RRE, the per-frame
// error along the path, and their text / JSON renderings (used by hdpv_eval and
// by the report).
#include <filesystem>
#include <string>
#include <vector>

#include "hdpv/core/config.h"
#include "hdpv/eval/loop_eval.h"
#include "hdpv/eval/metrics.h"
#include "hdpv/io/trajectory.h"

namespace hdpv::eval {

struct EvalOptions {
  std::string align = "se3";  // none | se3 | sim3
  io::AssociationOptions association;
  KittiOptions kitti;
  LoopEvalOptions loops;  // loop-closure evaluation (hdpv_slam runs with ground truth)

  template <class V>
  void VisitFields(V& v) {
    v.Field("align", align, "ATE alignment: none, se3 or sim3");
    v.Section("association", association);
    v.Section("kitti", kitti);
    v.Section("loops", loops);
  }
  void Check() const;
};

// How gt and est poses are paired.
enum class Pairing {
  kByIndex,  // pose i with pose i (KITTI files without times); sizes must match
  kByTime,   // io::AssociateByTime with options.association
};

struct EvalResult {
  std::size_t n_gt = 0, n_est = 0;  // poses read
  std::size_t n_poses = 0;          // associated pairs used
  AteResult ate;
  KittiResult kitti;
  ScaleError scale;  // local scale error over 50 m windows (before any alignment)
  // Per associated frame: gt timestamp, gt path distance (m) and ATE error (m),
  // i.e. the translation error along the path.
  std::vector<double> t, path_distance_m;
};

// Throws InputError when fewer than 3 pairs (1 with align none) associate, or
// kByIndex is asked with different sizes.
EvalResult Evaluate(const io::Trajectory& gt, const io::Trajectory& est, Pairing pairing,
                    const EvalOptions& options);

// A short human-readable table.
std::string FormatTable(const EvalResult& r);

// JSON object with ate_rmse_m, ate_mean_m, ate_median_m, ate_max_m, rte_percent,
// rre_deg_per_m (null when no pair), n_poses, n_pairs, align, lengths_m,
// per_length, and per-frame path_distance_m / translation_error_m arrays.
std::string ToJson(const EvalResult& r);

}  // namespace hdpv::eval
