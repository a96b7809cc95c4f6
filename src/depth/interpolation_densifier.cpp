#include "hdpv/depth/interpolation_densifier.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <opencv2/core/utility.hpp>
#include <vector>

namespace hdpv::depth {

namespace {

constexpr std::uint16_t kNone = 0xFFFF;

// Per row, for every column: distance to the nearest return at or left of it
// (ld) and at or right of it (rd), wrapping across the seam, and that
// return's range. Only rows with a return are filled; the others are never
// read (row_has), so the table needs no per-frame clearing. One entry per
// pixel keeps a look-up to one cache line.
struct Nearest {
  std::uint16_t ld, rd;
  float lz, rz;
};

struct RowTables {
  int w = 0, h = 0;
  std::vector<Nearest> t;  // w * h; rows without a return hold stale data
  std::vector<char> row_has;

  void Build(const cv::Mat& range, bool parallel) {
    w = range.cols;
    h = range.rows;
    t.resize(static_cast<size_t>(w) * h);  // resize, not assign: no per-frame fill
    row_has.assign(static_cast<size_t>(h), 0);
    auto body = [&](const cv::Range& rows) {
      for (int y = rows.start; y < rows.end; ++y) BuildRow(range.ptr<float>(y), y);
    };
    if (parallel) cv::parallel_for_(cv::Range(0, h), body, 8);
    else body(cv::Range(0, h));
  }

  void BuildRow(const float* z, int y) {
    int any = -1;
    for (int x = 0; x < w; ++x)
      if (z[x] > 0) { any = x; break; }
    if (any < 0) return;
    row_has[static_cast<size_t>(y)] = 1;
    Nearest* row = &t[static_cast<size_t>(y) * w];
    // Start the sweeps at a return so every column sees one within one turn.
    int last = any;
    for (int i = 0; i <= w; ++i) {
      int x = any + i;
      if (x >= w) x -= w;
      if (z[x] > 0) last = x;
      int d = x - last;
      if (d < 0) d += w;
      row[x].ld = static_cast<std::uint16_t>(std::min(d, static_cast<int>(kNone) - 1));
      row[x].lz = z[last];
    }
    last = any;
    for (int i = 0; i <= w; ++i) {
      int x = any - i;
      if (x < 0) x += w;
      if (z[x] > 0) last = x;
      int d = last - x;
      if (d < 0) d += w;
      row[x].rd = static_cast<std::uint16_t>(std::min(d, static_cast<int>(kNone) - 1));
      row[x].rz = z[last];
    }
  }
};

struct Neighbour {
  int dx = 0, dy = 0, d2 = 0;
  float z = 0;
};

}  // namespace

InterpolationDensifier::InterpolationDensifier(const Options& options) : options_(options) {
  options_.Check();
}

DenseDepth InterpolationDensifier::Densify(const cv::Mat& /*image_bgr*/, const SparseDepth& sparse) {
  return static_cast<const InterpolationDensifier*>(this)->Densify(sparse);
}

DenseDepth InterpolationDensifier::Densify(const SparseDepth& sparse) const {
  const cv::Mat& sp = sparse.range;
  HDPV_CHECK(sp.type() == CV_32F && sp.cols == sparse.camera.width() &&
                 sp.rows == sparse.camera.height() && sp.isContinuous(),
             "sparse range must be a continuous CV_32F image of the camera's size");
  const int w = sp.cols, h = sp.rows;
  const int r = options_.radius_px;
  const int r2 = r * r;
  const double spread = options_.max_relative_spread;
  const bool inverse = options_.inverse_range;
  // inverse_range: the bearing's cosines and sines of its polar angle per row
  // and of the longitude step per column offset.
  std::vector<double> cos_polar, sin_polar, cos_dlon, sin_dlon;
  if (inverse) {
    for (int y = 0; y < h; ++y) {
      const double polar = (y + 0.5) * M_PI / h;
      cos_polar.push_back(std::cos(polar));
      sin_polar.push_back(std::sin(polar));
    }
    for (int dx = -r; dx <= r; ++dx) {
      cos_dlon.push_back(std::cos(2 * M_PI * dx / w));
      sin_dlon.push_back(std::sin(2 * M_PI * dx / w));
    }
  }

  // Frame-sized scratch reused between frames of a thread (fresh pages cost
  // more than the sweeps); thread_local keeps concurrent Densify calls apart,
  // and the reference makes the worker lambdas below use the caller's tables.
  thread_local RowTables tables;
  RowTables& t = tables;
  t.Build(sp, options_.parallel);
  // Rows with a return within r rows: cheap skip of sky / ground without LiDAR.
  std::vector<int> prefix(static_cast<size_t>(h) + 1, 0);
  for (int y = 0; y < h; ++y) prefix[y + 1] = prefix[y] + t.row_has[static_cast<size_t>(y)];

  DenseDepth out;
  out.camera = sparse.camera;
  out.range = cv::Mat::zeros(h, w, CV_32F);
  out.or_mask = cv::Mat::zeros(h, w, CV_8U);

  auto body = [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const int y0 = std::max(0, y - r), y1 = std::min(h - 1, y + r);
      if (prefix[y1 + 1] - prefix[y0] == 0) continue;
      float* out_z = out.range.ptr<float>(y);
      std::uint8_t* out_m = out.or_mask.ptr<std::uint8_t>(y);
      const float* own = sp.ptr<float>(y);
      for (int x = 0; x < w; ++x) {
        const int xr = x + 1 == w ? 0 : x + 1;  // right neighbour column (wraps)
        const int xl = x == 0 ? w - 1 : x - 1;
        Neighbour nb[4];
        bool found[4] = {false, false, false, false};
        // Scans rows outwards from y; a quadrant stops once dy^2 alone cannot beat its best.
        auto scan = [&](int q, int dy_from, int dy_to, int step, bool right, bool strict) {
          for (int dy = dy_from; step > 0 ? dy <= dy_to : dy >= dy_to; dy += step) {
            const int yy = y + dy;
            if (yy < 0 || yy >= h) break;
            const int dy2 = dy * dy;
            if (dy2 > r2 || (found[q] && dy2 >= nb[q].d2)) break;
            if (!t.row_has[static_cast<size_t>(yy)]) continue;
            const Nearest& e = t.t[static_cast<size_t>(yy) * w + (strict ? (right ? xr : xl) : x)];
            const int d = (right ? e.rd : e.ld) + (strict ? 1 : 0);
            if (d > r) continue;
            const int d2 = d * d + dy2;
            if (d2 > r2 || (found[q] && d2 >= nb[q].d2)) continue;
            found[q] = true;
            nb[q].dx = right ? d : -d;
            nb[q].dy = dy;
            nb[q].d2 = d2;
            nb[q].z = right ? e.rz : e.lz;
          }
        };
        scan(0, 0, r, 1, true, true);     // dx > 0, dy >= 0
        scan(1, 1, r, 1, false, false);   // dx <= 0, dy > 0
        scan(2, 0, -r, -1, false, true);  // dx < 0, dy <= 0
        scan(3, -1, -r, -1, true, false); // dx >= 0, dy < 0
        const int n = found[0] + found[1] + found[2] + found[3];
        const float self = own[x];
        if (n == 0) {
          out_z[x] = self > 0 ? self : 0.f;
          continue;
        }
        double zmin = self > 0 ? self : 1e30, zmax = self > 0 ? self : 0;
        // Weighted least squares of z = a c0 + b c1 + c c2, normal equations'
        // entries (s = sum w c0^2, sx = sum w c0 c1, ..., sz = sum w c0 z):
        // range: c = (1, dx, dy) and z the range; inverse_range: c = the
        // neighbour's bearing in p's frame (along p's bearing, along the
        // longitude, along the polar angle) and z = 1 / range, so a = 1 / range at p.
        double s = 0, sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0, sz = 0, sxz = 0, syz = 0;
        double sw = 0, swz = 0;
        for (int q = 0; q < 4; ++q) {
          if (!found[q]) continue;
          zmin = std::min<double>(zmin, nb[q].z);
          zmax = std::max<double>(zmax, nb[q].z);
          const double wq = 1.0 / nb[q].d2;
          double c0 = 1, c1 = nb[q].dx, c2 = nb[q].dy, z = nb[q].z;
          if (inverse) {
            const size_t yy = static_cast<size_t>(y + nb[q].dy), k = static_cast<size_t>(nb[q].dx + r);
            const double cp = cos_polar[static_cast<size_t>(y)], sp_ = sin_polar[static_cast<size_t>(y)];
            const double cq = cos_polar[yy], sq = sin_polar[yy];
            c0 = sq * sp_ * cos_dlon[k] + cq * cp;
            c1 = sq * sin_dlon[k];
            c2 = sq * cp * cos_dlon[k] - cq * sp_;
            z = 1.0 / nb[q].z;
          }
          sw += wq; swz += wq * z;
          s += wq * c0 * c0; sx += wq * c0 * c1; sy += wq * c0 * c2; sz += wq * c0 * z;
          sxx += wq * c1 * c1; sxy += wq * c1 * c2; syy += wq * c2 * c2;
          sxz += wq * c1 * z; syz += wq * c2 * z;
        }
        double value = swz / sw;  // inverse-distance average (fallback)
        if (n >= 3) {
          // Cramer's rule for a.
          const double det = s * (sxx * syy - sxy * sxy) - sx * (sx * syy - sxy * sy) +
                             sy * (sx * sxy - sxx * sy);
          const double scale = s * sxx * syy;
          if (std::abs(det) > 1e-9 * scale) {
            value = (sz * (sxx * syy - sxy * sxy) - sx * (sxz * syy - sxy * syz) +
                     sy * (sxz * sxy - sxx * syz)) / det;
          }
        }
        if (inverse) value = value > 0 ? 1.0 / value : zmax;
        value = std::clamp(value, zmin, zmax);
        out_z[x] = self > 0 ? self : static_cast<float>(value);
        if (n == 4 && zmax - zmin <= spread * zmin) out_m[x] = 255;
      }
    }
  };
  if (options_.parallel) cv::parallel_for_(cv::Range(0, h), body, 16);
  else body(cv::Range(0, h));
  return out;
}

}  // namespace hdpv::depth
