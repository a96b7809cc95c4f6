// Simulator tests on tiny sequences (256 x 128, tens of metres).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <unistd.h>

#include "sim_test_util.h"
#include "hdpv/core/error.h"
#include "hdpv/geometry/equirect_camera.h"
#include "hdpv/io/trajectory.h"
#include "hdpv/io/yuto_dataset.h"
#include "hdpv/sim/options.h"
#include "hdpv/sim/simulator.h"
#include "hdpv/sim/town.h"
#include "hdpv/sim/trajectory.h"

namespace fs = std::filesystem;
using hdpv::sim_test::ListFiles;
using hdpv::sim_test::ReadAll;
using namespace hdpv;

namespace {

fs::path TempDir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("hdpv_sim_test_" + std::to_string(::getpid())) / name;
  fs::remove_all(p);
  fs::create_directories(p.parent_path());
  return p;
}

sim::SimOptions Tiny(double length = 12, std::uint64_t seed = 3) {
  sim::SimOptions o = sim::PresetOptions("sample");
  o.seed = seed;
  o.camera.width = 256;
  o.camera.height = 128;
  o.route.length_m = length;
  o.lidar.azimuth_steps = 600;
  o.Check();
  return o;
}

// One sequence shared by the read-back tests.
const fs::path& SharedSequence() {
  static const fs::path dir = [] {
    const fs::path d = TempDir("shared");
    sim::SimOptions o = Tiny(20, 5);
    o.lidar.azimuth_steps = 1800;
    o.camera.width = 512;  // depth pixels small enough for the LiDAR comparison
    o.camera.height = 256;
    // The clean rig: these tests check geometry against the whole view and
    // ring (the ego vehicle and the LiDAR sector: rig_test.cpp).
    o.ego.enabled = false;
    o.lidar.sector_width_deg = 360;
    sim::RunSimulation(o, d, false, false);
    return d;
  }();
  return dir;
}

// Removes this process's temporary sequences at exit.
class CleanupEnvironment : public ::testing::Environment {
 public:
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(fs::temp_directory_path() / ("hdpv_sim_test_" + std::to_string(::getpid())), ec);
  }
};
const auto* const kCleanup = ::testing::AddGlobalTestEnvironment(new CleanupEnvironment);

}  // namespace

TEST(SimOptions, PresetsAreValidAndUnknownOnesListTheValidNames) {
  for (const auto& name : sim::PresetNames()) EXPECT_NO_THROW(sim::PresetOptions(name).Check()) << name;
  try {
    sim::PresetOptions("seqZ");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("sample"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("seqD"), std::string::npos);
  }
  sim::SimOptions o = sim::PresetOptions("sample");
  EXPECT_THROW(sim::ApplyOverrides({"camera.nope=3"}, &o), ConfigError);
  EXPECT_THROW(sim::ApplyOverrides({"camera.width=300"}, &o), ConfigError);  // height != width / 2
  sim::ApplyOverrides({"camera.width=300", "camera.height=150"}, &o);
  EXPECT_EQ(o.camera.width, 300);
}

TEST(SimTown, EveryPresetRouteIsLongEnough) {
  for (const auto& name : sim::PresetNames()) {
    sim::SimOptions o = sim::PresetOptions(name);
    o.town.dress_radius_m = 20;  // the route is what is tested here, not the dressing
    const sim::Town t = sim::BuildTown(o);
    double len = 0;
    for (size_t i = 1; i < t.route_centre.size(); ++i) len += (t.route_centre[i] - t.route_centre[i - 1]).norm();
    EXPECT_NEAR(len, o.route.length_m, 1.0 + 1e-3 * o.route.length_m) << name;  // corners cut by resampling
    EXPECT_GT(t.mesh.triangles.size(), 100u) << name;
  }
}

// Corners are drivable: with the lane offset applied before rounding, no
// turn is tighter than a ~3.5 m radius (a car's is ~5 m; the Gaussian
// rounding peaks a little above the mean), left or right. Known gap: the
// random_loops routes (seqC, seqD) still have rare ~1 m cusps where a jittered
// node doubles back; tracking survives them with its yaw recovery.
// Every preset's driving line: a car's turning radius everywhere, on the road
// (near the lane it follows), and no U-turns (heading reversed within a few
// metres), which a block-grid route never needs.
TEST(SimTrajectory, CornersHaveACarsTurningRadiusInEveryPreset) {
  for (const std::string name : {"sample", "seqA", "seqB", "seqC", "seqD"}) {
    sim::SimOptions o = sim::PresetOptions(name);
    o.route.length_m = std::min(o.route.length_m, 2500.0);
    const sim::Town town = sim::BuildTown(o);
    const sim::VehicleTrajectory traj(town.route_centre, town.route_node_arclength, o.route, o.seed);
    double max_curvature = 0, max_s = 0;
    for (double s = 1.0; s + 1.0 < traj.length(); s += 0.5) {
      const Eigen::Vector2d a = traj.PositionAtDistance(s - 1.0), b = traj.PositionAtDistance(s),
                            c = traj.PositionAtDistance(s + 1.0);
      // Curvature of the circle through three points: 4 * area / (|ab| |bc| |ca|).
      const double cross = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
      const double k = 2 * std::abs(cross) / ((b - a).norm() * (c - b).norm() * (c - a).norm());
      if (k > max_curvature) max_s = s;
      max_curvature = std::max(max_curvature, k);
    }
    EXPECT_LT(max_curvature, 1 / 5.0) << name << ": tightest radius " << 1 / max_curvature << " m at " << max_s
                                      << " m of " << traj.length();
    // On the road: every driven point at least 0.5 m inside the curb, i.e.
    // within road_half_width - 0.5 of a centre line of the route (a corner's
    // road area is the union of its streets' strips).
    double worst = 0, worst_s = 0;
    for (double s = 0; s < traj.length(); s += 1.0) {
      const Eigen::Vector2d p = traj.PositionAtDistance(s);
      double best = 1e9;
      for (const auto& q : town.route_centre) best = std::min(best, (q - p).squaredNorm());
      if (std::sqrt(best) > worst) worst_s = s;
      worst = std::max(worst, std::sqrt(best));
    }
    EXPECT_LT(worst, o.town.road_half_width_m - 0.5) << name << " at " << worst_s << " m";
    // No U-turn: over any 15 m the heading turns by less than 150 degrees.
    for (double s = 0; s + 15.5 < traj.length(); s += 1.0) {
      const Eigen::Vector2d d0 = traj.PositionAtDistance(s + 0.5) - traj.PositionAtDistance(s);
      const Eigen::Vector2d d1 = traj.PositionAtDistance(s + 15.5) - traj.PositionAtDistance(s + 15.0);
      const double cosang = d0.normalized().dot(d1.normalized());
      ASSERT_GT(cosang, std::cos(150.0 * M_PI / 180)) << name << ": U-turn at " << s << " m";
    }
  }
}

TEST(SimTrajectory, SampleLoopRevisitsTheSameRoad) {
  const sim::SimOptions o = sim::PresetOptions("sample");
  const sim::Town town = sim::BuildTown(o);
  const sim::VehicleTrajectory traj(town.route_centre, town.route_node_arclength, o.route, o.seed);
  // Rounding the corners cuts ~0.8 m per right-angle turn off the centre line.
  EXPECT_NEAR(traj.length(), o.route.length_m, 0.02 * o.route.length_m);
  // Some pose more than 20 s after an early pose is within 1.5 m of it, and
  // heading the same way (same road segment driven again).
  int revisits = 0;
  for (double t0 = 2; t0 < 12; t0 += 1) {
    const geometry::Rigid3d a = traj.WorldFromVehicle(t0);
    double best = 1e9;
    geometry::Rigid3d best_pose;
    for (double t1 = t0 + 20; t1 < traj.duration(); t1 += 0.05) {
      const geometry::Rigid3d b = traj.WorldFromVehicle(t1);
      const double d = (a.translation - b.translation).norm();
      if (d < best) best = d, best_pose = b;
    }
    if (best < 1.5 && geometry::RotationDistanceDeg(a, best_pose) < 15) ++revisits;
  }
  EXPECT_GE(revisits, 8);
  // Speeds within the limits; stops happen only at zero speed.
  double vmax = 0;
  for (double t = 0; t < traj.duration(); t += 0.1) vmax = std::max(vmax, traj.SpeedAt(t));
  EXPECT_LE(vmax, o.route.max_speed_mps + 1e-9);
  EXPECT_GT(vmax, o.route.min_speed_mps);
}

TEST(SimOutput, SameSeedSameBytesOtherSeedDiffers) {
  const sim::SimOptions o = Tiny(8, 11);
  const fs::path a = TempDir("det_a"), b = TempDir("det_b"), c = TempDir("det_c");
  sim::RunSimulation(o, a, false, false);
  sim::RunSimulation(o, b, false, false);
  sim::SimOptions o2 = o;
  o2.seed = 12;
  sim::RunSimulation(o2, c, false, false);
  const auto files = ListFiles(a);
  ASSERT_EQ(files, ListFiles(b));
  ASSERT_GT(files.size(), 20u);
  for (const auto& f : files) EXPECT_EQ(ReadAll(a / f), ReadAll(b / f)) << f;
  const fs::path img = fs::path("PanoramicImages") / "pano_000003.jpg";
  ASSERT_TRUE(fs::exists(c / img));
  EXPECT_NE(ReadAll(a / img), ReadAll(c / img));
  EXPECT_NE(ReadAll(a / "GroundTruth_LBP_HQ_WGS_84_UTM___zone_17N_s.txt"),
            ReadAll(c / "GroundTruth_LBP_HQ_WGS_84_UTM___zone_17N_s.txt"));
}

TEST(SimOutput, ExistingFolderRefusedUnlessOverwrite) {
  const fs::path d = TempDir("exists");
  fs::create_directories(d);
  std::ofstream(d / "keep.txt") << "x";
  EXPECT_THROW(sim::RunSimulation(Tiny(3), d, false, false), InputError);
  EXPECT_TRUE(fs::exists(d / "keep.txt"));
  sim::RunSimulation(Tiny(3), d, true, false);
  EXPECT_FALSE(fs::exists(d / "keep.txt"));
  EXPECT_TRUE(fs::exists(d / "groundtruth_tum.txt"));
  // No temporary folder left behind.
  for (const auto& e : fs::directory_iterator(d.parent_path()))
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
}

TEST(SimOutput, LoaderReadsItBack) {
  const fs::path& dir = SharedSequence();
  io::DatasetOptions dopt;
  dopt.path = dir.string();
  const io::YutoDataset ds = io::YutoDataset::Open(dopt);
  ASSERT_EQ(ds.size(), 26u);  // 20 m / 0.8 m + 1
  EXPECT_EQ(ds.image_width(), 512);
  EXPECT_EQ(ds.image_height(), 256);
  std::string err;
  const auto f = ds.Load(7, &err);
  ASSERT_TRUE(f) << err;
  EXPECT_EQ(f->image.cols, 512);
  ASSERT_FALSE(f->depth_gt.empty());
  ASSERT_FALSE(f->scans.empty());
  EXPECT_GT(f->scans[0].points->size(), 10000u);
  // The loader's poses are the TUM file's.
  const io::Trajectory tum = io::ReadTumTrajectory(dir / "groundtruth_tum.txt");
  const auto gt = ds.GroundTruthPoses();
  ASSERT_EQ(tum.size(), gt.size());
  for (size_t i = 0; i < gt.size(); ++i) {
    EXPECT_LT(geometry::TranslationDistance(tum[i].world_from_cam, gt[i]), 1e-5);
    EXPECT_LT(geometry::RotationDistanceDeg(tum[i].world_from_cam, gt[i]), 1e-5);
  }
  // Upright panorama: sky (depth 0) in the top rows, ground close below.
  int sky_top = 0, ground_bottom = 0;
  for (int c = 0; c < 512; ++c) {
    sky_top += f->depth_gt.at<float>(3, c) == 0;
    const float d = f->depth_gt.at<float>(252, c);
    ground_bottom += d > 0 && d < 4;
  }
  EXPECT_GT(sky_top, 400);
  EXPECT_GT(ground_bottom, 500);
}

TEST(SimOutput, LidarAgreesWithDepthGroundTruth) {
  const fs::path& dir = SharedSequence();
  io::DatasetOptions dopt;
  dopt.path = dir.string();
  const io::YutoDataset ds = io::YutoDataset::Open(dopt);
  const auto poses = ds.GroundTruthPoses();
  const auto times = ds.Timestamps();
  const geometry::Rigid3d cam_from_lidar = ds.cam_from_lidar();
  const geometry::EquirectCamera cam(ds.image_width(), ds.image_height());
  for (size_t i : {5u, 12u, 20u}) {
    std::string err;
    const auto f = ds.Load(i, &err);
    ASSERT_TRUE(f) << err;
    const io::LidarScan& scan = f->scans[0];
    // The scan was taken at its own time: move its points with the camera
    // pose interpolated to that time.
    const double ts = scan.timestamp_ns * 1e-9;
    size_t k = 0;
    while (k + 2 < times.size() && times[k + 1] < ts) ++k;
    const double a = std::clamp((ts - times[k]) / (times[k + 1] - times[k]), 0.0, 1.0);
    const geometry::Rigid3d world_from_cam_scan = geometry::Interpolate(poses[k], poses[k + 1], a);
    const geometry::Rigid3d frame_from_lidar = poses[i].Inverse() * world_from_cam_scan * cam_from_lidar;
    std::vector<double> err_m;
    for (const auto& p : scan.points->points) {
      const Eigen::Vector3d q = frame_from_lidar * Eigen::Vector3d(p.x, p.y, p.z);
      Eigen::Vector2d uv;
      if (!cam.Project(q, &uv)) continue;
      const float d = f->depth_gt.at<float>(cam.Row(uv.y()), cam.Col(uv.x()));
      if (d <= 0) continue;
      err_m.push_back(std::abs(q.norm() - d));
    }
    ASSERT_GT(err_m.size(), 5000u);
    std::nth_element(err_m.begin(), err_m.begin() + err_m.size() / 2, err_m.end());
    EXPECT_LT(err_m[err_m.size() / 2], 0.05) << "frame " << i;
    std::cout << "frame " << i << ": " << err_m.size() << " LiDAR points, median |range - depth_gt| "
              << err_m[err_m.size() / 2] << " m\n";
  }
}

TEST(SimOutput, CameraFollowsTheRoad) {
  const fs::path& dir = SharedSequence();
  sim::SimOptions o = Tiny(20, 5);
  const sim::Town town = sim::BuildTown(o);
  io::DatasetOptions dopt;
  dopt.path = dir.string();
  const io::YutoDataset ds = io::YutoDataset::Open(dopt);
  const Eigen::Vector3d origin = ds.origin_enh() - Eigen::Vector3d(o.utm_east_m, o.utm_north_m, o.utm_height_m);
  for (const auto& pose : ds.GroundTruthPoses()) {
    const Eigen::Vector3d p = pose.translation + origin;
    const sim::StreetQuery q = town.index.Query(p.head<2>());
    EXPECT_LT(q.distance, o.town.road_half_width_m - 1.0);
    EXPECT_NEAR(p.z(), 2.6, 0.3);
    // Upright: the camera's z axis points up.
    EXPECT_GT((pose.rotation * Eigen::Vector3d::UnitZ()).z(), 0.99);
  }
}

TEST(SimCli, BadArgumentsExitWith2) {
  const std::string bin = std::string(HDPV_BIN_DIR) + "/hdpv_sim";
  if (!fs::exists(bin)) GTEST_SKIP() << bin << " not built";
  const fs::path out = TempDir("cli");
  const fs::path log = out.string() + ".log";
  auto run = [&](const std::string& args) {
    const int rc = std::system((bin + " " + args + " > " + log.string() + " 2>&1").c_str());
    return WEXITSTATUS(rc);
  };
  EXPECT_EQ(run("--preset nope --out " + out.string()), 2);
  EXPECT_NE(ReadAll(log).find("seqA"), std::string::npos);
  EXPECT_EQ(run("--preset sample --out " + out.string() + " --set camera.bogus=1"), 2);
  EXPECT_NE(ReadAll(log).find("bogus"), std::string::npos);
  EXPECT_EQ(run("--preset sample --bogus"), 2);
  fs::create_directories(out);
  EXPECT_EQ(run("--preset sample --quiet --length 10 --width 64 --out " + out.string()), 2);
  EXPECT_NE(ReadAll(log).find("--overwrite"), std::string::npos);
  EXPECT_EQ(run("--preset sample --quiet --length 10 --width 64 --overwrite --out " + out.string()), 0);
  EXPECT_TRUE(fs::exists(out / "GroundTruth_LBP_HQ_WGS_84_UTM___zone_17N_s.txt"));
}
