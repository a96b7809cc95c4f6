#include "hdpv/pipeline/report_svg.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace hdpv::pipeline::svg {

std::string Num(double v, int decimals) {
  if (!std::isfinite(v)) return "0";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  std::string s = buf;
  if (s.find('.') != std::string::npos) {
    while (s.back() == '0') s.pop_back();
    if (s.back() == '.') s.pop_back();
  }
  if (s == "-0") s = "0";
  return s;
}

std::string Escape(const std::string& s) {
  std::string o;
  o.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '&':
        o += "&amp;";
        break;
      case '"':
        o += "&quot;";
        break;
      case '\'':
        o += "&#39;";
        break;
      default:
        o += c;
    }
  }
  return o;
}

Ticks NiceTicks(double lo, double hi, int target) {
  Ticks t;
  if (!std::isfinite(lo) || !std::isfinite(hi)) return t;
  if (hi < lo) std::swap(lo, hi);
  if (hi - lo < 1e-12) {
    lo -= 0.5;
    hi += 0.5;
  }
  const double raw = (hi - lo) / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double norm = raw / mag;
  t.step = (norm < 1.5 ? 1 : norm < 3 ? 2 : norm < 7 ? 5 : 10) * mag;
  for (double k = std::ceil(lo / t.step - 1e-9); k * t.step <= hi + 1e-9 * t.step; k += 1) {
    t.values.push_back(k * t.step);
  }
  return t;
}

std::string TickLabel(double v, double step) {
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  return Num(v, decimals);
}

double NiceLength(double at_most) {
  if (!(at_most > 0)) return 1;
  const double mag = std::pow(10.0, std::floor(std::log10(at_most)));
  for (double m : {5.0, 2.0, 1.0}) {
    if (m * mag <= at_most * (1 + 1e-12)) return m * mag;
  }
  return mag;
}

std::array<std::uint8_t, 3> Turbo(double t) {
  t = std::clamp(t, 0.0, 1.0);
  const double r =
      0.13572138 +
      t * (4.61539260 + t * (-42.66032258 + t * (132.13108234 + t * (-152.94239396 + t * 59.28637943))));
  const double g =
      0.09140261 +
      t * (2.19418839 + t * (4.84296658 + t * (-14.18503333 + t * (4.27729857 + t * 2.82956604))));
  const double b =
      0.10667330 +
      t * (12.64194608 + t * (-60.58204836 + t * (110.36276771 + t * (-89.90310912 + t * 27.34824973))));
  auto byte = [](double v) { return static_cast<std::uint8_t>(std::lround(255 * std::clamp(v, 0.0, 1.0))); };
  return {byte(r), byte(g), byte(b)};
}

std::string Hex(const std::array<std::uint8_t, 3>& rgb) {
  char buf[8];
  std::snprintf(buf, sizeof(buf), "#%02x%02x%02x", rgb[0], rgb[1], rgb[2]);
  return buf;
}

std::vector<size_t> Decimate(size_t n, size_t max_points) {
  std::vector<size_t> out;
  if (n == 0) return out;
  const size_t step = std::max<size_t>(1, (n + max_points - 1) / std::max<size_t>(1, max_points));
  for (size_t i = 0; i < n; i += step) out.push_back(i);
  if (out.back() != n - 1) out.push_back(n - 1);
  return out;
}

Plot::Plot(std::string id, int width, int height, int left, int right, int top, int bottom)
    : id_(std::move(id)),
      width_(width),
      height_(height),
      left_(left),
      right_(right),
      top_(top),
      bottom_(bottom) {}

void Plot::SetRanges(double x0, double x1, double y0, double y1, bool equal_axes) {
  if (!(x1 - x0 > 1e-9)) x0 -= 0.5, x1 += 0.5;
  if (!(y1 - y0 > 1e-9)) y0 -= 0.5, y1 += 0.5;
  if (equal_axes) {
    const double w = right_edge() - left_, h = bottom_edge() - top_;
    const double scale = std::min(w / (x1 - x0), h / (y1 - y0));
    const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
    x0 = cx - 0.5 * w / scale, x1 = cx + 0.5 * w / scale;
    y0 = cy - 0.5 * h / scale, y1 = cy + 0.5 * h / scale;
  }
  x0_ = x0, x1_ = x1, y0_ = y0, y1_ = y1;
}

double Plot::Px(double x) const { return left_ + (x - x0_) / (x1_ - x0_) * (right_edge() - left_); }
double Plot::Py(double y) const { return bottom_edge() - (y - y0_) / (y1_ - y0_) * (bottom_edge() - top_); }

void Plot::Axes(const std::string& x_label, const std::string& y_label, int x_ticks, int y_ticks) {
  std::string grid = "<path d='", marks = "<path d='", labels;
  const Ticks tx = NiceTicks(x0_, x1_, x_ticks), ty = NiceTicks(y0_, y1_, y_ticks);
  for (double v : tx.values) {
    const std::string x = Num(Px(v));
    grid += "M" + x + " " + std::to_string(top_) + "V" + std::to_string(bottom_edge());
    marks += "M" + x + " " + std::to_string(bottom_edge()) + "v5";
    labels += "<text x='" + x + "' y='" + std::to_string(bottom_edge() + 17) + "' text-anchor='middle'>" +
              TickLabel(v, tx.step) + "</text>";
  }
  for (double v : ty.values) {
    const std::string y = Num(Py(v));
    grid += "M" + std::to_string(left_) + " " + y + "H" + std::to_string(right_edge());
    marks += "M" + std::to_string(left_) + " " + y + "h-5";
    labels += "<text x='" + std::to_string(left_ - 8) + "' y='" + y + "' dy='4' text-anchor='end'>" +
              TickLabel(v, ty.step) + "</text>";
  }
  under_ += grid + "' stroke='#e6e6e6' fill='none'/>";
  over_ += marks + "' stroke='#555' fill='none'/>" + labels;
  over_ += "<rect x='" + std::to_string(left_) + "' y='" + std::to_string(top_) + "' width='" +
           std::to_string(right_edge() - left_) + "' height='" + std::to_string(bottom_edge() - top_) +
           "' fill='none' stroke='#777'/>";
  over_ += "<text class='axis' x='" + Num(0.5 * (left_ + right_edge())) + "' y='" +
           std::to_string(height_ - 6) + "' text-anchor='middle'>" + Escape(x_label) + "</text>";
  const std::string cy = Num(0.5 * (top_ + bottom_edge()));
  over_ += "<text class='axis' transform='translate(14," + cy + ") rotate(-90)' text-anchor='middle'>" +
           Escape(y_label) + "</text>";
}

void Plot::Legend(const std::vector<LegendEntry>& entries) {
  double x = left_;
  const int y = top_ - 11;
  for (const LegendEntry& e : entries) {
    const std::string xs = Num(x), c = Escape(e.colour);
    switch (e.kind) {
      case LegendEntry::kLine:
      case LegendEntry::kDashed:
        over_ += "<path d='M" + xs + " " + std::to_string(y) + "h18' stroke='" + c + "' stroke-width='3'" +
                 (e.kind == LegendEntry::kDashed ? " stroke-dasharray='5 3'" : "") + "/>";
        break;
      case LegendEntry::kBox:
        over_ += "<rect x='" + xs + "' y='" + std::to_string(y - 6) + "' width='18' height='11' fill='" + c +
                 "'/>";
        break;
      case LegendEntry::kDot:
        over_ += "<circle cx='" + Num(x + 9) + "' cy='" + std::to_string(y) + "' r='4' fill='" + c + "'/>";
        break;
    }
    over_ += "<text x='" + Num(x + 23) + "' y='" + std::to_string(y + 4) + "'>" + Escape(e.label) + "</text>";
    x += 23 + 6.6 * e.label.size() + 16;
  }
}

void Plot::ScaleBar(const std::string& unit) {
  // In the bottom margin, right-aligned under the plot: never over the data.
  const double per_unit = (right_edge() - left_) / (x1_ - x0_);
  const double length = NiceLength((x1_ - x0_) / 6);
  const double px = length * per_unit;
  const double x = right_edge() - px, y = height_ - 9;
  const std::string label =
      length >= 1000 && unit == "m" ? Num(length / 1000, 3) + " km" : Num(length, 3) + " " + unit;
  over_ += "<path d='M" + Num(x) + " " + Num(y - 6) + "v6h" + Num(px) +
           "v-6' fill='none' stroke='#222' "
           "stroke-width='2'/>";
  over_ +=
      "<text x='" + Num(x - 8) + "' y='" + Num(y) + "' text-anchor='end'>scale " + Escape(label) + "</text>";
}

void Plot::ColourBar(double lo, double hi, const std::string& label) {
  const std::string gid = id_ + "-cb";
  const int x = right_edge() + 14, w = 14;
  under_ += "<defs><linearGradient id='" + gid + "' x1='0' y1='1' x2='0' y2='0'>";
  for (int i = 0; i <= 10; ++i) {
    under_ += "<stop offset='" + Num(i / 10.0, 2) + "' stop-color='" + Hex(Turbo(i / 10.0)) + "'/>";
  }
  under_ += "</linearGradient></defs>";
  over_ += "<rect x='" + std::to_string(x) + "' y='" + std::to_string(top_) + "' width='" +
           std::to_string(w) + "' height='" + std::to_string(bottom_edge() - top_) + "' fill='url(#" + gid +
           ")' stroke='#777'/>";
  if (!(hi > lo)) hi = lo + 1;
  const Ticks t = NiceTicks(lo, hi, 5);
  for (double v : t.values) {
    const double y = bottom_edge() - (v - lo) / (hi - lo) * (bottom_edge() - top_);
    over_ += "<path d='M" + std::to_string(x + w) + " " + Num(y) + "h4' stroke='#555'/><text x='" +
             std::to_string(x + w + 7) + "' y='" + Num(y) + "' dy='4'>" + TickLabel(v, t.step) + "</text>";
  }
  const std::string cx = std::to_string(width_ - 8), cy = Num(0.5 * (top_ + bottom_edge()));
  over_ += "<text class='axis' transform='translate(" + cx + "," + cy +
           ") rotate(-90)' text-anchor='middle'>" + Escape(label) + "</text>";
}

std::string Plot::PathData(const std::vector<Eigen::Vector2d>& pts) const {
  std::string d;
  bool pen = false;
  for (const Eigen::Vector2d& p : pts) {
    if (!std::isfinite(p.x()) || !std::isfinite(p.y())) {
      pen = false;
      continue;
    }
    d += (pen ? " " : "M") + Num(Px(p.x())) + " " + Num(Py(p.y()));
    pen = true;
  }
  return d;
}

void Plot::Line(const std::vector<Eigen::Vector2d>& pts, const std::string& attrs) {
  const std::string d = PathData(pts);
  if (d.empty()) return;
  marks_ += "<path class='d' fill='none' d='" + d + "' " + attrs + "/>";
}

void Plot::Band(const std::vector<double>& x, const std::vector<double>& lower,
                const std::vector<double>& upper, const std::string& fill) {
  if (x.empty()) return;
  std::string d;
  for (size_t i = 0; i < x.size(); ++i) d += (i ? " " : "M") + Num(Px(x[i])) + " " + Num(Py(upper[i]));
  for (size_t i = x.size(); i-- > 0;) d += " " + Num(Px(x[i])) + " " + Num(Py(lower[i]));
  marks_ += "<path class='d' d='" + d + "Z' fill='" + Escape(fill) + "' stroke='none'/>";
}

void Plot::Dots(const std::vector<Eigen::Vector2d>& pts, const std::string& colour, double size) {
  if (pts.empty()) return;
  std::string d;
  d.reserve(pts.size() * 14);
  for (const Eigen::Vector2d& p : pts) d += "M" + Num(Px(p.x())) + " " + Num(Py(p.y())) + "h0";
  marks_ += "<path class='d' d='" + d + "' stroke='" + Escape(colour) + "' stroke-width='" + Num(size) +
            "' stroke-linecap='round' fill='none'/>";
}

void Plot::Rug(const std::vector<double>& x, const std::string& colour, bool at_top, int length) {
  if (x.empty()) return;
  std::string d;
  const std::string y = at_top ? std::to_string(top_) : std::to_string(bottom_edge() - length);
  for (double v : x) d += "M" + Num(Px(v)) + " " + y + "v" + std::to_string(length);
  marks_ += "<path class='d' d='" + d + "' stroke='" + Escape(colour) + "' stroke-width='1.5' fill='none'/>";
}

std::string Plot::Render() const {
  const std::string clip = id_ + "-clip";
  return "<svg class='plot' id='" + Escape(id_) + "' xmlns='http://www.w3.org/2000/svg' viewBox='0 0 " +
         std::to_string(width_) + " " + std::to_string(height_) + "' width='" + std::to_string(width_) +
         "' height='" + std::to_string(height_) + "'><clipPath id='" + clip + "'><rect x='" +
         std::to_string(left_) + "' y='" + std::to_string(top_) + "' width='" +
         std::to_string(right_edge() - left_) + "' height='" + std::to_string(bottom_edge() - top_) +
         "'/></clipPath>" + under_ + "<g clip-path='url(#" + clip + ")'>" + marks_ + "</g>" + over_ +
         "</svg>";
}

}  // namespace hdpv::pipeline::svg
