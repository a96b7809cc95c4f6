#include "hdpv/eval/cloud_distance.h"

#include <gtest/gtest.h>

#include <random>

namespace hdpv::eval {
namespace {

// A wall x in [0, 10], z in [0, 5] at y = 0, sampled every 0.1 m.
std::vector<Eigen::Vector3d> Wall(double y, double dx = 0) {
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i <= 100; ++i)
    for (int k = 0; k <= 50; ++k) p.emplace_back(i * 0.1 + dx, y, k * 0.1);
  return p;
}

TEST(CloudToCloud, IdenticalCloudsAreZero) {
  const auto w = Wall(0);
  const CloudDistance d = CloudToCloud(w, w);
  EXPECT_EQ(d.points, w.size());
  EXPECT_EQ(d.median_m, 0);
  EXPECT_EQ(d.p95_m, 0);
  EXPECT_NEAR(d.plane_median_m, 0, 1e-12);
}

TEST(CloudToCloud, OffsetAlongTheNormalIsTheDistance) {
  // Exact: every point of the compared wall is 0.03 m in front of a point of
  // the reference and of its plane.
  const CloudDistance d = CloudToCloud(Wall(0.03), Wall(0));
  EXPECT_NEAR(d.median_m, 0.03, 1e-6);
  EXPECT_NEAR(d.p95_m, 0.03, 1e-6);
  EXPECT_NEAR(d.mean_m, 0.03, 1e-6);
  EXPECT_NEAR(d.plane_median_m, 0.03, 1e-6);
}

TEST(CloudToCloud, PlaneModelIgnoresTheSamplingOffset) {
  // Shifted by half the spacing within the wall: 5 cm to the nearest point,
  // 0 to the surface.
  const CloudDistance d = CloudToCloud(Wall(0, 0.05), Wall(0));
  EXPECT_NEAR(d.median_m, 0.05, 1e-6);
  EXPECT_NEAR(d.plane_median_m, 0, 1e-6);
  EXPECT_NEAR(d.plane_p95_m, 0, 1e-6);
}

TEST(CloudToCloud, NoisyOffsetWithinTolerance) {
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0, 0.005);
  std::vector<Eigen::Vector3d> c = Wall(0.02, 0.033);
  for (auto& p : c) p.y() += n(rng);
  const CloudDistance d = CloudToCloud(c, Wall(0));
  EXPECT_NEAR(d.plane_median_m, 0.02, 0.003);
  EXPECT_GT(d.median_m, d.plane_median_m);
}

TEST(CloudToCloud, EmptyAndUtmSized) {
  EXPECT_EQ(CloudToCloud({}, Wall(0)).points, 0u);
  EXPECT_EQ(CloudToCloud(Wall(0), {}).points, 0u);
  std::vector<Eigen::Vector3d> a = Wall(0.01), b = Wall(0);
  const Eigen::Vector3d utm(631234.5, 4851234.5, 180);
  for (auto& p : a) p += utm;
  for (auto& p : b) p += utm;
  EXPECT_NEAR(CloudToCloud(a, b).median_m, 0.01, 1e-5);
}

}  // namespace
}  // namespace hdpv::eval
