#pragma once
// The camera's pose after a gap in the panoramas, from the LiDAR scans
// recorded across it (tracking/lidar_bridge.h): the last posed frame's pose
// moved by the scans' chained registration, with the short offsets between
// each end's frame and its nearest scan spanned by the velocity there.
#include <string>
#include <vector>

#include "hdpv/geometry/rigid3.h"
#include "hdpv/io/yuto_dataset.h"
#include "hdpv/tracking/lidar_bridge.h"

namespace hdpv::pipeline {

struct GapBridge {
  bool ok = false;
  geometry::Rigid3d cam_from_world;  // at the new frame's time
  int steps = 0;                     // scan pairs registered
  double worst_inlier_share = 1, worst_rmse_m = 0;  // over the steps (tracking::BridgeResult)
  std::string why;                   // when !ok
};

// The registration of the last bridge, reused when the next frame bridges
// the same gap one frame further (a new segment's first frames may each
// fail to start a map, so each is bridged): only the new scans are
// registered. Reuse gives the same bits as registering them all again, so
// the cache is not part of a checkpoint.
struct GapBridgeCache {
  std::vector<std::int64_t> scan_ns;  // the scans the result spans
  geometry::Rigid3d first_step_guess;
  tracking::BridgeResult result;
};

// scans: from the one nearest t_last to the one nearest t_now, in time order.
// velocity: the camera's twist per second before the gap
// (cam(t) <- cam(t_last) = Exp(velocity * (t - t_last))). cache: may be null.
GapBridge BridgeGap(const std::vector<io::LidarScan>& scans, const geometry::Rigid3d& cam_from_lidar,
                    double t_last, const geometry::Rigid3d& cam_last_from_world,
                    const Eigen::Matrix<double, 6, 1>& velocity, double t_now,
                    const tracking::LidarBridgeOptions& options, GapBridgeCache* cache = nullptr);

}  // namespace hdpv::pipeline
