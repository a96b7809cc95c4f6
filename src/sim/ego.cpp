#include "ego.h"

#include <tbb/blocked_range.h>

#include <cmath>
#include <limits>

#include "hdpv/core/parallel_for.h"
#include "hdpv/geometry/equirect_camera.h"

namespace hdpv::sim::detail {
namespace {

bool IntersectBox(const EgoShape& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double* t,
                  Eigen::Vector3d* normal) {
  double t0 = 0, t1 = std::numeric_limits<double>::infinity();
  int axis0 = -1;
  double sign0 = 0;
  for (int k = 0; k < 3; ++k) {
    if (std::fabs(d[k]) < 1e-12) {
      if (o[k] < s.lo[k] || o[k] > s.hi[k]) return false;
      continue;
    }
    double a = (s.lo[k] - o[k]) / d[k], b = (s.hi[k] - o[k]) / d[k];
    double sign = -1;  // entering through the lo face
    if (a > b) std::swap(a, b), sign = 1;
    if (a > t0) t0 = a, axis0 = k, sign0 = sign;
    t1 = std::min(t1, b);
    if (t0 > t1) return false;
  }
  if (axis0 < 0) return false;  // origin inside the box: the camera is never inside a part
  *t = t0;
  *normal = Eigen::Vector3d::Zero();
  (*normal)[axis0] = sign0;
  return true;
}

bool IntersectCylinder(const EgoShape& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double* t,
                       Eigen::Vector3d* normal) {
  const Eigen::Vector3d oc = o - s.c;
  const double da = d.dot(s.a), oa = oc.dot(s.a);
  const Eigen::Vector3d dp = d - da * s.a, op = oc - oa * s.a;
  double best = std::numeric_limits<double>::infinity();
  const double qa = dp.squaredNorm(), qb = 2 * dp.dot(op), qc = op.squaredNorm() - s.radius * s.radius;
  if (qa > 1e-14) {
    const double disc = qb * qb - 4 * qa * qc;
    if (disc >= 0) {
      const double r = std::sqrt(disc);
      for (const double tc : {(-qb - r) / (2 * qa), (-qb + r) / (2 * qa)}) {
        if (tc <= 1e-9 || std::fabs(oa + tc * da) > s.half_length) continue;
        if (tc < best) {
          best = tc;
          *normal = (op + tc * dp).normalized();
        }
      }
    }
  }
  if (std::fabs(da) > 1e-12) {
    for (const double cap : {-s.half_length, s.half_length}) {
      const double tc = (cap - oa) / da;
      if (tc <= 1e-9 || tc >= best || (op + tc * dp).squaredNorm() > s.radius * s.radius) continue;
      best = tc;
      *normal = cap > 0 ? s.a : Eigen::Vector3d(-s.a);
    }
  }
  if (!std::isfinite(best)) return false;
  *t = best;
  return true;
}

EgoShape Box(EgoPart part, double x0, double x1, double y0, double y1, double z0, double z1) {
  EgoShape s;
  s.part = part;
  s.lo = Eigen::Vector3d(std::min(x0, x1), std::min(y0, y1), std::min(z0, z1));
  s.hi = Eigen::Vector3d(std::max(x0, x1), std::max(y0, y1), std::max(z0, z1));
  return s;
}

}  // namespace

bool IntersectEgoShape(const EgoShape& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double* t,
                       Eigen::Vector3d* normal) {
  const bool hit = s.cylinder ? IntersectCylinder(s, o, d, t, normal) : IntersectBox(s, o, d, t, normal);
  if (hit && normal->dot(d) > 0) *normal = -*normal;
  return hit;
}

std::vector<EgoShape> BuildEgoShapes(const EgoOptions& o, double imu_height_m,
                                     const geometry::Rigid3d& imu_from_lidar) {
  // Vehicle frame: z down from the IMU, so a height h above the road is z = H - h.
  const double H = imu_height_m;
  auto z = [H](double height) { return H - height; };
  const double xc = o.offset_forward_m;
  std::vector<EgoShape> s;
  s.push_back(Box(EgoPart::kBody, xc - 0.5 * o.body_length_m, xc + 0.5 * o.body_length_m, -0.5 * o.body_width_m,
                  0.5 * o.body_width_m, z(0.3), z(o.body_height_m)));
  // The cabin sits a little behind the body's centre, as on a sedan or SUV.
  const double cab = xc - 0.1 * o.body_length_m;
  s.push_back(Box(EgoPart::kBody, cab - 0.5 * o.cabin_length_m, cab + 0.5 * o.cabin_length_m,
                  -0.5 * o.cabin_width_m, 0.5 * o.cabin_width_m, z(o.body_height_m), z(o.cabin_height_m)));
  // Roof rack: two cross bars and a plate carrying the mast.
  for (const double bar : {-0.55, 0.55}) {
    s.push_back(Box(EgoPart::kRack, cab + bar - 0.04, cab + bar + 0.04, -0.5 * o.cabin_width_m,
                    0.5 * o.cabin_width_m, z(o.cabin_height_m), z(o.cabin_height_m + 0.08)));
  }
  s.push_back(Box(EgoPart::kRack, -0.35, 0.35, -0.35, 0.35, z(o.cabin_height_m + 0.08), z(o.rack_height_m)));
  // The LiDAR head (HDL-32E-like: 8.5 cm across, 14.5 cm long) along its
  // spin axis at its calibrated place, on a thin post down to the plate
  // (the head is ~16 cm from the camera: it and the post are seen large).
  const Eigen::Vector3d lidar = imu_from_lidar.translation;
  EgoShape head;
  head.part = EgoPart::kSensor;
  head.cylinder = true;
  head.c = lidar;
  head.a = (imu_from_lidar.rotation * Eigen::Vector3d::UnitZ()).normalized();
  head.radius = 0.043;
  head.half_length = 0.0725;
  s.push_back(head);
  const double post_top = lidar.z() + 0.09;  // below the head (z down)
  if (post_top < z(o.rack_height_m)) {
    s.push_back(Box(EgoPart::kRack, lidar.x() - 0.015, lidar.x() + 0.015, lidar.y() - 0.015, lidar.y() + 0.015,
                    post_top, z(o.rack_height_m)));
  }
  return s;
}

EgoImage RenderEgoImage(const std::vector<EgoShape>& shapes, const geometry::Rigid3d& imu_from_cam, int w, int h,
                        double black_band_fraction) {
  EgoImage img;
  img.width = w;
  img.height = h;
  img.part = cv::Mat::zeros(h, w, CV_8U);
  img.hit = cv::Mat::zeros(h, w, CV_32FC4);
  const geometry::EquirectCamera cam(w, h);
  const Eigen::Matrix3d r = imu_from_cam.rotation.toRotationMatrix();
  const Eigen::Vector3d o = imu_from_cam.translation;
  core::ParallelFor(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& rows) {
    for (int y = rows.begin(); y < rows.end(); ++y) {
      auto* part = img.part.ptr<std::uint8_t>(y);
      auto* hit = img.hit.ptr<cv::Vec4f>(y);
      if (y + 0.5 > black_band_fraction * h) {
        for (int x = 0; x < w; ++x) part[x] = static_cast<std::uint8_t>(EgoPart::kBand);
        continue;
      }
      for (int x = 0; x < w; ++x) {
        const Eigen::Vector3d b = cam.Unproject(Eigen::Vector2d(x + 0.5, y + 0.5));
        const Eigen::Vector3d d = r * b;
        double best = std::numeric_limits<double>::infinity();
        Eigen::Vector3d n_best;
        EgoPart p_best = EgoPart::kNone;
        for (const EgoShape& s : shapes) {
          double t;
          Eigen::Vector3d n;
          if (IntersectEgoShape(s, o, d, &t, &n) && t < best) best = t, n_best = n, p_best = s.part;
        }
        if (p_best == EgoPart::kNone) continue;
        const Eigen::Vector3d n_cam = r.transpose() * n_best;
        part[x] = static_cast<std::uint8_t>(p_best);
        hit[x] = cv::Vec4f(float(n_cam.x()), float(n_cam.y()), float(n_cam.z()), float(best));
      }
    }
  });
  return img;
}

}  // namespace hdpv::sim::detail
