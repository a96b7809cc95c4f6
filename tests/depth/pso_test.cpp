#include "hdpv/depth/pso.h"

#include <gtest/gtest.h>

#include <cmath>

#include "hdpv/core/config.h"

namespace hdpv::depth {
namespace {

TEST(Pso, FindsShiftedSphereMinimum) {
  Eigen::VectorXd c(5);
  c << 0.3, -0.7, 1.1, 0.0, -1.4;
  PsoOptions o;
  o.particles = 30;
  o.iterations = 150;
  o.lower = -2;
  o.upper = 2;
  o.start_at_origin = false;
  const PsoResult r = MinimizePso([&](const Eigen::VectorXd& x) { return (x - c).squaredNorm(); }, 5, o);
  EXPECT_LT((r.best_x - c).norm(), 1e-3);
  EXPECT_EQ(r.evaluations, 30 * 151);
  ASSERT_EQ(r.best_cost_per_iteration.size(), 151u);
  for (size_t i = 1; i < r.best_cost_per_iteration.size(); ++i)
    EXPECT_LE(r.best_cost_per_iteration[i], r.best_cost_per_iteration[i - 1]);
}

TEST(Pso, FindsRosenbrockValleyMinimum) {
  PsoOptions o;
  o.particles = 40;
  o.iterations = 300;
  o.lower = -2;
  o.upper = 2;
  o.inertia = 0.6;
  auto rosen = [](const Eigen::VectorXd& x) {
    return 100 * std::pow(x(1) - x(0) * x(0), 2) + std::pow(1 - x(0), 2);
  };
  const PsoResult r = MinimizePso(rosen, 2, o);
  EXPECT_NEAR(r.best_x(0), 1.0, 0.05);
  EXPECT_NEAR(r.best_x(1), 1.0, 0.1);
  EXPECT_LT(r.best_cost, 1e-3);
}

TEST(Pso, DeterministicForASeedAndSeedMatters) {
  PsoOptions o;
  o.iterations = 5;
  auto f = [](const Eigen::VectorXd& x) { return (x.array() - 0.1).abs().sum(); };
  const PsoResult a = MinimizePso(f, 8, o), b = MinimizePso(f, 8, o);
  EXPECT_EQ(a.best_x, b.best_x);
  EXPECT_EQ(a.best_cost, b.best_cost);
  o.seed = 2;
  const PsoResult c = MinimizePso(f, 8, o);
  EXPECT_NE(a.best_x, c.best_x);
}

TEST(Pso, ParallelSweepsGiveTheSerialResult) {
  PsoOptions o;
  o.particles = 9;
  o.iterations = 6;
  auto f = [](const Eigen::VectorXd& x) { return (x.array() - 0.07).square().sum() + std::abs(x(0)); };
  const PsoResult serial = MinimizePso(f, 5, o, false), parallel = MinimizePso(f, 5, o, true);
  EXPECT_EQ(serial.best_x, parallel.best_x);
  EXPECT_EQ(serial.best_cost, parallel.best_cost);
  EXPECT_EQ(serial.best_cost_per_iteration, parallel.best_cost_per_iteration);
  EXPECT_EQ(parallel.evaluations, 9 * 7);
}

TEST(Pso, StaysInBoundsAndNeverWorseThanOrigin) {
  PsoOptions o;
  o.lower = -0.2;
  o.upper = 0.3;
  // Minimum outside the box at x = 1: the result sits on the upper wall.
  auto f = [&](const Eigen::VectorXd& x) {
    EXPECT_TRUE((x.array() >= o.lower).all() && (x.array() <= o.upper).all());
    return (x.array() - 1.0).square().sum();
  };
  const PsoResult r = MinimizePso(f, 3, o);
  EXPECT_LE(r.best_cost, f(Eigen::VectorXd::Zero(3)));
  EXPECT_NEAR(r.best_x.maxCoeff(), 0.3, 0.05);
}

TEST(Pso, NanCostNeverWins) {
  PsoOptions o;
  o.iterations = 3;
  const PsoResult r = MinimizePso(
      [](const Eigen::VectorXd& x) { return x(0) > 0 ? std::nan("") : -x(0); }, 1, o);
  EXPECT_TRUE(std::isfinite(r.best_cost));
  EXPECT_LE(r.best_x(0), 0);
}

TEST(Pso, CheckRejectsBadOptions) {
  PsoOptions o;
  o.particles = 0;
  EXPECT_THROW(o.Check(), core::OptionError);
  o = PsoOptions();
  o.lower = 1;
  o.upper = 0;
  EXPECT_THROW(o.Check(), core::OptionError);
  o = PsoOptions();
  o.lower = 0.1;  // origin outside the box while start_at_origin
  EXPECT_THROW(o.Check(), core::OptionError);
}

}  // namespace
}  // namespace hdpv::depth
