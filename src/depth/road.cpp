#include "hdpv/depth/road.h"

#include <cmath>

namespace hdpv::depth {

void RoadOptions::Check() const {
  core::CheckOption(min_horizontal_m >= 0, "min_horizontal_m", "must be >= 0");
  core::CheckOption(max_horizontal_m > min_horizontal_m, "max_horizontal_m", "must be > min_horizontal_m");
  core::CheckOption(min_below_m >= 0, "min_below_m", "must be >= 0");
  core::CheckOption(max_below_m > min_below_m, "max_below_m", "must be > min_below_m");
  core::CheckOption(bin_m > 0 && bin_m < max_below_m - min_below_m, "bin_m",
                    "must be > 0 and smaller than max_below_m - min_below_m");
  core::CheckOption(min_returns >= 1, "min_returns", "must be >= 1");
}

std::optional<double> RoadBelowCamera(const std::vector<ScanInput>& scans, const RoadOptions& options) {
  const int bins = static_cast<int>(std::ceil((options.max_below_m - options.min_below_m) / options.bin_m));
  std::vector<int> count(static_cast<size_t>(bins), 0);
  std::vector<double> below;
  const double h2_min = options.min_horizontal_m * options.min_horizontal_m;
  const double h2_max = options.max_horizontal_m * options.max_horizontal_m;
  for (const ScanInput& scan : scans) {
    if (!scan.cloud) continue;
    const Eigen::Matrix3d r = scan.cam_from_lidar.rotation.toRotationMatrix();
    const Eigen::Vector3d t = scan.cam_from_lidar.translation;
    for (const pcl::PointXYZI& q : scan.cloud->points) {
      if (!std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.z)) continue;
      const Eigen::Vector3d p = r * Eigen::Vector3d(q.x, q.y, q.z) + t;
      const double h2 = p.x() * p.x() + p.y() * p.y();
      const double d = -p.z();
      if (h2 < h2_min || h2 > h2_max || d < options.min_below_m || d >= options.max_below_m) continue;
      const int b = std::min(bins - 1, static_cast<int>((d - options.min_below_m) / options.bin_m));
      ++count[static_cast<size_t>(b)];
      below.push_back(d);
    }
  }
  // The densest three-bin window (ties: the shallowest, deterministic).
  int best = -1, best_n = 0;
  for (int b = 0; b < bins; ++b) {
    int n = count[static_cast<size_t>(b)];
    if (b > 0) n += count[static_cast<size_t>(b - 1)];
    if (b + 1 < bins) n += count[static_cast<size_t>(b + 1)];
    if (n > best_n) {
      best = b;
      best_n = n;
    }
  }
  if (best < 0 || best_n < options.min_returns) return std::nullopt;
  const double centre = options.min_below_m + (best + 0.5) * options.bin_m;
  double sum = 0;
  int n = 0;
  for (double d : below) {
    if (std::abs(d - centre) > 1.5 * options.bin_m) continue;
    sum += d;
    ++n;
  }
  return n > 0 ? std::optional<double>(sum / n) : std::nullopt;
}

}  // namespace hdpv::depth
