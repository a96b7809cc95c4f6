#pragma once
// Sim(3) relative-pose edge for the pose graph.
//
// Vertices are S_k = k_from_world (cam_from_world as a similarity), stored as
// the 8-value blocks of Sim3Manifold. An edge (i, j) measures
// Z_ij = i_from_j. The current estimate of the same quantity is S_i S_j^-1, so
//   E = Z_ij^-1 * S_i * S_j^-1   (a j_from_j similarity, the identity when the
//                                 estimate agrees with the measurement)
//   r = L^T Log(E),  with information Lambda = L L^T (Cholesky).
// If the true relative pose is Z_ij Exp(eps) (noise on the right, in frame j)
// then E = Exp(eps) at the truth, so Lambda is the inverse covariance of eps and
// r^T r = Log(E)^T Lambda Log(E) is the Mahalanobis error.
//
// Two implementations of this residual: Sim3RelativeEdgeCost differentiates
// Sim3T::Log (sim3_lie.h) with autodiff, exactly, including the W^-1 factor
// that a first-order "rotation vector, translation, log scale" residual would
// drop; it is the reference the tests check the analytic
// Sim3RelativeEdgeAnalyticCost against, which the pose graph uses.
#include <ceres/autodiff_cost_function.h>
#include <ceres/sized_cost_function.h>

#include <Eigen/Core>
#include <Eigen/Cholesky>

#include "hdpv/core/error.h"
#include "hdpv/geometry/sim3.h"
#include "hdpv/optim/sim3_lie.h"

namespace hdpv::optim {

using Matrix7d = Eigen::Matrix<double, 7, 7>;

// L^T of information = L L^T; throws unless it is positive definite.
inline Matrix7d EdgeSqrtInformation(const Matrix7d& information) {
  const Eigen::LLT<Matrix7d> llt(information);
  HDPV_CHECK(llt.info() == Eigen::Success, "edge information is not positive definite");
  return llt.matrixU();
}

class Sim3RelativeEdgeCost {
 public:
  Sim3RelativeEdgeCost(const geometry::Sim3d& i_from_j, const Matrix7d& information)
      : j_from_i_meas_(ToSim3T(i_from_j).Inverse()), sqrt_information_(EdgeSqrtInformation(information)) {}

  template <class T>
  bool operator()(const T* i_from_world, const T* j_from_world, T* residual) const {
    const Sim3T<T> S_i = Sim3T<T>::FromAmbient(i_from_world);
    const Sim3T<T> S_j = Sim3T<T>::FromAmbient(j_from_world);
    Sim3T<T> Z_inv;
    Z_inv.rotation = j_from_i_meas_.rotation.template cast<T>();
    Z_inv.translation = j_from_i_meas_.translation.template cast<T>();
    Z_inv.log_scale = T(j_from_i_meas_.log_scale);
    const Eigen::Matrix<T, 7, 1> e = (Z_inv * (S_i * S_j.Inverse())).Log();
    Eigen::Map<Eigen::Matrix<T, 7, 1>> r(residual);
    r = sqrt_information_.template cast<T>() * e;
    return true;
  }

  static ceres::CostFunction* Create(const geometry::Sim3d& i_from_j,
                                     const Matrix7d& information) {
    return new ceres::AutoDiffCostFunction<Sim3RelativeEdgeCost, 7, 8, 8>(
        new Sim3RelativeEdgeCost(i_from_j, information));
  }

 private:
  Sim3Td j_from_i_meas_;
  Matrix7d sqrt_information_;
};

// Tangent-space helpers, order [omega; upsilon; sigma] (sim3_lie.h).
using Vector7d = Eigen::Matrix<double, 7, 1>;
// Ad(S): S Exp(xi) S^-1 = Exp(Ad(S) xi). With S = (R, t, s), conjugating the
// algebra element [[sigma I + [omega]^, upsilon], [0, 0]] gives
//   omega' = R omega,  upsilon' = s R upsilon + [t]^ R omega - sigma t,  sigma' = sigma.
Matrix7d Sim3Adjoint(const Sim3Td& S);
// ad(xi) eta = [xi^, eta^]: the commutator of the two algebra elements,
//   [[ [omega]^, 0, 0 ], [ [upsilon]^, sigma I + [omega]^, -upsilon ], [0, 0, 0]].
Matrix7d Sim3SmallAdjoint(const Vector7d& xi);
// Inverse left Jacobian, Log(Exp(d) Exp(xi)) = xi + Jl^-1(xi) d + O(d^2):
// the Bernoulli series sum_n B_n / n! ad(xi)^n, kept to n = 8. ad's
// eigenvalues are 0, sigma and +-i theta (+ sigma), and its upsilon rows are
// linear in upsilon, so the series converges for |sigma|, theta < 2 pi at any
// translation; the dropped terms are ~2e-8 |ad|^10, below 1e-10 for the
// rotation and scale errors (< 0.5) that pose-graph edges have.
Matrix7d Sim3LeftJacobianInverse(const Vector7d& xi);

// The same residual as Sim3RelativeEdgeCost with analytic Jacobians (the
// pose graph's hot loop: ~6x cheaper than autodiff through Log). With the
// manifold's left perturbation S <- Exp(d) S and E = Z^-1 S_i S_j^-1, e = Log(E):
//   S_i: E' = Z^-1 Exp(d_i) Z E = Exp(Ad(Z^-1) d_i) E  -> de/dd_i =  Jl^-1(e) Ad(Z^-1)
//   S_j: E' = E Exp(-d_j) = Exp(-Ad(E) d_j) E           -> de/dd_j = -Jl^-1(e) Ad(E)
// Ceres wants Jacobians in the 8 ambient coordinates and multiplies them by
// the manifold's PlusJacobian P; we return J_tangent * M with M the
// MinusJacobian, since M P = I.
class Sim3RelativeEdgeAnalyticCost : public ceres::SizedCostFunction<7, 8, 8> {
 public:
  Sim3RelativeEdgeAnalyticCost(const geometry::Sim3d& i_from_j, const Matrix7d& information);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  Sim3Td j_from_i_meas_;
  Matrix7d ad_j_from_i_meas_;
  Matrix7d sqrt_information_;
};

}  // namespace hdpv::optim
