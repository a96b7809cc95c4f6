#include "hdpv/optim/bundle_adjuster.h"

#include <gtest/gtest.h>

#include "optim_test_util.h"

namespace hdpv::optim {
namespace {

using geometry::Rigid3d;

// Cameras driving along x (1.5 m apart), points on "facades" on both sides.
struct Truth {
  std::vector<Rigid3d> cam_from_world;
  std::vector<Eigen::Vector3d> points;
};

Truth MakeTruth(int num_poses, int num_points, std::mt19937& rng) {
  Truth t;
  for (int i = 0; i < num_poses; ++i) {
    const Eigen::Vector3d centre(1.5 * i, 0.1 * std::sin(i), 0.0);
    const Eigen::Quaterniond r(Eigen::AngleAxisd(0.05 * i, Eigen::Vector3d::UnitZ()));
    t.cam_from_world.push_back(Rigid3d(r, centre).Inverse());  // world_from_cam -> inverse
  }
  std::uniform_real_distribution<double> ux(-10, 1.5 * num_poses + 10), uz(-2, 10), side(0, 1);
  for (int j = 0; j < num_points; ++j) {
    const double y = side(rng) < 0.5 ? -8.0 - 4 * side(rng) : 8.0 + 4 * side(rng);
    t.points.emplace_back(ux(rng), y, uz(rng));
  }
  return t;
}

BAProblem MakeProblem(const Truth& t, double noise_rad, bool ranges, std::mt19937& rng) {
  BAProblem p;
  for (const auto& c : t.cam_from_world) p.poses.push_back({c, false});
  for (const auto& x : t.points) p.points.push_back({x, false});
  const double sigma = BearingSigmaRad(1024, 0, 1.2);
  for (size_t i = 0; i < t.cam_from_world.size(); ++i) {
    for (size_t j = 0; j < t.points.size(); ++j) {
      const Eigen::Vector3d p_in_cam = t.cam_from_world[i] * t.points[j];
      if (p_in_cam.norm() > 30.0) continue;
      BAObservation o;
      o.pose = static_cast<int>(i);
      o.point = static_cast<int>(j);
      o.bearing = p_in_cam.normalized();
      if (noise_rad > 0) o.bearing = testing::Perturb(o.bearing, noise_rad, rng);
      o.sigma_rad = sigma;
      if (ranges) o.range_m = p_in_cam.norm();
      p.observations.push_back(o);
    }
  }
  return p;
}

double MaxPoseError(const BAProblem& p, const Truth& t) {
  double e = 0;
  for (size_t i = 0; i < p.poses.size(); ++i) {
    e = std::max(e, geometry::TranslationDistance(p.poses[i].cam_from_world, t.cam_from_world[i]));
  }
  return e;
}
double MaxPointError(const BAProblem& p, const Truth& t) {
  double e = 0;
  for (size_t j = 0; j < p.points.size(); ++j) e = std::max(e, (p.points[j].p_in_world - t.points[j]).norm());
  return e;
}

void Perturb(BAProblem* p, double rot, double trans, double point, std::mt19937& rng) {
  for (auto& pose : p->poses) {
    if (!pose.fixed) pose.cam_from_world = testing::RandomPose(rng, rot, trans) * pose.cam_from_world;
  }
  for (auto& x : p->points) {
    if (!x.fixed) x.p_in_world += testing::RandomUnit(rng) * point;
  }
}

TEST(BundleAdjuster, RemovesKnownPerturbationNoiseFree) {
  std::mt19937 rng(30);
  const Truth truth = MakeTruth(6, 300, rng);
  BAProblem p = MakeProblem(truth, 0.0, false, rng);
  p.poses[0].fixed = p.poses[1].fixed = true;  // fixes the gauge including scale
  Perturb(&p, 0.01, 0.1, 0.2, rng);
  ASSERT_GT(MaxPointError(p, truth), 0.1);
  BundleAdjuster::Options opt;
  opt.max_iterations = 50;
  const BAResult r = BundleAdjuster(opt).Solve(&p);
  ASSERT_TRUE(r.usable);
  EXPECT_EQ(r.num_outliers, 0);
  EXPECT_LT(r.final_cost, 1e-12 * r.initial_cost + 1e-12);
  EXPECT_LT(MaxPoseError(p, truth), 1e-6);
  EXPECT_LT(MaxPointError(p, truth), 1e-5);
}

TEST(BundleAdjuster, RangePriorsRecoverMetricScale) {
  std::mt19937 rng(31);
  const Truth truth = MakeTruth(6, 300, rng);
  for (bool ranges : {false, true}) {
    BAProblem p = MakeProblem(truth, BearingSigmaRad(1024, 0, 1.2) * 0.3, ranges, rng);
    p.poses[0].fixed = true;  // pose 0 is the identity-ish gauge; scale is free
    // Scale the whole scene about camera 0's centre by 1.3: bearings unchanged.
    const Eigen::Vector3d c0 = truth.cam_from_world[0].Inverse().translation;
    for (size_t i = 1; i < p.poses.size(); ++i) {
      Rigid3d w = p.poses[i].cam_from_world.Inverse();
      w.translation = c0 + 1.3 * (w.translation - c0);
      p.poses[i].cam_from_world = w.Inverse();
    }
    for (auto& x : p.points) x.p_in_world = c0 + 1.3 * (x.p_in_world - c0);
    BundleAdjuster::Options opt;
    opt.max_iterations = 30;
    opt.range_noise = {0.02, 0.0};
    const BAResult r = BundleAdjuster(opt).Solve(&p);
    ASSERT_TRUE(r.usable);
    const Eigen::Vector3d c5 = p.poses[5].cam_from_world.Inverse().translation;
    const double scale = (c5 - c0).norm() / (truth.cam_from_world[5].Inverse().translation - c0).norm();
    if (ranges) {
      EXPECT_NEAR(scale, 1.0, 2e-3);
      EXPECT_LT(MaxPoseError(p, truth), 0.03);
    } else {
      EXPECT_NEAR(scale, 1.3, 0.01);  // bearings alone cannot see scale
    }
  }
}

TEST(BundleAdjuster, FlagsOutliersAndKeepsNoisyAccuracy) {
  std::mt19937 rng(32);
  const Truth truth = MakeTruth(6, 300, rng);
  const double sigma = BearingSigmaRad(1024, 0, 1.2);
  BAProblem p = MakeProblem(truth, sigma, true, rng);
  p.poses[0].fixed = true;
  std::vector<char> corrupted(p.observations.size(), 0);
  // Random 5% (not every k-th: observations are grouped by pose, so a stride
  // would corrupt the same points in every view).
  std::uniform_real_distribution<double> u(0, 1);
  for (size_t i = 0; i < p.observations.size(); ++i) {
    if (u(rng) >= 0.05) continue;
    p.observations[i].bearing = testing::Perturb(p.observations[i].bearing, 0.1, rng);
    corrupted[i] = 1;
  }
  Perturb(&p, 0.005, 0.1, 0.1, rng);
  const BAResult r = BundleAdjuster().Solve(&p);
  ASSERT_TRUE(r.usable);
  // A point seen twice can follow a corrupted bearing along the epipolar
  // direction; require detection where at least 4 views pin the point down.
  std::vector<int> views(p.points.size(), 0);
  for (const auto& o : p.observations) ++views[o.point];
  int missed = 0, false_flags = 0;
  for (size_t i = 0; i < corrupted.size(); ++i) {
    if (corrupted[i] && !r.outliers[i] && views[p.observations[i].point] >= 4) {
      ++missed;
    }
    if (!corrupted[i] && r.outliers[i]) ++false_flags;
  }
  EXPECT_EQ(missed, 0);
  EXPECT_LT(false_flags, static_cast<int>(0.08 * corrupted.size()));
  EXPECT_LT(MaxPoseError(p, truth), 0.05);
}

TEST(BundleAdjuster, FixedPointsMovePosesOnly) {
  std::mt19937 rng(33);
  const Truth truth = MakeTruth(4, 200, rng);
  BAProblem p = MakeProblem(truth, 0.0, false, rng);
  for (auto& x : p.points) x.fixed = true;
  Perturb(&p, 0.01, 0.2, 0.0, rng);
  const BAResult r = BundleAdjuster().Solve(&p);
  ASSERT_TRUE(r.usable);
  EXPECT_LT(MaxPoseError(p, truth), 1e-6);
  EXPECT_EQ(MaxPointError(p, truth), 0.0);
}

TEST(BundleAdjuster, UpPriorSetsRollAndPitchNotYaw) {
  std::mt19937 rng(11);
  const Truth t = MakeTruth(6, 150, rng);
  const Eigen::Vector3d up_w = Eigen::Vector3d::UnitZ();
  // Pose 5's measured up: the truth's, rolled by 0.5 deg about its x axis,
  // with a sigma far below what the bearings give: the solution must follow it.
  const Eigen::Vector3d true_up = t.cam_from_world[5].rotation * up_w;
  const Eigen::Vector3d measured = Eigen::AngleAxisd(0.5 * M_PI / 180, Eigen::Vector3d::UnitX()) * true_up;
  for (bool with_prior : {false, true}) {
    BAProblem p = MakeProblem(t, 0.0, true, rng);
    p.poses[0].fixed = true;
    p.up_in_world = up_w;
    if (with_prior) {
      p.poses[5].up_in_cam = measured;
      p.poses[5].up_sigma_rad = 1e-6;
    }
    BundleAdjuster::Options opt;
    opt.max_iterations = 50;
    opt.refine_iterations = 0;
    const BAResult r = BundleAdjuster(opt).Solve(&p);
    ASSERT_TRUE(r.usable);
    const Eigen::Quaterniond q = p.poses[5].cam_from_world.rotation;
    const Eigen::Vector3d up = q * up_w;
    const Eigen::Vector3d target = with_prior ? measured : true_up;
    EXPECT_LT(std::acos(std::min(1.0, up.dot(target))) * 180 / M_PI, 0.01) << with_prior;
    // Heading (the camera's x axis on the ground plane) stays the truth's.
    const Eigen::Vector3d fx = q.inverse() * Eigen::Vector3d::UnitX();
    const Eigen::Vector3d gx = t.cam_from_world[5].rotation.inverse() * Eigen::Vector3d::UnitX();
    EXPECT_NEAR(std::atan2(fx.y(), fx.x()), std::atan2(gx.y(), gx.x()), 0.02 * M_PI / 180) << with_prior;
  }
}

TEST(BundleAdjuster, BadIndexIsAContractError) {
  BAProblem p;
  p.poses.resize(1);
  p.points.resize(1);
  BAObservation o;
  o.pose = 0;
  o.point = 3;
  p.observations.push_back(o);
  EXPECT_THROW(BundleAdjuster().Solve(&p), ContractError);
}

}  // namespace
}  // namespace hdpv::optim
