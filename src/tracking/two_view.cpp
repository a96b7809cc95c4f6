#include "hdpv/tracking/two_view.h"

#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>

#include "hdpv/core/logging.h"
#include "hdpv/core/ransac.h"
#include "hdpv/features/matcher.h"

namespace hdpv::tracking {

namespace {

constexpr std::size_t kSampleSize = 8;


// The larger of the two bearings' sines of angle to the other's epipolar plane.
double EpipolarError(const Eigen::Matrix3d& e, const Eigen::Vector3d& b1, const Eigen::Vector3d& b2) {
  const Eigen::Vector3d n2 = e * b1;              // epipolar plane of b1, in camera 2
  const Eigen::Vector3d n1 = e.transpose() * b2;  // of b2, in camera 1
  const double l2 = n2.norm(), l1 = n1.norm();
  if (!(l1 > 0) || !(l2 > 0)) return 1.0;
  return std::max(std::abs(b2.dot(n2)) / l2, std::abs(b1.dot(n1)) / l1);
}

// MSAC: the sum of squared errors truncated at the threshold (lower is
// better), so that among hypotheses with as many inliers the one that fits
// them best wins; *inliers flags the pairs within the threshold.
double ScoreEssential(const Eigen::Matrix3d& e, const std::vector<Eigen::Vector3d>& b1,
                      const std::vector<Eigen::Vector3d>& b2, double sin_threshold, std::vector<char>* inliers,
                      int* count) {
  inliers->assign(b1.size(), 0);
  *count = 0;
  double cost = 0;
  const double t2 = sin_threshold * sin_threshold;
  for (std::size_t i = 0; i < b1.size(); ++i) {
    const double err = EpipolarError(e, b1[i], b2[i]);
    if (err <= sin_threshold) {
      (*inliers)[i] = 1;
      ++*count;
      cost += err * err;
    } else {
      cost += t2;
    }
  }
  return cost;
}

// The decomposition of e that puts most epipolar inliers in front of both
// cameras; *inliers keeps only those.
geometry::Rigid3d Decompose(const Eigen::Matrix3d& e, const std::vector<Eigen::Vector3d>& b1,
                            const std::vector<Eigen::Vector3d>& b2, std::vector<char>* inliers,
                            int* in_front) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(e, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d u = svd.matrixU(), v = svd.matrixV();
  if (u.determinant() < 0) u = -u;
  if (v.determinant() < 0) v = -v;
  Eigen::Matrix3d w;
  w << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  const std::array<Eigen::Matrix3d, 2> rotations = {u * w * v.transpose(), u * w.transpose() * v.transpose()};
  const Eigen::Vector3d t = u.col(2);
  geometry::Rigid3d best;
  std::vector<char> best_front;
  *in_front = -1;
  for (const Eigen::Matrix3d& r : rotations) {
    for (const double sign : {1.0, -1.0}) {
      const geometry::Rigid3d cand(Eigen::Quaterniond(r).normalized(), sign * t);
      std::vector<char> front(b1.size(), 0);
      int count = 0;
      for (std::size_t i = 0; i < b1.size(); ++i) {
        if (!(*inliers)[i]) continue;
        double r2 = 0, parallax = 0;
        if (TriangulateRange(cand, b1[i], b2[i], &r2, &parallax) > 0 && r2 > 0) {
          front[i] = 1;
          ++count;
        }
      }
      if (count > *in_front) {
        *in_front = count;
        best = cand;
        best_front = std::move(front);
      }
    }
  }
  *inliers = std::move(best_front);
  return best;
}

}  // namespace

Eigen::Matrix3d EssentialFromBearings(const std::vector<Eigen::Vector3d>& b1,
                                      const std::vector<Eigen::Vector3d>& b2,
                                      const std::vector<std::size_t>& use) {
  HDPV_CHECK(b1.size() == b2.size(), "one bearing in each view per pair");
  if (use.size() < kSampleSize) return Eigen::Matrix3d::Zero();
  // b2^T E b1 = sum_ij b2_i E_ij b1_j: one row of kron(b2, b1) per pair.
  Eigen::Matrix<double, 9, 9> ata = Eigen::Matrix<double, 9, 9>::Zero();
  for (const std::size_t k : use) {
    Eigen::Matrix<double, 9, 1> row;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) row(3 * i + j) = b2[k](i) * b1[k](j);
    ata += row * row.transpose();
  }
  const Eigen::JacobiSVD<Eigen::Matrix<double, 9, 9>> svd(ata, Eigen::ComputeFullV);
  const Eigen::Matrix<double, 9, 1> x = svd.matrixV().col(8);
  Eigen::Matrix3d e;
  e << x(0), x(1), x(2), x(3), x(4), x(5), x(6), x(7), x(8);
  const Eigen::JacobiSVD<Eigen::Matrix3d> se(e, Eigen::ComputeFullU | Eigen::ComputeFullV);
  if (!(se.singularValues()(1) > 1e-12)) return Eigen::Matrix3d::Zero();
  return se.matrixU() * Eigen::Vector3d(1, 1, 0).asDiagonal() * se.matrixV().transpose();
}

double TriangulateRange(const geometry::Rigid3d& cam2_from_cam1, const Eigen::Vector3d& b1,
                        const Eigen::Vector3d& b2, double* range2, double* parallax_rad) {
  // Rays in camera 1: l1 * b1 and c2 + l2 * d2.
  const geometry::Rigid3d cam1_from_cam2 = cam2_from_cam1.Inverse();
  const Eigen::Vector3d c2 = cam1_from_cam2.translation;
  const Eigen::Vector3d d2 = cam1_from_cam2.rotation * b2;
  const double a = b1.dot(d2);
  *parallax_rad = std::acos(std::clamp(a, -1.0, 1.0));
  const double den = 1.0 - a * a;
  *range2 = -1;
  if (!(den > 1e-12)) return -1;
  // Minimise |l1 b1 - c2 - l2 d2|^2 over l1, l2.
  const double p = b1.dot(c2), q = d2.dot(c2);
  const double l1 = (p - a * q) / den;
  *range2 = (a * p - q) / den;
  return l1;
}

RelativePoseResult EstimateRelativePoseRansac(const std::vector<Eigen::Vector3d>& b1,
                                              const std::vector<Eigen::Vector3d>& b2, double inlier_angle_rad,
                                              int max_iterations, int min_inliers, std::uint64_t seed) {
  HDPV_CHECK(b1.size() == b2.size(), "one bearing in each view per pair");
  HDPV_CHECK(inlier_angle_rad > 0 && max_iterations >= 1, "bad RANSAC settings");
  RelativePoseResult best;
  const std::size_t n = b1.size();
  if (n < kSampleSize) return best;
  const double sin_threshold = std::sin(inlier_angle_rad);
  std::mt19937_64 rng(seed);
  std::vector<char> inliers, scratch;
  Eigen::Matrix3d best_e = Eigen::Matrix3d::Zero();
  double best_cost = std::numeric_limits<double>::infinity();
  int best_count = 0;
  int needed = max_iterations;
  for (int it = 0; it < needed; ++it) {
    ++best.iterations;
    const Eigen::Matrix3d e = EssentialFromBearings(b1, b2, core::DrawDistinct(rng, n, kSampleSize));
    if (e.isZero()) continue;
    int count = 0;
    const double cost = ScoreEssential(e, b1, b2, sin_threshold, &scratch, &count);
    if (!(cost < best_cost)) continue;
    best_cost = cost;
    best_e = e;
    inliers.swap(scratch);
    if (count > best_count) {
      best_count = count;
      needed = core::SamplesNeeded(count, static_cast<int>(n), static_cast<int>(kSampleSize), 1e-3, it + 1,
                                   max_iterations);
    }
  }
  int count = 0;
  if (best_e.isZero() || (ScoreEssential(best_e, b1, b2, sin_threshold, &inliers, &count), count < min_inliers)) {
    best.num_inliers = count;
    return best;
  }
  // The minimal sample's E carries its eight pairs' noise: refit on the
  // inliers while that lowers the cost.
  for (int round = 0; round < 3; ++round) {
    std::vector<std::size_t> use;
    for (std::size_t i = 0; i < n; ++i)
      if (inliers[i]) use.push_back(i);
    const Eigen::Matrix3d refit = EssentialFromBearings(b1, b2, use);
    if (refit.isZero()) break;
    int refit_count = 0;
    const double cost = ScoreEssential(refit, b1, b2, sin_threshold, &scratch, &refit_count);
    if (!(cost < best_cost)) break;
    best_cost = cost;
    best_e = refit;
    inliers.swap(scratch);
  }
  int in_front = 0;
  best.cam2_from_cam1 = Decompose(best_e, b1, b2, &inliers, &in_front);
  best.inliers = std::move(inliers);
  best.num_inliers = in_front;
  best.ok = in_front >= min_inliers;
  return best;
}

TrackResult TwoViewBootstrap(const mapping::Map& map, KeyframeId kf_id, const RelocalisationOptions& options,
                             std::uint64_t seed, mapping::Keyframe* frame) {
  TrackResult result;
  const mapping::Keyframe* kf = map.FindKeyframe(kf_id);
  if (!kf || options.two_view_min_inliers <= 0) return result;
  const features::MatchOptions mo = options.DescriptorMatch();
  const std::vector<features::Match> matches =
      features::MatchBruteForce(frame->descriptors, kf->descriptors, mo);
  result.matches = static_cast<int>(matches.size());
  std::vector<Eigen::Vector3d> b1, b2;
  for (const features::Match& m : matches) {
    b1.push_back(kf->Bearing(m.train));
    b2.push_back(frame->Bearing(m.query));
  }
  const double inlier_rad = options.InlierRad();
  const RelativePoseResult rel =
      EstimateRelativePoseRansac(b1, b2, inlier_rad, options.two_view_ransac_iterations,
                                 options.two_view_min_inliers, seed ^ (0xD1B54A32D192ED03ull * kf->id.value));
  result.inliers = rel.num_inliers;
  if (!rel.ok) return result;


  // The baseline's length: ranges measured (either view) over ranges
  // triangulated at unit baseline, of well-triangulated inliers.
  const double min_parallax = options.two_view_min_parallax_deg * M_PI / 180.0;
  std::vector<double> ratios;
  for (std::size_t i = 0; i < matches.size(); ++i) {
    if (!rel.inliers[i]) continue;
    double r2 = 0, parallax = 0;
    const double r1 = TriangulateRange(rel.cam2_from_cam1, b1[i], b2[i], &r2, &parallax);
    if (parallax < min_parallax || !(r1 > 0) || !(r2 > 0)) continue;
    const float d1 = kf->ranges[static_cast<std::size_t>(matches[i].train)];
    const float d2 = frame->ranges[static_cast<std::size_t>(matches[i].query)];
    if (d1 > 0) ratios.push_back(d1 / r1);
    if (d2 > 0) ratios.push_back(d2 / r2);
  }
  if (static_cast<int>(ratios.size()) < options.two_view_min_depth_points) {
    HDPV_LOG_DEBUG("two-view bootstrap: {} inliers, {} with depth: too few for the scale", rel.num_inliers,
                   ratios.size());
    return result;
  }
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  const double scale = median(ratios);
  std::vector<double> spread;
  for (const double r : ratios) spread.push_back(std::abs(r / scale - 1.0));
  const double mad = median(spread);
  if (!(scale > 0) || mad > options.two_view_max_scale_spread) {
    HDPV_LOG_DEBUG("two-view bootstrap: scale {:.3f} from {} ranges disagrees (median deviation {:.3f})",
                   scale, ratios.size(), mad);
    return result;
  }
  geometry::Rigid3d cam2_from_cam1 = rel.cam2_from_cam1;
  cam2_from_cam1.translation *= scale;
  frame->cam_from_world = cam2_from_cam1 * kf->cam_from_world;
  std::fill(frame->landmarks.begin(), frame->landmarks.end(), LandmarkId());
  for (std::size_t i = 0; i < matches.size(); ++i) {
    const LandmarkId lm = kf->landmarks[static_cast<std::size_t>(matches[i].train)];
    if (rel.inliers[i] && lm.Valid() && map.FindLandmark(lm))
      frame->landmarks[static_cast<std::size_t>(matches[i].query)] = lm;
  }
  result.ok = true;
  result.need_keyframe = true;
  HDPV_LOG_DEBUG("two-view bootstrap: {} of {} matches, baseline {:.3f} m from {} ranges", rel.num_inliers,
                 matches.size(), scale, ratios.size());
  return result;
}

}  // namespace hdpv::tracking
