#include "hdpv/eval/cloud_distance.h"

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

#include "hdpv/core/error.h"

namespace hdpv::eval {

namespace {

constexpr double kMinM = 1e-9, kMaxM = 1e3;
constexpr double kBinRatio = 1.00002;  // a bin's upper edge over its lower

size_t NumBins() {
  return static_cast<size_t>(std::ceil(std::log(kMaxM / kMinM) / std::log(kBinRatio))) + 2;
}

}  // namespace

DistanceHistogram::DistanceHistogram() : bins_(NumBins(), 0) {}

void DistanceHistogram::Add(double d) {
  HDPV_CHECK(d >= 0 && std::isfinite(d), "a distance must be finite and >= 0, got " << d);
  size_t b = 0;  // bin 0: [0, kMinM)
  if (d >= kMinM) {
    b = 1 + static_cast<size_t>(std::log(std::min(d, kMaxM) / kMinM) / std::log(kBinRatio));
    b = std::min(b, bins_.size() - 1);
  }
  ++bins_[b];
  ++count_;
  sum_ += d;
}

double DistanceHistogram::Quantile(double f) const {
  if (count_ == 0) return 0.0;
  const size_t k = std::min(count_ - 1, static_cast<size_t>(std::floor(f * (count_ - 1) + 0.5)));
  size_t cumulative = 0;
  for (size_t b = 0; b < bins_.size(); ++b) {
    cumulative += bins_[b];
    if (cumulative > k) return b == 0 ? 0.0 : kMinM * std::pow(kBinRatio, (b - 1) + 0.5);
  }
  return kMaxM;
}

void AddCloudDistances(const std::vector<Eigen::Vector3d>& compared, const std::vector<Eigen::Vector3d>& reference,
                       int plane_neighbours, DistanceHistogram* nn, DistanceHistogram* plane) {
  if (compared.empty() || reference.empty()) return;
  // The k-d tree works in float: centre both clouds on the reference's first
  // point so UTM-sized coordinates keep their millimetres.
  const Eigen::Vector3d centre = reference.front();
  auto cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->points.reserve(reference.size());
  for (const Eigen::Vector3d& p : reference) {
    const Eigen::Vector3f q = (p - centre).cast<float>();
    cloud->points.emplace_back(q.x(), q.y(), q.z());
  }
  cloud->width = static_cast<std::uint32_t>(cloud->points.size());
  cloud->height = 1;
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(cloud);
  const int k = std::max(1, std::min<int>(plane_neighbours, static_cast<int>(reference.size())));
  std::vector<int> index(k);
  std::vector<float> sq(k);
  for (const Eigen::Vector3d& c : compared) {
    const Eigen::Vector3d q = c - centre;
    const Eigen::Vector3f qf = q.cast<float>();
    tree.nearestKSearch(pcl::PointXYZ(qf.x(), qf.y(), qf.z()), k, index, sq);
    const double d = (reference[index[0]] - c).norm();
    double to_plane = d;
    if (k >= 3) {
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (int j = 0; j < k; ++j) mean += reference[index[j]] - centre;
      mean /= k;
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (int j = 0; j < k; ++j) {
        const Eigen::Vector3d e = reference[index[j]] - centre - mean;
        cov += e * e.transpose();
      }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
      eig.computeDirect(cov);
      // A degenerate neighbourhood (a line, a point) has no plane: keep the
      // point distance.
      if (eig.eigenvalues()(1) > 1e-6 * std::max(1e-12, eig.eigenvalues()(2)))
        to_plane = std::abs(eig.eigenvectors().col(0).dot(q - mean));
    }
    nn->Add(d);
    plane->Add(to_plane);
  }
}

CloudDistance Summarise(const DistanceHistogram& nn, const DistanceHistogram& plane) {
  CloudDistance r;
  r.points = nn.count();
  if (r.points == 0) return r;
  r.mean_m = nn.Mean();
  r.median_m = nn.Quantile(0.5);
  r.p95_m = nn.Quantile(0.95);
  r.plane_median_m = plane.Quantile(0.5);
  r.plane_p95_m = plane.Quantile(0.95);
  return r;
}

CloudDistance CloudToCloud(const std::vector<Eigen::Vector3d>& compared,
                           const std::vector<Eigen::Vector3d>& reference, int plane_neighbours) {
  DistanceHistogram nn, plane;
  AddCloudDistances(compared, reference, plane_neighbours, &nn, &plane);
  return Summarise(nn, plane);
}

}  // namespace hdpv::eval
