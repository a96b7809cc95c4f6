#include "hdpv/sim/traffic.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <ostream>

#include "hdpv/core/error.h"
#include "hdpv/core/logging.h"
#include "hdpv/sim/random.h"
#include "render_internal.h"

namespace hdpv::sim {

using Eigen::Vector2d;
using Eigen::Vector3d;
using Eigen::Vector3f;

namespace {

constexpr double kLineStep = 0.25;    // m between the samples of every agent line (the ego's own step)
constexpr float kCurbHeight = 0.13f;  // the raised sidewalk of dressing.cpp

// The centre line offset sideways (left > 0) with mitred corners, and the
// swallowtail an inner offset makes at a corner cut off: the line keeps the
// same distance from both streets of a junction, so a sidewalk line turns at
// the block's corner and one on the outer side crosses the side streets where
// their zebra crossings are.
std::vector<Vector2d> OffsetLine(const std::vector<Vector2d>& c, double offset) {
  const int n = static_cast<int>(c.size());
  auto dir = [&](int i) {  // unit direction of segment (i, i + 1)
    const Vector2d d = c[std::clamp(i + 1, 1, n - 1)] - c[std::clamp(i, 0, n - 2)];
    const double len = d.norm();
    return len > 1e-12 ? Vector2d(d / len) : Vector2d(1, 0);
  };
  std::vector<Vector2d> raw(n);
  for (int i = 0; i < n; ++i) {
    const Vector2d a = dir(i - 1), b = dir(i);
    const Vector2d na(-a.y(), a.x()), nb(-b.y(), b.x());
    // Mitre: (na + nb) / (1 + na.nb) has unit projection on both normals;
    // capped for turns sharper than ~140 deg (none on a drivable route).
    raw[i] = c[i] + offset * (na + nb) / std::max(1.0 + na.dot(nb), 0.25);
  }
  std::vector<Vector2d> out;
  const int window = static_cast<int>(4 * std::fabs(offset) / 0.5) + 8;
  for (int i = 0; i < n;) {
    out.push_back(raw[i]);
    if (i + 1 >= n) break;
    // The last later segment within the window that crosses (i, i + 1):
    // skip to the crossing.
    int cut = -1;
    Vector2d at;
    for (int j = std::min(n - 2, i + window); j > i + 1; --j) {
      const Vector2d u = raw[i + 1] - raw[i], v = raw[j + 1] - raw[j], w = raw[j] - raw[i];
      const double den = u.x() * v.y() - u.y() * v.x();
      if (std::abs(den) < 1e-12) continue;
      const double tu = (w.x() * v.y() - w.y() * v.x()) / den, tv = (w.x() * u.y() - w.y() * u.x()) / den;
      if (tu >= 0 && tu <= 1 && tv >= 0 && tv <= 1) {
        cut = j;
        at = raw[i] + tu * u;
        break;
      }
    }
    if (cut < 0) {
      ++i;
      continue;
    }
    out.push_back(at);
    i = cut + 1;
  }
  return out;
}

std::vector<Vector2d> Resample(const std::vector<Vector2d>& in, double step) {
  std::vector<double> arc(in.size(), 0.0);
  for (size_t i = 1; i < in.size(); ++i) arc[i] = arc[i - 1] + (in[i] - in[i - 1]).norm();
  const int n = static_cast<int>(std::floor(arc.back() / step)) + 1;
  std::vector<Vector2d> out(n);
  size_t j = 0;
  for (int k = 0; k < n; ++k) {
    const double s = k * step;
    while (j + 2 < in.size() && arc[j + 1] < s) ++j;
    const double len = arc[j + 1] - arc[j];
    const double f = len > 0 ? std::clamp((s - arc[j]) / len, 0.0, 1.0) : 0.0;
    out[k] = in[j] + f * (in[j + 1] - in[j]);
  }
  return out;
}

AgentLine SampleDrivingLine(const VehicleTrajectory& traj) {
  const int n = static_cast<int>(std::llround(traj.length() / kLineStep)) + 1;
  std::vector<Vector2d> p(n);
  for (int i = 0; i < n; ++i) p[i] = traj.PositionAtDistance(i * kLineStep);
  return AgentLine(std::move(p), std::vector<float>(n, 0.0f), kLineStep);
}

// Where dressing.cpp built a raised sidewalk: beside a street, away from its
// junctions (DressSide's trim), on streets long enough to get one.
bool OnRaisedSidewalk(const Town& town, const TownOptions& to, const Vector2d& p) {
  const StreetQuery q = town.index.Query(p);
  if (q.street < 0) return false;
  const double hw = to.road_half_width_m, sw = to.sidewalk_width_m;
  const double trim = hw + sw + 0.5, len = town.network.streets[q.street].arclength.back();
  return len - 2 * trim >= 4 && q.arclength >= trim && q.arclength <= len - trim && q.distance >= hw &&
         q.distance <= hw + sw;
}

AgentLine SidewalkLine(const Town& town, const TownOptions& to, double side) {
  const bool parking = to.style == "parking";
  // Tree trunks and poles stand on the curb half of the sidewalk; a parking
  // lot has no sidewalk, people walk between the stalls and the buildings.
  const double lateral = parking ? to.road_half_width_m + 6.0 : to.road_half_width_m + 0.8 * to.sidewalk_width_m;
  std::vector<Vector2d> p = Resample(OffsetLine(town.route_centre, side * lateral), kLineStep);
  std::vector<float> z(p.size(), 0.0f);
  if (!parking)
    for (size_t i = 0; i < p.size(); ++i) z[i] = OnRaisedSidewalk(town, to, p[i]) ? kCurbHeight : 0.0f;
  return AgentLine(std::move(p), std::move(z), kLineStep);
}

void StyleCar(Rng& r, Agent* a) {
  // The parked cars' palette (dressing.cpp), each a little lighter or darker.
  static const Vector3f palette[] = {{0.8f, 0.8f, 0.82f}, {0.08f, 0.08f, 0.09f}, {0.5f, 0.52f, 0.55f},
                                     {0.6f, 0.05f, 0.05f}, {0.08f, 0.15f, 0.45f}, {0.85f, 0.85f, 0.8f},
                                     {0.3f, 0.32f, 0.3f},  {0.55f, 0.45f, 0.3f},  {0.1f, 0.3f, 0.15f}};
  a->kind = AgentKind::kCar;
  a->length = static_cast<float>(r.Uniform(4.2, 4.8));
  a->width = static_cast<float>(r.Uniform(1.75, 1.85));
  a->height = static_cast<float>(r.Uniform(1.42, 1.5));
  a->body_top = static_cast<float>(r.Uniform(0.85, 0.95));
  a->cabin_length = a->length * static_cast<float>(r.Uniform(0.48, 0.58));
  a->color = palette[r.Int(0, 8)] * static_cast<float>(r.Uniform(0.9, 1.1));
}

void StylePedestrian(Rng& r, Agent* a) {
  static const Vector3f trousers[] = {{0.08f, 0.1f, 0.2f},  {0.04f, 0.04f, 0.045f}, {0.2f, 0.2f, 0.21f},
                                      {0.35f, 0.3f, 0.2f},  {0.12f, 0.08f, 0.06f}};
  static const Vector3f skin[] = {{0.62f, 0.45f, 0.36f}, {0.5f, 0.34f, 0.25f}, {0.35f, 0.22f, 0.15f},
                                  {0.2f, 0.12f, 0.08f}};
  a->kind = AgentKind::kPedestrian;
  a->length = 0.3f;
  a->width = 0.5f;
  a->height = static_cast<float>(r.Uniform(1.6, 1.85));
  a->color = detail::HsvToRgb(static_cast<float>(r.Uniform()), static_cast<float>(r.Uniform(0.2, 0.8)),
                 static_cast<float>(r.Uniform(0.15, 0.75)));
  a->color2 = trousers[r.Int(0, 4)];
  a->color3 = skin[r.Int(0, 3)];
}

}  // namespace

bool IntersectBox(const OrientedBox& b, const Vector3f& o, const Vector3f& d, float tmax, float* t, Vector3f* normal) {
  const Vector3f lo = b.rotation.transpose() * (o - b.centre);
  const Vector3f ld = b.rotation.transpose() * d;
  float t0 = -std::numeric_limits<float>::infinity(), t1 = std::numeric_limits<float>::infinity();
  int a0 = -1, a1 = -1;
  for (int i = 0; i < 3; ++i) {
    if (ld[i] == 0.0f) {  // parallel to this slab
      if (std::fabs(lo[i]) > b.half[i]) return false;
      continue;
    }
    const float inv = 1.0f / ld[i];
    float ta = (-b.half[i] - lo[i]) * inv, tb = (b.half[i] - lo[i]) * inv;
    if (ta > tb) std::swap(ta, tb);
    if (ta > t0) t0 = ta, a0 = i;
    if (tb < t1) t1 = tb, a1 = i;
    if (t0 > t1) return false;
  }
  float th;
  int axis;
  float sign;
  if (t0 > 0) {  // from outside: the entry face, its normal against d
    th = t0, axis = a0, sign = ld[axis] > 0 ? -1.0f : 1.0f;
  } else if (t1 > 0) {  // from inside: the exit face
    th = t1, axis = a1, sign = ld[axis] > 0 ? 1.0f : -1.0f;
  } else {
    return false;
  }
  if (axis < 0 || th >= tmax) return false;
  *t = th;
  *normal = sign * b.rotation.col(axis);
  return true;
}

bool FootprintsOverlap(const Footprint& a, const Footprint& b) {
  const Vector2d la(-a.forward.y(), a.forward.x()), lb(-b.forward.y(), b.forward.x());
  const Vector2d axes[4] = {a.forward, la, b.forward, lb};
  const Vector2d dc = b.centre - a.centre;
  for (const Vector2d& ax : axes) {
    const double ra = a.half_length * std::fabs(a.forward.dot(ax)) + a.half_width * std::fabs(la.dot(ax));
    const double rb = b.half_length * std::fabs(b.forward.dot(ax)) + b.half_width * std::fabs(lb.dot(ax));
    if (std::fabs(dc.dot(ax)) > ra + rb) return false;
  }
  return true;
}

Footprint Grown(Footprint f, double along, double across) {
  f.half_length += along;
  f.half_width += across;
  return f;
}

const char* AgentLaneName(AgentLane lane) {
  switch (lane) {
    case AgentLane::kLeading: return "leading";
    case AgentLane::kFollowing: return "following";
    case AgentLane::kOncoming: return "oncoming";
    case AgentLane::kSidewalkRight: return "sidewalk_right";
    case AgentLane::kSidewalkLeft: return "sidewalk_left";
  }
  return "?";
}

AgentLine::AgentLine(std::vector<Vector2d> points, std::vector<float> ground_z, double step)
    : points_(std::move(points)), z_(std::move(ground_z)), step_(step) {
  HDPV_CHECK(points_.size() == z_.size() && step_ > 0, "bad agent line");
  const int n = static_cast<int>(points_.size());
  tangents_.resize(n);
  for (int i = 0; i < n; ++i) {
    const Vector2d d = points_[std::min(n - 1, i + 1)] - points_[std::max(0, i - 1)];
    tangents_[i] = d.norm() > 1e-12 ? Vector2d(d.normalized()) : Vector2d(1, 0);
  }
}

void AgentLine::At(double s, Vector3d* p, Vector2d* tangent) const {
  const size_t n = points_.size();
  if (n < 2) {
    *p = n ? Vector3d(points_[0].x(), points_[0].y(), z_[0]) : Vector3d::Zero();
    *tangent = Vector2d(1, 0);
    return;
  }
  // Same interpolation as VehicleTrajectory's, so a car on the ego's line is
  // exactly where the ego is at the same arclength.
  const double f = std::clamp(s / step_, 0.0, static_cast<double>(n - 1));
  const size_t i = std::min(static_cast<size_t>(f), n - 2);
  const double a = f - static_cast<double>(i);
  const Vector2d xy = points_[i] + a * (points_[i + 1] - points_[i]);
  *p = Vector3d(xy.x(), xy.y(), z_[i] + a * (z_[i + 1] - z_[i]));
  const Vector2d t = tangents_[i] + a * (tangents_[i + 1] - tangents_[i]);
  *tangent = t.norm() > 1e-12 ? Vector2d(t.normalized()) : tangents_[i];
}

AgentShade ShadeAgent(const AgentBox& b, const Vector3f& p, const Vector3f& n) {
  AgentShade s;
  auto paint = [&] {
    s.albedo = b.color * 0.7f;
    s.specular = 0.15f;
    s.reflectivity = 0.45f;
  };
  switch (b.material) {
    case AgentMaterial::kPaint: paint(); break;
    case AgentMaterial::kCabin: {
      // Windows: a band round the cabin, with pillars at its corners.
      const Vector3f l = b.box.rotation.transpose() * (p - b.box.centre);
      const Vector3f ln = b.box.rotation.transpose() * n;
      const bool side = std::fabs(ln.y()) > 0.5f, end = std::fabs(ln.x()) > 0.5f;
      const bool pane = (side && std::fabs(l.x()) < b.box.half.x() - 0.12f) ||
                        (end && std::fabs(l.y()) < b.box.half.y() - 0.1f);
      if (pane && l.z() > b.glass_lo && l.z() < b.glass_hi) {
        s.albedo = Vector3f(0.03f, 0.035f, 0.04f);
        s.specular = 0.5f;
        s.reflectivity = 0.05f;
      } else {
        paint();
      }
      break;
    }
    case AgentMaterial::kTire:
      s.albedo = Vector3f::Constant(0.03f);
      s.reflectivity = 0.1f;
      break;
    case AgentMaterial::kCloth:
      s.albedo = b.color;
      s.reflectivity = 0.3f + 0.4f * std::min(1.0f, b.color.maxCoeff());
      break;
    case AgentMaterial::kSkin:
      s.albedo = b.color;
      s.reflectivity = 0.35f;
      break;
  }
  return s;
}

void AgentSet::Clear() {
  bounds_.clear();
  boxes_.clear();
  top_ = -1e30f;
}

bool AgentSet::Intersect(const Vector3f& o, const Vector3f& d, float tmax, Hit* hit) const {
  if (bounds_.empty() || (d.z() >= 0 && o.z() >= top_)) return false;
  float best = tmax;
  int best_box = -1;
  Vector3f best_n = Vector3f::Zero();
  for (const Bound& b : bounds_) {
    if (!RayMeetsBound(b, o, d, best)) continue;
    for (int k = b.first; k < b.first + b.count; ++k) {
      float t;
      Vector3f n;
      if (IntersectBox(boxes_[k].box, o, d, best, &t, &n)) best = t, best_box = k, best_n = n;
    }
  }
  if (best_box < 0) return false;
  hit->t = best;
  hit->normal = best_n;
  hit->box = best_box;
  return true;
}

bool AgentSet::RayMeetsBound(const Bound& b, const Vector3f& o, const Vector3f& d, float tmax) {
  const Vector3f oc = b.centre - o;
  const float tc = oc.dot(d);
  const float miss2 = oc.squaredNorm() - tc * tc;
  if (miss2 > b.radius2) return false;
  const float half = std::sqrt(b.radius2 - miss2);
  return tc + half > 0 && tc - half < tmax;
}

bool AgentSet::Occluded(const Vector3f& o, const Vector3f& d, float tmax) const {
  if (bounds_.empty() || (d.z() >= 0 && o.z() >= top_)) return false;
  for (const Bound& b : bounds_) {
    if (!RayMeetsBound(b, o, d, tmax)) continue;
    for (int k = b.first; k < b.first + b.count; ++k) {
      float t;
      Vector3f n;
      if (IntersectBox(boxes_[k].box, o, d, tmax, &t, &n)) return true;
    }
  }
  return false;
}

Traffic::Traffic(const Town& town, const SimOptions& options, const VehicleTrajectory& ego)
    : ego_(&ego), ego_body_(options.ego) {
  const TrafficOptions& to = options.traffic;
  const double duration = ego.duration();
  lines_[static_cast<int>(AgentLane::kLeading)] = SampleDrivingLine(ego);
  lines_[static_cast<int>(AgentLane::kFollowing)] = line(AgentLane::kLeading);
  if (to.cars_per_km > 0) {
    // The opposite lane is the right lane of the route driven backwards: the
    // ego's own lane construction (offset, corners rounded, a car's turning
    // circle) gives a line a car can drive.
    const std::vector<Vector2d> back(town.route_centre.rbegin(), town.route_centre.rend());
    const VehicleTrajectory opposite(back, {}, options.route, options.seed);
    lines_[static_cast<int>(AgentLane::kOncoming)] = SampleDrivingLine(opposite);
  }
  if (to.pedestrians_per_km > 0) {
    lines_[static_cast<int>(AgentLane::kSidewalkRight)] = SidewalkLine(town, options.town, -1.0);
    lines_[static_cast<int>(AgentLane::kSidewalkLeft)] = SidewalkLine(town, options.town, 1.0);
  }

  // Start arclengths on a jittered lattice, one car per 1000 / cars_per_km
  // metres, reaching back as far as the fastest car drives during the run
  // (those enter later); cars that never reach the line are not made.
  auto cars = [&](AgentLane lane, std::uint64_t stream) {
    const double spacing = 1000.0 / to.cars_per_km, length = line(lane).length();
    const double lowest = -to.car_max_speed_mps * duration;
    for (std::uint64_t k = 0;; ++k) {
      Rng r(Hash(options.seed, stream, k));
      const double s0 = length - spacing * (static_cast<double>(k) + r.Uniform(0.1, 0.9));
      if (s0 < lowest) break;
      Agent a;
      a.lane = lane;
      a.s0 = s0;
      a.speed_mps = r.Uniform(to.car_min_speed_mps, to.car_max_speed_mps);
      StyleCar(r, &a);
      if (s0 + a.speed_mps * duration < 0) continue;
      if (lane == AgentLane::kLeading) {
        // The ego starts at 0: ahead of it a leading car, behind it a following one.
        if (s0 < 0) a.lane = AgentLane::kFollowing;
        if (s0 >= 0 ? s0 < EgoGapAhead(a) : -s0 < EgoGapBehind(a)) continue;
      }
      agents_.push_back(a);
    }
  };
  auto pedestrians = [&](AgentLane lane, std::uint64_t stream) {
    const double spacing = 2000.0 / to.pedestrians_per_km, length = line(lane).length();
    const double reach = 1.2 * to.pedestrian_speed_mps * duration;
    for (std::uint64_t k = 0;; ++k) {
      Rng r(Hash(options.seed, stream, k));
      const double s0 = length + reach - spacing * (static_cast<double>(k) + r.Uniform(0.1, 0.9));
      if (s0 < -reach) break;
      Agent a;
      a.lane = lane;
      a.s0 = s0;
      a.direction = r.Bernoulli(0.5) ? 1 : -1;
      a.speed_mps = to.pedestrian_speed_mps * r.Uniform(0.8, 1.2);
      StylePedestrian(r, &a);
      const double s1 = s0 + a.direction * a.speed_mps * duration;
      if (std::max(s0, s1) < 0 || std::min(s0, s1) > length) continue;
      agents_.push_back(a);
    }
  };
  if (to.cars_per_km > 0) {
    cars(AgentLane::kLeading, 0x7a1ead);
    cars(AgentLane::kOncoming, 0x0c0e1a);
  }
  if (to.pedestrians_per_km > 0) {
    pedestrians(AgentLane::kSidewalkRight, 0x9ed0a1);
    pedestrians(AgentLane::kSidewalkLeft, 0x9ed0a2);
  }
  for (size_t i = 0; i < agents_.size(); ++i) agents_[i].id = static_cast<int>(i);
  BuildChains();
  // Leaving out an agent frees the ones queued behind it, which may then
  // conflict elsewhere: repeat until a whole drive is clean.
  for (;;) {
    const std::vector<int> bad = Conflicts();
    if (bad.empty()) break;
    std::vector<char> drop(agents_.size(), 0);
    for (int id : bad) drop[id] = 1;
    std::vector<Agent> kept;
    for (const Agent& a : agents_)
      if (!drop[a.id]) kept.push_back(a);
    removed_ += static_cast<int>(agents_.size() - kept.size());
    agents_ = std::move(kept);
    for (size_t i = 0; i < agents_.size(); ++i) agents_[i].id = static_cast<int>(i);
    BuildChains();
  }
  const auto n_cars = std::count_if(agents_.begin(), agents_.end(), [](const Agent& a) { return a.kind == AgentKind::kCar; });
  HDPV_LOG_INFO("hdpv_sim traffic: {} cars, {} pedestrians ({} left out: too close to the ego vehicle or another agent)",
                n_cars, agents_.size() - static_cast<size_t>(n_cars), removed_);
}

void Traffic::BuildChains() {
  leading_.clear();
  following_.clear();
  oncoming_.clear();
  for (const Agent& a : agents_) {
    if (a.lane == AgentLane::kLeading) leading_.push_back(a.id);
    if (a.lane == AgentLane::kFollowing) following_.push_back(a.id);
    if (a.lane == AgentLane::kOncoming) oncoming_.push_back(a.id);
  }
  for (auto* chain : {&leading_, &following_, &oncoming_})
    std::sort(chain->begin(), chain->end(), [&](int a, int b) { return agents_[a].s0 > agents_[b].s0; });
}

double Traffic::EgoGapAhead(const Agent& a) const {
  return ego_body_.offset_forward_m + 0.5 * ego_body_.body_length_m + 0.5 * a.length + kEgoClearanceM;
}

double Traffic::EgoGapBehind(const Agent& a) const {
  return 0.5 * ego_body_.body_length_m - ego_body_.offset_forward_m + 0.5 * a.length + kEgoClearanceM;
}

void Traffic::Arclengths(double t, std::vector<double>* out) const {
  std::vector<double>& s = *out;
  s.resize(agents_.size());
  for (const Agent& a : agents_) s[a.id] = a.s0 + a.direction * a.speed_mps * t;
  auto gap = [&](int a, int b) { return 0.5 * (agents_[a].length + agents_[b].length) + kCarClearanceM; };
  // A car closes up to a slower one ahead and follows it.
  auto queue = [&](const std::vector<int>& c) {
    for (size_t k = 1; k < c.size(); ++k) s[c[k]] = std::min(s[c[k]], s[c[k - 1]] - gap(c[k - 1], c[k]));
  };
  const double se = ego_->DistanceAt(t);
  queue(leading_);
  if (!leading_.empty()) {
    // The ego's motion is given: a car it catches up with goes at its pace,
    // and so does the queue in front of that car.
    s[leading_.back()] = std::max(s[leading_.back()], se + EgoGapAhead(agents_[leading_.back()]));
    for (size_t k = leading_.size() - 1; k-- > 0;)
      s[leading_[k]] = std::max(s[leading_[k]], s[leading_[k + 1]] + gap(leading_[k], leading_[k + 1]));
  }
  if (!following_.empty()) {
    s[following_[0]] = std::min(s[following_[0]], se - EgoGapBehind(agents_[following_[0]]));
    queue(following_);
  }
  queue(oncoming_);
}

std::vector<double> Traffic::ArclengthsAt(double t) const {
  std::vector<double> s;
  Arclengths(t, &s);
  return s;
}

bool Traffic::Present(int id, double s) const { return s >= 0 && s <= line(agents_[id].lane).length(); }

void Traffic::Place(int id, double s, Vector3d* p, Vector2d* forward) const {
  const Agent& a = agents_[id];
  line(a.lane).At(s, p, forward);
  *forward *= a.direction;
}

Footprint Traffic::FootprintAt(int id, double s) const {
  Vector3d p;
  Footprint f;
  Place(id, s, &p, &f.forward);
  f.centre = p.head<2>();
  f.half_length = 0.5 * agents_[id].length;
  f.half_width = 0.5 * agents_[id].width;
  return f;
}

Footprint Traffic::EgoFootprint(double t) const {
  const geometry::Rigid3d pose = ego_->WorldFromVehicle(t);
  Footprint f;
  f.forward = (pose.rotation * Vector3d::UnitX()).head<2>().normalized();
  f.centre = pose.translation.head<2>() + ego_body_.offset_forward_m * f.forward;
  f.half_length = 0.5 * ego_body_.body_length_m;
  f.half_width = 0.5 * ego_body_.body_width_m;
  return f;
}

double Traffic::RouteDistance(const Agent& a, double s, double t) const {
  // The opposite lane runs from the route's end: its arclength counts back.
  const double along = a.lane == AgentLane::kOncoming ? line(a.lane).length() - s : s;
  return std::fabs(along - ego_->DistanceAt(t));
}

std::vector<int> Traffic::Conflicts() const {
  // Keep-out zones: several metres before and behind the ego vehicle (a
  // route that drives a street twice puts cars of another pass in its lane),
  // a metre round it for pedestrians (crossing a street it drives again),
  // a metre and a half between the bumpers of cars of different lanes.
  constexpr double kRadius = kCullRadiusM + 5;
  std::vector<char> bad(agents_.size(), 0);
  std::vector<double> s;
  std::vector<int> near;
  std::vector<Footprint> fp;
  const double duration = ego_->duration();
  const int steps = static_cast<int>(std::ceil(duration / kCheckStepS));
  for (int i = 0; i <= steps; ++i) {
    const double t = std::min(duration, i * kCheckStepS);
    Arclengths(t, &s);
    const Footprint ego = EgoFootprint(t);
    const Footprint ego_car = Grown(ego, 2.5, 0.3), ego_walker = Grown(ego, 1.0, 1.0);
    near.clear();
    fp.clear();
    for (const Agent& a : agents_) {
      if (!Present(a.id, s[a.id])) continue;
      const Footprint f = FootprintAt(a.id, s[a.id]);
      if ((f.centre - ego.centre).squaredNorm() > kRadius * kRadius) continue;
      const bool car = a.kind == AgentKind::kCar;
      if (FootprintsOverlap(car ? ego_car : ego_walker, f)) bad[a.id] = 1;
      near.push_back(a.id);
      fp.push_back(car ? Grown(f, 0.75, 0.15) : Grown(f, 0.3, 0.3));
    }
    for (size_t x = 0; x < near.size(); ++x) {
      for (size_t y = x + 1; y < near.size(); ++y) {
        const Agent& a = agents_[near[x]];
        const Agent& b = agents_[near[y]];
        if (a.kind == AgentKind::kPedestrian && b.kind == AgentKind::kPedestrian) continue;
        if (bad[a.id] || bad[b.id]) continue;
        const double reach = fp[x].half_length + fp[x].half_width + fp[y].half_length + fp[y].half_width;
        if ((fp[x].centre - fp[y].centre).squaredNorm() > reach * reach) continue;
        if (!FootprintsOverlap(fp[x], fp[y])) continue;
        // A pedestrian gives way to a car; of two cars the one further from
        // the ego along the route goes: the other, of the pass being driven,
        // stays round the vehicle longer (a car of another pass only crosses).
        const double ra = RouteDistance(a, s[a.id], t), rb = RouteDistance(b, s[b.id], t);
        const int drop = a.kind == AgentKind::kPedestrian   ? a.id
                         : b.kind == AgentKind::kPedestrian ? b.id
                         : ra != rb                         ? (ra > rb ? a.id : b.id)
                                                            : std::max(a.id, b.id);
        bad[drop] = 1;
      }
    }
  }
  std::vector<int> ids;
  for (size_t i = 0; i < bad.size(); ++i)
    if (bad[i]) ids.push_back(static_cast<int>(i));
  return ids;
}

void Traffic::Collect(double t, const Vector3d& near, double radius, AgentSet* out) const {
  out->Clear();
  if (agents_.empty()) return;
  thread_local std::vector<double> s;
  Arclengths(t, &s);
  for (const Agent& a : agents_) {
    const double sa = s[a.id];
    if (!Present(a.id, sa)) continue;
    Vector3d p;
    Vector2d f2;
    Place(a.id, sa, &p, &f2);
    if ((p.head<2>() - near.head<2>()).squaredNorm() > radius * radius) continue;
    Eigen::Matrix3f rot;
    rot.col(0) = Vector3f(float(f2.x()), float(f2.y()), 0.0f);
    rot.col(1) = Vector3f(float(-f2.y()), float(f2.x()), 0.0f);
    rot.col(2) = Vector3f::UnitZ();
    const Vector3f base = p.cast<float>();
    AgentSet::Bound bound;
    bound.first = static_cast<int>(out->boxes_.size());
    auto add = [&](const Vector3f& centre_local, const Vector3f& half, AgentMaterial m, const Vector3f& color) {
      AgentBox b;
      b.box.centre = base + rot * centre_local;
      b.box.rotation = rot;
      b.box.half = half;
      b.material = m;
      b.color = color;
      b.agent = a.id;
      out->boxes_.push_back(b);
      return &out->boxes_.back();
    };
    if (a.kind == AgentKind::kCar) {
      const float hl = 0.5f * a.length, hw = 0.5f * a.width;
      add(Vector3f(0, 0, 0.5f * (0.3f + a.body_top)), Vector3f(hl, hw, 0.5f * (a.body_top - 0.3f)),
          AgentMaterial::kPaint, a.color);
      const float ch = 0.5f * (a.height - a.body_top);
      AgentBox* cabin = add(Vector3f(-0.08f * a.length, 0, a.body_top + ch),
                            Vector3f(0.5f * a.cabin_length, hw - 0.07f, ch), AgentMaterial::kCabin, a.color);
      cabin->glass_lo = -ch + 0.04f;
      cabin->glass_hi = ch - 0.08f;
      for (int i : {-1, 1})
        for (int j : {-1, 1})
          add(Vector3f(i * (hl - 0.75f), j * (hw - 0.13f), 0.31f), Vector3f(0.31f, 0.11f, 0.31f), AgentMaterial::kTire,
              Vector3f::Constant(0.03f));
    } else {
      // Legs swing with the distance walked (one stride cycle per 1.5 m).
      const float legs = 0.47f * a.height, torso = 0.35f * a.height, head = a.height - legs - torso - 0.03f;
      const float swing = 0.12f * static_cast<float>(std::sin(2 * M_PI * sa / 1.5));
      for (int j : {-1, 1})
        add(Vector3f(j * swing, j * 0.09f, 0.5f * legs), Vector3f(0.08f, 0.075f, 0.5f * legs), AgentMaterial::kCloth,
            a.color2);
      add(Vector3f(0, 0, legs + 0.5f * torso), Vector3f(0.13f, 0.23f, 0.5f * torso), AgentMaterial::kCloth, a.color);
      add(Vector3f(0, 0, a.height - 0.5f * head), Vector3f(0.1f, 0.085f, 0.5f * head), AgentMaterial::kSkin, a.color3);
    }
    bound.count = static_cast<int>(out->boxes_.size()) - bound.first;
    bound.centre = base + Vector3f(0, 0, 0.5f * a.height);
    const float r = 0.5f * std::sqrt(a.length * a.length + a.width * a.width + a.height * a.height) + 0.3f;
    bound.radius2 = r * r;
    out->bounds_.push_back(bound);
    out->top_ = std::max(out->top_, base.z() + a.height);
  }
}

void Traffic::WriteCsv(std::ostream& os) const {
  os << "id,kind,lane,direction,speed_mps,start_arclength_m\n";
  char line[160];
  for (const Agent& a : agents_) {
    std::snprintf(line, sizeof(line), "%d,%s,%s,%d,%.3f,%.3f\n", a.id,
                  a.kind == AgentKind::kCar ? "car" : "pedestrian", AgentLaneName(a.lane), a.direction, a.speed_mps,
                  a.s0);
    os << line;
  }
}

}  // namespace hdpv::sim
