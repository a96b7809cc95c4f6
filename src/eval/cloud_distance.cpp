#include "hdpv/eval/cloud_distance.h"

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

namespace hdpv::eval {

namespace {

// The value at fraction f of the sorted values (nearest rank); reorders d.
double Quantile(std::vector<double>* d, double f) {
  const size_t k = std::min(d->size() - 1, static_cast<size_t>(std::floor(f * (d->size() - 1) + 0.5)));
  std::nth_element(d->begin(), d->begin() + k, d->end());
  return (*d)[k];
}

}  // namespace

CloudDistance CloudToCloud(const std::vector<Eigen::Vector3d>& compared,
                           const std::vector<Eigen::Vector3d>& reference, int plane_neighbours) {
  CloudDistance r;
  if (compared.empty() || reference.empty()) return r;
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
  std::vector<double> nn(compared.size()), plane(compared.size());
  std::vector<int> index(k);
  std::vector<float> sq(k);
  double sum = 0;
  for (size_t i = 0; i < compared.size(); ++i) {
    const Eigen::Vector3d q = compared[i] - centre;
    const Eigen::Vector3f qf = q.cast<float>();
    tree.nearestKSearch(pcl::PointXYZ(qf.x(), qf.y(), qf.z()), k, index, sq);
    nn[i] = (reference[index[0]] - compared[i]).norm();
    sum += nn[i];
    plane[i] = nn[i];
    if (k >= 3) {
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (int j = 0; j < k; ++j) mean += reference[index[j]] - centre;
      mean /= k;
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (int j = 0; j < k; ++j) {
        const Eigen::Vector3d d = reference[index[j]] - centre - mean;
        cov += d * d.transpose();
      }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
      eig.computeDirect(cov);
      // A degenerate neighbourhood (a line, a point) has no plane: keep the
      // point distance.
      if (eig.eigenvalues()(1) > 1e-6 * std::max(1e-12, eig.eigenvalues()(2)))
        plane[i] = std::abs(eig.eigenvectors().col(0).dot(q - mean));
    }
  }
  r.points = nn.size();
  r.mean_m = sum / nn.size();
  r.median_m = Quantile(&nn, 0.5);
  r.p95_m = Quantile(&nn, 0.95);
  r.plane_median_m = Quantile(&plane, 0.5);
  r.plane_p95_m = Quantile(&plane, 0.95);
  return r;
}

}  // namespace hdpv::eval
