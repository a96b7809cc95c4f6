#include "hdpv/sim/trajectory.h"

#include <algorithm>
#include <cmath>

#include "hdpv/core/error.h"
#include "hdpv/sim/random.h"

namespace hdpv::sim {
namespace {

// Resamples a polyline every ds; also carries a per-point parameter along.
void Resample(const std::vector<Eigen::Vector2d>& in, const std::vector<double>& param, double ds,
              std::vector<Eigen::Vector2d>* out, std::vector<double>* out_param) {
  out->clear();
  out_param->clear();
  std::vector<double> arc(in.size(), 0.0);
  for (size_t i = 1; i < in.size(); ++i) arc[i] = arc[i - 1] + (in[i] - in[i - 1]).norm();
  size_t j = 0;
  for (double s = 0; s <= arc.back() + 1e-9; s += ds) {
    while (j + 2 < in.size() && arc[j + 1] < s) ++j;
    const double len = arc[j + 1] - arc[j];
    const double f = len > 0 ? std::clamp((s - arc[j]) / len, 0.0, 1.0) : 0.0;
    out->push_back(in[j] + f * (in[j + 1] - in[j]));
    out_param->push_back(param[j] + f * (param[j + 1] - param[j]));
  }
}

// The lane: the centre line offset to the right, with the swallowtail that
// an inner offset makes at a sharp corner cut off (the offset line
// overshoots the corner by offset * tan(turn / 2) and comes back). Offsetting
// before rounding (RoundCorners) gives left and right turns the same radius.
void OffsetLane(const std::vector<Eigen::Vector2d>& c, const std::vector<double>& cp, double offset_m, double ds,
                std::vector<Eigen::Vector2d>* lane, std::vector<double>* lane_p) {
  const int n = static_cast<int>(c.size());
  std::vector<Eigen::Vector2d> raw(n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d d = (c[std::min(n - 1, i + 1)] - c[std::max(0, i - 1)]).normalized();
    raw[i] = c[i] + offset_m * Eigen::Vector2d(d.y(), -d.x());
  }
  const int window = static_cast<int>(4 * offset_m / ds) + 4;
  for (int i = 0; i < n;) {
    lane->push_back(raw[i]);
    lane_p->push_back(cp[i]);
    // The last later segment (within the window) that crosses segment
    // (i, i + 1): skip to the crossing.
    int cut = -1;
    Eigen::Vector2d at;
    double at_p = 0;
    for (int j = std::min(n - 2, i + window); j > i + 1; --j) {
      const Eigen::Vector2d a = raw[i], b = raw[i + 1], q = raw[j], r = raw[j + 1];
      const Eigen::Vector2d u = b - a, v = r - q, w = q - a;
      const double den = u.x() * v.y() - u.y() * v.x();
      if (std::abs(den) < 1e-12) continue;
      const double tu = (w.x() * v.y() - w.y() * v.x()) / den, tv = (w.x() * u.y() - w.y() * u.x()) / den;
      if (tu >= 0 && tu <= 1 && tv >= 0 && tv <= 1) {
        cut = j;
        at = a + tu * u;
        at_p = cp[j] + tv * (cp[j + 1] - cp[j]);
        break;
      }
    }
    if (cut < 0) {
      ++i;
      continue;
    }
    lane->push_back(at);
    lane_p->push_back(at_p);
    i = cut + 1;
  }
}

// Resampled at ds and rounded: Gaussian, sigma 4.5 m, ends held by point reflection.
void RoundCorners(const std::vector<Eigen::Vector2d>& lane, const std::vector<double>& lane_p, double ds,
                  std::vector<Eigen::Vector2d>* rounded, std::vector<double>* rounded_p) {
  std::vector<Eigen::Vector2d> even;
  std::vector<double> even_p;
  Resample(lane, lane_p, ds, &even, &even_p);
  const int n = static_cast<int>(even.size());
  constexpr double kSigma = 4.5;
  const int half = static_cast<int>(3 * kSigma / ds);
  std::vector<double> w(2 * half + 1);
  for (int k = -half; k <= half; ++k) w[k + half] = std::exp(-0.5 * std::pow(k * ds / kSigma, 2));
  rounded->resize(n);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector2d acc = Eigen::Vector2d::Zero();
    double wsum = 0;
    for (int k = -half; k <= half; ++k) {
      // Point reflection at the ends keeps the end tangents.
      const int j = i + k;
      Eigen::Vector2d q;
      if (j < 0) q = 2 * even[0] - even[std::min(n - 1, -j)];
      else if (j >= n) q = 2 * even[n - 1] - even[std::max(0, 2 * (n - 1) - j)];
      else q = even[j];
      acc += w[k + half] * q;
      wsum += w[k + half];
    }
    (*rounded)[i] = acc / wsum;
  }
  *rounded_p = even_p;
}

// Driving the lane: a pure-pursuit follower whose curvature is clamped to a
// car's (|k| <= 1 / 5.5 m) and whose steering changes at a bounded rate,
// integrated at ds. The rounding alone leaves turns of more than ~110
// degrees (obtuse corners onto bent streets) tighter than a car can take;
// the follower makes the driven line curvature-bounded by construction and
// converges back onto the lane after such a turn.
void DriveLane(const std::vector<Eigen::Vector2d>& lane, const std::vector<double>& lane_p, double ds,
               std::vector<Eigen::Vector2d>* path, std::vector<double>* orig) {
  constexpr double kLookahead = 4.0;   // m along the lane
  constexpr double kMinRadius = 5.5;   // m, a car's turning circle
  constexpr double kSteerRate = 0.08;  // max |dk/ds| (1/m^2): 0 -> full lock in ~2.3 m
  constexpr double kWindow = 30.0;     // m of lane searched ahead for progress
  const int n = static_cast<int>(lane.size());
  const int ahead = static_cast<int>(kLookahead / ds), window = static_cast<int>(kWindow / ds);
  Eigen::Vector2d x = lane[0];
  const Eigen::Vector2d d0 = lane[std::min(n - 1, ahead)] - lane[0];
  double psi = std::atan2(d0.y(), d0.x()), kappa = 0;
  int j = 0;
  const int max_steps = 4 * n + 100;
  for (int step = 0; step < max_steps; ++step) {
    path->push_back(x);
    orig->push_back(lane_p[j]);
    // Progress: the nearest lane point a little ahead of the last one
    // (a window, so a later pass along the same street is not picked).
    int best = j;
    double best_d = (lane[j] - x).squaredNorm();
    for (int k = j + 1; k < std::min(n, j + window); ++k) {
      const double dk = (lane[k] - x).squaredNorm();
      if (dk < best_d) best_d = dk, best = k;
    }
    j = best;
    if (j >= n - 1) break;
    const Eigen::Vector2d to = lane[std::min(n - 1, j + ahead)] - x;
    const double dist = std::max(to.norm(), 1e-6);
    const double alpha = std::atan2(to.y(), to.x()) - psi;
    const double want = std::clamp(2 * std::sin(alpha) / dist, -1 / kMinRadius, 1 / kMinRadius);
    kappa += std::clamp(want - kappa, -kSteerRate * ds, kSteerRate * ds);
    psi += kappa * ds;
    x += ds * Eigen::Vector2d(std::cos(psi), std::sin(psi));
  }
  HDPV_CHECK(j >= n - 1, "driving line did not reach the route's end");
}

}  // namespace

VehicleTrajectory::VehicleTrajectory(const std::vector<Eigen::Vector2d>& centre,
                                     const std::vector<double>& node_arclength, const RouteOptions& o,
                                     std::uint64_t seed)
    : options_(o), seed_(seed) {
  HDPV_CHECK(centre.size() >= 4, "route too short");
  // 1. Centre line at ds, parameterised by its own arclength.
  std::vector<double> p0(centre.size());
  for (size_t i = 0; i < centre.size(); ++i) p0[i] = i == 0 ? 0 : p0[i - 1] + (centre[i] - centre[i - 1]).norm();
  std::vector<Eigen::Vector2d> c;
  std::vector<double> cp;
  Resample(centre, p0, ds_, &c, &cp);
  // 2. The lane (offset, swallowtails cut, corners rounded), then driven by
  // a curvature-bounded follower.
  std::vector<Eigen::Vector2d> lane, rounded, path;
  std::vector<double> lane_p, rounded_p, orig;
  OffsetLane(c, cp, o.lane_offset_m, ds_, &lane, &lane_p);
  RoundCorners(lane, lane_p, ds_, &rounded, &rounded_p);
  DriveLane(rounded, rounded_p, ds_, &path, &orig);
  // 3. Heading and curvature along the driven line.
  const int m = static_cast<int>(path.size());
  s_.resize(m);
  x_.resize(m);
  y_.resize(m);
  heading_.resize(m);
  for (int i = 0; i < m; ++i) {
    s_[i] = i * ds_;
    x_[i] = path[i].x();
    y_[i] = path[i].y();
    const Eigen::Vector2d d = path[std::min(m - 1, i + 1)] - path[std::max(0, i - 1)];
    heading_[i] = std::atan2(d.y(), d.x());
    if (i > 0) {
      while (heading_[i] - heading_[i - 1] > M_PI) heading_[i] -= 2 * M_PI;
      while (heading_[i] - heading_[i - 1] < -M_PI) heading_[i] += 2 * M_PI;
    }
  }
  curvature_.assign(m, 0.0);
  for (int i = 0; i < m; ++i) {
    const int a = std::max(0, i - 4), b = std::min(m - 1, i + 4);
    curvature_[i] = b > a ? (heading_[b] - heading_[a]) / ((b - a) * ds_) : 0.0;
  }
  // 4. Speed limits: per-street cruise speed, curves, stops before intersections.
  Rng rng(Hash(seed, 0x5beed));
  auto index_of_orig = [&](double so) {
    return static_cast<int>(std::lower_bound(orig.begin(), orig.end(), so) - orig.begin());
  };
  std::vector<double> limit(m, o.max_speed_mps);
  std::vector<double> dwell(m, 0.0);
  std::vector<double> nodes = node_arclength;
  nodes.push_back(1e30);
  double prev_node = 0;
  for (double node : nodes) {
    const double cruise = rng.Uniform(o.min_speed_mps, o.max_speed_mps);
    const int a = index_of_orig(prev_node), b = std::min(m, index_of_orig(node));
    for (int i = a; i < b; ++i) limit[i] = cruise;
    if (node < 1e29 && node > 10 && rng.Bernoulli(o.stop_probability)) {
      const int stop = index_of_orig(node - 8.0);
      if (stop > 0 && stop < m - 1) {
        limit[stop] = 0;
        dwell[stop] = rng.Uniform(o.stop_min_s, o.stop_max_s);
      }
    }
    prev_node = node;
  }
  for (int i = 0; i < m; ++i) {
    const double k = std::fabs(curvature_[i]);
    if (k > 1e-6) limit[i] = std::min(limit[i], std::sqrt(o.lateral_acc_mps2 / k));
  }
  limit.front() = 0;
  limit.back() = 0;
  speed_ = limit;
  for (int i = 1; i < m; ++i)
    speed_[i] = std::min(speed_[i], std::sqrt(speed_[i - 1] * speed_[i - 1] + 2 * o.accel_mps2 * ds_));
  for (int i = m - 2; i >= 0; --i)
    speed_[i] = std::min(speed_[i], std::sqrt(speed_[i + 1] * speed_[i + 1] + 2 * o.decel_mps2 * ds_));
  accel_.assign(m, 0.0);
  for (int i = 0; i + 1 < m; ++i)
    accel_[i] = (speed_[i + 1] * speed_[i + 1] - speed_[i] * speed_[i]) / (2 * ds_);
  // 5. Time along the path; a stop holds s for its dwell time.
  double t = 0;
  knot_t_.push_back(0);
  knot_s_.push_back(0);
  for (int i = 0; i + 1 < m; ++i) {
    if (dwell[i] > 0 && i > 0) {
      t += dwell[i];
      knot_t_.push_back(t);
      knot_s_.push_back(s_[i]);
    }
    const double v = 0.5 * (speed_[i] + speed_[i + 1]);
    HDPV_CHECK(v > 0, "speed profile stalls at s = " << s_[i]);
    t += ds_ / v;
    knot_t_.push_back(t);
    knot_s_.push_back(s_[i + 1]);
  }
}

double VehicleTrajectory::DistanceAt(double t) const {
  if (t <= 0) return 0;
  if (t >= knot_t_.back()) return knot_s_.back();
  const size_t i = std::upper_bound(knot_t_.begin(), knot_t_.end(), t) - knot_t_.begin();
  const double f = (t - knot_t_[i - 1]) / (knot_t_[i] - knot_t_[i - 1]);
  return knot_s_[i - 1] + f * (knot_s_[i] - knot_s_[i - 1]);
}

double VehicleTrajectory::TimeAtDistance(double s) const {
  if (s <= 0) return 0;
  if (s >= knot_s_.back()) return knot_t_.back();
  const size_t i = std::lower_bound(knot_s_.begin(), knot_s_.end(), s) - knot_s_.begin();
  const double ds = knot_s_[i] - knot_s_[i - 1];
  const double f = ds > 0 ? (s - knot_s_[i - 1]) / ds : 1.0;
  return knot_t_[i - 1] + f * (knot_t_[i] - knot_t_[i - 1]);
}

double VehicleTrajectory::Interp(const std::vector<double>& v, double s) const {
  const double f = std::clamp(s / ds_, 0.0, static_cast<double>(v.size() - 1));
  const size_t i = std::min(static_cast<size_t>(f), v.size() - 2);
  const double a = f - static_cast<double>(i);
  return v[i] + a * (v[i + 1] - v[i]);
}

double VehicleTrajectory::SpeedAt(double t) const {
  // A held stop knot has speed 0.
  const size_t i = std::upper_bound(knot_t_.begin(), knot_t_.end(), t) - knot_t_.begin();
  if (i > 0 && i < knot_t_.size() && knot_s_[i] == knot_s_[i - 1]) return 0;
  return Interp(speed_, DistanceAt(t));
}

Eigen::Vector2d VehicleTrajectory::PositionAtDistance(double s) const {
  return {Interp(x_, s), Interp(y_, s)};
}

geometry::Rigid3d VehicleTrajectory::WorldFromVehicle(double t) const {
  const double s = DistanceAt(t);
  const double psi = Interp(heading_, s);
  const double v = SpeedAt(t);
  const double kappa = Interp(curvature_, s);
  const double acc = v > 0 ? Interp(accel_, s) : 0.0;
  // Body roll outward in turns, squat/dive with acceleration, plus road sway
  // (sinusoids in distance with seeded phases).
  auto sway = [&](std::uint64_t k) {
    double a = 0;
    const double wl[3] = {7.3, 13.1, 23.7};
    for (int i = 0; i < 3; ++i) a += std::sin(2 * M_PI * s / wl[i] + 2 * M_PI * HashUniform(seed_, k, i)) / 3.0;
    return a;
  };
  const double deg = M_PI / 180;
  const double roll = (0.5 * v * v * kappa + options_.sway_deg * sway(11)) * deg;
  const double pitch = (0.6 * acc + options_.sway_deg * sway(12)) * deg;
  const double bounce = 0.01 * sway(13);
  const Eigen::Vector3d f(std::cos(psi), std::sin(psi), 0), r(std::sin(psi), -std::cos(psi), 0),
      d(0, 0, -1);
  Eigen::Matrix3d base;
  base << f, r, d;
  const Eigen::Matrix3d rot = base * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()).toRotationMatrix() *
                              Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()).toRotationMatrix();
  return geometry::Rigid3d(Eigen::Quaterniond(rot),
                           Eigen::Vector3d(Interp(x_, s), Interp(y_, s), options_.imu_height_m + bounce));
}

}  // namespace hdpv::sim
