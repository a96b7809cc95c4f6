#include "hdpv/optim/sim3_edge.h"

#include "hdpv/geometry/so3.h"
#include "hdpv/optim/sim3_manifold.h"

namespace hdpv::optim {

Matrix7d Sim3Adjoint(const Sim3Td& S) {
  const Eigen::Matrix3d R = S.rotation.normalized().toRotationMatrix();
  const double s = std::exp(S.log_scale);
  Matrix7d A = Matrix7d::Zero();
  A.block<3, 3>(0, 0) = R;
  A.block<3, 3>(3, 0) = geometry::Hat(S.translation) * R;
  A.block<3, 3>(3, 3) = s * R;
  A.block<3, 1>(3, 6) = -S.translation;
  A(6, 6) = 1.0;
  return A;
}

Matrix7d Sim3SmallAdjoint(const Vector7d& xi) {
  const Eigen::Matrix3d W = geometry::Hat(Eigen::Vector3d(xi.head<3>()));
  Matrix7d a = Matrix7d::Zero();
  a.block<3, 3>(0, 0) = W;
  a.block<3, 3>(3, 0) = geometry::Hat(Eigen::Vector3d(xi.segment<3>(3)));
  a.block<3, 3>(3, 3) = xi(6) * Eigen::Matrix3d::Identity() + W;
  a.block<3, 1>(3, 6) = -xi.segment<3>(3);
  return a;
}

Matrix7d Sim3LeftJacobianInverse(const Vector7d& xi) {
  // B_0..B_8 / n!: 1, -1/2, 1/12, 0, -1/720, 0, 1/30240, 0, -1/1209600 (Horner in ad^2).
  const Matrix7d a = Sim3SmallAdjoint(xi);
  const Matrix7d a2 = a * a;
  const Matrix7d I = Matrix7d::Identity();
  Matrix7d p = (1.0 / 30240) * I - (1.0 / 1209600) * a2;
  p = (-1.0 / 720) * I + a2 * p;
  p = (1.0 / 12) * I + a2 * p;
  return I - 0.5 * a + a2 * p;
}

Sim3RelativeEdgeAnalyticCost::Sim3RelativeEdgeAnalyticCost(const geometry::Sim3d& i_from_j,
                                                           const Matrix7d& information)
    : j_from_i_meas_(ToSim3T(i_from_j).Inverse()),
      ad_j_from_i_meas_(Sim3Adjoint(j_from_i_meas_)),
      sqrt_information_(EdgeSqrtInformation(information)) {}

bool Sim3RelativeEdgeAnalyticCost::Evaluate(double const* const* parameters, double* residuals,
                                            double** jacobians) const {
  Sim3Td S_i = Sim3Td::FromAmbient(parameters[0]);
  Sim3Td S_j = Sim3Td::FromAmbient(parameters[1]);
  S_i.rotation.normalize();
  S_j.rotation.normalize();
  const Sim3Td E = j_from_i_meas_ * (S_i * S_j.Inverse());
  const Vector7d e = E.Log();
  Eigen::Map<Vector7d> r(residuals);
  r = sqrt_information_ * e;
  if (jacobians == nullptr) return true;
  const Matrix7d LJ = sqrt_information_ * Sim3LeftJacobianInverse(e);
  using RowMajor78 = Eigen::Matrix<double, 7, 8, Eigen::RowMajor>;
  const Sim3Manifold manifold;
  RowMajor78 minus;
  if (jacobians[0] != nullptr) {
    manifold.MinusJacobian(parameters[0], minus.data());
    Eigen::Map<RowMajor78> J(jacobians[0]);
    J = (LJ * ad_j_from_i_meas_) * minus;
  }
  if (jacobians[1] != nullptr) {
    manifold.MinusJacobian(parameters[1], minus.data());
    Eigen::Map<RowMajor78> J(jacobians[1]);
    J = -(LJ * Sim3Adjoint(E)) * minus;
  }
  return true;
}

}  // namespace hdpv::optim
