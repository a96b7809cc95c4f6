#include "hdpv/eval/metrics.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "hdpv/core/error.h"

namespace hdpv::eval {

std::string ToString(Alignment a) {
  switch (a) {
    case Alignment::kNone: return "none";
    case Alignment::kSE3: return "se3";
    case Alignment::kSim3: return "sim3";
  }
  return "?";
}

Alignment ParseAlignment(const std::string& s) {
  if (s == "none") return Alignment::kNone;
  if (s == "se3") return Alignment::kSE3;
  if (s == "sim3") return Alignment::kSim3;
  throw InputError("align: '" + s + "' is not one of none, se3, sim3");
}

Stats ComputeStats(const std::vector<double>& values) {
  Stats s;
  s.n = values.size();
  if (values.empty()) return s;
  double sum = 0, sum_sq = 0;
  for (double v : values) sum += v, sum_sq += v * v;
  s.mean = sum / s.n;
  s.rmse = std::sqrt(sum_sq / s.n);
  auto [lo, hi] = std::minmax_element(values.begin(), values.end());
  s.min = *lo;
  s.max = *hi;
  std::vector<double> sorted = values;
  std::sort(sorted.begin(), sorted.end());
  // numpy's median: the mean of the two middle values for an even count.
  s.median = (s.n % 2) ? sorted[s.n / 2] : 0.5 * (sorted[s.n / 2 - 1] + sorted[s.n / 2]);
  return s;
}

AteResult ComputeAte(const std::vector<Eigen::Vector3d>& gt_positions,
                     const std::vector<Eigen::Vector3d>& est_positions, Alignment alignment) {
  HDPV_CHECK(gt_positions.size() == est_positions.size(),
             "ATE needs paired positions: " << gt_positions.size() << " vs " << est_positions.size());
  const std::size_t n = gt_positions.size();
  HDPV_CHECK(n >= (alignment == Alignment::kNone ? 1u : 3u),
             "ATE with " << ToString(alignment) << " alignment needs more poses, got " << n);
  AteResult r;
  r.alignment = alignment;
  if (alignment != Alignment::kNone) {
    Eigen::Matrix3Xd src(3, n), dst(3, n);
    for (std::size_t i = 0; i < n; ++i) src.col(i) = est_positions[i], dst.col(i) = gt_positions[i];
    const Eigen::Matrix4d T = Eigen::umeyama(src, dst, alignment == Alignment::kSim3);
    const Eigen::Matrix3d sR = T.topLeftCorner<3, 3>();
    // Columns of s R all have norm s (> 0 from Umeyama's positive trace).
    const double s = sR.col(0).norm();
    r.gt_from_est = geometry::Sim3d(s, Eigen::Quaterniond(sR / s).normalized(), T.topRightCorner<3, 1>());
  }
  r.errors.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    r.errors[i] = (gt_positions[i] - r.gt_from_est * est_positions[i]).norm();
  }
  r.stats = ComputeStats(r.errors);
  return r;
}

void KittiOptions::Check() const {
  core::CheckOption(!lengths.empty(), "lengths", "must not be empty");
  for (double l : lengths) core::CheckOption(l > 0.0 && std::isfinite(l), "lengths", "each must be > 0");
  core::CheckOption(step_frames >= 1, "step_frames", "must be >= 1");
}

ScaleError ComputeScaleError(const std::vector<geometry::Rigid3d>& gt, const std::vector<geometry::Rigid3d>& est,
                             double window_m) {
  HDPV_CHECK(gt.size() == est.size(), "ComputeScaleError: " << gt.size() << " vs " << est.size() << " poses");
  HDPV_CHECK(window_m > 0, "ComputeScaleError: window must be > 0");
  ScaleError r;
  r.window_m = window_m;
  const std::vector<double> dist = PathDistances(gt);
  std::vector<double> ratios;
  size_t j = 0;
  for (size_t i = 0; i < gt.size(); ++i) {
    j = std::max(j, i);
    while (j < gt.size() && dist[j] - dist[i] < window_m) ++j;
    if (j >= gt.size()) break;
    const double g = (gt[j].translation - gt[i].translation).norm();
    if (g < 0.25 * window_m) continue;  // a U-turn within the window: no displacement to compare
    ratios.push_back((est[j].translation - est[i].translation).norm() / g);
  }
  r.count = ratios.size();
  if (ratios.empty()) {
    r.median = std::numeric_limits<double>::quiet_NaN();
    return r;
  }
  r.median = ComputeStats(ratios).median - 1.0;
  return r;
}

std::vector<double> PathDistances(const std::vector<geometry::Rigid3d>& poses) {
  std::vector<double> dist(poses.size(), 0.0);
  for (std::size_t i = 1; i < poses.size(); ++i) {
    dist[i] = dist[i - 1] + (poses[i].translation - poses[i - 1].translation).norm();
  }
  return dist;
}

KittiResult ComputeKittiErrors(const std::vector<geometry::Rigid3d>& gt,
                               const std::vector<geometry::Rigid3d>& est,
                               const KittiOptions& options) {
  options.Check();
  HDPV_CHECK(gt.size() == est.size(), "KITTI errors need paired poses: " << gt.size() << " vs " << est.size());
  KittiResult r;
  r.lengths = options.lengths;
  for (double l : options.lengths) r.per_length.push_back({l, 0, 0.0, 0.0});
  const std::vector<double> dist = PathDistances(gt);
  const std::size_t step = static_cast<std::size_t>(options.step_frames);

  for (std::size_t first = 0; first < gt.size(); first += step) {
    for (std::size_t k = 0; k < options.lengths.size(); ++k) {
      const double len = options.lengths[k];
      // First frame whose distance exceeds dist[first] + len (dist is non-decreasing).
      const auto it = std::upper_bound(dist.begin() + first, dist.end(), dist[first] + len);
      if (it == dist.end()) continue;
      const std::size_t last = static_cast<std::size_t>(it - dist.begin());
      const geometry::Rigid3d delta_gt = gt[first].Inverse() * gt[last];
      const geometry::Rigid3d delta_est = est[first].Inverse() * est[last];
      const geometry::Rigid3d e = delta_est.Inverse() * delta_gt;
      const Eigen::Matrix3d re = e.rotation.normalized().toRotationMatrix();
      // The devkit's clamp keeps acos defined when rounding pushes the cosine past 1.
      const double c = std::max(std::min(0.5 * (re.trace() - 1.0), 1.0), -1.0);
      KittiSegment seg{first, last, len, e.translation.norm() / len, std::acos(c) / len};
      r.segments.push_back(seg);
      KittiLengthSummary& pl = r.per_length[k];
      ++pl.n;
      pl.rte_percent += seg.t_err;
      pl.rre_deg_per_m += seg.r_err;
    }
  }
  r.n_pairs = r.segments.size();
  const double kDeg = 180.0 / M_PI;
  if (r.n_pairs == 0) {
    r.rte_percent = r.rre_deg_per_m = std::numeric_limits<double>::quiet_NaN();
  } else {
    double t = 0, rot = 0;
    for (const KittiSegment& s : r.segments) t += s.t_err, rot += s.r_err;
    r.rte_percent = 100.0 * t / r.n_pairs;
    r.rre_deg_per_m = kDeg * rot / r.n_pairs;
  }
  for (KittiLengthSummary& pl : r.per_length) {
    if (pl.n == 0) {
      pl.rte_percent = pl.rre_deg_per_m = std::numeric_limits<double>::quiet_NaN();
    } else {
      pl.rte_percent *= 100.0 / pl.n;
      pl.rre_deg_per_m *= kDeg / pl.n;
    }
  }
  return r;
}

}  // namespace hdpv::eval
