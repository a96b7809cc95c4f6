#include "hdpv/sim/simulator.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "hdpv/core/data_dir.h"
#include "hdpv/core/error.h"
#include "hdpv/core/fs.h"
#include "hdpv/core/logging.h"
#include "hdpv/core/progress.h"
#include "hdpv/io/trajectory.h"
#include "hdpv/io/yuto_calibration.h"
#include "hdpv/io/yuto_dataset.h"
#include "hdpv/sim/random.h"
#include "hdpv/sim/renderer.h"
#include "hdpv/sim/town.h"
#include "hdpv/sim/traffic.h"
#include "hdpv/sim/trajectory.h"
#include "artefacts.h"


namespace hdpv::sim {
namespace fs = std::filesystem;

fs::path DataDir() { return core::DataDir(); }

namespace {

void WriteBytes(const fs::path& path, const void* data, size_t size) {
  std::ofstream f(path, std::ios::binary);
  f.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
  f.close();
  HDPV_INPUT_CHECK(f.good(), path.string() << ": cannot write");
}

void WriteJpeg(const fs::path& path, const cv::Mat& bgr, int quality) {
  std::vector<uchar> buf;
  HDPV_CHECK(cv::imencode(".jpg", bgr, buf, {cv::IMWRITE_JPEG_QUALITY, quality}), "JPEG encoding failed");
  WriteBytes(path, buf.data(), buf.size());
}

void WritePng(const fs::path& path, const cv::Mat& img) {
  std::vector<uchar> buf;
  HDPV_CHECK(cv::imencode(".png", img, buf, {cv::IMWRITE_PNG_COMPRESSION, 3}), "PNG encoding failed");
  WriteBytes(path, buf.data(), buf.size());
}

// Camera response of frame k at time t: slow auto-exposure drift plus faster
// gain changes.
FrameLook Look(const SimOptions& o, std::uint64_t k, double t) {
  FrameLook look;
  look.frame_seed = Hash(o.seed, 0xf4a3e, k);
  look.time_s = t;
  const double e = o.camera.exposure_variation;
  const double p1 = 2 * M_PI * HashUniform(o.seed, 0xe1), p2 = 2 * M_PI * HashUniform(o.seed, 0xe2);
  look.gain = std::exp(std::log1p(e) * (0.7 * std::sin(2 * M_PI * t / 53.0 + p1) + 0.3 * std::sin(2 * M_PI * t / 11.0 + p2)));
  look.frame_index = k;
  const ArtefactOptions& a = o.artefacts;
  if (a.exposure_jump_probability > 0 || a.white_balance_variation > 0) {
    const detail::CameraResponse r = detail::AutoExposureAndWhiteBalance(a, o.seed, k, t);
    look.gain *= std::exp(r.log_exposure);
    look.channel_gain = r.channel_gain;
  }
  return look;
}

// The camera's motion over the shutter, centred on the frame's time t: the
// blur then spreads symmetrically about the ground-truth pose instead of
// trailing it by half the shutter.
void SetShutterMotion(const SimOptions& o, const VehicleTrajectory& traj, const geometry::Rigid3d& imu_from_cam,
                      const geometry::Rigid3d& world_from_cam, double t, FrameLook* look) {
  const double half = 0.5 * o.artefacts.motion_blur_exposure_s;
  if (half <= 0) return;
  look->cam_at_open_from_cam = (traj.WorldFromVehicle(t - half) * imu_from_cam).Inverse() * world_from_cam;
  look->cam_at_close_from_cam = (traj.WorldFromVehicle(t + half) * imu_from_cam).Inverse() * world_from_cam;
}

}  // namespace

std::vector<LidarPoint> KeepSector(std::vector<LidarPoint> points, const geometry::Rigid3d& cam_from_lidar,
                                   const LidarOptions& o) {
  if (o.sector_width_deg >= 360) return points;
  const double half = 0.5 * o.sector_width_deg * M_PI / 180, centre = o.sector_center_deg * M_PI / 180;
  size_t kept = 0;
  for (const LidarPoint& p : points) {
    const Eigen::Vector3d in_cam = cam_from_lidar * Eigen::Vector3d(p.x, p.y, p.z);
    const double az = std::atan2(in_cam.y(), in_cam.x());
    if (std::fabs(std::remainder(az - centre, 2 * M_PI)) <= half) points[kept++] = p;
  }
  points.resize(kept);
  return points;
}

namespace {

struct Paths {
  fs::path calib, textures;
};

Paths ResolveInputs(const SimOptions& o) {
  Paths p;
  p.calib = o.calib_dir.empty() ? DataDir() / "calib" / "param_b" : fs::path(o.calib_dir);
  p.textures = o.town.texture_dir.empty() ? DataDir() / "textures" : fs::path(o.town.texture_dir);
  core::RequireFile(p.calib / "lidar.lcp", "LiDAR calibration (calib_dir)");
  core::RequireFile(p.calib / "camera.ccp", "camera calibration (calib_dir)");
  core::RequireDirectory(p.textures, "simulator textures (town.texture_dir)");
  return p;
}

void WritePanoramaSequence(const SimOptions& o, const Town& town, const VehicleTrajectory& traj,
                           const Renderer& renderer, const io::YutoCalibration& calib, const fs::path& dir,
                           bool show_progress, RunStats* stats) {
  fs::create_directories(dir / "PanoramicImages");
  fs::create_directories(dir / "LidarData");
  if (o.write_depth) fs::create_directories(dir / "depth_gt");
  // Which pixels show moving cars and pedestrians: to measure what of them
  // reaches tracking and the map (hdpv_slam's metrics.json "moving_objects").
  const bool write_moving = o.write_depth && (o.traffic.cars_per_km > 0 || o.traffic.pedestrians_per_km > 0);
  if (write_moving) fs::create_directories(dir / "moving_gt");
  const geometry::Rigid3d imu_from_cam = calib.imu_from_cam();
  const geometry::Rigid3d imu_from_lidar = calib.imu_from_lidar();
  const geometry::Rigid3d cam_from_lidar = imu_from_cam.Inverse() * imu_from_lidar;
  (void)town;

  const int frames = static_cast<int>(std::floor(traj.length() / o.camera.spacing_m + 1e-9)) + 1;
  std::vector<double> frame_t(frames);
  for (int k = 0; k < frames; ++k) frame_t[k] = traj.TimeAtDistance(k * o.camera.spacing_m);
  std::vector<double> scan_t;
  for (double t = o.lidar.start_offset_s; t <= traj.duration(); t += 1.0 / o.lidar.rate_hz) scan_t.push_back(t);

  std::string gt = "ImNum Cam CamImNm Rotate Error GPSTime Index Filename East North Height Omega Phi Kappa img_h img_w\n";
  io::Trajectory tum, lidar_tum;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  core::Progress progress("hdpv_sim frames", static_cast<size_t>(frames), show_progress);
  size_t next_scan = 0;
  auto write_scans_until = [&](double t_end) {
    for (; next_scan < scan_t.size() && scan_t[next_scan] <= t_end; ++next_scan) {
      const double t = scan_t[next_scan];
      const double period = 1.0 / o.lidar.rate_hz;
      // Each azimuth fires at its own time: the vehicle and the traffic move on.
      auto firing_time = [&](double fraction) {
        return o.lidar.motion_distortion ? t + (fraction - 0.5) * period : t;
      };
      auto pose = [&](double fraction) { return traj.WorldFromVehicle(firing_time(fraction)) * imu_from_lidar; };
      const std::vector<LidarPoint> pts =
          KeepSector(renderer.Scan(pose, firing_time, Hash(o.seed, 0x5ca9, next_scan)), cam_from_lidar, o.lidar);
      const double gps = o.gps_start_s + t;
      const auto name = static_cast<long long>(std::llround(gps * 1e9));
      WriteBytes(dir / "LidarData" / (std::to_string(name) + ".bin"), pts.data(), pts.size() * sizeof(LidarPoint));
      geometry::Rigid3d w = traj.WorldFromVehicle(t) * imu_from_lidar;
      w.translation -= origin;
      lidar_tum.push_back({gps, w});
      ++stats->scans;
    }
  };
  char line[512];
  for (int k = 0; k < frames; ++k) {
    const double t = frame_t[k];
    const geometry::Rigid3d world_from_cam = traj.WorldFromVehicle(t) * imu_from_cam;
    if (k == 0) origin = world_from_cam.translation;
    write_scans_until(t);
    char stem[32];
    std::snprintf(stem, sizeof(stem), "pano_%06d", k);
    cv::Mat bgr, depth, moving;
    FrameLook look = Look(o, static_cast<std::uint64_t>(k), t);
    SetShutterMotion(o, traj, imu_from_cam, world_from_cam, t, &look);
    renderer.RenderPanorama(world_from_cam, look, &bgr, o.write_depth ? &depth : nullptr,
                            write_moving ? &moving : nullptr);
    WriteJpeg(dir / "PanoramicImages" / (std::string(stem) + ".jpg"), bgr, o.camera.jpeg_quality);
    if (o.write_depth) io::WriteDepthPng(dir / "depth_gt" / (std::string(stem) + ".png"), depth);
    if (write_moving) WritePng(dir / "moving_gt" / (std::string(stem) + ".png"), moving);
    const double gps = o.gps_start_s + t;
    const Eigen::Vector3d enh = world_from_cam.translation + Eigen::Vector3d(o.utm_east_m, o.utm_north_m, o.utm_height_m);
    const Eigen::Vector3d opk =
        io::RotationToOpk(world_from_cam.rotation.toRotationMatrix(), io::OpkConvention::kRxRyRz);
    std::snprintf(line, sizeof(line), "%d 0 %d 0 0.000 %.6f %d %s.tif %.6f %.6f %.6f %.9f %.9f %.9f %d %d\n", k, k,
                  gps, k, stem, enh.x(), enh.y(), enh.z(), opk.x(), opk.y(), opk.z(), o.camera.height,
                  o.camera.width);
    gt += line;
    geometry::Rigid3d local = world_from_cam;
    local.translation -= origin;
    tum.push_back({gps, local});
    ++stats->panoramas;
    progress.Update(static_cast<size_t>(k + 1), std::to_string(stats->scans) + " scans");
  }
  write_scans_until(traj.duration());
  progress.Finish(std::to_string(stats->scans) + " scans");
  core::WriteFileAtomically(dir / "GroundTruth_LBP_HQ_WGS_84_UTM___zone_17N_s.txt",
                            [&](std::ostream& os) { os << gt; });
  io::WriteTumTrajectory(dir / "groundtruth_tum.txt", tum);
  io::WriteTumTrajectory(dir / "groundtruth_lidar_tum.txt", lidar_tum);
}

void WritePerspectiveSet(const SimOptions& o, const VehicleTrajectory& traj, const Renderer& renderer,
                         const io::YutoCalibration& calib, const fs::path& dir, bool show_progress,
                         RunStats* stats) {
  const PerspectiveOptions& po = o.perspective;
  const fs::path root = dir / "perspective";
  fs::create_directories(root / "rgb");
  fs::create_directories(root / "depth");
  const double fx = 0.5 * po.width / std::tan(0.5 * po.hfov_deg * M_PI / 180);
  const double fy = fx, cx = 0.5 * po.width - 0.5, cy = 0.5 * po.height - 0.5;
  core::WriteFileAtomically(root / "intrinsics.txt", [&](std::ostream& os) {
    os << "# fx fy cx cy width height (pixels; OpenCV convention, pixel centres at integers)\n";
    char buf[256];
    std::snprintf(buf, sizeof(buf), "%.9f %.9f %.9f %.9f %d %d\n", fx, fy, cx, cy, po.width, po.height);
    os << buf;
  });
  const int positions = static_cast<int>(std::floor(traj.length() / po.spacing_m)) + 1;
  const geometry::Rigid3d imu_from_cam = calib.imu_from_cam();
  io::Trajectory poses;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  core::Progress progress("hdpv_sim views", static_cast<size_t>(positions * po.views_per_position), show_progress);
  int view = 0;
  for (int k = 0; k < positions; ++k) {
    const double t = traj.TimeAtDistance(k * po.spacing_m);
    const Eigen::Vector3d c = (traj.WorldFromVehicle(t) * imu_from_cam).translation;
    if (k == 0) origin = c;
    for (int v = 0; v < po.views_per_position; ++v, ++view) {
      const double yaw = 2 * M_PI * HashUniform(o.seed, 0x7a3, view);
      const double pitch = po.max_pitch_deg * M_PI / 180 * (2 * HashUniform(o.seed, 0x717, view) - 1);
      const Eigen::Vector3d z(std::cos(yaw) * std::cos(pitch), std::sin(yaw) * std::cos(pitch), std::sin(pitch));
      const Eigen::Vector3d x = Eigen::Vector3d(std::sin(yaw), -std::cos(yaw), 0).normalized();
      const Eigen::Vector3d y = z.cross(x);
      Eigen::Matrix3d r;
      r << x, y, z;
      const geometry::Rigid3d world_from_cam(Eigen::Quaterniond(r), c);
      cv::Mat bgr, depth, moving;
      renderer.RenderPinhole(world_from_cam, fx, fy, cx, cy, po.width, po.height,
                             Look(o, static_cast<std::uint64_t>(view), t), &bgr, &depth);
      char stem[32];
      std::snprintf(stem, sizeof(stem), "%06d", view);
      WritePng(root / "rgb" / (std::string(stem) + ".png"), bgr);
      io::WriteDepthPng(root / "depth" / (std::string(stem) + ".png"), depth);
      geometry::Rigid3d local = world_from_cam;
      local.translation -= origin;
      poses.push_back({o.gps_start_s + t, local});
      ++stats->panoramas;
      progress.Update(static_cast<size_t>(view + 1));
    }
  }
  progress.Finish();
  io::WriteTumTrajectory(root / "poses_tum.txt", poses);
}

}  // namespace

RunStats RunSimulation(const SimOptions& options_in, const fs::path& out, bool overwrite, bool show_progress) {
  core::Stopwatch watch;
  SimOptions o = options_in;
  o.Check();
  const Paths inputs = ResolveInputs(o);
  o.town.texture_dir = inputs.textures.string();
  o.calib_dir = inputs.calib.string();
  HDPV_INPUT_CHECK(!out.empty(), "--out must name the output folder");
  if (fs::exists(out) && !overwrite)
    throw InputError(out.string() + ": output folder exists; pass --overwrite to replace it");
  fs::path target = fs::absolute(out).lexically_normal();
  if (target.filename().empty()) target = target.parent_path();
  const fs::path tmp = target.parent_path() / (target.filename().string() + ".tmp-" + std::to_string(::getpid()));
  fs::remove_all(tmp);
  fs::create_directories(tmp / "Calibration");
  fs::copy_file(inputs.calib / "lidar.lcp", tmp / "Calibration" / "lidar.lcp");
  fs::copy_file(inputs.calib / "camera.ccp", tmp / "Calibration" / "camera.ccp");
  // The sensor geometry comes from the copied files, through the loader's own
  // reference chain, so the data read back projects exactly.
  const io::YutoCalibration calib =
      io::LoadYutoCalibration(tmp / "Calibration" / "lidar.lcp", tmp / "Calibration" / "camera.ccp");

  RunStats stats;
  try {
    const Town town = BuildTown(o);
    const VehicleTrajectory traj(town.route_centre, town.route_node_arclength, o.route, o.seed);
    stats.route_length_m = traj.length();
    stats.duration_s = traj.duration();
    HDPV_LOG_INFO("hdpv_sim: {} triangles, {} objects, route {:.0f} m, {:.1f} s", town.mesh.triangles.size(),
                  town.objects.size(), traj.length(), traj.duration());
    Renderer renderer(town, o, &traj);
    if (const Traffic* traffic = renderer.traffic())
      core::WriteFileAtomically(tmp / "traffic.csv", [&](std::ostream& os) { traffic->WriteCsv(os); });
    renderer.SetRig(calib.imu_from_cam(), calib.imu_from_lidar());
    if (o.mode == "perspective") {
      WritePerspectiveSet(o, traj, renderer, calib, tmp, show_progress, &stats);
    } else {
      WritePanoramaSequence(o, town, traj, renderer, calib, tmp, show_progress, &stats);
    }
    // Input folders as given (not resolved), so the bytes do not depend on the checkout.
    SimOptions written = o;
    written.town.texture_dir = options_in.town.texture_dir;
    written.calib_dir = options_in.calib_dir;
    core::WriteFileAtomically(tmp / "sim_config.yaml", [&](std::ostream& os) { os << core::WriteOptions(written); });
  } catch (...) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
    throw;
  }
  if (fs::exists(target)) fs::remove_all(target);
  fs::rename(tmp, target);
  stats.seconds = watch.ElapsedMs() / 1000.0;
  return stats;
}

}  // namespace hdpv::sim
