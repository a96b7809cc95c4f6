#include "hdpv/loop/sim3_ransac.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <random>

#include "hdpv/core/error.h"
#include "hdpv/core/ransac.h"

namespace hdpv::loop {

void Sim3RansacOptions::Check() const {
  core::CheckOption(max_iterations > 0, "max_iterations", "must be > 0");
  core::CheckOption(confidence > 0 && confidence < 1, "confidence", "must be in (0, 1)");
  core::CheckOption(inlier_threshold > 0, "inlier_threshold", "must be > 0");
  core::CheckOption(relative_threshold >= 0, "relative_threshold", "must be >= 0");
  core::CheckOption(min_inliers >= 3, "min_inliers", "must be >= 3");
  core::CheckOption(min_inlier_ratio >= 0 && min_inlier_ratio <= 1, "min_inlier_ratio",
                    "must be in [0, 1]");
  core::CheckOption(min_scale > 0 && min_scale <= 1, "min_scale", "must be in (0, 1]");
  core::CheckOption(max_scale >= 1, "max_scale", "must be >= 1");
  core::CheckOption(min_sample_area >= 0, "min_sample_area", "must be >= 0");
  core::CheckOption(refine_iterations >= 0, "refine_iterations", "must be >= 0");
}

geometry::Sim3d FitSim3(const std::vector<Eigen::Vector3d>& points_a,
                        const std::vector<Eigen::Vector3d>& points_b,
                        const std::vector<int>& indices, bool estimate_scale) {
  HDPV_CHECK(points_a.size() == points_b.size(), "point sets differ in size");
  const int n = indices.empty() ? static_cast<int>(points_a.size()) : static_cast<int>(indices.size());
  HDPV_CHECK(n >= 3, "a Sim(3) needs at least 3 correspondences, got " << n);
  Eigen::Matrix3Xd a(3, n), b(3, n);
  for (int k = 0; k < n; ++k) {
    const int i = indices.empty() ? k : indices[k];
    a.col(k) = points_a[i];
    b.col(k) = points_b[i];
  }
  const Eigen::Matrix4d m = Eigen::umeyama(a, b, estimate_scale);
  const Eigen::Matrix3d sr = m.topLeftCorner<3, 3>();
  // umeyama returns s R with det(R) = +1, so s is the cube root of det(s R).
  const double s = std::cbrt(sr.determinant());
  if (!(s > 0) || !std::isfinite(s)) return geometry::Sim3d(1.0, Eigen::Quaterniond::Identity(),
                                                            Eigen::Vector3d::Zero());
  Eigen::Quaterniond q(sr / s);
  q.normalize();
  return geometry::Sim3d(s, q, m.topRightCorner<3, 1>());
}

namespace {

struct Evaluation {
  std::vector<char> inliers;
  int count = 0;
  double sq_error_b = 0;
};

// Two-way test: the point of A mapped into B and the point of B mapped back
// into A must both land within the range-dependent threshold. The second
// direction matters when the scale is away from 1 (a shrinking model would
// otherwise make distances in B look small).
Evaluation Evaluate(const geometry::Sim3d& b_from_a, const std::vector<Eigen::Vector3d>& pa,
                    const std::vector<Eigen::Vector3d>& pb, const Sim3RansacOptions& o) {
  const geometry::Sim3d a_from_b = b_from_a.Inverse();
  Evaluation ev;
  ev.inliers.assign(pa.size(), 0);
  for (size_t i = 0; i < pa.size(); ++i) {
    const double eb = (b_from_a * pa[i] - pb[i]).norm();
    const double ea = (a_from_b * pb[i] - pa[i]).norm();
    const double tb = o.inlier_threshold + o.relative_threshold * pb[i].norm();
    const double ta = o.inlier_threshold + o.relative_threshold * pa[i].norm();
    if (eb <= tb && ea <= ta) {
      ev.inliers[i] = 1;
      ++ev.count;
      ev.sq_error_b += eb * eb;
    }
  }
  return ev;
}

double TriangleArea(const Eigen::Vector3d& p, const Eigen::Vector3d& q, const Eigen::Vector3d& r) {
  return 0.5 * (q - p).cross(r - p).norm();
}

}  // namespace

Sim3RansacResult EstimateSim3Ransac(const std::vector<Eigen::Vector3d>& points_a,
                                    const std::vector<Eigen::Vector3d>& points_b,
                                    const Sim3RansacOptions& options) {
  options.Check();
  HDPV_CHECK(points_a.size() == points_b.size(),
             "point sets differ in size: " << points_a.size() << " vs " << points_b.size());
  Sim3RansacResult result;
  const int n = static_cast<int>(points_a.size());
  result.inliers.assign(n, 0);
  if (n < 3) {
    result.reason = "fewer than 3 correspondences";
    return result;
  }
  std::mt19937_64 rng(options.seed);

  Evaluation best;
  geometry::Sim3d best_model;
  int needed = options.max_iterations;
  int it = 0;
  int degenerate = 0;
  for (; it < needed && it < options.max_iterations; ++it) {
    const std::array<size_t, 3> s = core::DrawTriple(rng, static_cast<size_t>(n));
    if (TriangleArea(points_a[s[0]], points_a[s[1]], points_a[s[2]]) < options.min_sample_area ||
        TriangleArea(points_b[s[0]], points_b[s[1]], points_b[s[2]]) < options.min_sample_area) {
      ++degenerate;
      continue;
    }
    const std::vector<int> sample{static_cast<int>(s[0]), static_cast<int>(s[1]), static_cast<int>(s[2])};
    const geometry::Sim3d model = FitSim3(points_a, points_b, sample, options.estimate_scale);
    if (model.scale < options.min_scale || model.scale > options.max_scale) continue;
    Evaluation ev = Evaluate(model, points_a, points_b, options);
    if (ev.count > best.count || (ev.count == best.count && ev.count > 0 && ev.sq_error_b < best.sq_error_b)) {
      best = std::move(ev);
      best_model = model;
      if (best.count > 0) needed = core::TripleSamplesNeeded(best.count, n, 1.0 - options.confidence, it + 1,
                                                             options.max_iterations);
    }
  }
  result.iterations = it;
  if (best.count < 3) {
    result.reason = degenerate == it ? "every minimal sample was degenerate (near-collinear points)"
                                     : "no hypothesis with 3 inliers";
    return result;
  }

  // Refinement: least squares on the inliers, re-evaluated until the inlier set settles.
  for (int r = 0; r < options.refine_iterations; ++r) {
    std::vector<int> idx;
    for (int i = 0; i < n; ++i) {
      if (best.inliers[i]) idx.push_back(i);
    }
    const geometry::Sim3d refined = FitSim3(points_a, points_b, idx, options.estimate_scale);
    Evaluation ev = Evaluate(refined, points_a, points_b, options);
    if (ev.count < best.count) break;
    const bool same = ev.inliers == best.inliers;
    best = std::move(ev);
    best_model = refined;
    if (same) break;
  }

  result.b_from_a = best_model;
  result.scale = best_model.scale;
  result.inliers = best.inliers;
  result.num_inliers = best.count;
  result.rms_error = std::sqrt(best.sq_error_b / best.count);
  if (best.count < options.min_inliers) {
    result.reason = std::to_string(best.count) + " inliers < min_inliers " +
                    std::to_string(options.min_inliers);
  } else if (best.count < options.min_inlier_ratio * n) {
    result.reason = "inlier ratio " + std::to_string(static_cast<double>(best.count) / n) +
                    " < min_inlier_ratio";
  } else if (result.scale < options.min_scale || result.scale > options.max_scale) {
    result.reason = "scale " + std::to_string(result.scale) + " outside [min_scale, max_scale]";
  } else {
    result.accepted = true;
  }
  return result;
}

}  // namespace hdpv::loop
