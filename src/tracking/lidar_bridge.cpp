#include "hdpv/tracking/lidar_bridge.h"

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/registration/gicp.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <sstream>

#include "hdpv/core/error.h"

namespace hdpv::tracking {
namespace {

using XyzCloud = pcl::PointCloud<pcl::PointXYZ>;

// One point per voxel (the centroid of its returns within the range band),
// in voxel-key order. Written here rather than with pcl::VoxelGrid: the
// filters library costs every run ~11 MB of resident memory at load time.
XyzCloud::Ptr Filtered(const io::Cloud& in, const LidarBridgeOptions& o) {
  const double r0 = o.min_range_m * o.min_range_m, r1 = o.max_range_m * o.max_range_m;
  const double inv = 1.0 / o.voxel_m;
  std::vector<std::pair<std::array<std::int64_t, 3>, Eigen::Vector3d>> keyed;
  keyed.reserve(in.size());
  for (const pcl::PointXYZI& p : in) {
    const Eigen::Vector3d v(p.x, p.y, p.z);
    const double r2 = v.squaredNorm();
    if (r2 < r0 || r2 > r1) continue;
    keyed.push_back({{static_cast<std::int64_t>(std::floor(v.x() * inv)), static_cast<std::int64_t>(std::floor(v.y() * inv)),
                      static_cast<std::int64_t>(std::floor(v.z() * inv))},
                     v});
  }
  std::stable_sort(keyed.begin(), keyed.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  XyzCloud::Ptr out(new XyzCloud);
  for (size_t i = 0; i < keyed.size();) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    size_t j = i;
    for (; j < keyed.size() && keyed[j].first == keyed[i].first; ++j) sum += keyed[j].second;
    const Eigen::Vector3d c = sum / static_cast<double>(j - i);
    out->push_back(pcl::PointXYZ(static_cast<float>(c.x()), static_cast<float>(c.y()), static_cast<float>(c.z())));
    i = j;
  }
  return out;
}

Eigen::Matrix4f ToMatrix(const geometry::Rigid3d& t) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = t.rotation.toRotationMatrix();
  m.topRightCorner<3, 1>() = t.translation;
  return m.cast<float>();
}

geometry::Rigid3d FromMatrix(const Eigen::Matrix4f& mf) {
  const Eigen::Matrix4d m = mf.cast<double>();
  Eigen::Quaterniond q(m.topLeftCorner<3, 3>());
  return geometry::Rigid3d(q.normalized(), m.topRightCorner<3, 1>());
}

double RotationDeg(const geometry::Rigid3d& t) {
  return Eigen::AngleAxisd(t.rotation).angle() * 180.0 / M_PI;
}

// Both clouds already filtered; the target's tree built by the caller.
ScanAlignment Align(const XyzCloud::Ptr& target, const pcl::KdTreeFLANN<pcl::PointXYZ>& target_tree,
                    const XyzCloud::Ptr& source, const geometry::Rigid3d& guess, const LidarBridgeOptions& o) {
  ScanAlignment a;
  constexpr size_t kMinPoints = 50;
  if (target->size() < kMinPoints || source->size() < kMinPoints) {
    a.why = "too few returns (" + std::to_string(target->size()) + " and " + std::to_string(source->size()) +
            " after filtering)";
    return a;
  }
  pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> gicp;
  gicp.setInputTarget(target);
  gicp.setInputSource(source);
  gicp.setMaxCorrespondenceDistance(o.max_correspondence_m);
  gicp.setMaximumIterations(o.max_iterations);
  gicp.setTransformationEpsilon(1e-8);
  XyzCloud aligned;
  gicp.align(aligned, ToMatrix(guess));
  a.target_from_source = FromMatrix(gicp.getFinalTransformation());
  // Quality: the share of aligned points near the target (the overlap) and
  // their RMS distance to the target's local plane (the nearest point alone
  // is as far as the scan lines are apart, ~0.15 m, however good the fit).
  size_t inliers = 0;
  double sum2 = 0;
  constexpr int kPlanePoints = 6;
  std::vector<int> index(kPlanePoints);
  std::vector<float> d2(kPlanePoints);
  const double gate2 = o.inlier_m * o.inlier_m;
  for (const pcl::PointXYZ& p : aligned) {
    if (target_tree.nearestKSearch(p, kPlanePoints, index, d2) != kPlanePoints || d2[0] > gate2) continue;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const int i : index) mean += (*target)[i].getVector3fMap().cast<double>();
    mean /= kPlanePoints;
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const int i : index) {
      const Eigen::Vector3d q = (*target)[i].getVector3fMap().cast<double>() - mean;
      cov += q * q.transpose();
    }
    const Eigen::Vector3d normal = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors().col(0);
    const double dist = normal.dot(p.getVector3fMap().cast<double>() - mean);
    ++inliers;
    sum2 += dist * dist;
  }
  a.inlier_share = static_cast<double>(inliers) / static_cast<double>(aligned.size());
  a.rmse_m = inliers ? std::sqrt(sum2 / static_cast<double>(inliers)) : 0.0;
  std::ostringstream why;
  if (!gicp.hasConverged()) why << "ICP did not converge";
  else if (a.inlier_share < o.min_inlier_share) why << "inlier share " << a.inlier_share << " < " << o.min_inlier_share;
  else if (a.rmse_m > o.max_rmse_m) why << "inlier RMS " << a.rmse_m << " m > " << o.max_rmse_m;
  else if (a.target_from_source.translation.norm() > o.max_step_m)
    why << "step of " << a.target_from_source.translation.norm() << " m";
  else if (RotationDeg(a.target_from_source) > o.max_step_deg)
    why << "step of " << RotationDeg(a.target_from_source) << " deg";
  a.why = why.str();
  a.ok = a.why.empty();
  return a;
}

}  // namespace

void LidarBridgeOptions::Check() const {
  core::CheckOption(min_missing_frames >= 1, "min_missing_frames", "must be >= 1");
  core::CheckOption(max_scans >= 2, "max_scans", "must be >= 2");
  core::CheckOption(std::isfinite(voxel_m) && voxel_m > 0, "voxel_m", "must be > 0");
  core::CheckOption(std::isfinite(min_range_m) && min_range_m >= 0, "min_range_m", "must be >= 0");
  core::CheckOption(std::isfinite(max_range_m) && max_range_m > min_range_m, "max_range_m",
                    "must be > min_range_m");
  core::CheckOption(std::isfinite(max_correspondence_m) && max_correspondence_m > 0, "max_correspondence_m",
                    "must be > 0");
  core::CheckOption(max_iterations >= 1, "max_iterations", "must be >= 1");
  core::CheckOption(std::isfinite(inlier_m) && inlier_m > 0, "inlier_m", "must be > 0");
  core::CheckOption(std::isfinite(min_inlier_share) && min_inlier_share >= 0 && min_inlier_share <= 1,
                    "min_inlier_share", "must be in [0, 1]");
  core::CheckOption(std::isfinite(max_rmse_m) && max_rmse_m > 0, "max_rmse_m", "must be > 0");
  core::CheckOption(std::isfinite(max_step_m) && max_step_m > 0, "max_step_m", "must be > 0");
  core::CheckOption(std::isfinite(max_step_deg) && max_step_deg > 0, "max_step_deg", "must be > 0");
  core::CheckOption(std::isfinite(max_step_change_m) && max_step_change_m > 0, "max_step_change_m", "must be > 0");
  core::CheckOption(std::isfinite(max_step_change_deg) && max_step_change_deg > 0, "max_step_change_deg",
                    "must be > 0");
}

ScanAlignment AlignScans(const io::Cloud& target, const io::Cloud& source,
                         const geometry::Rigid3d& target_from_source_guess, const LidarBridgeOptions& options) {
  const XyzCloud::Ptr t = Filtered(target, options);
  const XyzCloud::Ptr s = Filtered(source, options);
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  if (!t->empty()) tree.setInputCloud(t);
  return Align(t, tree, s, target_from_source_guess, options);
}

BridgeResult BridgeScans(const std::vector<const io::Cloud*>& scans, const geometry::Rigid3d& first_step_guess,
                         const LidarBridgeOptions& options, const BridgeResult* known) {
  HDPV_CHECK(scans.size() >= 2, "BridgeScans needs two scans, got " << scans.size());
  BridgeResult r;
  geometry::Rigid3d guess = first_step_guess;
  auto accept = [&r, &guess](const ScanAlignment& a) {
    r.first_from_last = r.first_from_last * a.target_from_source;
    r.last_step = a.target_from_source;
    r.worst_inlier_share = std::min(r.worst_inlier_share, a.inlier_share);
    r.worst_rmse_m = std::max(r.worst_rmse_m, a.rmse_m);
    r.alignments.push_back(a);
    ++r.steps;
    guess = a.target_from_source;
  };
  size_t first = 1;
  if (known) {
    HDPV_CHECK(known->ok && known->alignments.size() < scans.size(),
               "BridgeScans: the known result must be a successful one over fewer scans");
    for (const ScanAlignment& a : known->alignments) accept(a);
    first = known->alignments.size() + 1;
  }
  XyzCloud::Ptr target = Filtered(*scans[first - 1], options);
  for (size_t k = first; k < scans.size(); ++k) {
    XyzCloud::Ptr source = Filtered(*scans[k], options);
    pcl::KdTreeFLANN<pcl::PointXYZ> tree;
    if (!target->empty()) tree.setInputCloud(target);
    ScanAlignment a = Align(target, tree, source, guess, options);
    if (a.ok) {
      const geometry::Rigid3d change = guess.Inverse() * a.target_from_source;
      std::ostringstream why;
      if (change.translation.norm() > options.max_step_change_m)
        why << "step " << change.translation.norm() << " m from the one before";
      else if (RotationDeg(change) > options.max_step_change_deg)
        why << "step " << RotationDeg(change) << " deg from the one before";
      a.why = why.str();
      a.ok = a.why.empty();
    }
    if (!a.ok) {
      r.why = "scan " + std::to_string(k) + " of " + std::to_string(scans.size()) + ": " + a.why;
      return r;
    }
    accept(a);
    target = std::move(source);
  }
  r.ok = true;
  return r;
}

}  // namespace hdpv::tracking
