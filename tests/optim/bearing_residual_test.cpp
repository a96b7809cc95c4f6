#include "hdpv/optim/bearing_residual.h"

#include <gtest/gtest.h>

#include "optim_test_util.h"

namespace hdpv::optim {
namespace {

using testing::RandomPose;
using testing::RandomUnit;

TEST(TangentBasis, OrthonormalEverywhereIncludingPoles) {
  std::mt19937 rng(1);
  std::vector<Eigen::Vector3d> bs = {Eigen::Vector3d::UnitZ(), -Eigen::Vector3d::UnitZ(),
                                     Eigen::Vector3d::UnitX(), -Eigen::Vector3d::UnitY(),
                                     Eigen::Vector3d(1e-9, 0, 1).normalized()};
  for (int i = 0; i < 100; ++i) bs.push_back(RandomUnit(rng));
  for (const auto& b : bs) {
    Eigen::Vector3d t1, t2;
    TangentBasis(b, &t1, &t2);
    EXPECT_NEAR(t1.norm(), 1.0, 1e-12);
    EXPECT_NEAR(t2.norm(), 1.0, 1e-12);
    EXPECT_NEAR(t1.dot(b), 0.0, 1e-12);
    EXPECT_NEAR(t2.dot(b), 0.0, 1e-12);
    EXPECT_NEAR(t1.dot(t2), 0.0, 1e-12);
    EXPECT_NEAR(t1.cross(t2).dot(b), 1.0, 1e-12);
  }
}

TEST(BearingSigma, OnePixelAtOctaveZero) {
  EXPECT_DOUBLE_EQ(BearingSigmaRad(512, 0, 1.2), M_PI / 512);
  EXPECT_NEAR(BearingSigmaRad(1000, 2, 1.2), M_PI / 1000 * 1.44, 1e-15);
}

// Small residual norm * sigma equals the angle between prediction and bearing,
// also at the poles and across the seam where pixel errors misbehave.
TEST(BearingResidual, IsAngularErrorAtAllLatitudes) {
  std::mt19937 rng(2);
  const double sigma = 1e-3;
  for (const Eigen::Vector3d& b : {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(-1, 1e-7, 0).normalized(),
                                  Eigen::Vector3d(-1, -1e-7, 0).normalized(),
                                  Eigen::Vector3d(0.3, 0.2, -0.9).normalized()}) {
    const double angle = 2e-4;
    const Eigen::Vector3d x = testing::Perturb(b, angle, rng) * 7.0;  // point at 7 m
    BearingCostFunction cost(b, sigma);
    const Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    const Eigen::Vector3d t = Eigen::Vector3d::Zero();
    const double* params[3] = {q.coeffs().data(), t.data(), x.data()};
    Eigen::Vector2d r;
    ASSERT_TRUE(cost.Evaluate(params, r.data(), nullptr));
    EXPECT_NEAR(r.norm() * sigma, angle, 1e-10);
    EXPECT_NEAR(BearingChi2(x, b, sigma), r.squaredNorm(), 1e-6);
  }
  // The opposite hemisphere is an outlier, not a small error.
  EXPECT_TRUE(std::isinf(BearingChi2(-Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitX(), 1e-3)));
}

// Central differences on the manifold: J * PlusJacobian vs d r(x [+] delta).
template <int kRes>
void CheckAgainstNumeric(const ceres::CostFunction& cost, Eigen::Quaterniond q,
                         Eigen::Vector3d t, Eigen::Vector3d p) {
  const double* params[3] = {q.coeffs().data(), t.data(), p.data()};
  Eigen::Matrix<double, kRes, 1> r;
  Eigen::Matrix<double, kRes, 4, Eigen::RowMajor> jq;
  Eigen::Matrix<double, kRes, 3, Eigen::RowMajor> jt, jp;
  double* jac[3] = {jq.data(), jt.data(), jp.data()};
  ASSERT_TRUE(cost.Evaluate(params, r.data(), jac));

  ceres::EigenQuaternionManifold manifold;
  Eigen::Matrix<double, 4, 3, Eigen::RowMajor> plus_jac;
  manifold.PlusJacobian(q.coeffs().data(), plus_jac.data());
  const Eigen::Matrix<double, kRes, 3> jq_tangent = jq * plus_jac;

  const double h = 1e-6;
  auto eval = [&](const Eigen::Quaterniond& qq, const Eigen::Vector3d& tt,
                  const Eigen::Vector3d& pp) {
    const double* ps[3] = {qq.coeffs().data(), tt.data(), pp.data()};
    Eigen::Matrix<double, kRes, 1> out;
    EXPECT_TRUE(cost.Evaluate(ps, out.data(), nullptr));
    return out;
  };
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    d[k] = h;
    Eigen::Quaterniond qp, qm;
    Eigen::Vector3d dm = -d;
    manifold.Plus(q.coeffs().data(), d.data(), qp.coeffs().data());
    manifold.Plus(q.coeffs().data(), dm.data(), qm.coeffs().data());
    const Eigen::Matrix<double, kRes, 1> num_q = (eval(qp, t, p) - eval(qm, t, p)) / (2 * h);
    const Eigen::Matrix<double, kRes, 1> num_t = (eval(q, t + d, p) - eval(q, t - d, p)) / (2 * h);
    const Eigen::Matrix<double, kRes, 1> num_p = (eval(q, t, p + d) - eval(q, t, p - d)) / (2 * h);
    const double scale = 1.0 + r.norm() + jq_tangent.norm();
    EXPECT_NEAR((jq_tangent.col(k) - num_q).norm() / scale, 0.0, 1e-6) << "rotation " << k;
    EXPECT_NEAR((jt.col(k) - num_t).norm() / scale, 0.0, 1e-6) << "translation " << k;
    EXPECT_NEAR((jp.col(k) - num_p).norm() / scale, 0.0, 1e-6) << "point " << k;
  }
}

template <class Functor, int kRes>
void CheckAgainstAutodiff(const ceres::CostFunction& analytic, Functor* functor,
                          const Eigen::Quaterniond& q, const Eigen::Vector3d& t,
                          const Eigen::Vector3d& p) {
  ceres::AutoDiffCostFunction<Functor, kRes, 4, 3, 3> autodiff(functor);
  const double* params[3] = {q.coeffs().data(), t.data(), p.data()};
  Eigen::Matrix<double, kRes, 1> ra, rb;
  Eigen::Matrix<double, kRes, 4, Eigen::RowMajor> qa, qb;
  Eigen::Matrix<double, kRes, 3, Eigen::RowMajor> ta, tb, pa, pb;
  double* ja[3] = {qa.data(), ta.data(), pa.data()};
  double* jb[3] = {qb.data(), tb.data(), pb.data()};
  ASSERT_TRUE(analytic.Evaluate(params, ra.data(), ja));
  ASSERT_TRUE(autodiff.Evaluate(params, rb.data(), jb));
  const double s = 1.0 + qb.norm() + pb.norm();
  EXPECT_NEAR((ra - rb).norm(), 0.0, 1e-9 * (1.0 + rb.norm()));
  EXPECT_NEAR((qa - qb).norm() / s, 0.0, 1e-10);
  EXPECT_NEAR((ta - tb).norm() / s, 0.0, 1e-10);
  EXPECT_NEAR((pa - pb).norm() / s, 0.0, 1e-10);
}

TEST(BearingResidual, AnalyticJacobiansMatchAutodiffAndNumeric) {
  std::mt19937 rng(3);
  for (int i = 0; i < 50; ++i) {
    const geometry::Rigid3d pose = RandomPose(rng, 2.5, 3.0);
    // Points near the poles of the camera for some samples.
    Eigen::Vector3d dir = i % 5 == 0 ? Eigen::Vector3d(1e-4, -2e-4, i % 10 == 0 ? 1 : -1).normalized()
                                     : RandomUnit(rng);
    const Eigen::Vector3d p_in_cam = dir * (1.0 + 20.0 * (i % 7) / 7.0);
    const Eigen::Vector3d p_w = pose.Inverse() * p_in_cam;
    const Eigen::Vector3d b = testing::Perturb(dir, 0.01, rng);
    const double sigma = BearingSigmaRad(512, i % 4, 1.2);
    BearingCostFunction cost(b, sigma);
    CheckAgainstAutodiff<BearingFunctor, 2>(cost, new BearingFunctor(b, sigma), pose.rotation,
                                            pose.translation, p_w);
    CheckAgainstNumeric<2>(cost, pose.rotation, pose.translation, p_w);
  }
}

TEST(RangeResidual, ValueAndJacobians) {
  std::mt19937 rng(4);
  RangeNoise noise{0.05, 0.01};
  EXPECT_DOUBLE_EQ(noise.Sigma(10.0), 0.15);
  for (int i = 0; i < 30; ++i) {
    const geometry::Rigid3d pose = RandomPose(rng, 2.0, 3.0);
    const Eigen::Vector3d p_in_cam = RandomUnit(rng) * (2.0 + i);
    const Eigen::Vector3d p_w = pose.Inverse() * p_in_cam;
    const double d = p_in_cam.norm() + 0.3;
    RangeCostFunction cost(d, noise.Sigma(d));
    const double* params[3] = {pose.rotation.coeffs().data(), pose.translation.data(), p_w.data()};
    double r;
    ASSERT_TRUE(cost.Evaluate(params, &r, nullptr));
    EXPECT_NEAR(r, -0.3 / noise.Sigma(d), 1e-9);
    CheckAgainstAutodiff<RangeFunctor, 1>(cost, new RangeFunctor(d, noise.Sigma(d)),
                                          pose.rotation, pose.translation, p_w);
    CheckAgainstNumeric<1>(cost, pose.rotation, pose.translation, p_w);
  }
}

TEST(UpPrior, ZeroAtTheTruthAngleOverSigmaOffItBlindToYaw) {
  const Eigen::Vector3d up_w = Eigen::Vector3d(0.02, -0.01, 1).normalized();
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.3, -0.5, 1).normalized()));  // cam_from_world
  const double sigma = 0.01;
  auto residual = [&](const Eigen::Quaterniond& rot, const Eigen::Vector3d& measured) {
    UpPriorFunctor f(measured, up_w, sigma);
    Eigen::Vector2d r;
    f(rot.coeffs().data(), r.data());
    return r;
  };
  const Eigen::Vector3d truth = q * up_w;
  EXPECT_LT(residual(q, truth).norm(), 1e-12);
  // 0.3 deg off: |r| = angle / sigma (to first order).
  const double a = 0.3 * M_PI / 180;
  const Eigen::Vector3d off = Eigen::AngleAxisd(a, truth.unitOrthogonal()) * truth;
  EXPECT_NEAR(residual(q, off).norm(), std::sin(a) / sigma, 1e-9);
  // A rotation about the world's up changes nothing.
  const Eigen::Quaterniond yawed = q * Eigen::Quaterniond(Eigen::AngleAxisd(1.0, up_w));
  EXPECT_LT((residual(yawed, off) - residual(q, off)).norm(), 1e-9);
}

}  // namespace
}  // namespace hdpv::optim
