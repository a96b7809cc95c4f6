#include "hdpv/eval/cloud_distance.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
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


TEST(DistanceHistogram, QuantilesWithinTheirResolutionAndExactMean) {
  std::mt19937 rng(3);
  std::lognormal_distribution<double> ln(-2.0, 1.5);
  DistanceHistogram h;
  std::vector<double> d;
  double sum = 0;
  for (int i = 0; i < 20001; ++i) {
    d.push_back(i % 97 == 0 ? 0.0 : ln(rng));
    sum += d.back();
    h.Add(d.back());
  }
  std::vector<double> sorted = d;
  std::sort(sorted.begin(), sorted.end());
  for (const double f : {0.0, 0.05, 0.5, 0.95, 1.0}) {
    const double exact = sorted[static_cast<size_t>(std::floor(f * (sorted.size() - 1) + 0.5))];
    EXPECT_NEAR(h.Quantile(f), exact, 1e-5 * exact) << f;
  }
  EXPECT_EQ(h.Quantile(0.0), 0.0);  // the zeros
  EXPECT_DOUBLE_EQ(h.Mean(), sum / d.size());
  EXPECT_EQ(h.count(), d.size());
  EXPECT_EQ(DistanceHistogram().Quantile(0.5), 0.0);
  EXPECT_THROW(h.Add(-1.0), std::exception);
}

TEST(CloudToCloud, SplitIntoPartsGivesTheSameSummary) {
  // The streamed LiDAR map adds its tiles' distances one part at a time.
  const auto compared = Wall(0.02, 0.033), reference = Wall(0);
  DistanceHistogram nn, plane;
  const size_t half = compared.size() / 2;
  AddCloudDistances({compared.begin(), compared.begin() + half}, reference, 6, &nn, &plane);
  AddCloudDistances({compared.begin() + half, compared.end()}, reference, 6, &nn, &plane);
  const CloudDistance a = Summarise(nn, plane), b = CloudToCloud(compared, reference);
  EXPECT_EQ(a.points, b.points);
  EXPECT_EQ(a.median_m, b.median_m);
  EXPECT_EQ(a.plane_p95_m, b.plane_p95_m);
  EXPECT_NEAR(a.mean_m, b.mean_m, 1e-15);
}

}  // namespace
}  // namespace hdpv::eval
