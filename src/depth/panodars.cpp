#include "hdpv/depth/panodars.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <memory>
#include <numeric>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "hdpv/core/data_dir.h"
#include "hdpv/core/error.h"
#include "hdpv/depth/delaunay.h"
#include "hdpv/depth/depth_accuracy.h"

namespace hdpv::depth {
namespace {

using Clock = std::chrono::steady_clock;
double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// Delaunay over the panorama with the columns near the seam copied to the
// other side, so triangles connect returns across it. Sites are continuous
// panorama coordinates with pixel centres at integers (OpenCV's convention);
// domain column = panorama column + wrap, domain row = panorama row - r0,
// r0 one row above the sites' first pixel row (a sub-pixel site lies up to
// half a pixel beyond its pixel's centre).
class WrappedDelaunay {
 public:
  // Sites with pixel rows in [row_min, row_max] of a width x height panorama.
  WrappedDelaunay(const std::vector<cv::Point2f>& pts, int width, int height, int row_min, int row_max,
                  int wrap, double max_edge) {
    wrap_ = std::min(wrap, width);
    r0_ = std::max(0, row_min - 1);
    const int r0 = r0_, rows = std::min(height - 1, row_max + 1) - r0 + 1;
    const cv::Size domain(width + 2 * wrap_, rows);
    std::vector<cv::Point2f> sites;
    for (size_t i = 0; i < pts.size(); ++i) {
      const float y = std::clamp(pts[i].y - static_cast<float>(r0), 0.f, static_cast<float>(rows - 1));
      auto add = [&](float x) {
        // A return in the left half of column 0 lies left of its centre: with
        // no wrap there is no domain for it, so it sits on the border.
        sites.emplace_back(std::clamp(x, 0.f, static_cast<float>(domain.width - 1)), y);
        source_.push_back(static_cast<int>(i));
      };
      const float x = pts[i].x;
      add(x + static_cast<float>(wrap_));
      if (x < static_cast<float>(wrap_) - 0.5f) add(x + static_cast<float>(width + wrap_));
      if (x >= static_cast<float>(width - wrap_) - 0.5f) add(x - static_cast<float>(width - wrap_));
    }
    interp_ = std::make_unique<DelaunayInterpolator>(sites, domain, max_edge);
  }
  Barycentric At(int col, int row) const { return interp_->At(col + wrap_, row - r0_); }
  // Weights at a continuous point, in the triangle of its nearest pixel.
  Barycentric AtPoint(float x, float y) const {
    return interp_->AtPoint(x + static_cast<float>(wrap_), y - static_cast<float>(r0_));
  }
  int Source(int site) const { return source_[static_cast<size_t>(site)]; }  // index into the input points
  // Per-input values -> per-site values.
  void Expand(const std::vector<float>& v, std::vector<float>* out) const {
    out->resize(source_.size());
    for (size_t k = 0; k < source_.size(); ++k) (*out)[k] = v[source_[k]];
  }

 private:
  int wrap_ = 0, r0_ = 0;
  std::vector<int> source_;
  std::unique_ptr<DelaunayInterpolator> interp_;
};

// Linear taps from a destination pixel to a source grid (cv::resize's
// half-pixel mapping, clamped at the borders).
struct Tap {
  int i0, i1;
  float w1;
};
std::vector<Tap> Taps(int dst_size, int src_size) {
  std::vector<Tap> t(dst_size);
  for (int d = 0; d < dst_size; ++d) {
    float s = (d + 0.5f) * static_cast<float>(src_size) / static_cast<float>(dst_size) - 0.5f;
    s = std::clamp(s, 0.f, static_cast<float>(src_size - 1));
    const int i0 = static_cast<int>(s);
    t[d] = {i0, std::min(i0 + 1, src_size - 1), s - static_cast<float>(i0)};
  }
  return t;
}

// The network's view of the frame: the rows around the LiDAR, wrapped.
struct Strip {
  int r0 = 0, r1 = 0, wrap = 0, width = 0;  // panorama rows [r0, r1), width W
  std::vector<Tap> tx, ty;                  // crop pixel -> head output
  int out_cols = 0;
  float Sample(const Tensor& out, int pano_row, int pano_col) const {
    const Tap& a = ty[pano_row - r0];
    const Tap& b = tx[pano_col + wrap];
    const float* d = out.data.data();  // 1 channel: contiguous
    const float top = (1 - b.w1) * d[a.i0 * out_cols + b.i0] + b.w1 * d[a.i0 * out_cols + b.i1];
    const float bot = (1 - b.w1) * d[a.i1 * out_cols + b.i0] + b.w1 * d[a.i1 * out_cols + b.i1];
    return (1 - a.w1) * top + a.w1 * bot;
  }
  void MarkTaps(int pano_row, int pano_col, cv::Mat* need) const {
    const Tap& a = ty[pano_row - r0];
    const Tap& b = tx[pano_col + wrap];
    for (int r : {a.i0, a.i1})
      for (int c : {b.i0, b.i1}) need->at<uint8_t>(r, c) = 1;
  }
  // The 4 panorama pixels around a continuous point (centres at integers) and
  // their bilinear weights; columns wrap, rows clamp to the strip.
  struct Quad {
    int row[2], col[2];
    float wy, wx;
  };
  Quad Around(cv::Point2f p) const {
    Quad q;
    const float fy = std::floor(p.y), fx = std::floor(p.x);
    q.wy = p.y - fy;
    q.wx = p.x - fx;
    const int y0 = static_cast<int>(fy), x0 = static_cast<int>(fx);
    q.row[0] = std::clamp(y0, r0, r1 - 1);
    q.row[1] = std::clamp(y0 + 1, r0, r1 - 1);
    q.col[0] = (x0 % width + width) % width;
    q.col[1] = (x0 + 1) % width;
    return q;
  }
  float SampleAt(const Tensor& out, cv::Point2f p) const {
    const Quad q = Around(p);
    const float top = (1 - q.wx) * Sample(out, q.row[0], q.col[0]) + q.wx * Sample(out, q.row[0], q.col[1]);
    const float bot = (1 - q.wx) * Sample(out, q.row[1], q.col[0]) + q.wx * Sample(out, q.row[1], q.col[1]);
    return (1 - q.wy) * top + q.wy * bot;
  }
  void MarkTapsAt(cv::Point2f p, cv::Mat* need) const {
    const Quad q = Around(p);
    for (int r : q.row)
      for (int c : q.col) MarkTaps(r, c, need);
  }
};

// Where a return's site is: its exact projection (pixel centres at integers)
// or, with subpixel off, the centre of its pixel.
cv::Point2f SitePoint(const DepthSample& s, bool subpixel) {
  return subpixel ? cv::Point2f(s.uv.x() - 0.5f, s.uv.y() - 0.5f)
                  : cv::Point2f(static_cast<float>(s.col), static_cast<float>(s.row));
}

cv::Mat StripDepth(const Strip& s, const Tensor& out, cv::Size size) {
  cv::Mat d(size, CV_32F, cv::Scalar(0));
  for (int r = s.r0; r < s.r1; ++r) {
    float* p = d.ptr<float>(r);
    for (int c = 0; c < size.width; ++c) p[c] = s.Sample(out, r, c);
  }
  return d;
}

Tensor Modulate(const Tensor& f, const Eigen::VectorXd& x, const Eigen::VectorXf& sigma) {
  const int c = f.channels;
  Tensor y = f;
  const Eigen::ArrayXf scale = (1.0 + x.head(c).array()).cast<float>();
  const Eigen::ArrayXf bias = x.tail(c).cast<float>().array() * sigma.array();
  y.data = (f.data.array().colwise() * scale).colwise() + bias;
  return y;
}

// The first return (row-major) of every cell x cell block: Subdiv2D costs
// microseconds per site, and returns along a scan line are ~1 px apart.
SparseDepth Thin(const SparseDepth& in, int cell) {
  if (cell <= 1) return in;
  SparseDepth out;
  out.camera = in.camera;
  out.range = in.range;
  const int cols = (in.range.cols + cell - 1) / cell;
  std::vector<uint8_t> taken(static_cast<size_t>(cols) * ((in.range.rows + cell - 1) / cell), 0);
  for (const DepthSample& s : in.samples) {
    uint8_t& t = taken[static_cast<size_t>(s.row / cell) * cols + s.col / cell];
    if (t) continue;
    t = 1;
    out.samples.push_back(s);
  }
  return out;
}

}  // namespace

void PanoDarsOptions::Check() const {
  core::CheckOption(!model.empty(), "model", "must name a weight file");
  core::CheckOption(stages == 1 || stages == 2, "stages", "must be 1 or 2");
  core::CheckOption(net_scale > 0 && net_scale <= 4, "net_scale", "must be in (0, 4]");
  core::CheckOption(margin_px >= 0, "margin_px", "must be >= 0");
  core::CheckOption(wrap_px >= 0, "wrap_px", "must be >= 0");
  core::CheckOption(max_edge_px > 0, "max_edge_px", "must be > 0");
  core::CheckOption(site_cell_px >= 1 && site_cell_px <= 16, "site_cell_px", "must be in [1, 16]");
  core::CheckOption(max_relative_spread >= 0 && max_relative_spread < 10, "max_relative_spread",
                    "must be in [0, 10)");
  core::CheckOption(holdout_every >= 2, "holdout_every", "must be >= 2");
  core::CheckOption(pso_max_sites >= 3, "pso_max_sites", "must be >= 3");
  core::CheckOption(pso_max_holdout >= 1, "pso_max_holdout", "must be >= 1");
  core::CheckSection("pso", pso);
}

cv::Mat CorrectWithDelaunay(const cv::Mat& network_range, const SparseDepth& sparse,
                            const CorrectionOptions& options, cv::Mat* or_mask) {
  const bool subpixel = options.subpixel;
  HDPV_CHECK(network_range.type() == CV_32F && network_range.size() == sparse.range.size(),
             "network depth must be CV_32F of the sparse depth's size");
  cv::Mat out(network_range.size(), CV_32F, cv::Scalar(0));
  if (or_mask) *or_mask = cv::Mat(network_range.size(), CV_8U, cv::Scalar(0));
  std::vector<cv::Point2f> px;
  std::vector<float> offset, lidar, net;
  int rmin = network_range.rows, rmax = -1;
  // The network where a return was measured: bilinear between pixel centres
  // holding network depth, as features sample a densified image.
  const DenseDepth network{sparse.camera, network_range, network_range > 0};
  for (const DepthSample& s : sparse.samples) {
    const cv::Point2f p = SitePoint(s, subpixel);
    const float d =
        subpixel ? SampleDepth(network, s.uv.cast<double>()) : network_range.at<float>(s.row, s.col);
    if (!(d > 0) || !(s.range_m > 0)) continue;
    px.push_back(p);
    offset.push_back(s.range_m - d);  // d^s - d: moves the network onto the LiDAR
    lidar.push_back(s.range_m);
    net.push_back(d);
    rmin = std::min(rmin, s.row);
    rmax = std::max(rmax, s.row);
  }
  if (px.size() < 3) return out;
  const WrappedDelaunay q(px, network_range.cols, network_range.rows, rmin, rmax, options.wrap_px,
                          options.max_edge_px);
  std::vector<float> site_offset, site_lidar, site_net;
  q.Expand(offset, &site_offset);
  q.Expand(lidar, &site_lidar);
  q.Expand(net, &site_net);
  const float spread = static_cast<float>(options.max_relative_spread);
  const bool pick = options.network_picks_edge_side;
  auto rows = [&](const cv::Range& range) {
    for (int r = range.start; r < range.end; ++r) {
      const float* n = network_range.ptr<float>(r);
      float* o = out.ptr<float>(r);
      uint8_t* m = or_mask ? or_mask->ptr<uint8_t>(r) : nullptr;
      for (int c = 0; c < network_range.cols; ++c) {
        const Barycentric b = q.At(c, r);
        if (!b.valid() || !(n[c] > 0)) continue;
        if (spread > 0) {
          const float r0 = site_lidar[b.site[0]], r1 = site_lidar[b.site[1]], r2 = site_lidar[b.site[2]];
          const float lo = std::min({r0, r1, r2}), hi = std::max({r0, r1, r2});
          if (hi - lo > spread * lo) {
            if (!pick) continue;
            int best = b.site[0];
            for (int k : b.site)
              if (std::abs(site_net[k] - n[c]) < std::abs(site_net[best] - n[c])) best = k;
            if (std::abs(site_net[best] - n[c]) > spread * site_net[best]) continue;
            o[c] = std::max(0.f, n[c] + site_offset[best]);
            if (m) m[c] = 255;
            continue;
          }
        }
        o[c] = std::max(0.f, n[c] + b.Apply(site_offset));
        if (m) m[c] = 255;
      }
    }
  };
  cv::parallel_for_(cv::Range(rmin, rmax + 1), rows, 8);
  return out;
}

PanoDarsDensifier::PanoDarsDensifier(const Options& options) : options_(options) {
  options_.Check();
  // Relative names resolve against the data folder too (core/data_dir.h).
  net_ = Cnn::Load(core::ResolveDataPath(options_.model).string());
}

PanoDarsDensifier::PanoDarsDensifier(const Options& options, Cnn net)
    : options_(options), net_(std::move(net)) {
  options_.Check();
  HDPV_CHECK(!net_.empty(), "empty network");
}

DenseDepth PanoDarsDensifier::Densify(const cv::Mat& image_bgr, const SparseDepth& sparse) {
  return Run(image_bgr, sparse, /*intermediates=*/false).depth;
}

namespace {

// Pixel options are given for a 1024-px-wide panorama (the network's
// training resolution in px/deg at net_scale 0.5) and scale with the width,
// so a 2000- or 8000-px panorama gets the same angular sizes.
struct WidthScaled {
  int site_cell = 1, margin = 0, wrap_px = 0;
  double max_edge = 0, net_scale = 0;
  CorrectionOptions correction;
};

WidthScaled ScaleToWidth(const PanoDarsOptions& o, int cols) {
  const double k = cols / 1024.0;
  auto px = [k](double v) { return v * k; };
  WidthScaled ws;
  ws.site_cell = std::clamp(static_cast<int>(std::lround(px(o.site_cell_px))), 1, 64);
  ws.margin = static_cast<int>(std::lround(px(o.margin_px)));
  ws.wrap_px = static_cast<int>(std::lround(px(o.wrap_px)));
  ws.max_edge = px(o.max_edge_px);
  ws.net_scale = o.net_scale / k;
  ws.correction.max_edge_px = ws.max_edge;
  ws.correction.wrap_px = ws.wrap_px;
  ws.correction.max_relative_spread = o.max_relative_spread;
  ws.correction.network_picks_edge_side = o.network_picks_edge_side;
  ws.correction.subpixel = o.subpixel_sites;
  return ws;
}

// The network on the strip of panorama rows [rmin, rmax] (the LiDAR's) plus
// a margin, wrapped across the seam, at the network's scale.
struct NetworkPass {
  Strip strip;
  Tensor features;  // G(I)
  Tensor head;      // H(G(I))
};

NetworkPass RunOnStrip(const Cnn& net, const cv::Mat& image_bgr, int rmin, int rmax, const WidthScaled& ws) {
  const cv::Size size = image_bgr.size();
  NetworkPass pass;
  Strip& strip = pass.strip;
  strip.r0 = std::max(0, rmin - ws.margin);
  strip.r1 = std::min(size.height, rmax + 1 + ws.margin);
  strip.wrap = std::min(ws.wrap_px, size.width);
  strip.width = size.width;
  cv::Mat crop;
  cv::copyMakeBorder(image_bgr.rowRange(strip.r0, strip.r1), crop, 0, 0, strip.wrap, strip.wrap,
                     cv::BORDER_WRAP | cv::BORDER_ISOLATED);
  const int stride = net.body_stride();
  auto net_len = [&](int n) {
    return std::max(stride, static_cast<int>(std::lround(n * ws.net_scale / stride)) * stride);
  };
  cv::Mat net_in;
  cv::resize(crop, net_in, cv::Size(net_len(crop.cols), net_len(crop.rows)), 0, 0, cv::INTER_AREA);
  pass.features = net.Body(net.Preprocess(net_in));
  pass.head = net.Head(pass.features);
  strip.tx = Taps(crop.cols, pass.head.cols);
  strip.ty = Taps(crop.rows, pass.head.rows);
  strip.out_cols = pass.head.cols;
  return pass;
}

// Stage 2's loss terms. Hold-out split (seeded): every k-th of a shuffled
// order is scored, the rest (a bounded subset) is used for the correction
// inside the loss. A held-out return's corrected depth reads only the
// offsets at the three vertices of its triangle, so the loss needs the
// network at those vertices and at the held-out returns, nothing else.
struct LossTerms {
  struct Scored {
    size_t sample;
    std::array<int, 3> vertex;  // into `active`
    std::array<float, 3> weight;
  };
  std::vector<size_t> active;  // returns whose offsets the scored ones read
  std::vector<Scored> scored;  // held-out returns inside a triangle
};

LossTerms BuildLossTerms(const SparseDepth& sparse, const PanoDarsOptions& o, const WidthScaled& ws, int rmin,
                         int rmax) {
  const size_t n = sparse.samples.size();
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t{0});
  std::mt19937_64 rng(o.seed);
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<size_t> held, used;
  for (size_t k = 0; k < n; ++k) {
    if (k % o.holdout_every == 0) {
      if (held.size() < static_cast<size_t>(o.pso_max_holdout)) held.push_back(order[k]);
    } else if (used.size() < static_cast<size_t>(o.pso_max_sites)) {
      used.push_back(order[k]);
    }
  }
  const bool sub = o.subpixel_sites;
  std::vector<cv::Point2f> used_px;
  for (size_t i : used) used_px.push_back(SitePoint(sparse.samples[i], sub));
  const cv::Size size = sparse.range.size();
  const WrappedDelaunay q(used_px, size.width, size.height, rmin, rmax, ws.wrap_px, ws.max_edge);
  LossTerms t;
  std::vector<int> slot(used.size(), -1);
  for (size_t i : held) {
    const cv::Point2f p = SitePoint(sparse.samples[i], sub);
    const Barycentric b = sub ? q.AtPoint(p.x, p.y) : q.At(sparse.samples[i].col, sparse.samples[i].row);
    if (!b.valid()) continue;
    LossTerms::Scored sc{i, {}, b.weight};
    for (int k = 0; k < 3; ++k) {
      const int u = q.Source(b.site[k]);
      if (slot[u] < 0) {
        slot[u] = static_cast<int>(t.active.size());
        t.active.push_back(used[u]);
      }
      sc.vertex[k] = slot[u];
    }
    t.scored.push_back(sc);
  }
  return t;
}

// Stage 2: PSO over channel-wise scales and biases of G(I), minimising the
// held-out returns' error after correction; returns the network depth with
// the best modulation.
cv::Mat SearchModulation(const Cnn& net, const NetworkPass& pass, const SparseDepth& sparse,
                         const PanoDarsOptions& o, const WidthScaled& ws, int rmin, int rmax,
                         PanoDarsTimings* timings) {
  const Strip& strip = pass.strip;
  const Tensor& features = pass.features;
  const bool sub = o.subpixel_sites;
  const LossTerms terms = BuildLossTerms(sparse, o, ws, rmin, rmax);
  cv::Mat need(pass.head.rows, pass.head.cols, CV_8U, cv::Scalar(0));
  auto mark = [&](size_t i) {
    const DepthSample& s = sparse.samples[i];
    if (sub)
      strip.MarkTapsAt(SitePoint(s, true), &need);
    else
      strip.MarkTaps(s.row, s.col, &need);
  };
  auto net_at = [&](const Tensor& out, size_t i) {
    const DepthSample& s = sparse.samples[i];
    return sub ? strip.SampleAt(out, SitePoint(s, true)) : strip.Sample(out, s.row, s.col);
  };
  for (size_t i : terms.active) mark(i);
  for (const LossTerms::Scored& sc : terms.scored) mark(sc.sample);
  const HeadPlan plan = net.PlanHead(features.rows, features.cols, need);
  // Biases are searched in units of each channel's spread so one box fits all.
  const int c = features.channels;
  Eigen::VectorXf sigma(c);
  for (int k = 0; k < c; ++k) {
    const Eigen::ArrayXf row = features.data.row(k).array();
    sigma(k) = std::max(1e-3f, std::sqrt((row - row.mean()).square().mean()));
  }
  // Pure (no shared state): PSO evaluates a sweep's particles in parallel.
  auto loss = [&](const Eigen::VectorXd& x) {
    if (terms.scored.empty()) return 0.0;
    const Tensor out = net.HeadMasked(Modulate(features, x, sigma), plan);
    std::vector<float> offset(terms.active.size());
    for (size_t k = 0; k < terms.active.size(); ++k)
      offset[k] = sparse.samples[terms.active[k]].range_m - net_at(out, terms.active[k]);
    double sum = 0;
    for (const LossTerms::Scored& sc : terms.scored) {
      const DepthSample& s = sparse.samples[sc.sample];
      float corrected = net_at(out, sc.sample);
      for (int k = 0; k < 3; ++k) corrected += sc.weight[k] * offset[sc.vertex[k]];
      sum += std::abs(corrected - s.range_m);
    }
    return sum / static_cast<double>(terms.scored.size());
  };
  timings->pso_loss_initial = loss(Eigen::VectorXd::Zero(2 * c));
  const PsoResult best = MinimizePso(loss, 2 * c, o.pso, /*parallel=*/true);
  timings->pso_evaluations = best.evaluations + 1;
  timings->pso_loss_final = best.best_cost;
  return StripDepth(strip, net.Head(Modulate(features, best.best_x, sigma)), sparse.range.size());
}

}  // namespace

PanoDarsResult PanoDarsDensifier::Run(const cv::Mat& image_bgr, const SparseDepth& all,
                                      bool intermediates) const {
  const auto t0 = Clock::now();
  const WidthScaled ws = ScaleToWidth(options_, all.range.cols);
  const SparseDepth sparse = Thin(all, ws.site_cell);
  const cv::Size size = sparse.range.size();
  HDPV_CHECK(image_bgr.type() == CV_8UC3 && image_bgr.size() == size,
             "PanoDARS needs the BGR panorama of the sparse depth's size, got " << image_bgr.size());
  PanoDarsResult res;
  res.depth.camera = sparse.camera;
  res.depth.range = cv::Mat(size, CV_32F, cv::Scalar(0));
  res.depth.or_mask = cv::Mat(size, CV_8U, cv::Scalar(0));
  res.network = res.depth.range.clone();
  if (intermediates || options_.stages == 1) res.stage1 = res.depth.range.clone();  // else empty (see Run)
  if (sparse.samples.size() < 3) return res;

  int rmin = size.height, rmax = -1;  // the LiDAR rows
  for (const DepthSample& s : sparse.samples) {
    rmin = std::min(rmin, s.row);
    rmax = std::max(rmax, s.row);
  }
  const NetworkPass pass = RunOnStrip(net_, image_bgr, rmin, rmax, ws);
  res.network = StripDepth(pass.strip, pass.head, size);
  const auto t1 = Clock::now();
  res.timings.network_ms = Ms(t0, t1);

  cv::Mat or_mask;
  if (options_.stages == 1 || intermediates) {
    res.stage1 = CorrectWithDelaunay(res.network, sparse, ws.correction, &or_mask);
  }  // else stage 2 replaces it; computing it would cost a Delaunay correction
  const auto t2 = Clock::now();
  res.timings.stage1_ms = Ms(t1, t2);
  cv::Mat final_depth = res.stage1, final_network = res.network;
  if (options_.stages == 2) {
    final_network = SearchModulation(net_, pass, sparse, options_, ws, rmin, rmax, &res.timings);
    const auto t3 = Clock::now();
    res.timings.stage2_ms = Ms(t2, t3);
    res.stage2 = CorrectWithDelaunay(final_network, sparse, ws.correction, &or_mask);
    final_depth = res.stage2;
    // Stage 1 is the correction that makes the output; the preview of the
    // unmodified network's correction (intermediates) is in total_ms only.
    res.timings.stage1_ms = Ms(t3, Clock::now());
  }

  // OR_t gets the corrected depth; the rest of the strip keeps the (untrusted) network depth.
  final_network.copyTo(res.depth.range);
  final_depth.copyTo(res.depth.range, or_mask);
  res.depth.or_mask = or_mask;
  res.timings.total_ms = Ms(t0, Clock::now());
  return res;
}

}  // namespace hdpv::depth
