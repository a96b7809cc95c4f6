#pragma once
// Cloud-to-cloud distance (CloudCompare's C2C): for every point of one cloud,
// the distance to its nearest neighbour in the other.
#include <Eigen/Core>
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

// Distances from each point of `compared` to `reference` (k-d tree,
// pcl::KdTreeFLANN). No points in either gives points = 0 and zeros.
CloudDistance CloudToCloud(const std::vector<Eigen::Vector3d>& compared,
                           const std::vector<Eigen::Vector3d>& reference, int plane_neighbours = 6);

}  // namespace hdpv::eval
