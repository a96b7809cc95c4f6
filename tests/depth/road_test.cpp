#include "hdpv/depth/road.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace hdpv::depth {
namespace {

using geometry::Rigid3d;
using Cloud = pcl::PointCloud<pcl::PointXYZI>;

// A tilted LiDAR on a mast: its frame is neither level nor at the camera.
Rigid3d TiltedCamFromLidar() {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.5, Eigen::Vector3d(1.0, 0.2, 0.0).normalized()));
  return Rigid3d(q, Eigen::Vector3d(0.3, -0.1, 0.2));
}

void Add(Cloud* c, const Rigid3d& cam_from_lidar, const Eigen::Vector3d& p_in_cam) {
  const Eigen::Vector3d p = cam_from_lidar.Inverse() * p_in_cam;
  pcl::PointXYZI q;
  q.x = static_cast<float>(p.x());
  q.y = static_cast<float>(p.y());
  q.z = static_cast<float>(p.z());
  q.intensity = 1.f;
  c->push_back(q);
}

// Road `road_m` below the camera on one side (y < 0), the vehicle's own rack
// at 1 m and, with clutter, a facade at y = -9 from the road up to 12 m and a
// car body at x = 8 (their returns just above the road pull the mean up by a
// few millimetres).
ScanInput Street(double road_m, int road_points, double noise_m, std::mt19937& rng, bool clutter = true) {
  const Rigid3d cfl = TiltedCamFromLidar();
  auto cloud = std::make_shared<Cloud>();
  std::uniform_real_distribution<double> ux(-20, 20), uy(-9, 0), uz(-road_m, 12), u(0, 1);
  std::normal_distribution<double> n(0, noise_m);
  for (int i = 0; i < road_points; ++i) Add(cloud.get(), cfl, {ux(rng), uy(rng), -road_m + n(rng)});
  for (int i = 0; clutter && i < 3 * road_points; ++i) Add(cloud.get(), cfl, {ux(rng), -9.0, uz(rng)});
  for (int i = 0; clutter && i < road_points / 2; ++i) Add(cloud.get(), cfl, {8 + 4 * u(rng), -3 - 2 * u(rng), -road_m + 1.5 * u(rng)});
  for (int i = 0; i < road_points; ++i) Add(cloud.get(), cfl, {2 * u(rng) - 1, 2 * u(rng) - 1, -1.0});
  ScanInput in;
  in.cloud = cloud;
  in.cam_from_lidar = cfl;
  return in;
}

TEST(RoadBelowCamera, ExactOnANoiseFreeRoad) {
  std::mt19937 rng(1);
  const auto d = RoadBelowCamera({Street(2.6, 2000, 0.0, rng, false)}, RoadOptions());
  ASSERT_TRUE(d.has_value());
  EXPECT_NEAR(*d, 2.6, 1e-5);
}

TEST(RoadBelowCamera, FacadesCarsAndTheVehicleDoNotMoveIt) {
  std::mt19937 rng(2);
  for (double road : {1.8, 2.6, 3.4}) {
    const auto d = RoadBelowCamera({Street(road, 1500, 0.02, rng)}, RoadOptions());
    ASSERT_TRUE(d.has_value()) << road;
    EXPECT_NEAR(*d, road, 0.02) << road;
  }
}

TEST(RoadBelowCamera, TwoScansCountTogether) {
  std::mt19937 rng(3);
  RoadOptions o;
  o.min_returns = 150;
  EXPECT_FALSE(RoadBelowCamera({Street(2.6, 80, 0.0, rng, false)}, o).has_value());
  const auto d = RoadBelowCamera({Street(2.6, 80, 0.0, rng, false), Street(2.6, 80, 0.0, rng, false)}, o);
  ASSERT_TRUE(d.has_value());
  EXPECT_NEAR(*d, 2.6, 1e-5);
}

TEST(RoadBelowCamera, NothingWithoutReturnsInTheBand) {
  const Rigid3d cfl = TiltedCamFromLidar();
  auto cloud = std::make_shared<Cloud>();
  for (int i = 0; i < 1000; ++i) Add(cloud.get(), cfl, {10.0 + 0.01 * i, 3.0, 2.0});  // above the camera
  for (int i = 0; i < 1000; ++i) Add(cloud.get(), cfl, {40.0 + 0.01 * i, 0.0, -2.6});  // too far out
  ScanInput in;
  in.cloud = cloud;
  in.cam_from_lidar = cfl;
  EXPECT_FALSE(RoadBelowCamera({in}, RoadOptions()).has_value());
  EXPECT_FALSE(RoadBelowCamera({}, RoadOptions()).has_value());
  ScanInput empty;
  EXPECT_FALSE(RoadBelowCamera({empty}, RoadOptions()).has_value());
}

TEST(RoadOptions, CheckNamesTheKey) {
  RoadOptions o;
  o.max_horizontal_m = 2.0;
  EXPECT_THROW(o.Check(), core::OptionError);
  o = RoadOptions();
  o.bin_m = 0;
  EXPECT_THROW(o.Check(), core::OptionError);
}

}  // namespace
}  // namespace hdpv::depth
