#include "hdpv/depth/projection.h"

#include <cmath>
#include <limits>
#include <opencv2/core/utility.hpp>

namespace hdpv::depth {

void ProjectionOptions::Check() const {
  core::CheckOption(std::isfinite(min_range_m) && min_range_m >= 0, "min_range_m", "must be >= 0");
  core::CheckOption(std::isfinite(max_range_m) && max_range_m > min_range_m, "max_range_m",
                    "must be > min_range_m");
  core::CheckOption(std::isfinite(surface_tolerance) && surface_tolerance >= 0 && surface_tolerance < 1,
                    "surface_tolerance", "must be in [0, 1)");
  core::CheckOption(self_box_min.size() == self_box_max.size(), "self_box_max",
                    "self_box_min and self_box_max must both be empty or both have 3 numbers");
  core::CheckOption(self_box_min.empty() || self_box_min.size() == 3, "self_box_min",
                    "must be [] or [x, y, z]");
  for (size_t i = 0; i < self_box_min.size(); ++i)
    core::CheckOption(self_box_min[i] < self_box_max[i], "self_box_max",
                      "each coordinate must be > the one of self_box_min");
}

namespace {

// Per-point projection result; pixel < 0 marks a dropped point with the reason.
struct Projected {
  int pixel;
  float range;
  float u, v;
};
constexpr int kInvalid = -1, kRange = -2, kSelf = -3;

}  // namespace

SparseDepth ProjectScans(const std::vector<ScanInput>& scans,
                         const geometry::EquirectCamera& camera,
                         const ProjectionOptions& options) {
  options.Check();
  HDPV_CHECK(camera.width() > 0 && camera.height() > 0, "camera has no size");
  const int w = camera.width(), h = camera.height();

  size_t total = 0;
  std::vector<size_t> offset(scans.size());
  for (size_t s = 0; s < scans.size(); ++s) {
    HDPV_CHECK(scans[s].cloud, "scan " << s << " has no cloud");
    offset[s] = total;
    total += scans[s].cloud->size();
  }
  // Scratch reused between frames of a thread (fresh pages are expensive);
  // the lambdas below capture this reference, so workers write the caller's buffer.
  thread_local std::vector<Projected> proj_buf;
  proj_buf.resize(total);  // every entry is written below
  std::vector<Projected>& proj = proj_buf;

  const bool use_box = options.has_self_box();
  Eigen::Array3d box_lo = Eigen::Array3d::Zero(), box_hi = Eigen::Array3d::Zero();
  if (use_box) {
    box_lo << options.self_box_min[0], options.self_box_min[1], options.self_box_min[2];
    box_hi << options.self_box_max[0], options.self_box_max[1], options.self_box_max[2];
  }

  // Projection is independent per point (the expensive part: two atan2 and a
  // sqrt), so it runs in parallel into a flat array; the z-buffer below is a
  // serial pass in point order, which makes the result thread-independent.
  for (size_t s = 0; s < scans.size(); ++s) {
    const auto& cloud = *scans[s].cloud;
    const Eigen::Matrix3d rot = scans[s].cam_from_lidar.rotation.toRotationMatrix();
    const Eigen::Vector3d trans = scans[s].cam_from_lidar.translation;
    const size_t n = cloud.size();
    const size_t base = offset[s];
    auto body = [&](const cv::Range& r) {
      for (int i = r.start; i < r.end; ++i) {
        const auto& pt = cloud.points[static_cast<size_t>(i)];
        Projected& out = proj[base + static_cast<size_t>(i)];
        out.pixel = kInvalid;
        if (!std::isfinite(pt.x) || !std::isfinite(pt.y) || !std::isfinite(pt.z)) continue;
        const Eigen::Vector3d p_in_lidar(pt.x, pt.y, pt.z);
        if (use_box && (p_in_lidar.array() > box_lo).all() && (p_in_lidar.array() < box_hi).all()) {
          out.pixel = kSelf;
          continue;
        }
        const Eigen::Vector3d p_in_cam = rot * p_in_lidar + trans;
        const double range = p_in_cam.norm();
        if (range < options.min_range_m || range > options.max_range_m) {
          out.pixel = kRange;
          continue;
        }
        Eigen::Vector2d uv;
        if (!camera.Project(p_in_cam, &uv)) continue;
        out.pixel = camera.Row(uv.y()) * w + camera.Col(uv.x());
        out.range = static_cast<float>(range);
        out.u = static_cast<float>(uv.x());
        out.v = static_cast<float>(uv.y());
      }
    };
    if (!options.parallel || n < 4096) {
      body(cv::Range(0, static_cast<int>(n)));
    } else {
      cv::parallel_for_(cv::Range(0, static_cast<int>(n)), body,
                        static_cast<double>(n) / 8192.0);
    }
  }

  SparseDepth out;
  out.camera = camera;
  out.range = cv::Mat::zeros(h, w, CV_32F);
  out.stats.points_in = total;
  // Winner index per pixel; -1 = empty. Kept all -1 between calls: only the
  // pixels that got a winner are reset below, instead of a fill per frame.
  thread_local std::vector<int> winner;
  if (winner.size() != static_cast<size_t>(w) * h) winner.assign(static_cast<size_t>(w) * h, -1);
  float* range = out.range.ptr<float>();
  out.samples.reserve(total);  // before the z-buffer: nothing below throws, so winner is always reset
  for (size_t i = 0; i < total; ++i) {
    const Projected& p = proj[i];
    if (p.pixel < 0) {
      if (p.pixel == kRange) ++out.stats.dropped_range;
      else if (p.pixel == kSelf) ++out.stats.dropped_self;
      else ++out.stats.dropped_invalid;
      continue;
    }
    int& win = winner[static_cast<size_t>(p.pixel)];
    if (win < 0) {
      win = static_cast<int>(i);
      range[p.pixel] = p.range;
    } else {
      ++out.stats.occluded;
      if (p.range < range[p.pixel]) {  // strict: the earlier point wins ties
        win = static_cast<int>(i);
        range[p.pixel] = p.range;
      }
    }
  }
  // Same surface: a second serial pass (point order, so thread-independent)
  // sums the returns within the tolerance of each pixel's nearest.
  const double tol = options.surface_tolerance;
  thread_local std::vector<double> sum_r, sum_u, sum_v;
  thread_local std::vector<int> count;
  if (tol > 0) {
    const size_t npx = static_cast<size_t>(w) * h;
    if (count.size() != npx) {
      sum_r.assign(npx, 0.0);
      sum_u.assign(npx, 0.0);
      sum_v.assign(npx, 0.0);
      count.assign(npx, 0);
    }
    for (size_t i = 0; i < total; ++i) {
      const Projected& p = proj[i];
      if (p.pixel < 0 || p.range > range[p.pixel] * (1.0 + tol)) continue;
      const size_t px = static_cast<size_t>(p.pixel);
      if (count[px] == 0) sum_u[px] = sum_v[px] = sum_r[px] = 0.0;
      sum_u[px] += p.u;  // one pixel's returns share its column: no seam to cross
      sum_v[px] += p.v;
      sum_r[px] += p.range;
      ++count[px];
    }
  }
  for (int px = 0; px < w * h; ++px) {
    const int win = winner[static_cast<size_t>(px)];
    if (win < 0) continue;
    winner[static_cast<size_t>(px)] = -1;
    const Projected& p = proj[static_cast<size_t>(win)];
    DepthSample s;
    s.col = px % w;
    s.row = px / w;
    s.uv = Eigen::Vector2f(p.u, p.v);
    s.range_m = p.range;
    if (tol > 0) {
      const size_t q = static_cast<size_t>(px);
      const int n = count[q];
      count[q] = 0;  // kept all 0 between calls, like winner
      if (n > 1) {
        s.range_m = static_cast<float>(sum_r[q] / n);
        s.uv = Eigen::Vector2f(static_cast<float>(sum_u[q] / n), static_cast<float>(sum_v[q] / n));
        range[px] = s.range_m;
        out.stats.averaged += static_cast<size_t>(n - 1);
        out.stats.occluded -= static_cast<size_t>(n - 1);
      }
    }
    out.samples.push_back(s);
  }
  return out;
}

SparseDepth SparseFromImage(const cv::Mat& range, const geometry::EquirectCamera& camera) {
  HDPV_CHECK(range.type() == CV_32F && range.cols == camera.width() && range.rows == camera.height(),
             "sparse range image must be CV_32F of the camera's size");
  SparseDepth out;
  out.camera = camera;
  out.range = cv::Mat::zeros(range.size(), CV_32F);
  for (int r = 0; r < range.rows; ++r) {
    const float* row = range.ptr<float>(r);
    for (int c = 0; c < range.cols; ++c) {
      if (!(row[c] > 0) || !std::isfinite(row[c])) continue;
      out.range.at<float>(r, c) = row[c];
      DepthSample s;
      s.col = c;
      s.row = r;
      s.uv = Eigen::Vector2f(c + 0.5f, r + 0.5f);
      s.range_m = row[c];
      out.samples.push_back(s);
    }
  }
  out.stats.points_in = out.samples.size();
  return out;
}

size_t DropMaskedSamples(const cv::Mat& usable, SparseDepth* sparse) {
  HDPV_CHECK(usable.type() == CV_8U && usable.size() == sparse->range.size(),
             "DropMaskedSamples: CV_8U mask of the image's size expected");
  size_t kept = 0;
  for (const DepthSample& s : sparse->samples) {
    if (usable.at<std::uint8_t>(s.row, s.col)) {
      sparse->samples[kept++] = s;
    } else {
      sparse->range.at<float>(s.row, s.col) = 0;
    }
  }
  const size_t dropped = sparse->samples.size() - kept;
  sparse->samples.resize(kept);
  return dropped;
}

}  // namespace hdpv::depth
