#include "hdpv/pipeline/lidar_map.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <ostream>

#include "hdpv/core/error.h"
#include "hdpv/core/fs.h"
#include "hdpv/core/interrupt.h"
#include "hdpv/core/logging.h"
#include "hdpv/core/progress.h"
#include "hdpv/geometry/equirect_camera.h"

namespace hdpv::pipeline {

void LidarMapOptions::Check() const {
  using core::CheckOption;
  CheckOption(voxel_m >= 0.01 && voxel_m <= 10, "voxel_m", "must be in [0.01, 10]");
  CheckOption(min_range_m >= 0, "min_range_m", "must be >= 0");
  CheckOption(max_range_m > min_range_m, "max_range_m", "must be > min_range_m");
  CheckOption(vehicle_box_min.size() == 3, "vehicle_box_min", "must hold 3 numbers [x, y, z]");
  CheckOption(vehicle_box_max.size() == 3, "vehicle_box_max", "must hold 3 numbers [x, y, z]");
  for (size_t k = 0; k < 3; ++k)
    CheckOption(vehicle_box_min[k] <= vehicle_box_max[k], "vehicle_box_max",
                "each coordinate must be >= the one of vehicle_box_min");
  CheckOption(max_pose_gap_s > 0, "max_pose_gap_s", "must be > 0");
}

namespace {

constexpr int kBits = 21;  // per axis
constexpr std::int64_t kHalf = std::int64_t{1} << (kBits - 1);
constexpr std::uint64_t kMask = (std::uint64_t{1} << kBits) - 1;

}  // namespace

VoxelAccumulator::VoxelAccumulator(double voxel_m) : voxel_m_(voxel_m) {
  HDPV_CHECK(voxel_m > 0, "voxel size must be > 0");
}

void VoxelAccumulator::Add(const Eigen::Vector3d& p, const std::array<std::uint8_t, 3>& rgb) {
  std::uint64_t key = 0;
  for (int k = 2; k >= 0; --k) {
    const std::int64_t i = static_cast<std::int64_t>(std::floor(p[k] / voxel_m_));
    // +-2^20 voxels: +-105 km at 0.1 m around the local origin.
    HDPV_CHECK(i >= -kHalf && i < kHalf, "point " << p.transpose() << " beyond the voxel grid's extent");
    key = (key << kBits) | (static_cast<std::uint64_t>(i + kHalf) & kMask);
  }
  Sums& s = voxels_[key];
  s.p += p;
  for (int c = 0; c < 3; ++c) s.rgb[c] += rgb[c];
  ++s.n;
  ++added_;
}

std::vector<ColouredPoint> VoxelAccumulator::Points() const {
  std::vector<std::pair<std::uint64_t, const Sums*>> sorted;
  sorted.reserve(voxels_.size());
  for (const auto& [key, s] : voxels_) sorted.emplace_back(key, &s);
  std::sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<ColouredPoint> out;
  out.reserve(sorted.size());
  for (const auto& [key, s] : sorted) {
    ColouredPoint q;
    q.p = s->p / s->n;
    for (int c = 0; c < 3; ++c) q.rgb[c] = static_cast<std::uint8_t>((s->rgb[c] + s->n / 2) / s->n);
    out.push_back(q);
  }
  return out;
}

namespace {

// The selected frame whose timestamp equals t (trajectories carry the
// dataset's timestamps), or -1.
int FrameAt(const std::vector<double>& stamps, double t) {
  const auto it = std::lower_bound(stamps.begin(), stamps.end(), t - 1e-6);
  return it != stamps.end() && std::abs(*it - t) <= 1e-6 ? static_cast<int>(it - stamps.begin()) : -1;
}

// The panorama of one frame, read when the scans reach it (scans come in
// time order, so each image is read about once).
class PanoramaCache {
 public:
  explicit PanoramaCache(const io::YutoDataset& dataset) : dataset_(dataset) {}
  const cv::Mat& Get(int frame) {
    if (frame != frame_) {
      frame_ = frame;
      image_ = frame < 0 ? cv::Mat() : cv::imread(dataset_.image_path(static_cast<size_t>(frame)).string());
    }
    return image_;  // empty when unreadable: the scan stays grey
  }

 private:
  const io::YutoDataset& dataset_;
  int frame_ = -1;
  cv::Mat image_;
};

}  // namespace

LidarMap BuildLidarMap(const io::YutoDataset& dataset, const io::Trajectory& world_from_cam,
                       const LidarMapOptions& options, const geometry::Sim3d& out_from_world,
                       const cv::Mat& usable, bool colour) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  LidarMap map;
  LidarMapStats& st = map.stats;
  VoxelAccumulator voxels(options.voxel_m);
  const std::vector<double> stamps = dataset.Timestamps();
  const geometry::Rigid3d cam_from_lidar = dataset.cam_from_lidar();
  const geometry::EquirectCamera camera(dataset.image_width(), dataset.image_height());
  const Eigen::Vector3d box_lo(options.vehicle_box_min.data()), box_hi(options.vehicle_box_max.data());
  PanoramaCache panoramas(dataset);
  const std::array<std::uint8_t, 3> grey{128, 128, 128};
  colour = colour && options.colour;
  size_t seg = 0;  // world_from_cam[seg].t <= t < world_from_cam[seg + 1].t
  for (size_t k = 0; k < dataset.NumScans(); ++k) {
    const double t = dataset.scan_timestamp_ns(k) * 1e-9;
    if (world_from_cam.size() < 2 || t < world_from_cam.front().t || t > world_from_cam.back().t) {
      ++st.scans_outside;
      continue;
    }
    while (seg + 2 < world_from_cam.size() && world_from_cam[seg + 1].t <= t) ++seg;
    const io::StampedPose& a = world_from_cam[seg];
    const io::StampedPose& b = world_from_cam[seg + 1];
    if (b.t - a.t > options.max_pose_gap_s) {
      ++st.scans_outside;
      continue;
    }
    const double w = (t - a.t) / std::max(1e-12, b.t - a.t);
    const geometry::Rigid3d world_from_cam_t = geometry::Interpolate(a.world_from_cam, b.world_from_cam, w);
    const io::StampedPose& nearest = w < 0.5 ? a : b;
    const geometry::Rigid3d pano_from_cam_t = nearest.world_from_cam.Inverse() * world_from_cam_t;
    const cv::Mat& image = colour ? panoramas.Get(FrameAt(stamps, nearest.t)) : cv::Mat();
    const bool has_image = !image.empty() && image.cols == camera.width() && image.rows == camera.height();
    core::ThrowIfInterrupted("while building the LiDAR map");
    const io::LidarScan scan = io::ReadLidarScan(dataset.scan_path(k));
    ++st.scans_used;
    for (const pcl::PointXYZI& q : scan.points->points) {
      const Eigen::Vector3d p_in_cam = cam_from_lidar * Eigen::Vector3d(q.x, q.y, q.z);
      const double range = p_in_cam.norm();
      if (range < options.min_range_m || range > options.max_range_m) {
        ++st.returns_range;
        continue;
      }
      if ((p_in_cam.array() >= box_lo.array()).all() && (p_in_cam.array() <= box_hi.array()).all()) {
        ++st.returns_vehicle;
        continue;
      }
      std::array<std::uint8_t, 3> rgb = grey;
      Eigen::Vector2d uv;
      if (has_image && camera.Project(Eigen::Vector3d(pano_from_cam_t * p_in_cam), &uv)) {
        const int r = camera.Row(uv.y()), c = camera.Col(uv.x());
        if (usable.empty() || usable.size() != image.size() || usable.at<std::uint8_t>(r, c) != 0) {
          const cv::Vec3b bgr = image.at<cv::Vec3b>(r, c);
          rgb = {bgr[2], bgr[1], bgr[0]};
        }
      }
      voxels.Add(out_from_world * (world_from_cam_t * p_in_cam), rgb);
      ++st.returns_used;
    }
  }
  map.points = voxels.Points();
  st.points = map.points.size();
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return map;
}

void WriteCloudPly(const std::filesystem::path& path, const std::vector<ColouredPoint>& points,
                   const std::string& comment, const geometry::Sim3d& out_from_points) {
  core::WriteFileAtomically(path, [&](std::ostream& out) {
    out << "ply\nformat binary_little_endian 1.0\ncomment " << comment << "\nelement vertex " << points.size()
        << "\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\nproperty uchar "
           "green\n"
           "property uchar blue\nend_header\n";
    char record[3 * sizeof(double) + 3];
    for (const ColouredPoint& q : points) {
      // Little-endian hosts only (x86-64, arm64): the bytes are written as they are.
      const Eigen::Vector3d p = out_from_points * q.p;
      std::memcpy(record, p.data(), 3 * sizeof(double));
      std::memcpy(record + 3 * sizeof(double), q.rgb.data(), 3);
      out.write(record, sizeof(record));
    }
  });
}

}  // namespace hdpv::pipeline
