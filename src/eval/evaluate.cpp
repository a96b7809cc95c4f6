#include "hdpv/eval/evaluate.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "hdpv/core/error.h"

namespace hdpv::eval {
namespace {

std::string Num(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.10g", v);
  return buf;
}

template <class T, class F>
std::string Array(const std::vector<T>& xs, F&& f) {
  std::string s = "[";
  for (std::size_t i = 0; i < xs.size(); ++i) s += (i ? ", " : "") + f(xs[i]);
  return s + "]";
}

}  // namespace

void EvalOptions::Check() const {
  try {
    ParseAlignment(align);
  } catch (const InputError&) {
    throw core::OptionError("align", "must be none, se3 or sim3, got '" + align + "'");
  }
  core::CheckSection("association", association);
  core::CheckSection("kitti", kitti);
  core::CheckSection("loops", loops);
}

EvalResult Evaluate(const io::Trajectory& gt, const io::Trajectory& est, Pairing pairing,
                    const EvalOptions& options) {
  options.Check();
  const Alignment alignment = ParseAlignment(options.align);
  EvalResult r;
  r.n_gt = gt.size();
  r.n_est = est.size();

  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  if (pairing == Pairing::kByIndex) {
    if (gt.size() != est.size()) {
      throw InputError("ground truth has " + std::to_string(gt.size()) + " poses, estimate " +
                       std::to_string(est.size()) +
                       ": pairing by index needs equal counts (give times files to associate by time)");
    }
    for (std::size_t i = 0; i < gt.size(); ++i) pairs.emplace_back(i, i);
  } else {
    pairs = io::AssociateByTime(gt, est, options.association);
  }
  const std::size_t need = alignment == Alignment::kNone ? 1 : 3;
  if (pairs.size() < need) {
    throw InputError("only " + std::to_string(pairs.size()) + " of " + std::to_string(est.size()) +
                     " estimated poses matched the ground truth (need " + std::to_string(need) +
                     "; check --max-dt and the time bases)");
  }
  r.n_poses = pairs.size();

  std::vector<geometry::Rigid3d> g, e;
  std::vector<Eigen::Vector3d> pg, pe;
  for (const auto& [i, j] : pairs) {
    g.push_back(gt[i].world_from_cam);
    e.push_back(est[j].world_from_cam);
    pg.push_back(gt[i].world_from_cam.translation);
    pe.push_back(est[j].world_from_cam.translation);
    r.t.push_back(gt[i].t);
  }
  r.ate = ComputeAte(pg, pe, alignment);
  r.scale = ComputeScaleError(g, e);
  // RTE/RRE are invariant to a rigid alignment but not to scale: with sim3 the
  // estimate is scaled first, so that a monocular run is judged on its shape.
  if (alignment == Alignment::kSim3) {
    for (auto& p : e) p.translation *= r.ate.gt_from_est.scale;
  }
  r.kitti = ComputeKittiErrors(g, e, options.kitti);
  r.path_distance_m = PathDistances(g);
  return r;
}

std::string FormatTable(const EvalResult& r) {
  std::ostringstream os;
  char buf[160];
  std::snprintf(buf, sizeof(buf), "poses      %zu associated (gt %zu, est %zu)\n", r.n_poses, r.n_gt,
                r.n_est);
  os << buf;
  const Stats& s = r.ate.stats;
  std::snprintf(buf, sizeof(buf),
                "ATE (%s)  rmse %.4f m  mean %.4f  median %.4f  max %.4f\n",
                ToString(r.ate.alignment).c_str(), s.rmse, s.mean, s.median, s.max);
  os << buf;
  if (r.ate.alignment == Alignment::kSim3) {
    std::snprintf(buf, sizeof(buf), "scale      %.6f\n", r.ate.gt_from_est.scale);
    os << buf;
  }
  std::snprintf(buf, sizeof(buf), "scale err  %+.3f %%   (median over %zu windows of %.0f m)\n", 100 * r.scale.median,
                r.scale.count, r.scale.window_m);
  os << buf;
  std::snprintf(buf, sizeof(buf), "RTE        %.4f %%   RRE %.6f deg/m   (%zu sub-trajectories)\n",
                r.kitti.rte_percent, r.kitti.rre_deg_per_m, r.kitti.n_pairs);
  os << buf;
  for (const KittiLengthSummary& pl : r.kitti.per_length) {
    std::snprintf(buf, sizeof(buf), "  %7.1f m  n %5zu  RTE %8.4f %%  RRE %.6f deg/m\n", pl.length,
                  pl.n, pl.rte_percent, pl.rre_deg_per_m);
    os << buf;
  }
  if (r.kitti.n_pairs == 0) {
    os << "  (no sub-trajectory fits: the ground-truth path is shorter than the lengths; "
          "use shorter --lengths)\n";
  }
  return os.str();
}

std::string ToJson(const EvalResult& r) {
  const Stats& s = r.ate.stats;
  std::ostringstream os;
  os << "{\n";
  os << "  \"align\": \"" << ToString(r.ate.alignment) << "\",\n";
  os << "  \"n_gt\": " << r.n_gt << ",\n  \"n_est\": " << r.n_est << ",\n";
  os << "  \"n_poses\": " << r.n_poses << ",\n";
  os << "  \"ate_rmse_m\": " << Num(s.rmse) << ",\n";
  os << "  \"ate_mean_m\": " << Num(s.mean) << ",\n";
  os << "  \"ate_median_m\": " << Num(s.median) << ",\n";
  os << "  \"ate_min_m\": " << Num(s.min) << ",\n";
  os << "  \"ate_max_m\": " << Num(s.max) << ",\n";
  os << "  \"sim3_scale\": " << Num(r.ate.gt_from_est.scale) << ",\n";
  os << "  \"scale_error_percent\": " << Num(100 * r.scale.median) << ",\n";
  os << "  \"scale_error_windows\": " << r.scale.count << ",\n";
  os << "  \"rte_percent\": " << Num(r.kitti.rte_percent) << ",\n";
  os << "  \"rre_deg_per_m\": " << Num(r.kitti.rre_deg_per_m) << ",\n";
  os << "  \"n_pairs\": " << r.kitti.n_pairs << ",\n";
  os << "  \"lengths_m\": " << Array(r.kitti.lengths, Num) << ",\n";
  os << "  \"per_length\": "
     << Array(r.kitti.per_length,
              [](const KittiLengthSummary& pl) {
                return "{\"length_m\": " + Num(pl.length) + ", \"n\": " + std::to_string(pl.n) +
                       ", \"rte_percent\": " + Num(pl.rte_percent) +
                       ", \"rre_deg_per_m\": " + Num(pl.rre_deg_per_m) + "}";
              })
     << ",\n";
  os << "  \"t\": " << Array(r.t, Num) << ",\n";
  os << "  \"path_distance_m\": " << Array(r.path_distance_m, Num) << ",\n";
  os << "  \"translation_error_m\": " << Array(r.ate.errors, Num) << "\n";
  os << "}\n";
  return os.str();
}

}  // namespace hdpv::eval
