#include "report_plots.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include "hdpv/pipeline/report_svg.h"

namespace hdpv::pipeline::report {
namespace {

using Path = std::vector<ReportInput::PathPoint>;
using svg::Num;
constexpr int kWide = 1320;

const ReportInput::PathPoint* AtFrame(const Path& path, int frame) {
  const auto it = std::lower_bound(path.begin(), path.end(), frame,
                                   [](const ReportInput::PathPoint& p, int f) { return p.frame < f; });
  return it != path.end() && it->frame == frame ? &*it : nullptr;
}

Eigen::Vector2d Xy(const Eigen::Vector3d& p) { return p.head<2>(); }

struct Extent {
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  void Add(const Eigen::Vector2d& p) {
    if (!std::isfinite(p.x()) || !std::isfinite(p.y())) return;
    x0 = std::min(x0, p.x()), x1 = std::max(x1, p.x());
    y0 = std::min(y0, p.y()), y1 = std::max(y1, p.y());
  }
  bool Empty() const { return !(x1 >= x0); }
  // Some room around the data, at least 2 m.
  void Pad() {
    const double m = std::max(2.0, 0.03 * std::max(x1 - x0, y1 - y0));
    x0 -= m, x1 += m, y0 -= m, y1 += m;
  }
};

// A top view's plot box: as tall as the data's aspect asks, within limits.
svg::Plot TopViewPlot(const std::string& id, const Extent& e, int right_margin) {
  const double w = kWide - 64 - right_margin;
  const double h = std::clamp(w * (e.y1 - e.y0) / std::max(1e-9, e.x1 - e.x0), 320.0, 820.0);
  svg::Plot plot(id, kWide, static_cast<int>(h) + 30 + 50, 64, right_margin, 30, 50);
  plot.SetRanges(e.x0, e.x1, e.y0, e.y1, true);
  return plot;
}

// Means of per-frame values over bins of consecutive frames, so a series has
// at most kMaxFramePoints points; x is the bin's mean frame index.
struct Series {
  std::vector<double> x, y;
};
Series Binned(const std::vector<ReportInput::Frame>& frames,
              const std::function<double(const ReportInput::Frame&)>& f) {
  Series s;
  const size_t bin = std::max<size_t>(1, (frames.size() + kMaxFramePoints - 1) / kMaxFramePoints);
  for (size_t i = 0; i < frames.size(); i += bin) {
    const size_t end = std::min(frames.size(), i + bin);
    double sx = 0, sy = 0;
    for (size_t k = i; k < end; ++k) sx += frames[k].frame, sy += f(frames[k]);
    s.x.push_back(sx / (end - i));
    s.y.push_back(sy / (end - i));
  }
  return s;
}

std::vector<Eigen::Vector2d> Points(const Series& s) {
  std::vector<Eigen::Vector2d> p;
  for (size_t i = 0; i < s.x.size(); ++i) p.emplace_back(s.x[i], s.y[i]);
  return p;
}

size_t BinSize(const ReportInput& in) {
  return std::max<size_t>(1, (in.frames.size() + kMaxFramePoints - 1) / kMaxFramePoints);
}

// A per-frame plot over the run's frame range.
svg::Plot FramePlot(const std::string& id, const ReportInput& in, double y_max, int height = 230) {
  svg::Plot plot(id, kWide, height);
  const double f0 = in.frames.front().frame, f1 = std::max<double>(in.frames.back().frame, f0 + 1);
  plot.SetRanges(f0, f1, 0, y_max > 0 ? y_max * 1.08 : 1);
  return plot;
}

std::string FrameAxisLabel(const ReportInput& in) {
  const size_t bin = BinSize(in);
  return bin > 1 ? "frame (values are means over " + std::to_string(bin) + " frames)" : "frame";
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(pos));
  const double f = pos - i;
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

std::string LoopTitle(const ReportInput::Loop& l) {
  return "<title>" + std::string(l.closed ? "loop closed" : "loop rejected") + ": frame " +
         std::to_string(l.query_frame) + " to frame " + std::to_string(l.candidate_frame) + ", BoW " +
         Num(l.bow_score, 3) + ", " + std::to_string(l.inliers) + " 3D inliers, " +
         std::to_string(l.pose_inliers) + " pose inliers" +
         (l.closed ? ", moved " + Num(l.correction_m, 2) + " m" : ": " + svg::Escape(l.reason)) + "</title>";
}

}  // namespace

std::string TopView(const ReportInput& in) {
  if (in.path.empty()) return "";
  Extent e;
  for (const auto& p : in.ground_truth) e.Add(Xy(p));
  for (const auto& p : in.path) e.Add(Xy(p.estimate));
  e.Pad();
  svg::Plot plot = TopViewPlot("topview", e, 96);
  double max_error = 0;
  for (const auto& p : in.path) max_error = std::max(max_error, p.error_m);
  if (!(max_error > 0)) max_error = 1;

  std::vector<Eigen::Vector2d> gt;
  for (size_t i : svg::Decimate(in.ground_truth.size(), kMaxPathVertices))
    gt.push_back(Xy(in.ground_truth[i]));
  plot.Raw("<g class='t-gt'>");
  plot.Line(gt, "stroke='#b4b4b4' stroke-width='8' stroke-linejoin='round' stroke-linecap='round'");
  plot.Raw("</g><g class='t-est'>");
  // The estimate as runs of segments of one colour bin each: one path per run.
  constexpr int kBins = 16;
  const std::vector<size_t> idx = svg::Decimate(in.path.size(), kMaxPathVertices);
  for (size_t k = 0; k + 1 < idx.size();) {
    auto bin_of = [&](size_t j) {
      const double err = 0.5 * (in.path[idx[j]].error_m + in.path[idx[j + 1]].error_m);
      return std::min(kBins - 1, static_cast<int>(err / max_error * kBins));
    };
    const int bin = bin_of(k);
    std::vector<Eigen::Vector2d> run = {Xy(in.path[idx[k]].estimate)};
    while (k + 1 < idx.size() && bin_of(k) == bin) run.push_back(Xy(in.path[idx[++k]].estimate));
    plot.Line(run, "stroke='" + svg::Hex(svg::Turbo((bin + 0.5) / kBins)) +
                       "' stroke-width='3' stroke-linejoin='round' stroke-linecap='round'");
  }
  plot.Raw("</g><g class='t-kf'>");
  // Keyframes at least 10 px apart: on a long run every keyframe would merge
  // into a dark line over the error colours.
  std::vector<Eigen::Vector2d> kfs;
  int kf_total = 0;
  for (int f : in.keyframe_frames) {
    const auto* p = AtFrame(in.path, f);
    if (!p) continue;
    ++kf_total;
    const Eigen::Vector2d px(plot.Px(p->estimate.x()), plot.Py(p->estimate.y()));
    if (!kfs.empty() && (Eigen::Vector2d(plot.Px(kfs.back().x()), plot.Py(kfs.back().y())) - px).norm() < 10)
      continue;
    kfs.push_back(Xy(p->estimate));
  }
  plot.Dots(kfs, "#222", 3.2);
  plot.Raw("</g>");
  for (const bool closed : {false, true}) {
    plot.Raw(closed ? "<g class='t-loop'>" : "<g class='t-rej' style='display:none'>");
    // Rejected candidates of a long run can number thousands: the first
    // kMaxRejected are drawn (loops.csv and the table have all).
    constexpr int kMaxRejected = 2000;
    int drawn = 0;
    for (const auto& l : in.loops) {
      if (l.closed != closed || (!closed && drawn >= kMaxRejected)) continue;
      drawn += !closed;
      const auto* q = AtFrame(in.path, l.query_frame);
      const auto* c = AtFrame(in.path, l.candidate_frame);
      if (!q || !c) continue;
      const std::string colour = closed ? kLoopColour : kRejectedColour;
      const double qx = plot.Px(q->estimate.x()), qy = plot.Py(q->estimate.y());
      const double cx = plot.Px(c->estimate.x()), cy = plot.Py(c->estimate.y());
      plot.Raw("<g>" + LoopTitle(l) + "<path class='d' d='M" + Num(qx) + " " + Num(qy) + "L" + Num(cx) + " " +
               Num(cy) + "' stroke='" + colour + "' stroke-width='2.5'" +
               (closed ? "" : " stroke-dasharray='6 4'") + "/><circle cx='" + Num(qx) + "' cy='" + Num(qy) +
               "' r='6' fill='none' stroke='" + colour + "' stroke-width='2'/><circle cx='" + Num(cx) +
               "' cy='" + Num(cy) + "' r='3.5' fill='" + colour + "'/></g>");
    }
    plot.Raw("</g>");
  }
  const Eigen::Vector2d start = Xy(in.path.front().estimate), end = Xy(in.path.back().estimate);
  plot.Raw("<path d='M" + Num(plot.Px(start.x())) + " " + Num(plot.Py(start.y()) - 9) +
           "l7 13h-14z' fill='#111'>"
           "<title>start</title></path><rect x='" +
           Num(plot.Px(end.x()) - 5) + "' y='" + Num(plot.Py(end.y()) - 5) +
           "' width='10' height='10' fill='none' stroke='#111' stroke-width='2'><title>end</title></rect>");
  plot.Axes("x (m, reference frame)", "y (m)");
  plot.ScaleBar();
  plot.ColourBar(0, max_error, "estimate's error (m)");
  plot.Legend(
      {{"ground truth", "#b4b4b4"},
       {"estimate, coloured by error", svg::Hex(svg::Turbo(0.2))},
       {kfs.size() < static_cast<size_t>(kf_total) ? "keyframes (" + std::to_string(kfs.size()) + " of " +
                                                         std::to_string(kf_total) + ", ≥ 10 px apart)"
                                                   : "keyframes",
        "#222", svg::LegendEntry::kDot},
       {"loop closed", kLoopColour},
       {"rejected candidate", kRejectedColour, svg::LegendEntry::kDashed},
       {"▲ start  □ end", "#fff", svg::LegendEntry::kBox}});
  return plot.Render();
}

std::string ErrorAlongPath(const ReportInput& in) {
  if (in.path.size() < 2) return "";
  const eval::Stats& st = in.evaluation.ate.stats;
  svg::Plot plot("ape", kWide, 300, 64, 110);
  plot.SetRanges(in.path.front().distance_m, in.path.back().distance_m, 0, std::max(st.max, 1e-3) * 1.08);
  plot.Raw("<g class='t-loop'>");
  std::vector<double> loops;
  for (const auto& l : in.loops) {
    if (const auto* q = l.closed ? AtFrame(in.path, l.query_frame) : nullptr) loops.push_back(q->distance_m);
  }
  std::string d;
  for (double x : loops)
    d += "M" + Num(plot.Px(x)) + " " + std::to_string(plot.top()) + "V" + std::to_string(plot.bottom_edge());
  if (!d.empty())
    plot.Raw("<path d='" + d + "' stroke='" + std::string(kLoopColour) + "' stroke-opacity='0.5'/>");
  plot.Raw("</g>");
  std::vector<Eigen::Vector2d> pts;
  for (size_t i : svg::Decimate(in.path.size(), kMaxPathVertices)) {
    pts.emplace_back(in.path[i].distance_m, in.path[i].error_m);
  }
  plot.Line(pts, "stroke='#2b59c3' stroke-width='1.4'");
  const struct {
    const char* name;
    double v;
    const char* dash;
  } lines[] = {{"RMSE", st.rmse, "8 4"}, {"mean", st.mean, "2 3"}, {"median", st.median, "10 3 2 3"}};
  const double x0 = in.path.front().distance_m, x1 = in.path.back().distance_m;
  // Labels at the right margin, pushed apart where the statistics are close.
  std::vector<std::pair<double, std::string>> labels;
  for (const auto& l : lines) {
    plot.Line({{x0, l.v}, {x1, l.v}}, "stroke='#333' stroke-dasharray='" + std::string(l.dash) + "'");
    labels.emplace_back(plot.Py(l.v), std::string(l.name) + " " + Num(l.v, 3));
  }
  std::sort(labels.begin(), labels.end());
  for (size_t i = 1; i < labels.size(); ++i)
    labels[i].first = std::max(labels[i].first, labels[i - 1].first + 14);
  for (const auto& [y, text] : labels) {
    plot.RawOver("<text x='" + std::to_string(plot.right_edge() + 6) + "' y='" + Num(y) + "' dy='4'>" + text +
                 "</text>");
  }
  plot.Axes("distance along the reference path (m)", "APE, translation (m)");
  plot.Legend({{"error |p_gt − S p_est| after the " + in.alignment + " alignment", "#2b59c3"},
               {"RMSE", "#333", svg::LegendEntry::kDashed},
               {"loop closed (query frame)", kLoopColour}});
  return plot.Render();
}

std::string PerLength(const ReportInput& in, bool rotation) {
  const eval::KittiResult& k = in.evaluation.kitti;
  if (k.segments.empty()) return "";
  const double unit = rotation ? 180.0 / M_PI : 100.0;
  std::vector<double> lengths;
  std::vector<std::vector<double>> values;
  for (double len : k.lengths) {
    std::vector<double> v;
    for (const auto& s : k.segments) {
      if (s.length == len) v.push_back((rotation ? s.r_err : s.t_err) * unit);
    }
    if (v.empty()) continue;
    lengths.push_back(len);
    values.push_back(std::move(v));
  }
  if (lengths.empty()) return "";
  double y_max = 0,
         spacing = lengths.size() > 1 ? std::numeric_limits<double>::infinity() : std::max(1.0, lengths[0]);
  for (size_t i = 0; i < lengths.size(); ++i) {
    y_max = std::max(y_max, *std::max_element(values[i].begin(), values[i].end()));
    if (i) spacing = std::min(spacing, lengths[i] - lengths[i - 1]);
  }
  svg::Plot plot(rotation ? "rre" : "rte", 650, 300);
  plot.SetRanges(lengths.front() - 0.6 * spacing, lengths.back() + 0.6 * spacing, 0,
                 std::max(y_max, 1e-6) * 1.1);
  const std::string colour = rotation ? "#8c4fb8" : "#2b59c3";
  for (size_t i = 0; i < lengths.size(); ++i) {
    const auto& v = values[i];
    double mean = 0;
    for (double x : v) mean += x;
    mean /= v.size();
    const double q1 = Quantile(v, 0.25), med = Quantile(v, 0.5), q3 = Quantile(v, 0.75);
    const double lo = *std::min_element(v.begin(), v.end()), hi = *std::max_element(v.begin(), v.end());
    const double cx = plot.Px(lengths[i]), half = 0.3 * (plot.Px(spacing) - plot.Px(0));
    const std::string x = Num(cx);
    plot.Raw("<g><title>" + Num(lengths[i], 1) + " m: " + std::to_string(v.size()) + " segments, mean " +
             Num(mean, 4) + ", median " + Num(med, 4) + ", quartiles " + Num(q1, 4) + " – " + Num(q3, 4) +
             ", min " + Num(lo, 4) + ", max " + Num(hi, 4) + "</title><path d='M" + x + " " +
             Num(plot.Py(lo)) + "V" + Num(plot.Py(q1)) + "M" + x + " " + Num(plot.Py(q3)) + "V" +
             Num(plot.Py(hi)) + "M" + Num(cx - half / 2) + " " + Num(plot.Py(lo)) + "h" + Num(half) + "M" +
             Num(cx - half / 2) + " " + Num(plot.Py(hi)) + "h" + Num(half) +
             "' stroke='#444'/><rect class='d' x='" + Num(cx - half) + "' y='" + Num(plot.Py(q3)) +
             "' width='" + Num(2 * half) + "' height='" + Num(std::max(1.0, plot.Py(q1) - plot.Py(q3))) +
             "' fill='" + colour + "' fill-opacity='0.35' stroke='" + colour + "'/><path d='M" +
             Num(cx - half) + " " + Num(plot.Py(med)) + "h" + Num(2 * half) +
             "' stroke='#111' stroke-width='2'/><path d='M" + x + " " + Num(plot.Py(mean) - 5) +
             "l5 5l-5 5l-5 -5z' fill='#111'/><text x='" + x + "' y='" + std::to_string(plot.top() + 14) +
             "' text-anchor='middle' class='small'>n=" + std::to_string(v.size()) + "</text></g>");
  }
  plot.Axes("sub-trajectory length (m)", rotation ? "RRE (deg/m)" : "RTE (%)", 8, 6);
  plot.Legend({{"quartiles, median", colour, svg::LegendEntry::kBox},
               {"◆ mean (the devkit's figure); whiskers min–max", "#fff", svg::LegendEntry::kBox}});
  return plot.Render();
}

std::string TrackingPlot(const ReportInput& in) {
  if (in.frames.empty()) return "";
  const Series features = Binned(in.frames, [](const auto& f) { return f.features; });
  const Series inliers = Binned(in.frames, [](const auto& f) { return f.inliers; });
  const double y_max = std::max(*std::max_element(features.y.begin(), features.y.end()),
                                *std::max_element(inliers.y.begin(), inliers.y.end()));
  svg::Plot plot = FramePlot("tracking", in, y_max, 250);
  plot.Line(Points(features), "stroke='#9a9a9a' stroke-width='1.2'");
  plot.Line(Points(inliers), "stroke='#1f5fd0' stroke-width='1.4'");
  std::vector<double> kf, lost, loops;
  for (const auto& f : in.frames) {
    if (f.keyframe) kf.push_back(f.frame);
    if (f.state == 'l' || f.state == 's') lost.push_back(f.frame);
  }
  for (const auto& l : in.loops) {
    if (l.closed) loops.push_back(l.query_frame);
  }
  std::vector<double> kf_shown;
  for (size_t i : svg::Decimate(kf.size(), kMaxPathVertices)) kf_shown.push_back(kf[i]);
  plot.Rug(kf_shown, "#333", false, 7);
  plot.Rug(lost, kRejectedColour, false, 16);
  plot.Rug(loops, kLoopColour, true, 14);
  plot.Axes(FrameAxisLabel(in), "features per frame");
  plot.Legend(
      {{"ORB features extracted", "#9a9a9a"},
       {"tracked inliers (pose optimisation)", "#1f5fd0"},
       {"| keyframe inserted (" + std::to_string(kf.size()) + ")", "#333", svg::LegendEntry::kBox},
       {"| lost / skipped (" + std::to_string(lost.size()) + ")", kRejectedColour, svg::LegendEntry::kBox},
       {"| loop closed (" + std::to_string(loops.size()) + ")", kLoopColour, svg::LegendEntry::kBox}});
  return plot.Render();
}

std::string DepthSourcePlot(const ReportInput& in) {
  if (in.frames.empty()) return "";
  const Series lidar = Binned(in.frames, [](const auto& f) { return f.depth.lidar; });
  const Series dens = Binned(in.frames, [](const auto& f) { return f.depth.densified; });
  const Series tri = Binned(in.frames, [](const auto& f) { return f.depth.triangulated; });
  const Series all = Binned(in.frames, [](const auto& f) { return f.features; });
  const double y_max = *std::max_element(all.y.begin(), all.y.end());
  svg::Plot plot = FramePlot("depth", in, y_max);
  std::vector<double> zero(lidar.x.size(), 0.0), a = lidar.y, b = a, c = a;
  for (size_t i = 0; i < b.size(); ++i) b[i] += dens.y[i], c[i] = b[i] + tri.y[i];
  plot.Band(lidar.x, zero, a, kLidarColour);
  plot.Band(lidar.x, a, b, kDensifiedColour);
  plot.Band(lidar.x, b, c, kTriangulatedColour);
  plot.Line(Points(all), "stroke='#555' stroke-width='1'");
  plot.Axes(FrameAxisLabel(in), "features per frame");
  plot.Legend({{"LiDAR return in the pixel", kLidarColour, svg::LegendEntry::kBox},
               {"densified (D̂ in OR_t, no return there)", kDensifiedColour, svg::LegendEntry::kBox},
               {"triangulated map point, no D̂ range", kTriangulatedColour, svg::LegendEntry::kBox},
               {"all features", "#555"}});
  return plot.Render();
}

std::string AssociationPlot(const ReportInput& in) {
  if (in.frames.empty() || !(in.theta_m > 0)) return "";
  const Series a = Binned(in.frames, [](const auto& f) { return f.association_a; });
  const Series b = Binned(in.frames, [](const auto& f) { return f.association_b; });
  const Series refused = Binned(in.frames, [](const auto& f) { return f.association_refused; });
  double y_max = 1;
  for (const Series* s : {&a, &b, &refused})
    y_max = std::max(y_max, *std::max_element(s->y.begin(), s->y.end()));
  svg::Plot plot = FramePlot("association", in, y_max);
  plot.Line(Points(refused), "stroke='#b0b0b0' stroke-width='1.2'");
  plot.Line(Points(a), "stroke='" + std::string(kTriangulatedColour) + "' stroke-width='1.4'");
  plot.Line(Points(b), "stroke='" + std::string(kMovedColour) + "' stroke-width='1.4'");
  plot.Axes(FrameAxisLabel(in), "map points per frame");
  plot.Legend({{"moved, policy a (triangulated, never set by depth)", kTriangulatedColour},
               {"moved, policy b (closer than the depth that set it)", kMovedColour},
               {"refused: move ≥ θ = " + Num(in.theta_m, 2) + " m", "#b0b0b0"}});
  return plot.Render();
}

std::string StageTimePlot(const ReportInput& in) {
  if (in.frames.empty() || in.stage_names.empty()) return "";
  static const char* kPalette[] = {"#8c8c8c", "#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd",
                                   "#d62728", "#17becf", "#bcbd22", "#e377c2", "#7f7f7f"};
  std::vector<Series> stages;
  for (size_t s = 0; s < in.stage_names.size(); ++s) {
    stages.push_back(
        Binned(in.frames, [s](const auto& f) { return s < f.stage_ms.size() ? f.stage_ms[s] : 0.0; }));
  }
  std::vector<std::vector<double>> top(stages.size());
  std::vector<double> lower(stages[0].x.size(), 0.0);
  double y_max = 0;
  for (size_t s = 0; s < stages.size(); ++s) {
    top[s] = lower;
    for (size_t i = 0; i < lower.size(); ++i) top[s][i] += stages[s].y[i];
    lower = top[s];
  }
  // The y range follows the 99th percentile of the total so one slow
  // keyframe (a loop's pose graph) does not flatten the rest.
  y_max = Quantile(lower, 0.99);
  const double peak = *std::max_element(lower.begin(), lower.end());
  svg::Plot plot = FramePlot("times", in, std::max(y_max, 1e-3), 260);
  std::vector<double> base(lower.size(), 0.0);
  std::vector<svg::LegendEntry> legend;
  for (size_t s = 0; s < stages.size(); ++s) {
    plot.Band(stages[s].x, base, top[s], kPalette[s % 10]);
    base = top[s];
    legend.push_back({in.stage_names[s], kPalette[s % 10], svg::LegendEntry::kBox});
  }
  plot.Axes(FrameAxisLabel(in) + (peak > y_max * 1.08 ? "; peaks up to " + Num(peak, 0) + " ms clipped" : ""),
            "ms per frame (stacked)");
  plot.Legend(legend);
  return plot.Render();
}

std::string MapView(const ReportInput& in) {
  if (in.map_points.empty()) return "";
  Extent e;
  for (const auto& p : in.path) e.Add(Xy(p.estimate));
  // Far outliers (points at the range limit) would shrink the street to a
  // line: the view keeps the central 99.5 % of the points.
  std::vector<double> xs, ys;
  for (const auto& p : in.map_points) xs.push_back(p.x), ys.push_back(p.y);
  e.Add({Quantile(xs, 0.0025), Quantile(ys, 0.0025)});
  e.Add({Quantile(xs, 0.9975), Quantile(ys, 0.9975)});
  e.Pad();
  svg::Plot plot = TopViewPlot("map", e, 24);
  std::vector<Eigen::Vector2d> pts[3];
  size_t count[3] = {0, 0, 0};
  for (const auto& p : in.map_points) ++count[static_cast<int>(p.provenance)];
  for (size_t i : svg::Decimate(in.map_points.size(), kMaxMapPoints)) {
    const auto& p = in.map_points[i];
    pts[static_cast<int>(p.provenance)].emplace_back(p.x, p.y);
  }
  const char* colours[] = {kLidarColour, kTriangulatedColour, kMovedColour};
  // Triangulated points first: the most numerous and the noisiest, they
  // would hide the depth points' facades.
  for (int k : {1, 0, 2}) {
    plot.Raw("<g class='t-m" + std::to_string(k) + "'>");
    plot.Dots(pts[k], colours[k], 2.0);
    plot.Raw("</g>");
  }
  std::vector<Eigen::Vector2d> path;
  for (size_t i : svg::Decimate(in.path.size(), kMaxPathVertices)) path.push_back(Xy(in.path[i].estimate));
  plot.Raw("<g class='t-mpath'>");
  plot.Line(path, "stroke='#222' stroke-width='1' stroke-opacity='0.7'");
  plot.Raw("</g>");
  plot.Axes("x (m)", "y (m)");
  plot.ScaleBar();
  const size_t shown = pts[0].size() + pts[1].size() + pts[2].size();
  plot.Legend(
      {{"created from depth (" + std::to_string(count[0]) + ")", kLidarColour, svg::LegendEntry::kDot},
       {"triangulated (" + std::to_string(count[1]) + ")", kTriangulatedColour, svg::LegendEntry::kDot},
       {"moved by depth association (" + std::to_string(count[2]) + ")", kMovedColour,
        svg::LegendEntry::kDot},
       {"trajectory", "#222"},
       {shown < in.map_points.size()
            ? "every " + std::to_string((in.map_points.size() + kMaxMapPoints - 1) / kMaxMapPoints) +
                  "th point drawn"
            : "all points drawn",
        "#fff", svg::LegendEntry::kBox}});
  return plot.Render();
}

}  // namespace hdpv::pipeline::report
