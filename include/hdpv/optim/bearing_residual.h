#pragma once
// Bearing and range residuals for the equirectangular camera.
//
// Why a tangent-plane bearing error and not a pixel error: the equirectangular
// pixel (u, v) is (longitude, polar angle). Near the poles the longitude is
// ill-defined (du/dp blows up as 1/rho, so a few millimetres of motion become
// hundreds of pixels), and at the seam u = 0 == W a small angular error can
// read as a full image width unless every difference is wrapped. The error
// between unit vectors has neither problem: with the observed bearing b and an
// orthonormal basis (t1, t2) of the plane orthogonal to b, the residual
//   r = [t1 . x, t2 . x] / sigma,   x = normalize(R p_w + t)
// is the tangent-plane projection of the chordal error x - b (since t_i . b = 0),
// ~ the angular error in radians for small errors, isotropic on the sphere and
// smooth everywhere except at x = -b (which outlier classification catches:
// see BearingChi2). sigma is an angle: one equirectangular pixel spans pi / H
// rad in both directions, scaled by the ORB pyramid factor^octave.
//
// Parameter blocks (all analytic and autodiff versions agree):
//   rotation: Eigen quaternion coefficients (x, y, z, w) of cam_from_world,
//             to be used with ceres::EigenQuaternionManifold;
//   translation: cam_from_world translation (3);
//   point: p_in_world (3).
#include <ceres/ceres.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

#include "hdpv/geometry/rigid3.h"

namespace hdpv::optim {

// An orthonormal basis (t1, t2) of the plane orthogonal to the unit vector b,
// (t1, t2, b) right-handed. Continuous except where it must switch helper axis.
void TangentBasis(const Eigen::Vector3d& b, Eigen::Vector3d* t1, Eigen::Vector3d* t2);

// Angular size (rad) of one pixel at `octave` of an equirectangular image
// `image_height` pixels tall: pi / H * scale_factor^octave. A keypoint's
// bearing sigma is this times its position sigma in pixels
// (mapping::Map::BearingSigma, features.keypoint_sigma_px).
double BearingSigmaRad(int image_height, int octave, double scale_factor);

// Range noise model sigma_d(d) = a + b * d (metres).
struct RangeNoise {
  double a_m = 0.05;
  double b = 0.01;
  double Sigma(double range_m) const { return a_m + b * range_m; }
};

// Squared normalised bearing error (2 dof) of x = normalize(p_in_cam) against
// b. Returns +inf when x points into the hemisphere opposite b (the tangent
// residual would be small there, but it is a gross outlier).
double BearingChi2(const Eigen::Vector3d& p_in_cam, const Eigen::Vector3d& bearing,
                   double sigma_rad);

// Templated functor (for ceres::AutoDiffCostFunction<BearingFunctor, 2, 4, 3, 3>).
struct BearingFunctor {
  BearingFunctor(const Eigen::Vector3d& bearing, double sigma_rad) {
    TangentBasis(bearing, &t1, &t2);
    inv_sigma = 1.0 / sigma_rad;
  }
  template <class T>
  bool operator()(const T* q_xyzw, const T* t, const T* p_w, T* r) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q(q_xyzw);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> tr(t);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p(p_w);
    const Eigen::Matrix<T, 3, 1> y = q * p + tr;
    const T n = y.norm();
    r[0] = T(inv_sigma) * t1.cast<T>().dot(y) / n;
    r[1] = T(inv_sigma) * t2.cast<T>().dot(y) / n;
    return true;
  }
  Eigen::Vector3d t1, t2;
  double inv_sigma;
};

// Up prior on a pose's rotation (for ceres::AutoDiffCostFunction<UpPriorFunctor, 2, 4>):
// the world's up rotated into the camera, y = q * up_in_world, against the
// measured up_in_cam, as the tangent-plane error of BearingFunctor (a unit
// vector against a unit vector; no translation, no point). Only roll and
// pitch are observed: a rotation about up leaves y unchanged.
struct UpPriorFunctor {
  UpPriorFunctor(const Eigen::Vector3d& up_in_cam, const Eigen::Vector3d& up_in_world, double sigma_rad)
      : up_w(up_in_world.normalized()) {
    TangentBasis(up_in_cam.normalized(), &t1, &t2);
    inv_sigma = 1.0 / sigma_rad;
  }
  template <class T>
  bool operator()(const T* q_xyzw, T* r) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q(q_xyzw);
    const Eigen::Matrix<T, 3, 1> y = q * up_w.cast<T>();
    r[0] = T(inv_sigma) * t1.cast<T>().dot(y);
    r[1] = T(inv_sigma) * t2.cast<T>().dot(y);
    return true;
  }
  Eigen::Vector3d up_w, t1, t2;
  double inv_sigma;
};

// The same residual with analytic Jacobians (the fast path).
class BearingCostFunction : public ceres::SizedCostFunction<2, 4, 3, 3> {
 public:
  BearingCostFunction(const Eigen::Vector3d& bearing, double sigma_rad);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  Eigen::Matrix<double, 2, 3> basis_scaled_;  // [t1^T; t2^T] / sigma
};

// Range prior r = (|R p_w + t| - d) / sigma_d(d), templated.
struct RangeFunctor {
  RangeFunctor(double range_m, double sigma_m) : range(range_m), inv_sigma(1.0 / sigma_m) {}
  template <class T>
  bool operator()(const T* q_xyzw, const T* t, const T* p_w, T* r) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q(q_xyzw);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> tr(t);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p(p_w);
    r[0] = T(inv_sigma) * ((q * p + tr).norm() - T(range));
    return true;
  }
  double range;
  double inv_sigma;
};

class RangeCostFunction : public ceres::SizedCostFunction<1, 4, 3, 3> {
 public:
  RangeCostFunction(double range_m, double sigma_m);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  double range_;
  double inv_sigma_;
};

// d(q * p)/d(q.x, q.y, q.z, q.w) for a unit quaternion, evaluated with the
// formula Eigen uses (p + 2w (v x p) + 2 v x (v x p)); on the unit sphere this
// equals the derivative of R(q) p along every tangent direction.
Eigen::Matrix<double, 3, 4> RotatePointJacobianWrtQuaternion(const Eigen::Quaterniond& q,
                                                             const Eigen::Vector3d& p);

}  // namespace hdpv::optim
