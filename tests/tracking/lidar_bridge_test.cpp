#include "hdpv/tracking/lidar_bridge.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "hdpv/core/error.h"

namespace hdpv::tracking {
namespace {

using geometry::Rigid3d;

struct Box {
  Eigen::Vector3d lo, hi;
};

// A street corner in the world frame (z up): the road, a wall along one side
// with pillars, parked cars and poles, and a wall across the end.
std::vector<Box> Street() {
  std::vector<Box> s;
  s.push_back({{-60, 9, 0}, {120, 10, 8}});    // wall, left side
  s.push_back({{40, -40, 0}, {41, 10, 8}});     // wall across the end
  for (int i = 0; i < 20; ++i) {
    const double x = -50 + 8.0 * i;
    s.push_back({{x, 8.4, 0}, {x + 0.6, 9, 8}});                   // pillars
    if (i % 3 == 0) s.push_back({{x + 2, 5.5, 0}, {x + 6.5, 7.3, 1.5}});  // parked cars
    if (i % 2 == 1) s.push_back({{x + 3, 4.6, 0}, {x + 3.2, 4.8, 5}});    // poles
  }
  return s;
}

// Distance along the ray to the nearest hit of the road (z = 0) or a box, inf if none.
double Cast(const std::vector<Box>& scene, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  double best = std::numeric_limits<double>::infinity();
  if (d.z() < -1e-9) best = -o.z() / d.z();
  for (const Box& b : scene) {
    double t0 = 0, t1 = best;
    for (int a = 0; a < 3 && t0 <= t1; ++a) {
      if (std::abs(d[a]) < 1e-12) {
        if (o[a] < b.lo[a] || o[a] > b.hi[a]) t0 = t1 + 1;
        continue;
      }
      double ta = (b.lo[a] - o[a]) / d[a], tb = (b.hi[a] - o[a]) / d[a];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
    }
    if (t0 <= t1 && t0 > 0) best = t0;
  }
  return best;
}

// The vehicle at `world_from_lidar` scans the street: 32 beams of a scanner
// tilted 45 degrees, returns kept on the left half (one-sided, as YUTO's).
io::Cloud Scan(const std::vector<Box>& scene, const Rigid3d& world_from_lidar, double noise_m, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, noise_m);
  io::Cloud c;
  const Eigen::Matrix3d tilt = Eigen::AngleAxisd(M_PI / 4, Eigen::Vector3d::UnitX()).toRotationMatrix();
  for (int beam = 0; beam < 32; ++beam) {
    const double el = (-20.0 + 40.0 * beam / 31.0) * M_PI / 180;
    for (int k = 0; k < 900; ++k) {
      const double az = 2 * M_PI * k / 900.0;
      const Eigen::Vector3d d_in_lidar =
          tilt * Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      const Eigen::Vector3d d = world_from_lidar.rotation * d_in_lidar;
      const double r = Cast(scene, world_from_lidar.translation, d);
      if (!std::isfinite(r) || r > 80) continue;
      const Eigen::Vector3d p = d_in_lidar * (r + (noise_m > 0 ? n(rng) : 0.0));
      if (p.y() < 0) continue;  // the half of the ring that does not face the left side
      c.push_back(pcl::PointXYZI(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()), 0.f));
    }
  }
  return c;
}

// Poses of a vehicle driving 0.45 m per scan, turning 1.2 degrees per scan to the left.
std::vector<Rigid3d> Drive(int n) {
  std::vector<Rigid3d> poses;
  double x = 0, y = 0, yaw = 0;
  for (int i = 0; i < n; ++i) {
    poses.emplace_back(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())), Eigen::Vector3d(x, y, 2.0));
    x += 0.45 * std::cos(yaw);
    y += 0.45 * std::sin(yaw);
    yaw += 1.2 * M_PI / 180;
  }
  return poses;
}

double DegBetween(const Rigid3d& a, const Rigid3d& b) {
  return Eigen::AngleAxisd(a.rotation.inverse() * b.rotation).angle() * 180 / M_PI;
}

TEST(LidarBridge, OneStepRecoversTheMotion) {
  const auto scene = Street();
  const auto poses = Drive(2);
  const io::Cloud a = Scan(scene, poses[0], 0, 1), b = Scan(scene, poses[1], 0, 2);
  ASSERT_GT(a.size(), 5000u);
  const Rigid3d truth = poses[0].Inverse() * poses[1];
  const ScanAlignment s = AlignScans(a, b, Rigid3d(), LidarBridgeOptions());
  ASSERT_TRUE(s.ok) << s.why;
  EXPECT_LT((s.target_from_source.translation - truth.translation).norm(), 0.02);
  EXPECT_LT(DegBetween(s.target_from_source, truth), 0.1);
  EXPECT_GT(s.inlier_share, 0.9);
}

// 24 steps through a 29-degree turn (a 12-panorama gap), with 2 cm range noise.
TEST(LidarBridge, ChainedStepsBridgeATurnWithNoise) {
  const auto scene = Street();
  const auto poses = Drive(25);
  std::vector<io::Cloud> clouds;
  for (size_t i = 0; i < poses.size(); ++i) clouds.push_back(Scan(scene, poses[i], 0.02, 10 + i));
  std::vector<const io::Cloud*> scans;
  for (const io::Cloud& c : clouds) scans.push_back(&c);
  // The motion model's guess: straight on at the speed before the gap.
  const Rigid3d guess(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.45, 0, 0));
  const BridgeResult r = BridgeScans(scans, guess, LidarBridgeOptions());
  ASSERT_TRUE(r.ok) << r.why;
  EXPECT_EQ(r.steps, 24);
  const Rigid3d truth = poses.front().Inverse() * poses.back();
  const Rigid3d straight = Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.45 * 24, 0, 0));
  const double err_m = (r.first_from_last.translation - truth.translation).norm();
  EXPECT_LT(err_m, 0.15) << "the motion model's guess is off by "
                         << (straight.translation - truth.translation).norm() << " m";
  // Roll drifts most (0.84 deg here): the one-sided scans' surfaces are the
  // road and one wall. The motion model's guess is 29 degrees off.
  EXPECT_LT(DegBetween(r.first_from_last, truth), 1.0);

  EXPECT_LT(r.worst_rmse_m, 0.06);
  EXPECT_LT(DegBetween(r.last_step, poses[23].Inverse() * poses[24]), 0.3);
}

// A vehicle cannot change its speed by 4.5 m/s in 0.1 s: a first step that
// far from the motion model's guess (or a step from the one before) is
// refused, though the alignment itself is good; an empty scan is refused
// for its returns.
TEST(LidarBridge, RefusesStepsNoVehicleMakes) {
  const auto scene = Street();
  const auto poses = Drive(3);
  const io::Cloud a = Scan(scene, poses[0], 0, 1), b = Scan(scene, poses[1], 0, 2);
  const Rigid3d step(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.45, 0, 0));
  const BridgeResult ok = BridgeScans({&a, &b}, step, LidarBridgeOptions());
  EXPECT_TRUE(ok.ok) << ok.why;
  const BridgeResult r = BridgeScans({&a, &b}, Rigid3d(), LidarBridgeOptions());
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.why.find("scan 1 of 2: step 0.4"), std::string::npos) << r.why;
  EXPECT_NE(r.why.find("m from the one before"), std::string::npos) << r.why;
  // Aligned alone, from the same guess, the step is found.
  const ScanAlignment s = AlignScans(a, b, Rigid3d(), LidarBridgeOptions());
  EXPECT_TRUE(s.ok) << s.why;
  EXPECT_NEAR(s.target_from_source.translation.x(), 0.45, 0.02);

  const io::Cloud empty;
  const BridgeResult e = BridgeScans({&a, &b, &empty}, step, LidarBridgeOptions());
  EXPECT_FALSE(e.ok);
  EXPECT_NE(e.why.find("scan 2 of 3"), std::string::npos) << e.why;
  EXPECT_NE(e.why.find("too few returns"), std::string::npos) << e.why;
}

TEST(LidarBridge, SameScansGiveTheSameBits) {
  const auto scene = Street();
  const auto poses = Drive(4);
  std::vector<io::Cloud> clouds;
  for (size_t i = 0; i < poses.size(); ++i) clouds.push_back(Scan(scene, poses[i], 0.02, 30 + i));
  std::vector<const io::Cloud*> scans;
  for (const io::Cloud& c : clouds) scans.push_back(&c);
  const Rigid3d step(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.45, 0, 0));
  const BridgeResult a = BridgeScans(scans, step, LidarBridgeOptions());
  const BridgeResult b = BridgeScans(scans, step, LidarBridgeOptions());
  ASSERT_TRUE(a.ok) << a.why;
  EXPECT_EQ(a.first_from_last.translation, b.first_from_last.translation);
  EXPECT_EQ(a.first_from_last.rotation.coeffs(), b.first_from_last.rotation.coeffs());
  // The first three scans' result reused: only the last step is registered, and the bits are the same.
  const BridgeResult head = BridgeScans({scans[0], scans[1], scans[2]}, step, LidarBridgeOptions());
  ASSERT_TRUE(head.ok) << head.why;
  const BridgeResult c = BridgeScans(scans, step, LidarBridgeOptions(), &head);
  ASSERT_TRUE(c.ok) << c.why;
  EXPECT_EQ(c.steps, 3);
  EXPECT_EQ(a.first_from_last.translation, c.first_from_last.translation);
  EXPECT_EQ(a.first_from_last.rotation.coeffs(), c.first_from_last.rotation.coeffs());
  EXPECT_EQ(a.last_step.translation, c.last_step.translation);
  EXPECT_EQ(a.worst_rmse_m, c.worst_rmse_m);
}

TEST(LidarBridge, OptionsAreChecked) {
  LidarBridgeOptions o;
  EXPECT_NO_THROW(o.Check());
  o.max_range_m = o.min_range_m;
  EXPECT_THROW(o.Check(), InputError);
  o = LidarBridgeOptions();
  o.min_inlier_share = 1.5;
  EXPECT_THROW(o.Check(), InputError);
  o = LidarBridgeOptions();
  o.min_missing_frames = 0;
  EXPECT_THROW(o.Check(), InputError);
}

}  // namespace
}  // namespace hdpv::tracking
