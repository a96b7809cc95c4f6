#include "hdpv/features/vertical.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "hdpv/core/error.h"

namespace hdpv::features {

void VerticalOptions::Check() const {
  using core::CheckOption;
  CheckOption(work_width >= 64, "work_width", "must be >= 64");
  CheckOption(min_length_deg > 0 && min_length_deg < 90, "min_length_deg", "must be in (0, 90)");
  CheckOption(gate_deg > 0 && gate_deg <= 45, "gate_deg", "must be in (0, 45]");
  CheckOption(refine_gate_deg > 0 && refine_gate_deg <= gate_deg, "refine_gate_deg", "must be in (0, gate_deg]");
  CheckOption(refine_iterations >= 0, "refine_iterations", "must be >= 0");
  CheckOption(min_segments >= 3, "min_segments", "must be >= 3");
  CheckOption(max_correction_deg > 0, "max_correction_deg", "must be > 0");
  CheckOption(max_abs_elevation_deg > 0 && max_abs_elevation_deg <= 90, "max_abs_elevation_deg", "must be in (0, 90]");
}

namespace {

struct Segment {
  Eigen::Vector3d n;  // unit normal of its great circle
  double w;           // angular length (rad)
};

// Smallest-eigenvalue eigenvector of sum w n n^T over the segments within
// gate of holding `up`, signed like `up`; false with fewer than min_segments.
bool Fit(const std::vector<Segment>& segs, const Eigen::Vector3d& up, double gate_rad, int min_segments,
         VerticalEstimate* out) {
  const double s = std::sin(gate_rad);
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  int used = 0;
  for (const Segment& g : segs) {
    if (std::abs(g.n.dot(up)) > s) continue;
    m += g.w * g.n * g.n.transpose();
    ++used;
  }
  if (used < min_segments) return false;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(m);
  // Eigenvalues ascending; a well-posed fit has the two largest (the spread
  // of segment planes around up) clearly above the smallest.
  if (!(es.eigenvalues()(1) > 10 * es.eigenvalues()(0))) return false;
  Eigen::Vector3d v = es.eigenvectors().col(0).normalized();
  if (v.dot(up) < 0) v = -v;
  double sum2 = 0, sumw = 0;
  for (const Segment& g : segs) {
    if (std::abs(g.n.dot(up)) > s) continue;
    const double e = std::asin(std::clamp(g.n.dot(v), -1.0, 1.0));
    sum2 += g.w * e * e;
    sumw += g.w;
  }
  out->up_in_cam = v;
  out->segments = used;
  out->rms_deg = std::sqrt(sum2 / sumw) * 180.0 / M_PI;
  out->ok = true;
  return true;
}

// CV_32F image at (x, y) in pixel-centre coordinates; the caller keeps
// (x, y) at least one pixel inside.
double Bilinear(const cv::Mat& img, const Eigen::Vector2d& q) {
  const int x0 = static_cast<int>(q.x()), y0 = static_cast<int>(q.y());
  const double fx = q.x() - x0, fy = q.y() - y0;
  const float* r0 = img.ptr<float>(y0);
  const float* r1 = img.ptr<float>(y0 + 1);
  return (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) + fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]);
}

}  // namespace

VerticalEstimate EstimateVertical(const cv::Mat& grey, const cv::Mat& mask, const geometry::EquirectCamera& camera,
                                  const Eigen::Vector3d& predicted_up_in_cam, const VerticalOptions& o) {
  HDPV_CHECK(grey.type() == CV_8U && grey.cols == camera.width() && grey.rows == camera.height(),
             "EstimateVertical: grey image must be CV_8U of the camera's size");
  HDPV_CHECK(mask.empty() || (mask.type() == CV_8U && mask.size() == grey.size()),
             "EstimateVertical: mask must be empty or CV_8U of the image's size");
  const double scale = static_cast<double>(grey.cols) / o.work_width;  // full px per work px
  cv::Mat work;
  if (grey.cols == o.work_width) {
    work = grey;
  } else {
    cv::resize(grey, work, cv::Size(o.work_width, std::max(1, static_cast<int>(std::lround(grey.rows / scale)))), 0,
               0, cv::INTER_AREA);
  }
  // Only the band of rows within max_abs_elevation_deg of the horizon and
  // above the masked bottom rows (the vehicle) is searched: less work, and
  // near the poles every direction is "vertical".
  const double sy = static_cast<double>(grey.rows) / work.rows;
  int r0 = static_cast<int>(std::floor(work.rows * (90.0 - o.max_abs_elevation_deg) / 180.0));
  int r1 = static_cast<int>(std::ceil(work.rows * (90.0 + o.max_abs_elevation_deg) / 180.0));
  if (!mask.empty()) {
    while (r1 > r0 && cv::countNonZero(mask.row(std::min(mask.rows - 1, static_cast<int>((r1 - 0.5) * sy)))) == 0) --r1;
  }
  r0 = std::clamp(r0, 0, work.rows);
  r1 = std::clamp(r1, r0, work.rows);
  if (r1 - r0 < 8) return {};
  const cv::Mat band = work.rowRange(r0, r1);
  std::vector<cv::Vec4f> lines;
  cv::createLineSegmentDetector(cv::LSD_REFINE_STD)->detect(band, lines);
  cv::Mat gx, gy;
  cv::Sobel(band, gx, CV_32F, 1, 0, 3);
  cv::Sobel(band, gy, CV_32F, 0, 1, 3);
  const double min_len = o.min_length_deg * M_PI / 180.0;
  // One work pixel (rad): the fit's tolerance is a fraction of it.
  const double pixel_rad = 2.0 * M_PI / work.cols;
  auto to_bearing = [&](double x, double y) {  // band pixel-centre coordinates -> unit bearing
    return camera.Unproject(Eigen::Vector2d((x + 0.5) * scale, (y + r0 + 0.5) * sy));
  };
  std::vector<Segment> segs;
  segs.reserve(lines.size());
  std::vector<Eigen::Vector3d> edge;
  for (const cv::Vec4f& l : lines) {
    const Eigen::Vector2d a(l[0], l[1]), b(l[2], l[3]);
    if (!mask.empty() &&
        (mask.at<std::uint8_t>(camera.Row((a.y() + r0 + 0.5) * sy), camera.Col((a.x() + 0.5) * scale)) == 0 ||
         mask.at<std::uint8_t>(camera.Row((b.y() + r0 + 0.5) * sy), camera.Col((b.x() + 0.5) * scale)) == 0)) {
      continue;
    }
    const Eigen::Vector3d ba = to_bearing(a.x(), a.y()), bb = to_bearing(b.x(), b.y());
    const double len = std::atan2(ba.cross(bb).norm(), ba.dot(bb));
    if (len < min_len) continue;
    // LSD's end points lie on the straight axis it fitted; the image of a 3D
    // line is a great circle, curved in the panorama, so they are off it by
    // up to the arc's sagitta and tilt the plane. Fit the plane to the edge
    // itself instead: the gradient maximum across the segment, every pixel
    // along it, to sub-pixel.
    const double lpx = (b - a).norm();
    const Eigen::Vector2d d = (b - a) / lpx, nrm(-d.y(), d.x());
    edge.clear();
    for (double t = 1.0; t <= lpx - 1.0; t += 1.0) {
      const Eigen::Vector2d c = a + t * d;
      double g[7];
      bool inside = true;
      for (int k = -3; k <= 3 && inside; ++k) {
        const Eigen::Vector2d q = c + k * nrm;
        if (q.x() < 1 || q.y() < 1 || q.x() > band.cols - 2 || q.y() > band.rows - 2) {
          inside = false;
          break;
        }
        g[k + 3] = std::abs(Bilinear(gx, q) * nrm.x() + Bilinear(gy, q) * nrm.y());
      }
      if (!inside) continue;
      int best = 3;
      for (int k = 1; k < 6; ++k) if (g[k] > g[best]) best = k;
      if (best == 0 || best == 6) continue;
      const double den = g[best - 1] - 2 * g[best] + g[best + 1];
      const double off = den < 0 ? 0.5 * (g[best - 1] - g[best + 1]) / den : 0.0;
      const Eigen::Vector2d e = c + (best - 3 + off) * nrm;
      edge.push_back(to_bearing(e.x(), e.y()));
    }
    if (edge.size() < 5) continue;
    Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
    for (const Eigen::Vector3d& e : edge) m += e * e.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(m);
    const Eigen::Vector3d n = es.eigenvectors().col(0).normalized();
    // Not a straight 3D edge (a tree crown's outline, a curved kerb): drop.
    double worst = 0;
    for (const Eigen::Vector3d& e : edge) worst = std::max(worst, std::abs(n.dot(e)));
    if (worst > 0.7 * pixel_rad) continue;
    segs.push_back({n, len});
  }
  const Eigen::Vector3d predicted = predicted_up_in_cam.normalized();
  VerticalEstimate est;
  if (!Fit(segs, predicted, o.gate_deg * M_PI / 180.0, o.min_segments, &est)) return {};
  for (int it = 0; it < o.refine_iterations; ++it) {
    VerticalEstimate next;
    if (!Fit(segs, est.up_in_cam, o.refine_gate_deg * M_PI / 180.0, o.min_segments, &next)) return {};
    est = next;
  }
  const double correction = std::acos(std::clamp(est.up_in_cam.dot(predicted), -1.0, 1.0)) * 180.0 / M_PI;
  if (correction > o.max_correction_deg) return {};
  return est;
}

}  // namespace hdpv::features
