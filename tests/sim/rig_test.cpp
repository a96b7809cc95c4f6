// The real rig's traits in the simulator: the ego vehicle in the panorama
// and the LiDAR's one-sided overlap (options ego.*, lidar.sector_*,
// lidar.beam_stride).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <set>

#include "../../src/sim/ego.h"
#include "hdpv/geometry/equirect_camera.h"
#include "hdpv/io/yuto_dataset.h"
#include "hdpv/sim/options.h"
#include "hdpv/sim/simulator.h"

namespace hdpv {
namespace {
namespace fs = std::filesystem;

TEST(EgoShapes, BoxHitDistanceAndNormalAreExact) {
  sim::detail::EgoShape box;
  box.lo = Eigen::Vector3d(-1, -1, 1);
  box.hi = Eigen::Vector3d(1, 1, 2);
  double t;
  Eigen::Vector3d n;
  // Straight down (z down) from 0.5 above the top face.
  ASSERT_TRUE(sim::detail::IntersectEgoShape(box, Eigen::Vector3d(0.2, 0.1, 0.5), Eigen::Vector3d(0, 0, 1), &t, &n));
  EXPECT_DOUBLE_EQ(t, 0.5);
  EXPECT_EQ(n, Eigen::Vector3d(0, 0, -1));
  // Slanted into the side face x = 1.
  const Eigen::Vector3d d = Eigen::Vector3d(-1, 0, 0.5).normalized();
  ASSERT_TRUE(sim::detail::IntersectEgoShape(box, Eigen::Vector3d(2, 0, 0.5), d, &t, &n));
  EXPECT_NEAR(t, std::sqrt(1.25), 1e-12);
  EXPECT_EQ(n, Eigen::Vector3d(1, 0, 0));
  EXPECT_FALSE(sim::detail::IntersectEgoShape(box, Eigen::Vector3d(0, 0, 0.5), Eigen::Vector3d(0, 0, -1), &t, &n));
}

TEST(EgoShapes, CylinderSideAndCapHits) {
  sim::detail::EgoShape c;
  c.cylinder = true;
  c.c = Eigen::Vector3d(0, 0, 0);
  c.a = Eigen::Vector3d(0, 0, 1);
  c.radius = 0.5;
  c.half_length = 1;
  double t;
  Eigen::Vector3d n;
  ASSERT_TRUE(sim::detail::IntersectEgoShape(c, Eigen::Vector3d(3, 0, 0.2), Eigen::Vector3d(-1, 0, 0), &t, &n));
  EXPECT_NEAR(t, 2.5, 1e-12);
  EXPECT_NEAR((n - Eigen::Vector3d(1, 0, 0)).norm(), 0, 1e-12);
  ASSERT_TRUE(sim::detail::IntersectEgoShape(c, Eigen::Vector3d(0.1, 0, -3), Eigen::Vector3d(0, 0, 1), &t, &n));
  EXPECT_NEAR(t, 2.0, 1e-12);
  EXPECT_NEAR((n - Eigen::Vector3d(0, 0, -1)).norm(), 0, 1e-12);
  EXPECT_FALSE(sim::detail::IntersectEgoShape(c, Eigen::Vector3d(3, 0, 1.5), Eigen::Vector3d(-1, 0, 0), &t, &n));
}

TEST(KeepSector, KeepsExactlyTheReturnsInsideTheCameraSector) {
  sim::LidarOptions o;
  o.sector_center_deg = 90;
  o.sector_width_deg = 100;
  // LiDAR frame = camera frame rotated by 30 deg about z.
  const geometry::Rigid3d cam_from_lidar(
      Eigen::Quaterniond(Eigen::AngleAxisd(30 * M_PI / 180, Eigen::Vector3d::UnitZ())), Eigen::Vector3d(0.1, 0, 0));
  std::vector<sim::LidarPoint> pts;
  for (int a = -180; a < 180; a += 5) {
    const double r = a * M_PI / 180;
    pts.push_back({float(10 * std::cos(r)), float(10 * std::sin(r)), 1.0f, float(a + 180)});
  }
  const auto kept = sim::KeepSector(pts, cam_from_lidar, o);
  size_t expected = 0;
  for (const auto& p : pts) {
    const Eigen::Vector3d q = cam_from_lidar * Eigen::Vector3d(p.x, p.y, p.z);
    expected += std::fabs(std::remainder(std::atan2(q.y(), q.x()) - M_PI / 2, 2 * M_PI)) <= 50 * M_PI / 180;
  }
  EXPECT_EQ(kept.size(), expected);
  EXPECT_GT(expected, 15u);
  EXPECT_LT(expected, 25u);
  for (const auto& p : kept) {
    const Eigen::Vector3d q = cam_from_lidar * Eigen::Vector3d(p.x, p.y, p.z);
    EXPECT_LE(std::fabs(std::remainder(std::atan2(q.y(), q.x()) - M_PI / 2, 2 * M_PI)), 50 * M_PI / 180 + 1e-9);
  }
  o.sector_width_deg = 360;
  EXPECT_EQ(sim::KeepSector(pts, cam_from_lidar, o).size(), pts.size());
}

// A short sequence with the real rig (the sample preset has it).
// Removed when the test program exits, so that runs leave no folders behind.
struct TempDir {
  fs::path path;
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

const fs::path& RigSequence() {
  static const TempDir dir{[] {
    const fs::path d = fs::temp_directory_path() / ("hdpv_rig_test_" + std::to_string(::getpid()));
    sim::SimOptions o = sim::PresetOptions("sample");
    o.seed = 4;
    o.camera.width = 256;
    o.camera.height = 128;
    o.route.length_m = 10;
    o.lidar.azimuth_steps = 600;
    o.lidar.beam_stride = 2;
    sim::RunSimulation(o, d, true, false);
    return d;
  }()};
  return dir.path;
}

TEST(RealRig, EgoVehicleIsStaticBlackBelowTheBandAndHasNoDepth) {
  io::DatasetOptions dopt;
  dopt.path = RigSequence().string();
  const io::YutoDataset ds = io::YutoDataset::Open(dopt);
  ASSERT_GE(ds.size(), 10u);
  std::string err;
  const auto a = ds.Load(1, &err), b = ds.Load(9, &err);
  ASSERT_TRUE(a && b) << err;
  const int h = a->image.rows, w = a->image.cols;
  const int band = static_cast<int>(std::ceil(0.8 * h - 0.5));
  for (int y = band; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      EXPECT_EQ(a->depth_gt.at<float>(y, x), 0.0f);
      // Black, but for the optics' blur and JPEG ringing at its edge.
      if (y < band + 3) continue;
      const cv::Vec3b p = a->image.at<cv::Vec3b>(y, x);
      EXPECT_LE(std::max({p[0], p[1], p[2]}), 12) << y << "," << x;
    }
  }
  // Just above the band, below the horizon: the body (no depth) in every
  // column straight ahead and behind, the same pixels in both frames.
  int body = 0, same = 0;
  for (int y = h / 2 + 8; y < band; ++y) {
    for (int x = 0; x < w; ++x) {
      const bool ea = a->depth_gt.at<float>(y, x) == 0, eb = b->depth_gt.at<float>(y, x) == 0;
      body += ea;
      same += ea == eb;
    }
  }
  EXPECT_GT(body, 0.3 * w * (band - h / 2 - 8));
  EXPECT_EQ(same, w * (band - h / 2 - 8));
}

TEST(RealRig, LidarReturnsLieInTheSectorAndHalfTheBeamsRemain) {
  io::DatasetOptions dopt;
  dopt.path = RigSequence().string();
  const io::YutoDataset ds = io::YutoDataset::Open(dopt);
  const sim::SimOptions o = sim::PresetOptions("sample");
  std::string err;
  const auto f = ds.Load(3, &err);
  ASSERT_TRUE(f) << err;
  const geometry::Rigid3d cam_from_lidar = ds.cam_from_lidar();
  std::set<int> elevations;
  size_t n = 0;
  for (const auto& scan : f->scans) {
    for (const auto& p : scan.points->points) {
      const Eigen::Vector3d q = cam_from_lidar * Eigen::Vector3d(p.x, p.y, p.z);
      const double off = std::remainder(std::atan2(q.y(), q.x()) - o.lidar.sector_center_deg * M_PI / 180, 2 * M_PI);
      EXPECT_LE(std::fabs(off), 0.5 * o.lidar.sector_width_deg * M_PI / 180 + 1e-6);
      elevations.insert(static_cast<int>(std::lround(
          std::atan2(p.z, std::hypot(p.x, p.y)) * 180 / M_PI * 3 / 4)));  // beams 4/3 deg apart
      ++n;
    }
  }
  EXPECT_GT(n, 1000u);
  EXPECT_LE(elevations.size(), 17u);  // 16 beams (noise may split one bin)
  EXPECT_GE(elevations.size(), 10u);
}

}  // namespace
}  // namespace hdpv
