#include "hdpv/pipeline/report.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace hdpv::pipeline {
namespace {

std::string Escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '&': o += "&amp;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

// Polyline points of (x, y) mapped into a w x h box with a margin, same scale on both axes.
struct Box {
  double x0, y0, scale;
  int w, h, m;
  std::string Pt(double x, double y) const {
    std::ostringstream s;
    s.precision(5);
    s << m + (x - x0) * scale << "," << h - m - (y - y0) * scale << " ";
    return s.str();
  }
};

Box FitBox(const std::vector<Eigen::Vector2d>& pts, int w, int h, int m, bool equal_axes) {
  Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
  for (const auto& p : pts) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector2d span = (hi - lo).cwiseMax(Eigen::Vector2d(1e-6, 1e-6));
  const double sx = (w - 2 * m) / span.x(), sy = (h - 2 * m) / span.y();
  Box b{lo.x(), lo.y(), equal_axes ? std::min(sx, sy) : sx, w, h, m};
  return b;
}

std::string TopView(const io::Trajectory& gt, const io::Trajectory& est) {
  std::vector<Eigen::Vector2d> all;
  for (const auto& p : gt) all.push_back(p.world_from_cam.translation.head<2>());
  for (const auto& p : est) all.push_back(p.world_from_cam.translation.head<2>());
  if (all.empty()) return "<p>no poses</p>";
  const Box b = FitBox(all, 640, 480, 20, true);
  std::ostringstream s;
  s << "<svg width='640' height='480' style='background:#fafafa;border:1px solid #ccc'>";
  for (int k = 0; k < 2; ++k) {
    const io::Trajectory& t = k == 0 ? gt : est;
    s << "<polyline fill='none' stroke='" << (k == 0 ? "#333" : "#d33") << "' stroke-width='"
      << (k == 0 ? 2 : 1.5) << "' points='";
    for (const auto& p : t) s << b.Pt(p.world_from_cam.translation.x(), p.world_from_cam.translation.y());
    s << "'/>";
  }
  s << "<text x='30' y='20' font-size='12' fill='#333'>ground truth</text>"
    << "<text x='130' y='20' font-size='12' fill='#d33'>estimate (aligned)</text></svg>";
  return s.str();
}

std::string ErrorPlot(const eval::EvalResult& r) {
  const auto& d = r.path_distance_m;
  const auto& e = r.ate.errors;
  if (d.empty() || d.size() != e.size()) return "<p>no per-frame errors</p>";
  std::vector<Eigen::Vector2d> pts;
  for (size_t i = 0; i < d.size(); ++i) pts.emplace_back(d[i], e[i]);
  pts.emplace_back(d.front(), 0.0);
  const Box b = FitBox(pts, 640, 240, 30, false);
  const double ymax = *std::max_element(e.begin(), e.end());
  Box by = b;
  by.scale = (240 - 60) / std::max(ymax, 1e-6);
  std::ostringstream s;
  s << "<svg width='640' height='240' style='background:#fafafa;border:1px solid #ccc'>"
    << "<polyline fill='none' stroke='#36c' stroke-width='1.5' points='";
  for (size_t i = 0; i < d.size(); ++i) {
    s << 30 + (d[i] - b.x0) * b.scale << "," << 240 - 30 - e[i] * by.scale << " ";
  }
  s.precision(3);
  s << "'/><text x='35' y='20' font-size='12'>max " << ymax << " m</text>"
    << "<text x='500' y='232' font-size='12'>path distance " << d.back() << " m</text></svg>";
  return s.str();
}

}  // namespace

std::string RenderReportHtml(const ReportInput& in) {
  std::ostringstream s;
  s << "<!doctype html><html><head><meta charset='utf-8'><title>" << Escape(in.title) << "</title>"
    << "<style>body{font-family:sans-serif;margin:2em;max-width:1000px}table{border-collapse:collapse}"
       "td,th{border:1px solid #ccc;padding:3px 8px;text-align:left}pre{background:#f4f4f4;padding:1em;"
       "max-height:300px;overflow:auto}</style></head><body>"
    << "<h1>" << Escape(in.title) << "</h1><h2>Metrics</h2><table>";
  for (const auto& [k, v] : in.metrics) s << "<tr><th>" << Escape(k) << "</th><td>" << Escape(v) << "</td></tr>";
  s << "</table><h2>Top view</h2>" << TopView(in.ground_truth, in.estimate_aligned)
    << "<h2>Translation error along the path (after alignment)</h2>" << ErrorPlot(in.evaluation)
    << "<h2>Per-stage time (mean ms per frame)</h2><table>";
  s.precision(4);
  for (const auto& [k, v] : in.stage_ms) s << "<tr><th>" << Escape(k) << "</th><td>" << v << "</td></tr>";
  s << "</table>";
  if (!in.ego_mask_jpeg_base64.empty()) {
    s << "<h2>Ego-vehicle mask</h2><p>" << Escape(in.ego_mask_caption)
      << "</p><img style=\"max-width:100%\" alt=\"ego-vehicle mask\" src=\"data:image/jpeg;base64,"
      << in.ego_mask_jpeg_base64 << "\">";
  }
  s << "<h2>Effective configuration</h2><pre>" << Escape(in.config_yaml) << "</pre></body></html>\n";
  return s.str();
}

}  // namespace hdpv::pipeline
