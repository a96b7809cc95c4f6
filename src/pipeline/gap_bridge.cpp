#include "hdpv/pipeline/gap_bridge.h"

#include <algorithm>

namespace hdpv::pipeline {

GapBridge BridgeGap(const std::vector<io::LidarScan>& scans, const geometry::Rigid3d& cam_from_lidar,
                    double t_last, const geometry::Rigid3d& cam_last_from_world,
                    const Eigen::Matrix<double, 6, 1>& velocity, double t_now,
                    const tracking::LidarBridgeOptions& options, GapBridgeCache* cache) {
  GapBridge g;
  if (scans.size() < 2) {
    g.why = std::to_string(scans.size()) + " scan(s) across the gap";
    return g;
  }
  if (static_cast<int>(scans.size()) > options.max_scans) {
    g.why = std::to_string(scans.size()) + " scans across the gap, more than max_scans " +
            std::to_string(options.max_scans);
    return g;
  }
  const geometry::Rigid3d lidar_from_cam = cam_from_lidar.Inverse();
  auto t_of = [&](size_t k) { return static_cast<double>(scans[k].timestamp_ns) * 1e-9; };
  // The first step's guess: the velocity before the gap, over the first scan interval.
  const geometry::Rigid3d cam1_from_cam0 = geometry::Rigid3d::Exp(velocity * (t_of(1) - t_of(0)));
  const geometry::Rigid3d guess = lidar_from_cam * cam1_from_cam0.Inverse() * cam_from_lidar;
  std::vector<const io::Cloud*> clouds;
  for (const io::LidarScan& s : scans) clouds.push_back(s.points.get());
  std::vector<std::int64_t> scan_ns;
  for (const io::LidarScan& s : scans) scan_ns.push_back(s.timestamp_ns);
  const tracking::BridgeResult* known = nullptr;
  if (cache && cache->result.ok && cache->scan_ns.size() < scan_ns.size() &&
      std::equal(cache->scan_ns.begin(), cache->scan_ns.end(), scan_ns.begin()) &&
      cache->first_step_guess.translation == guess.translation &&
      cache->first_step_guess.rotation.coeffs() == guess.rotation.coeffs())
    known = &cache->result;
  const tracking::BridgeResult r = tracking::BridgeScans(clouds, guess, options, known);
  if (cache && r.ok) *cache = GapBridgeCache{std::move(scan_ns), guess, r};
  if (!r.ok) {
    g.why = r.why;
    return g;
  }
  g.steps = r.steps;
  g.worst_inlier_share = r.worst_inlier_share;
  g.worst_rmse_m = r.worst_rmse_m;
  // cam(first scan) <- cam(t_last) and cam(t_now) <- cam(last scan): the
  // velocities at each end over offsets of at most max_scan_offset_s.
  const geometry::Rigid3d first_from_last_frame = geometry::Rigid3d::Exp(velocity * (t_of(0) - t_last));
  const double dt_end = t_of(scans.size() - 1) - t_of(scans.size() - 2);
  const geometry::Rigid3d end_step = cam_from_lidar * r.last_step.Inverse() * lidar_from_cam;  // cam(k+1) <- cam(k)
  const Eigen::Matrix<double, 6, 1> v_end = dt_end > 0 ? Eigen::Matrix<double, 6, 1>(end_step.Log() / dt_end)
                                                       : Eigen::Matrix<double, 6, 1>(velocity);
  const geometry::Rigid3d now_from_last_scan = geometry::Rigid3d::Exp(v_end * (t_now - t_of(scans.size() - 1)));
  const geometry::Rigid3d last_scan_from_first_scan = cam_from_lidar * r.first_from_last.Inverse() * lidar_from_cam;
  g.cam_from_world = now_from_last_scan * last_scan_from_first_scan * first_from_last_frame * cam_last_from_world;
  g.ok = true;
  return g;
}

}  // namespace hdpv::pipeline
