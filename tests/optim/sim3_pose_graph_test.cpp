#include "hdpv/optim/sim3_pose_graph.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "hdpv/core/error.h"
#include "hdpv/optim/sim3_edge.h"
#include "hdpv/optim/sim3_manifold.h"

namespace hdpv::optim {
namespace {

using geometry::Sim3d;
using Vec7 = Eigen::Matrix<double, 7, 1>;

// A ring of n cam_from_world poses on a circle of radius r, looking along it.
std::vector<Sim3d> Ring(int n, double radius) {
  std::vector<Sim3d> poses;
  for (int k = 0; k < n; ++k) {
    const double a = 2 * M_PI * k / n;
    const Eigen::Quaterniond world_rot(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()));
    const Eigen::Vector3d centre(radius * std::cos(a), radius * std::sin(a), 0.1 * std::sin(3 * a));
    const Sim3d world_from_cam(1.0, world_rot, centre);
    poses.push_back(world_from_cam.Inverse());
  }
  return poses;
}

Vec7 Drift() {
  Vec7 d;
  d << 0.01, -0.02, 0.015, 0.05, -0.03, 0.02, 0.01;  // rad, m, log-scale per edge
  return d;
}

// Chains i_from_j measurements from vertex 0: S_{k+1} = Z_{k,k+1}^-1 S_k.
std::vector<Sim3d> Chain(const Sim3d& first, const std::vector<Sim3d>& k_from_k1) {
  std::vector<Sim3d> out{first};
  for (const Sim3d& z : k_from_k1) out.push_back(z.Inverse() * out.back());
  return out;
}

double CentreError(const Sim3d& est, const Sim3d& truth) {
  return (est.Inverse().translation - truth.Inverse().translation).norm();
}

double LoopResidual(const Sim3PoseGraph& g, int i, int j, const Sim3d& i_from_j) {
  return ((i_from_j.Inverse() * g.Vertex(i) * g.Vertex(j).Inverse()).Log()).norm();
}

TEST(Sim3PoseGraph, RecoversTruthFromDriftedStartExactMeasurements) {
  const int n = 30;
  const std::vector<Sim3d> truth = Ring(n, 20.0);
  std::vector<Sim3d> drifted_odometry;
  for (int k = 0; k + 1 < n; ++k) {
    drifted_odometry.push_back(truth[k] * truth[k + 1].Inverse() * Sim3d::Exp(Drift()));
  }
  const std::vector<Sim3d> start = Chain(truth[0], drifted_odometry);
  Sim3PoseGraph g;
  for (int k = 0; k < n; ++k) g.AddVertex(start[k], k == 0);
  for (int k = 0; k + 1 < n; ++k) {
    g.AddEdge({k, k + 1, truth[k] * truth[k + 1].Inverse(), Matrix7d::Identity()});
  }
  g.AddEdge({n - 1, 0, truth[n - 1] * truth[0].Inverse(), Matrix7d::Identity()});
  ASSERT_GT(CentreError(g.Vertex(n - 1), truth[n - 1]), 5.0);  // the drift is large
  const Sim3PoseGraphSummary s = g.Solve();
  ASSERT_TRUE(s.usable) << s.message;
  EXPECT_LT(s.final_cost, 1e-16);
  for (int k = 0; k < n; ++k) {
    EXPECT_LT(CentreError(g.Vertex(k), truth[k]), 1e-6) << k;
    EXPECT_NEAR(g.Vertex(k).scale, 1.0, 1e-8) << k;
    EXPECT_LT(g.Vertex(k).rotation.angularDistance(truth[k].rotation), 1e-8) << k;
  }
}

TEST(Sim3PoseGraph, ClosesLoopWithDriftedOdometry) {
  const int n = 40;
  const std::vector<Sim3d> truth = Ring(n, 25.0);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 1e-3);
  std::vector<Sim3d> odometry;
  for (int k = 0; k + 1 < n; ++k) {
    Vec7 d = Drift();
    for (int c = 0; c < 7; ++c) d(c) += noise(rng);
    odometry.push_back(truth[k] * truth[k + 1].Inverse() * Sim3d::Exp(d));
  }
  const std::vector<Sim3d> start = Chain(truth[0], odometry);
  Sim3PoseGraph g;
  for (int k = 0; k < n; ++k) g.AddVertex(start[k], k == 0);
  for (int k = 0; k + 1 < n; ++k) g.AddEdge({k, k + 1, odometry[k], Matrix7d::Identity()});
  const Sim3d loop = truth[n - 1] * truth[0].Inverse();  // a verified loop: exact
  g.AddEdge({n - 1, 0, loop, 1e6 * Matrix7d::Identity()});

  const double loop_before = LoopResidual(g, n - 1, 0, loop);
  double worst_before = 0;
  for (int k = 0; k < n; ++k) worst_before = std::max(worst_before, CentreError(g.Vertex(k), truth[k]));
  const Sim3PoseGraphSummary s = g.Solve();
  ASSERT_TRUE(s.usable) << s.message;
  EXPECT_LT(s.final_cost, s.initial_cost * 1e-3);

  EXPECT_GT(loop_before, 1.0);
  EXPECT_LT(LoopResidual(g, n - 1, 0, loop), 1e-4);
  double worst_after = 0;
  for (int k = 0; k < n; ++k) worst_after = std::max(worst_after, CentreError(g.Vertex(k), truth[k]));
  // The constant bias cannot be removed, only spread around the ring.
  EXPECT_LT(worst_after, 0.2 * worst_before) << worst_before << " -> " << worst_after;
  EXPECT_NEAR(g.Vertex(n - 1).scale, truth[n - 1].scale, 0.1);
}

TEST(Sim3PoseGraph, GaugeDefaultsToVertexZero) {
  const std::vector<Sim3d> truth = Ring(6, 5.0);
  Sim3PoseGraph g;
  const Sim3d off = truth[0] * Sim3d::Exp((Vec7() << 0.1, 0, 0, 0.5, 0, 0, 0.1).finished());
  g.AddVertex(off);
  for (int k = 1; k < 6; ++k) g.AddVertex(truth[k]);
  for (int k = 0; k + 1 < 6; ++k) g.AddEdge({k, k + 1, truth[k] * truth[k + 1].Inverse()});
  const Sim3PoseGraphSummary s = g.Solve();
  ASSERT_TRUE(s.usable) << s.message;
  EXPECT_LT((g.Vertex(0).Log() - off.Log()).norm(), 1e-15);
  // Every other vertex followed vertex 0 by the same gauge transform.
  const Sim3d gauge = truth[0].Inverse() * off;
  for (int k = 1; k < 6; ++k) {
    EXPECT_LT(((truth[k] * gauge).Inverse() * g.Vertex(k)).Log().norm(), 1e-6) << k;
  }
}

TEST(Sim3PoseGraph, CostMatchesSolverInitialCost) {
  const std::vector<Sim3d> truth = Ring(5, 5.0);
  Sim3PoseGraph g;
  for (int k = 0; k < 5; ++k) g.AddVertex(truth[k] * Sim3d::Exp(0.05 * Drift() * k));
  for (int k = 0; k + 1 < 5; ++k) {
    g.AddEdge({k, k + 1, truth[k] * truth[k + 1].Inverse(),
               Sim3PoseGraphEdge::DiagonalInformation(4.0, 2.0, 9.0)});
  }
  const double c = g.Cost();
  const Sim3PoseGraphSummary s = g.Solve();
  EXPECT_NEAR(c, s.initial_cost, 1e-12 * (1 + c));
  EXPECT_GT(c, 0);
}

TEST(Sim3PoseGraph, RejectsBadInput) {
  Sim3PoseGraph g;
  EXPECT_THROW(g.Solve(), ContractError);
  g.AddVertex(Sim3d::Identity());
  g.AddVertex(Sim3d::Identity());
  EXPECT_THROW(g.AddEdge({0, 2, Sim3d::Identity()}), ContractError);
  EXPECT_THROW(g.AddEdge({0, 0, Sim3d::Identity()}), ContractError);
  EXPECT_THROW(g.AddEdge({0, 1, Sim3d::Identity(), -Matrix7d::Identity()}), ContractError);
  Sim3PoseGraphOptions bad;
  bad.max_iterations = 0;
  EXPECT_THROW(bad.Check(), core::OptionError);
}

// Largest deviation of an edge's Jacobians, taken through the manifold, from
// central differences of its residual under Plus, relative to the column.
double WorstJacobianError(const ceres::CostFunction& cost, const Sim3d& si, const Sim3d& sj) {
  const Sim3Manifold m;
  double xi[8], xj[8];
  Sim3ToAmbient(si, xi);
  Sim3ToAmbient(sj, xj);
  const double* params[2] = {xi, xj};
  double r[7];
  Eigen::Matrix<double, 7, 8, Eigen::RowMajor> Ji, Jj;
  double* jac[2] = {Ji.data(), Jj.data()};
  EXPECT_TRUE(cost.Evaluate(params, r, jac));
  Eigen::Matrix<double, 8, 7, Eigen::RowMajor> Pi, Pj;
  m.PlusJacobian(xi, Pi.data());
  m.PlusJacobian(xj, Pj.data());
  const Eigen::Matrix<double, 7, 7> Ti = Ji * Pi, Tj = Jj * Pj;
  const double h = 1e-6;
  double worst = 0;
  for (int which = 0; which < 2; ++which) {
    for (int c = 0; c < 7; ++c) {
      double xp[8], xm[8];
      Vec7 dp = Vec7::Zero(), dm = Vec7::Zero();
      dp(c) = h;
      dm(c) = -h;
      m.Plus(which == 0 ? xi : xj, dp.data(), xp);
      m.Plus(which == 0 ? xi : xj, dm.data(), xm);
      const double* pp[2] = {which == 0 ? xp : xi, which == 0 ? xj : xp};
      const double* pm[2] = {which == 0 ? xm : xi, which == 0 ? xj : xm};
      Eigen::Matrix<double, 7, 1> rp, rm;
      cost.Evaluate(pp, rp.data(), nullptr);
      cost.Evaluate(pm, rm.data(), nullptr);
      const Eigen::Matrix<double, 7, 1> numeric = (rp - rm) / (2 * h);
      const Eigen::Matrix<double, 7, 1> analytic = which == 0 ? Ti.col(c) : Tj.col(c);
      worst = std::max(worst, (numeric - analytic).norm() / (1 + numeric.norm()));
    }
  }
  return worst;
}

Matrix7d TestInformation() {
  Matrix7d info = Matrix7d::Identity();
  info(0, 3) = info(3, 0) = 0.3;
  info(6, 6) = 5.0;
  return info;
}

// The autodiff Jacobian against central differences. Checks the Jet path of
// Sim3T::Log in both its small-angle and general branches.
TEST(Sim3RelativeEdgeCost, JacobianMatchesNumeric) {
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 6; ++trial) {
    Vec7 a, b, z;
    for (int c = 0; c < 7; ++c) a(c) = n(rng), b(c) = n(rng), z(c) = n(rng);
    const Sim3d si = Sim3d::Exp(a), sj = Sim3d::Exp(b);
    // Half the trials with a near-consistent measurement (error ~1e-5).
    const Sim3d meas = trial % 2 ? si * sj.Inverse() * Sim3d::Exp(1e-5 * z) : Sim3d::Exp(z);
    std::unique_ptr<ceres::CostFunction> cost(Sim3RelativeEdgeCost::Create(meas, TestInformation()));
    EXPECT_LT(WorstJacobianError(*cost, si, sj), 1e-6) << "trial " << trial;
  }
}

// The analytic edge: same residual as the autodiff one; Jacobians exact to
// 1e-6 for edge errors of pose-graph size (rotation/scale up to ~0.5) and
// within 1 % (series truncation) for errors of 1-3 rad.
TEST(Sim3RelativeEdgeAnalyticCost, MatchesAutodiffResidualAndNumericJacobian) {
  std::mt19937 rng(12);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 12; ++trial) {
    Vec7 a, b, z;
    for (int c = 0; c < 7; ++c) a(c) = 2 * n(rng), b(c) = 2 * n(rng), z(c) = n(rng);
    const double error_scale = trial < 4 ? 1e-5 : trial < 10 ? 0.25 : 1.0;
    const Sim3d si = Sim3d::Exp(a), sj = Sim3d::Exp(b);
    const Sim3d meas = si * sj.Inverse() * Sim3d::Exp(error_scale * z);
    const Sim3RelativeEdgeAnalyticCost analytic(meas, TestInformation());
    std::unique_ptr<ceres::CostFunction> autodiff(Sim3RelativeEdgeCost::Create(meas, TestInformation()));
    double xi[8], xj[8];
    Sim3ToAmbient(si, xi);
    Sim3ToAmbient(sj, xj);
    const double* params[2] = {xi, xj};
    Vec7 ra, rb;
    ASSERT_TRUE(analytic.Evaluate(params, ra.data(), nullptr));
    ASSERT_TRUE(autodiff->Evaluate(params, rb.data(), nullptr));
    EXPECT_LT((ra - rb).norm(), 1e-9 * (1 + rb.norm())) << "trial " << trial;
    EXPECT_LT(WorstJacobianError(analytic, si, sj), error_scale < 0.5 ? 1e-6 : 1e-2) << "trial " << trial;
  }
}

// Ad and ad against their definitions on 4x4 matrices.
TEST(Sim3Adjoint, MatchesConjugationAndCommutator) {
  std::mt19937 rng(13);
  std::normal_distribution<double> n(0.0, 1.0);
  auto hat = [](const Vec7& xi) {
    Eigen::Matrix4d X = Eigen::Matrix4d::Zero();
    X.block<3, 3>(0, 0) = xi(6) * Eigen::Matrix3d::Identity() + geometry::Hat(Eigen::Vector3d(xi.head<3>()));
    X.block<3, 1>(0, 3) = xi.segment<3>(3);
    return X;
  };
  for (int trial = 0; trial < 5; ++trial) {
    Vec7 a, x, y;
    for (int c = 0; c < 7; ++c) a(c) = n(rng), x(c) = n(rng), y(c) = n(rng);
    const Sim3d S = Sim3d::Exp(a);
    const Eigen::Matrix4d M = S.ToMatrix();
    const Eigen::Matrix4d conj = M * hat(x) * M.inverse();
    EXPECT_LT((hat(Sim3Adjoint(ToSim3T(S)) * x) - conj).norm(), 1e-9 * (1 + conj.norm()));
    const Eigen::Matrix4d comm = hat(x) * hat(y) - hat(y) * hat(x);
    EXPECT_LT((hat(Sim3SmallAdjoint(x) * y) - comm).norm(), 1e-12 * (1 + comm.norm()));
  }
}

}  // namespace
}  // namespace hdpv::optim
