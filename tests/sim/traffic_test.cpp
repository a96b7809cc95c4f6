// Moving cars and pedestrians: the ray-box test, the agents' motion along
// their lines, the clearances they keep, and their agreement across the
// camera, depth_gt and the LiDAR.
#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <opencv2/core.hpp>
#include <string>

#include "sim_test_util.h"
#include "hdpv/geometry/equirect_camera.h"
#include "hdpv/io/yuto_calibration.h"
#include "hdpv/sim/options.h"
#include "hdpv/sim/renderer.h"
#include "hdpv/sim/simulator.h"
#include "hdpv/sim/town.h"
#include "hdpv/sim/traffic.h"
#include "hdpv/sim/trajectory.h"

namespace hdpv::sim {
namespace {

namespace fs = std::filesystem;
using sim_test::ListFiles;
using sim_test::ReadAll;
using Eigen::Vector2d;
using Eigen::Vector3d;
using Eigen::Vector3f;

const std::string kSource = HDPV_SOURCE_DIR;

SimOptions WithTraffic(const std::string& preset, double length, double cars, double pedestrians) {
  SimOptions o = PresetOptions(preset);
  o.route.length_m = length;
  o.traffic.cars_per_km = cars;
  o.traffic.pedestrians_per_km = pedestrians;
  o.town.texture_dir = kSource + "/data/textures";
  o.calib_dir = kSource + "/data/calib/param_b";
  o.Check();
  return o;
}

// A town, the drive through it and its traffic.
struct Drive {
  explicit Drive(const SimOptions& opts)
      : o(opts), town(BuildTown(o)), ego(town.route_centre, town.route_node_arclength, o.route, o.seed),
        traffic(town, o, ego) {}
  SimOptions o;
  Town town;
  VehicleTrajectory ego;
  Traffic traffic;
};

fs::path TempDir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("hdpv_traffic_test_" + std::to_string(::getpid())) / name;
  fs::remove_all(p);
  fs::create_directories(p.parent_path());
  return p;
}

class CleanupEnvironment : public ::testing::Environment {
 public:
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(fs::temp_directory_path() / ("hdpv_traffic_test_" + std::to_string(::getpid())), ec);
  }
};
const auto* const kCleanup = ::testing::AddGlobalTestEnvironment(new CleanupEnvironment);

TEST(SimTraffic, RayMeetsAnAxisAlignedBox) {
  OrientedBox b;
  b.centre = Vector3f(0, 0, 0);
  b.half = Vector3f(1, 2, 3);
  float t;
  Vector3f n;
  ASSERT_TRUE(IntersectBox(b, Vector3f(-5, 0.5f, 0.5f), Vector3f(1, 0, 0), 100, &t, &n));
  EXPECT_FLOAT_EQ(t, 4.0f);
  EXPECT_TRUE(n.isApprox(Vector3f(-1, 0, 0)));
  ASSERT_TRUE(IntersectBox(b, Vector3f(0.2f, -0.3f, 10), Vector3f(0, 0, -1), 100, &t, &n));
  EXPECT_FLOAT_EQ(t, 7.0f);
  EXPECT_TRUE(n.isApprox(Vector3f(0, 0, 1)));
  // A slanted ray through the y = -2 face: enters at t = 2.5 (x = -0.5).
  const Vector3f d = Vector3f(0.6f, 0.8f, 0).normalized();
  ASSERT_TRUE(IntersectBox(b, Vector3f(-2, -4, 0), d, 100, &t, &n));
  EXPECT_NEAR(t, 2.5f, 1e-5f);
  EXPECT_TRUE(n.isApprox(Vector3f(0, -1, 0)));
  // Misses: beside it, pointing away, beyond tmax.
  EXPECT_FALSE(IntersectBox(b, Vector3f(-5, 2.1f, 0), Vector3f(1, 0, 0), 100, &t, &n));
  EXPECT_FALSE(IntersectBox(b, Vector3f(-5, 0, 0), Vector3f(-1, 0, 0), 100, &t, &n));
  EXPECT_FALSE(IntersectBox(b, Vector3f(-5, 0, 0), Vector3f(1, 0, 0), 3.9f, &t, &n));
  // Parallel to a slab, outside it.
  EXPECT_FALSE(IntersectBox(b, Vector3f(-5, 0, 3.5f), Vector3f(1, 0, 0), 100, &t, &n));
  // From inside: the exit face, its outward normal.
  ASSERT_TRUE(IntersectBox(b, Vector3f(0, 0, 0), Vector3f(0, 1, 0), 100, &t, &n));
  EXPECT_FLOAT_EQ(t, 2.0f);
  EXPECT_TRUE(n.isApprox(Vector3f(0, 1, 0)));
  ASSERT_TRUE(IntersectBox(b, Vector3f(0.5f, 0, 0), Vector3f(-1, 0, 0), 100, &t, &n));
  EXPECT_FLOAT_EQ(t, 1.5f);
  EXPECT_TRUE(n.isApprox(Vector3f(-1, 0, 0)));
}

TEST(SimTraffic, RayMeetsARotatedBox) {
  OrientedBox b;
  b.centre = Vector3f(10, 5, 1);
  b.rotation = Eigen::AngleAxisf(0.5f, Vector3f(0.2f, 0.3f, 1).normalized()).toRotationMatrix();
  b.half = Vector3f(2, 1, 0.5f);
  const Eigen::Matrix3f& r = b.rotation;
  float t;
  Vector3f n;
  // Along the box's own x axis onto its -x face.
  ASSERT_TRUE(IntersectBox(b, b.centre + r * Vector3f(-6, 0.3f, 0.1f), r.col(0), 100, &t, &n));
  EXPECT_NEAR(t, 4.0f, 1e-4f);
  EXPECT_TRUE(n.isApprox(-r.col(0), 1e-5f));
  // Slanted in the box frame: from (-4, -3, 0) along (0.8, 0.6, 0) the y = -1
  // face comes first, at t = 10 / 3 (x = -4 / 3 there).
  ASSERT_TRUE(IntersectBox(b, b.centre + r * Vector3f(-4, -3, 0), r * Vector3f(0.8f, 0.6f, 0), 100, &t, &n));
  EXPECT_NEAR(t, 10.0f / 3.0f, 1e-4f);
  EXPECT_TRUE(n.isApprox(-r.col(1), 1e-5f));
  // Just beside the face in the box frame: a miss, although it would hit the
  // axis-aligned box of the same size.
  EXPECT_FALSE(IntersectBox(b, b.centre + r * Vector3f(-6, 1.05f, 0), r.col(0), 100, &t, &n));
  // From inside, straight up in the box frame: the top face at 0.5.
  ASSERT_TRUE(IntersectBox(b, b.centre, r.col(2), 100, &t, &n));
  EXPECT_NEAR(t, 0.5f, 1e-5f);
  EXPECT_TRUE(n.isApprox(r.col(2), 1e-5f));
}

TEST(SimTraffic, FootprintsOverlapBySeparatingAxes) {
  Footprint a, b;
  a.half_length = 2;
  a.half_width = 1;
  b = a;
  b.centre = Vector2d(4.1, 0);
  EXPECT_FALSE(FootprintsOverlap(a, b));
  EXPECT_TRUE(FootprintsOverlap(Grown(a, 0.1, 0), b));
  // Rotated 45 deg: its corner reaches sqrt(2) * 1.5 along x.
  b.forward = Vector2d(1, 1).normalized();
  b.half_length = b.half_width = 1.5;
  b.centre = Vector2d(2 + 1.5 * std::sqrt(2.0) + 0.05, 0);
  EXPECT_FALSE(FootprintsOverlap(a, b));
  b.centre.x() -= 0.1;
  EXPECT_TRUE(FootprintsOverlap(a, b));
}

TEST(SimTraffic, LineInterpolatesLikeTheEgoTrajectory) {
  std::vector<Vector2d> p;
  for (int i = 0; i <= 8; ++i) p.emplace_back(i * 0.25, i < 4 ? 0.0 : (i - 4) * 0.25);
  const AgentLine line(p, std::vector<float>(p.size(), 0.13f), 0.25);
  EXPECT_DOUBLE_EQ(line.length(), 2.0);
  Vector3d q;
  Vector2d tan;
  line.At(0.6, &q, &tan);
  EXPECT_NEAR(q.x(), 0.6, 1e-12);
  EXPECT_NEAR(q.y(), 0.0, 1e-12);
  EXPECT_NEAR(q.z(), 0.13, 1e-6);
  EXPECT_NEAR(tan.x(), 1.0, 1e-12);
  line.At(5.0, &q, &tan);  // clamped to the end
  EXPECT_NEAR(q.x(), 2.0, 1e-12);
  EXPECT_NEAR(q.y(), 1.0, 1e-12);
}

TEST(SimTraffic, AgentsFollowTheirLinesAtTheirSpeed) {
  const Drive w(WithTraffic("sample", 250, 30, 60));
  const Traffic& tr = w.traffic;
  ASSERT_GT(tr.agents().size(), 20u);
  int free_cars = 0, walkers = 0;
  for (double t : {0.0, 3.7, 11.0, 24.5}) {
    const std::vector<double> s = tr.ArclengthsAt(t), later = tr.ArclengthsAt(t + 0.5);
    for (const Agent& a : tr.agents()) {
      const double free_s = a.s0 + a.direction * a.speed_mps * t;
      if (a.kind == AgentKind::kPedestrian) {
        EXPECT_DOUBLE_EQ(s[a.id], free_s);  // nothing holds a pedestrian
      } else if (a.lane != AgentLane::kLeading) {
        // Only ever held back (a leading car may also be pushed on by the
        // ego: CarsKeepClearOfTheEgoVehicleOverWholeRoutes).
        EXPECT_LE(s[a.id], free_s + 1e-9);
      }
      if (!tr.Present(a.id, s[a.id]) || !tr.Present(a.id, later[a.id])) continue;
      Vector3d p, p2;
      Vector2d f, f2;
      tr.Place(a.id, s[a.id], &p, &f);
      tr.Place(a.id, later[a.id], &p2, &f2);
      // On its line, facing its way along it.
      Vector3d on;
      Vector2d tan;
      tr.line(a.lane).At(s[a.id], &on, &tan);
      EXPECT_LT((p - on).norm(), 1e-12);
      EXPECT_NEAR(f.dot(a.direction * tan), 1.0, 1e-12);
      if (a.lane == AgentLane::kLeading || a.lane == AgentLane::kFollowing) {
        EXPECT_LT((p.head<2>() - w.ego.PositionAtDistance(s[a.id])).norm(), 1e-9);
      }
      // At its speed when free: half a second moves it v / 2 along the line
      // (the chord of a curve is a little shorter).
      if (std::fabs(s[a.id] - free_s) < 1e-9 &&
          std::fabs(later[a.id] - (a.s0 + a.direction * a.speed_mps * (t + 0.5))) < 1e-9) {
        const double moved = (p2 - p).head<2>().norm();
        EXPECT_LE(moved, 0.5 * a.speed_mps + 1e-6);
        EXPECT_GE(moved, 0.5 * a.speed_mps * 0.9);
        (a.kind == AgentKind::kCar ? free_cars : walkers)++;
        const Vector2d step = (p2 - p).head<2>().normalized();
        EXPECT_GT(step.dot(f), 0.9);
      }
    }
  }
  EXPECT_GT(free_cars, 5);
  EXPECT_GT(walkers, 10);
}

// The clearances over a whole drive, between the check's own samples.
void ExpectClearances(const Drive& w) {
  const Traffic& tr = w.traffic;
  int close_ahead = 0, close_behind = 0;
  for (double t = 0.05; t <= w.ego.duration(); t += Traffic::kCheckStepS) {
    const std::vector<double> s = tr.ArclengthsAt(t);
    const double se = w.ego.DistanceAt(t);
    const Footprint ego = tr.EgoFootprint(t);
    std::vector<int> drawn;  // what a sensor on the vehicle can see
    for (const Agent& a : tr.agents()) {
      if (!tr.Present(a.id, s[a.id])) continue;
      const Footprint f = tr.FootprintAt(a.id, s[a.id]);
      if ((f.centre - ego.centre).norm() < Traffic::kCullRadiusM) drawn.push_back(a.id);
      if (a.kind == AgentKind::kPedestrian) {
        EXPECT_FALSE(FootprintsOverlap(Grown(ego, 0.9, 0.9), f)) << "pedestrian " << a.id << " at t = " << t;
        continue;
      }
      // Along the ego's lane the bumpers stay kEgoClearanceM apart...
      if (a.lane == AgentLane::kLeading) {
        EXPECT_GE(s[a.id] - se, tr.EgoGapAhead(a) - 1e-6) << "car " << a.id << " at t = " << t;
        close_ahead += s[a.id] - se < tr.EgoGapAhead(a) + 1;
      }
      if (a.lane == AgentLane::kFollowing) {
        EXPECT_GE(se - s[a.id], tr.EgoGapBehind(a) - 1e-6) << "car " << a.id << " at t = " << t;
        close_behind += se - s[a.id] < tr.EgoGapBehind(a) + 1;
      }
      // ... and in the world no car comes within 2 m before or behind the
      // ego's body or 0.25 m beside it (cars of other passes, oncoming ones).
      EXPECT_FALSE(FootprintsOverlap(Grown(ego, 2.0, 0.25), f)) << "car " << a.id << " at t = " << t;
    }
    for (size_t i = 0; i < drawn.size(); ++i) {
      for (size_t j = i + 1; j < drawn.size(); ++j) {
        const Agent& a = tr.agents()[drawn[i]];
        const Agent& b = tr.agents()[drawn[j]];
        if (a.kind == AgentKind::kPedestrian || b.kind == AgentKind::kPedestrian) continue;
        // Same lane, same pass: the queue's gap (cars of one lane far apart
        // along it can meet where the route drives a street again).
        if (a.lane == b.lane && std::fabs(s[a.id] - s[b.id]) < 30) {
          EXPECT_GE(std::fabs(s[a.id] - s[b.id]), 0.5 * (a.length + b.length) + Traffic::kCarClearanceM - 1e-6)
              << "cars " << a.id << ", " << b.id << " at t = " << t;
        }
        EXPECT_FALSE(FootprintsOverlap(tr.FootprintAt(a.id, s[a.id]), tr.FootprintAt(b.id, s[b.id])))
            << "cars " << a.id << ", " << b.id << " at t = " << t;
      }
    }
  }
  // The rule was exercised: cars did close up to the ego.
  EXPECT_GT(close_ahead + close_behind, 0);
}

TEST(SimTraffic, CarsKeepClearOfTheEgoVehicleOverWholeRoutes) {
  // The sample route drives its first street twice; seqA has narrow aisles;
  // the yuto route's block loops drive streets again in both directions.
  for (const std::string preset : {"sample", "seqA", "yuto"}) {
    SCOPED_TRACE(preset);
    const Drive w(WithTraffic(preset, PresetOptions(preset).route.length_m, 40, 40));
    int cars = 0;
    for (const Agent& a : w.traffic.agents()) cars += a.kind == AgentKind::kCar;
    EXPECT_GT(cars, 10);
    ExpectClearances(w);
  }
}

TEST(SimTraffic, PedestriansStayOnSidewalksAndCrossAtJunctions) {
  const Drive w(WithTraffic("sample", 250, 0, 120));
  const double hw = w.o.town.road_half_width_m, sw = w.o.town.sidewalk_width_m;
  int on_sidewalk = 0, crossing = 0, raised = 0;
  for (double t = 0; t <= w.ego.duration(); t += 0.5) {
    const std::vector<double> s = w.traffic.ArclengthsAt(t);
    for (const Agent& a : w.traffic.agents()) {
      if (!w.traffic.Present(a.id, s[a.id])) continue;
      Vector3d p;
      Vector2d f;
      w.traffic.Place(a.id, s[a.id], &p, &f);
      const StreetQuery q = w.town.index.Query(p.head<2>());
      // Beside a street within its sidewalk, or crossing a side street at a
      // junction (the zebra crossings lie 1-4 m past the junction's edge).
      const bool beside = q.distance >= hw && q.distance <= hw + sw;
      const bool junction = q.node_distance < 2 * (hw + sw);
      EXPECT_TRUE(beside || junction) << "pedestrian " << a.id << " at t = " << t << ": " << q.distance
                                      << " m from the street, " << q.node_distance << " m from a junction";
      on_sidewalk += beside;
      crossing += !beside;
      raised += p.z() > 0.1;
      EXPECT_TRUE(p.z() == 0 || std::fabs(p.z() - 0.13) < 1e-6 || junction) << p.z();
    }
  }
  // The sample's 50 x 40 m blocks leave ~17 m of every street without a
  // sidewalk at its ends, and the outer side of each turn crosses two streets.
  std::cout << on_sidewalk << " samples on sidewalks, " << crossing << " at junctions\n";
  EXPECT_GT(on_sidewalk, 200);
  EXPECT_GT(on_sidewalk, 3 * crossing);
  EXPECT_GT(raised, on_sidewalk / 2);  // up on the curb where the sidewalk is built
}

TEST(SimTraffic, LidarAndDepthAgreeOnACar) {
  SimOptions o = WithTraffic("sample", 150, 40, 0);
  o.camera.width = 1024;
  o.camera.height = 512;
  o.camera.noise_sigma = 0;
  const Town town = BuildTown(o);
  const VehicleTrajectory ego(town.route_centre, town.route_node_arclength, o.route, o.seed);
  const Renderer with(town, o, &ego);
  SimOptions no_traffic = o;
  no_traffic.traffic.cars_per_km = 0;
  const Renderer without(town, no_traffic, &ego);
  const io::YutoCalibration calib =
      io::LoadYutoCalibration(kSource + "/data/calib/param_b/lidar.lcp", kSource + "/data/calib/param_b/camera.ccp");
  // The time (of a few) whose scan has most returns from cars: the same
  // scan without traffic differs there (same seed, same noise elsewhere).
  double t = -1;
  size_t most = 0;
  for (double u = 1; u < ego.duration() - 2; u += 1.0) {
    if (ego.SpeedAt(u) < 2) continue;  // everything near it moves on (below)
    const geometry::Rigid3d pose = ego.WorldFromVehicle(u) * calib.imu_from_lidar();
    const auto a = with.Scan([&](double) { return pose; }, [&](double) { return u; }, 7);
    const auto b = without.Scan([&](double) { return pose; }, [&](double) { return u; }, 7);
    size_t changed = a.size() > b.size() ? a.size() - b.size() : b.size() - a.size();
    for (size_t i = 0; i < std::min(a.size(), b.size()); ++i) changed += a[i].x != b[i].x || a[i].y != b[i].y;
    if (changed > most) most = changed, t = u;
  }
  ASSERT_GT(t, 0) << "no car in the LiDAR's view";
  const geometry::Rigid3d world_from_cam = ego.WorldFromVehicle(t) * calib.imu_from_cam();
  FrameLook look;
  look.time_s = t;
  cv::Mat bgr, depth, depth0;
  cv::Mat moving, moving0;
  with.RenderPanorama(world_from_cam, look, &bgr, &depth, &moving);
  without.RenderPanorama(world_from_cam, look, nullptr, &depth0, &moving0);
  // The moving-object mask (moving_gt) is where a car stands in front of
  // what is there without traffic, and nowhere else.
  ASSERT_EQ(moving.type(), CV_8U);
  EXPECT_EQ(cv::countNonZero(moving0), 0);
  int in_front = 0, in_front_masked = 0, masked = 0, masked_in_front = 0;
  for (int r = 0; r < depth.rows; ++r) {
    for (int c = 0; c < depth.cols; ++c) {
      const float d = depth.at<float>(r, c), d0 = depth0.at<float>(r, c);
      const bool front = d > 0 && (d0 == 0 || d0 - d > 0.01f);
      const bool m = moving.at<std::uint8_t>(r, c) != 0;
      in_front += front;
      in_front_masked += front && m;
      masked += m;
      masked_in_front += m && front;
    }
  }
  ASSERT_GT(masked, 100) << "a car in view";
  EXPECT_EQ(masked_in_front, masked);
  EXPECT_EQ(in_front_masked, in_front);
  const geometry::Rigid3d world_from_lidar = ego.WorldFromVehicle(t) * calib.imu_from_lidar();
  const geometry::Rigid3d cam_from_lidar = calib.cam_from_lidar();
  const geometry::EquirectCamera cam(o.camera.width, o.camera.height);
  auto on_car = [&](const std::vector<LidarPoint>& scan, std::vector<double>* err) {
    for (const LidarPoint& p : scan) {
      const Vector3d q = cam_from_lidar * Vector3d(p.x, p.y, p.z);
      Eigen::Vector2d uv;
      if (!cam.Project(q, &uv)) continue;
      const int r = cam.Row(uv.y()), c = cam.Col(uv.x());
      const float d = depth.at<float>(r, c), d0 = depth0.at<float>(r, c);
      // A car's pixel: the car stands in front of what is there without it.
      if (d <= 0 || (d0 > 0 && d0 - d < 0.5f)) continue;
      err->push_back(std::fabs(q.norm() - d));
    }
  };
  const std::vector<LidarPoint> scan = with.Scan([&](double) { return world_from_lidar; }, [&](double) { return t; }, 7);
  std::vector<double> err;
  on_car(scan, &err);
  ASSERT_GT(err.size(), 30u) << "LiDAR points on the car";
  std::nth_element(err.begin(), err.begin() + err.size() / 2, err.end());
  EXPECT_LT(err[err.size() / 2], 0.05);
  std::cout << "t = " << t << " s: " << err.size() << " LiDAR points on cars, median |range - depth_gt| "
            << err[err.size() / 2] << " m\n";
  // The same scan two seconds later (same pose) no longer finds the car there.
  const std::vector<LidarPoint> later =
      with.Scan([&](double) { return world_from_lidar; }, [&](double) { return t + 2.0; }, 7);
  std::vector<double> err_later;
  on_car(later, &err_later);
  size_t agree = 0, agree_later = 0;
  for (double e : err) agree += e < 0.1;
  for (double e : err_later) agree_later += e < 0.1;
  EXPECT_LT(agree_later, agree / 2);
  // Scan is ScanWithPoses with the times it gives.
  const std::vector<geometry::Rigid3d> poses(o.lidar.azimuth_steps, world_from_lidar);
  const std::vector<double> times(o.lidar.azimuth_steps, t);
  const std::vector<LidarPoint> same = with.ScanWithPoses(poses, times, 7);
  ASSERT_EQ(same.size(), scan.size());
  EXPECT_EQ(0, std::memcmp(same.data(), scan.data(), scan.size() * sizeof(LidarPoint)));
}

TEST(SimTraffic, SameSeedSameBytesWhateverTheThreads) {
  SimOptions o = WithTraffic("sample", 10, 60, 120);
  o.camera.width = 256;
  o.camera.height = 128;
  o.lidar.azimuth_steps = 600;
  o.lidar.motion_distortion = true;
  const fs::path a = TempDir("one_thread"), b = TempDir("all_threads");
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    RunSimulation(o, a, false, false);
  }
  RunSimulation(o, b, false, false);
  const auto files = ListFiles(a);
  ASSERT_EQ(files, ListFiles(b));
  ASSERT_TRUE(fs::exists(a / "traffic.csv"));
  for (const auto& f : files) EXPECT_EQ(ReadAll(a / f), ReadAll(b / f)) << f;
  const std::string csv = ReadAll(a / "traffic.csv");
  EXPECT_EQ(csv.rfind("id,kind,lane,direction,speed_mps,start_arclength_m\n", 0), 0u);
  EXPECT_NE(csv.find(",car,"), std::string::npos);
  EXPECT_NE(csv.find(",pedestrian,"), std::string::npos);
}

TEST(SimTraffic, OffChangesNothingAndPosesNeverDependOnIt) {
  SimOptions o = WithTraffic("sample", 40, 0, 0);
  o.camera.width = 256;
  o.camera.height = 128;
  o.lidar.azimuth_steps = 600;
  // With traffic at 0, giving the renderer the trajectory changes no byte.
  const Town town = BuildTown(o);
  const VehicleTrajectory ego(town.route_centre, town.route_node_arclength, o.route, o.seed);
  const Renderer plain(town, o), given(town, o, &ego);
  EXPECT_EQ(given.traffic(), nullptr);
  const geometry::Rigid3d pose = ego.WorldFromVehicle(4.0);
  FrameLook look;
  look.time_s = 4.0;
  cv::Mat a, da, b, db;
  plain.RenderPanorama(pose, look, &a, &da);
  given.RenderPanorama(pose, look, &b, &db);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(da, db, cv::NORM_INF), 0.0);
  auto at = [&](double) { return pose; };
  auto when = [&](double) { return 4.0; };
  const auto sa = plain.Scan(at, when, 3), sb = given.Scan(at, when, 3);
  ASSERT_EQ(sa.size(), sb.size());
  EXPECT_EQ(0, std::memcmp(sa.data(), sb.data(), sa.size() * sizeof(LidarPoint)));

  // Whole sequences: no traffic.csv without traffic; poses and ground truth
  // the same with it.
  o.route.length_m = 12;
  const fs::path off = TempDir("off"), on = TempDir("on");
  RunSimulation(o, off, false, false);
  EXPECT_FALSE(fs::exists(off / "traffic.csv"));
  SimOptions busy = o;
  busy.traffic.cars_per_km = 100;
  busy.traffic.pedestrians_per_km = 300;
  RunSimulation(busy, on, false, false);
  EXPECT_TRUE(fs::exists(on / "traffic.csv"));
  for (const char* f : {"groundtruth_tum.txt", "groundtruth_lidar_tum.txt", "GroundTruth_LBP_HQ_WGS_84_UTM___zone_17N_s.txt"})
    EXPECT_EQ(ReadAll(off / f), ReadAll(on / f)) << f;
  int changed = 0;
  for (const auto& f : ListFiles(off))
    if (f.parent_path() == "depth_gt") changed += ReadAll(off / f) != ReadAll(on / f);
  EXPECT_GT(changed, 0) << "the agents show in depth_gt";
}

}  // namespace
}  // namespace hdpv::sim
