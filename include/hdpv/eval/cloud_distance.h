#pragma once
// Cloud-to-cloud distance (CloudCompare's C2C): for every point of one cloud,
// the distance to its nearest neighbour in the other.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace hdpv::eval {

struct CloudDistance {
  size_t points = 0;  // of the compared cloud
  // To the nearest reference point: includes the sampling of both clouds
  // (two voxel grids of the same wall are up to half a voxel apart).
  double median_m = 0, p95_m = 0, mean_m = 0;
  // To the least-squares plane of the nearest `plane_neighbours` reference
  // points (CloudCompare's C2C with a local plane model): the offset of the
  // surfaces themselves.
  double plane_median_m = 0, plane_p95_m = 0;
};

// Quantiles of many distances in bounded memory: bins of 0.002 % relative
// width from 1 nm to 1 km (1.4 M counters, 5.5 MB, whatever the number of
// distances), so a quantile is within 1e-5 of its value relative (exact for
// 0; below 1 nm counts as 0, above 1 km as 1 km). The mean is exact. A map of
// tens of millions of points would need hundreds of MB to keep each
// distance for an exact median.
class DistanceHistogram {
 public:
  DistanceHistogram();
  void Add(double d);
  size_t count() const { return count_; }
  double Mean() const { return count_ ? sum_ / count_ : 0.0; }
  // The value of rank floor(f (n - 1) + 0.5) among the sorted distances
  // (nearest rank), as its bin's centre; 0 when empty.
  double Quantile(double f) const;

 private:
  std::vector<std::uint32_t> bins_;
  size_t count_ = 0;
  double sum_ = 0;
};

// Distances from each point of `compared` to `reference` (k-d tree,
// pcl::KdTreeFLANN), added to `nn` (to the nearest point) and `plane` (to the
// plane of the nearest plane_neighbours). Nothing is added when either cloud
// is empty.
void AddCloudDistances(const std::vector<Eigen::Vector3d>& compared, const std::vector<Eigen::Vector3d>& reference,
                       int plane_neighbours, DistanceHistogram* nn, DistanceHistogram* plane);
CloudDistance Summarise(const DistanceHistogram& nn, const DistanceHistogram& plane);

// Both at once. No points in either gives points = 0 and zeros.
CloudDistance CloudToCloud(const std::vector<Eigen::Vector3d>& compared,
                           const std::vector<Eigen::Vector3d>& reference, int plane_neighbours = 6);

}  // namespace hdpv::eval
