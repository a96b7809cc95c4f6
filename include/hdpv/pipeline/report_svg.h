#pragma once
// Plot primitives of report.html: inline SVG with real axes (ticks at 1, 2, 5
// x 10^k, gridlines, labels), legends, colour bars and scale bars, so every
// plot of the page reads like a figure. Data marks carry class "d": the
// page's self-check (report.cpp) counts a plot as drawn when one of them has
// a non-empty box.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace hdpv::pipeline::svg {

// Compact decimal for SVG attributes and labels (at most `decimals`, trailing zeros dropped).
std::string Num(double v, int decimals = 1);
std::string Escape(const std::string& s);

struct Ticks {
  std::vector<double> values;
  double step = 1;
};
// About `target` ticks at multiples of 1, 2 or 5 x 10^k inside [lo, hi].
Ticks NiceTicks(double lo, double hi, int target);
// v labelled with as many decimals as the tick step needs.
std::string TickLabel(double v, double step);
// The largest 1, 2 or 5 x 10^k not above at_most (> 0), for scale bars.
double NiceLength(double at_most);

// Google's Turbo colour map (polynomial fit), t in [0, 1] from blue to red.
std::array<std::uint8_t, 3> Turbo(double t);
std::string Hex(const std::array<std::uint8_t, 3>& rgb);

// Indices 0, k, 2k, ... and the last, at most about max_points of them.
std::vector<size_t> Decimate(size_t n, size_t max_points);

struct LegendEntry {
  std::string label;
  std::string colour;
  enum Kind { kLine, kDashed, kBox, kDot } kind = kLine;
};

class Plot {
 public:
  // A width x height figure; margins leave room for tick labels and axis titles.
  Plot(std::string id, int width, int height, int left = 64, int right = 24, int top = 30, int bottom = 44);

  // Data ranges; equal_axes: one unit as long on both axes (top views), the
  // ranges widened around their centres so the figure is filled.
  void SetRanges(double x0, double x1, double y0, double y1, bool equal_axes = false);
  double Px(double x) const;
  double Py(double y) const;
  int width() const { return width_; }
  int height() const { return height_; }
  int left() const { return left_; }
  int right_edge() const { return width_ - right_; }
  int top() const { return top_; }
  int bottom_edge() const { return height_ - bottom_; }

  // Gridlines, tick labels and axis titles.
  void Axes(const std::string& x_label, const std::string& y_label, int x_ticks = 10, int y_ticks = 6);
  // Legend in a row above the plot area.
  void Legend(const std::vector<LegendEntry>& entries);
  // Horizontal scale bar (equal axes) in the lower left of the plot area.
  void ScaleBar(const std::string& unit = "m");
  // Vertical colour bar at the right margin for Turbo over [lo, hi].
  void ColourBar(double lo, double hi, const std::string& label);

  // "M x y L x y ..." in data coordinates; non-finite points break the line.
  std::string PathData(const std::vector<Eigen::Vector2d>& pts) const;
  // A data polyline (class d) with the given extra attributes (stroke etc.).
  void Line(const std::vector<Eigen::Vector2d>& pts, const std::string& attrs);
  // Filled band between lower and upper (same x), e.g. one layer of a stack.
  void Band(const std::vector<double>& x, const std::vector<double>& lower, const std::vector<double>& upper,
            const std::string& fill);
  // Dots as zero-length round-capped segments: small for many points.
  void Dots(const std::vector<Eigen::Vector2d>& pts, const std::string& colour, double size);
  // Short vertical ticks at x along the bottom (or top) of the plot area.
  void Rug(const std::vector<double>& x, const std::string& colour, bool at_top, int length = 8);
  // Raw SVG among the data marks (clipped to the plot area) or above everything.
  void Raw(const std::string& svg) { marks_ += svg; }
  void RawOver(const std::string& svg) { over_ += svg; }

  std::string Render() const;

 private:
  std::string id_;
  int width_, height_, left_, right_, top_, bottom_;
  double x0_ = 0, x1_ = 1, y0_ = 0, y1_ = 1;
  std::string under_, marks_, over_;  // gridlines; data (clipped); frame, labels, legend
};

}  // namespace hdpv::pipeline::svg
