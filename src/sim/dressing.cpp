// Puts everything on the street network: sidewalks and curbs, buildings,
// trees, lamp poles, traffic signs and parked cars.
#include <algorithm>
#include <array>
#include <cmath>
#include <map>

#include "hdpv/sim/random.h"
#include "hdpv/sim/town.h"

#include "render_internal.h"

namespace hdpv::sim {
namespace {

using Eigen::Vector2d;
using Eigen::Vector2f;
using Eigen::Vector3f;

struct Frame2 {
  Vector2d p, t, n;  // point, unit tangent, left normal
};

Frame2 StreetFrame(const Street& s, double arc) {
  const auto& a = s.arclength;
  size_t i = std::upper_bound(a.begin(), a.end(), arc) - a.begin();
  i = std::clamp<size_t>(i, 1, a.size() - 1);
  const double len = a[i] - a[i - 1];
  const double f = len > 0 ? std::clamp((arc - a[i - 1]) / len, 0.0, 1.0) : 0.0;
  Frame2 fr;
  fr.p = s.points[i - 1] + f * (s.points[i] - s.points[i - 1]);
  fr.t = (s.points[i] - s.points[i - 1]).normalized();
  fr.n = Vector2d(-fr.t.y(), fr.t.x());
  return fr;
}

Vector3f Lift(const Vector2d& p, double z) { return Vector3f(float(p.x()), float(p.y()), float(z)); }

// Building footprints on a 1 m raster, so buildings never overlap.
class Occupancy {
 public:
  Occupancy(const Eigen::AlignedBox2d& box) : origin_(box.min()) {
    nx_ = static_cast<int>(box.sizes().x()) + 2;
    ny_ = static_cast<int>(box.sizes().y()) + 2;
    cells_.assign(static_cast<size_t>(nx_) * ny_, 0);
  }
  template <class F>
  bool ForFootprint(const Vector2d& c, const Vector2d& f, double hl, double hw, F&& fn) {
    const Vector2d l(-f.y(), f.x());
    for (double a = -hl; a <= hl + 1e-9; a += 0.7) {
      for (double b = -hw; b <= hw + 1e-9; b += 0.7) {
        const Vector2d p = c + a * f + b * l;
        if (!fn(p)) return false;
      }
    }
    return true;
  }
  bool Free(const Vector2d& p) const {
    const int x = static_cast<int>(p.x() - origin_.x()), y = static_cast<int>(p.y() - origin_.y());
    if (x < 0 || y < 0 || x >= nx_ || y >= ny_) return false;
    return cells_[static_cast<size_t>(y) * nx_ + x] == 0;
  }
  void Mark(const Vector2d& p) {
    const int x = static_cast<int>(p.x() - origin_.x()), y = static_cast<int>(p.y() - origin_.y());
    if (x < 0 || y < 0 || x >= nx_ || y >= ny_) return;
    cells_[static_cast<size_t>(y) * nx_ + x] = 1;
  }

 private:
  Vector2d origin_;
  int nx_, ny_;
  std::vector<std::uint8_t> cells_;
};

const char* const kSyllables[] = {"ka", "lo", "mi", "ra", "ven", "tor", "bel", "sa", "no", "dri",
                                  "ma", "quin", "zel", "po", "ar", "ton", "fi", "lu", "ger", "wes"};
const char* const kShops[] = {"CAFE",   "BAKERY", "BOOKS", "PHARMACY", "PIZZA", "MARKET", "BANK",
                              "DELI",   "SHOES",  "OPTICS", "SUSHI",   "HAIR",  "TAILOR", "FLOWERS",
                              "GRILL",  "DENTAL", "HARDWARE", "LAUNDRY", "TOYS", "JEWELS"};

std::string ShopName(Rng& rng) {
  std::string name;
  const int n = rng.Int(2, 3);
  for (int i = 0; i < n; ++i) name += kSyllables[rng.Int(0, 19)];
  for (auto& ch : name) ch = static_cast<char>(std::toupper(ch));
  name += " ";
  name += kShops[rng.Int(0, 19)];
  if (rng.Bernoulli(0.3)) name += " " + std::to_string(rng.Int(1, 999));
  return name;
}

class Dresser {
 public:
  Dresser(const SimOptions& o, Town* town)
      : o_(o), t_(*town), rng_(Hash(o.seed, 0xd7e55)), occ_(Bounds(o, *town)) {}

  void Run() {
    SceneMesh& m = t_.mesh;
    t_.objects.push_back(ObjectStyle{});  // 0: ground and other shared surfaces
    const Eigen::AlignedBox2d b = Bounds(o_, t_);
    t_.bounds = b;
    m.AddQuad(Lift(b.corner(Eigen::AlignedBox2d::BottomLeft), 0), Lift(b.corner(Eigen::AlignedBox2d::BottomRight), 0),
              Lift(b.corner(Eigen::AlignedBox2d::TopRight), 0), Lift(b.corner(Eigen::AlignedBox2d::TopLeft), 0),
              Material::kGround, 0);
    const auto& net = t_.network;
    for (size_t si = 0; si < net.streets.size(); ++si) {
      if (!NearRoute(net.streets[si])) continue;
      for (int side : {-1, 1}) DressSide(net.streets[si], side);
    }
  }

  static Eigen::AlignedBox2d Bounds(const SimOptions& o, const Town& t) {
    Eigen::AlignedBox2d b;
    for (const auto& p : t.route_centre) b.extend(p);
    const double margin = o.town.dress_radius_m + 150;
    b.min() -= Vector2d(margin, margin);
    b.max() += Vector2d(margin, margin);
    return b;
  }

 private:
  bool NearRoute(const Street& s) const {
    const double r2 = o_.town.dress_radius_m * o_.town.dress_radius_m;
    for (size_t i = 0; i < s.points.size(); i += 5) {
      for (size_t j = 0; j < t_.route_centre.size(); j += 10) {
        if ((s.points[i] - t_.route_centre[j]).squaredNorm() < r2) return true;
      }
    }
    return false;
  }

  bool Parking() const { return o_.town.style == "parking"; }
  bool Residential() const { return o_.town.style == "residential"; }

  void DressSide(const Street& s, int side) {
    const double hw = o_.town.road_half_width_m, sw = o_.town.sidewalk_width_m;
    const double trim = hw + (Parking() ? 1.0 : sw) + 0.5;
    const double s0 = trim, s1 = s.arclength.back() - trim;
    if (s1 - s0 < 4) return;
    if (!Parking()) Sidewalk(s, side, s0, s1);
    std::vector<double> pole_s;
    if (o_.town.pole_spacing_m > 0) {
      for (double a = s0 + rng_.Uniform(1, o_.town.pole_spacing_m); a < s1 - 1;
           a += o_.town.pole_spacing_m * rng_.Uniform(0.8, 1.2)) {
        Pole(StreetFrame(s, a), side, hw + 0.45);
        pole_s.push_back(a);
      }
    }
    for (double a = s0 + rng_.Uniform(5, 40); a < s1 - 3; a += rng_.Uniform(50, 90)) {
      if (NearAny(pole_s, a, 2.0)) continue;
      SignPost(StreetFrame(s, a), side, hw + 0.4);
      pole_s.push_back(a);
    }
    if (o_.town.tree_spacing_m > 0) {
      const double off = Parking() ? hw + 11.0 : hw + 0.6 * sw;
      for (double a = s0 + rng_.Uniform(1, o_.town.tree_spacing_m); a < s1 - 1;
           a += o_.town.tree_spacing_m * rng_.Uniform(0.7, 1.3)) {
        if (NearAny(pole_s, a, 2.5)) continue;
        Tree(StreetFrame(s, a), side, off);
      }
    }
    ParkedCars(s, side, s0, s1);
    Buildings(s, side, s0, s1);
  }

  static bool NearAny(const std::vector<double>& v, double a, double d) {
    for (double x : v)
      if (std::fabs(x - a) < d) return true;
    return false;
  }

  // Raised sidewalk: a curb face at the road edge, the walking surface (ground
  // material, so the ground shader draws its slabs) and a back step.
  void Sidewalk(const Street& s, int side, double s0, double s1) {
    const double hw = o_.town.road_half_width_m, sw = o_.town.sidewalk_width_m;
    const float h = 0.13f;
    Frame2 prev = StreetFrame(s, s0);
    for (double a = s0; a < s1 - 1e-6;) {
      const double next = std::min(s1, a + 1.0);
      const Frame2 cur = StreetFrame(s, next);
      const Vector2d i0 = prev.p + side * hw * prev.n, i1 = cur.p + side * hw * cur.n;
      const Vector2d o0 = prev.p + side * (hw + sw) * prev.n, o1 = cur.p + side * (hw + sw) * cur.n;
      SceneMesh& m = t_.mesh;
      m.AddQuad(Lift(i0, 0), Lift(i1, 0), Lift(i1, h), Lift(i0, h), Material::kCurb, 0);
      m.AddQuad(Lift(i0, h), Lift(i1, h), Lift(o1, h), Lift(o0, h), Material::kGround, 0);
      m.AddQuad(Lift(o0, 0), Lift(o1, 0), Lift(o1, h), Lift(o0, h), Material::kCurb, 0);
      prev = cur;
      a = next;
    }
  }

  std::uint32_t NewObject(const ObjectStyle& st) {
    t_.objects.push_back(st);
    t_.objects.back().seed = rng_.Next();
    return static_cast<std::uint32_t>(t_.objects.size() - 1);
  }

  void Pole(const Frame2& f, int side, double off) {
    ObjectStyle st;
    st.color = Vector3f::Constant(float(rng_.Uniform(0.25, 0.45)));
    const std::uint32_t id = NewObject(st);
    const Vector2d p = f.p + side * off * f.n;
    const float height = float(rng_.Uniform(6.5, 8.5));
    SceneMesh& m = t_.mesh;
    m.AddBox(p.cast<float>(), 0.f, 0.08f, 0.08f, 0.f, height, Material::kPole, Material::kPole, id);
    // Arm over the road and a lamp head at its end.
    const Vector2d arm_c = p - side * 0.9 * f.n;
    const float heading = float(std::atan2(f.n.y(), f.n.x()));
    m.AddBox(arm_c.cast<float>(), heading, 0.9f, 0.05f, height - 0.12f, height - 0.02f, Material::kPole,
             Material::kPole, id, true);
    const Vector2d lamp = p - side * 1.7 * f.n;
    m.AddBox(lamp.cast<float>(), heading, 0.3f, 0.15f, height - 0.3f, height - 0.05f, Material::kLamp,
             Material::kPole, id, true);
  }

  void SignPost(const Frame2& f, int side, double off) {
    ObjectStyle st;
    const int kind = rng_.Int(0, 3);
    const Vector3f colors[4] = {{0.7f, 0.05f, 0.05f}, {0.05f, 0.2f, 0.65f}, {0.85f, 0.7f, 0.05f}, {0.05f, 0.45f, 0.15f}};
    st.color = colors[kind];
    st.color2 = Vector3f::Constant(0.9f);
    st.wall_kind = kind;
    const std::uint32_t id = NewObject(st);
    const Vector2d p = f.p + side * off * f.n;
    SceneMesh& m = t_.mesh;
    m.AddBox(p.cast<float>(), 0.f, 0.04f, 0.04f, 0.f, 2.9f, Material::kPole, Material::kPole, id);
    // Plate facing the traffic of this side (right-hand traffic).
    const Vector2d tdir = side < 0 ? f.t : Vector2d(-f.t);
    const Vector2d across(-tdir.y(), tdir.x());
    const Vector2d c = p - 0.06 * tdir;
    const Vector2d a = c - 0.35 * across, b = c + 0.35 * across;
    m.AddQuad(Lift(b, 2.1), Lift(a, 2.1), Lift(a, 2.8), Lift(b, 2.8), Material::kSignPlate, id);
    m.AddQuad(Lift(a, 2.1), Lift(b, 2.1), Lift(b, 2.8), Lift(a, 2.8), Material::kPole, id);
  }

  void Tree(const Frame2& f, int side, double off) {
    ObjectStyle st;
    st.color = detail::HsvToRgb(float(rng_.Uniform(0.2, 0.33)), float(rng_.Uniform(0.45, 0.8)), float(rng_.Uniform(0.3, 0.6)));
    st.color2 = Vector3f(0.32f, 0.24f, 0.17f) * float(rng_.Uniform(0.7, 1.2));
    const std::uint32_t id = NewObject(st);
    const Vector2d p = f.p + side * off * f.n;
    const float trunk_h = float(rng_.Uniform(2.6, 3.8));
    const float r = float(rng_.Uniform(1.3, 2.4));
    const float rz = r * float(rng_.Uniform(0.9, 1.4));
    SceneMesh& m = t_.mesh;
    m.AddBox(p.cast<float>(), float(rng_.Uniform(0, 1.5)), 0.14f, 0.14f, 0.f, trunk_h + 0.5f * rz,
             Material::kTrunk, Material::kTrunk, id);
    Crown(Vector3f(float(p.x()), float(p.y()), trunk_h + 0.85f * rz), r, rz, id);
  }

  // A noisy once-subdivided icosahedron.
  void Crown(const Vector3f& c, float r, float rz, std::uint32_t id) {
    static const float t = 1.6180339887f;
    std::vector<Vector3f> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                               {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
    std::vector<std::array<int, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                         {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                         {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                         {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back(0.5f * (v[a] + v[b]));
      return mid[key] = static_cast<int>(v.size() - 1);
    };
    std::vector<std::array<int, 3>> f2;
    for (const auto& tri : f) {
      const int ab = midpoint(tri[0], tri[1]), bc = midpoint(tri[1], tri[2]), ca = midpoint(tri[2], tri[0]);
      f2.push_back({tri[0], ab, ca});
      f2.push_back({tri[1], bc, ab});
      f2.push_back({tri[2], ca, bc});
      f2.push_back({ab, bc, ca});
    }
    for (auto& p : v) {
      const float k = 1.0f + 0.22f * float(rng_.Uniform() * 2 - 1);
      p = p.normalized() * k;
      p = Vector3f(c.x() + r * p.x(), c.y() + r * p.y(), c.z() + rz * p.z());
    }
    Surface s;
    s.material = Material::kFoliage;
    s.object = id;
    s.origin = c;
    SceneMesh& m = t_.mesh;
    const auto sid = static_cast<std::uint32_t>(m.surfaces.size());
    m.surfaces.push_back(s);
    for (const auto& tri : f2) m.AddTriangle(v[tri[0]], v[tri[1]], v[tri[2]], sid);
  }

  void Car(const Vector2d& c, double heading) {
    ObjectStyle st;
    static const Vector3f palette[] = {{0.8f, 0.8f, 0.82f}, {0.08f, 0.08f, 0.09f}, {0.5f, 0.52f, 0.55f},
                                       {0.6f, 0.05f, 0.05f}, {0.08f, 0.15f, 0.45f}, {0.85f, 0.85f, 0.8f},
                                       {0.3f, 0.32f, 0.3f},  {0.55f, 0.45f, 0.3f},  {0.1f, 0.3f, 0.15f}};
    st.color = palette[rng_.Int(0, 8)];
    const std::uint32_t id = NewObject(st);
    const float h = float(heading);
    const Vector2f cf = c.cast<float>();
    const float len = float(rng_.Uniform(2.0, 2.45)), wid = float(rng_.Uniform(0.85, 0.95));
    const float body_top = float(rng_.Uniform(0.95, 1.15));
    SceneMesh& m = t_.mesh;
    m.AddBox(cf, h, len, wid, 0.3f, body_top, Material::kCarBody, Material::kCarBody, id, true);
    const Vector2f f(std::cos(h), std::sin(h)), l(-f.y(), f.x());
    const float cab = len * float(rng_.Uniform(0.45, 0.6));
    m.AddBox(cf - 0.15f * len * f, h, cab, wid - 0.08f, body_top, body_top + float(rng_.Uniform(0.4, 0.55)),
             Material::kCarGlass, Material::kCarBody, id);
    for (int i : {-1, 1}) {
      for (int j : {-1, 1}) {
        m.AddBox(cf + i * (len - 0.55f) * f + j * (wid - 0.1f) * l, h, 0.33f, 0.12f, 0.f, 0.62f,
                 Material::kTire, Material::kTire, id);
      }
    }
  }

  void ParkedCars(const Street& s, int side, double s0, double s1) {
    const double hw = o_.town.road_half_width_m;
    const double p = o_.town.parked_car_probability;
    if (Parking()) {
      // Perpendicular stalls beside the aisle.
      for (double a = s0 + 1.5; a < s1 - 1.5; a += 2.7) {
        if (!rng_.Bernoulli(p)) continue;
        const Frame2 f = StreetFrame(s, a);
        Car(f.p + side * (hw + 2.7) * f.n, std::atan2(f.n.y(), f.n.x()) + (rng_.Bernoulli(0.5) ? 0 : M_PI));
      }
      return;
    }
    for (double a = s0 + 6; a < s1 - 6; a += 7.0) {
      if (!rng_.Bernoulli(p)) continue;
      const Frame2 f = StreetFrame(s, a + rng_.Uniform(-0.6, 0.6));
      const double heading = std::atan2(f.t.y(), f.t.x()) + (side > 0 ? M_PI : 0.0);
      Car(f.p + side * (hw - 1.15) * f.n, heading);
    }
  }

  void Buildings(const Street& s, int side, double s0, double s1) {
    const double hw = o_.town.road_half_width_m, sw = o_.town.sidewalk_width_m;
    const bool res = Residential();
    double front = hw + sw;
    if (Parking()) {
      // Only on the outer side of the lot's border aisles, beyond the stalls.
      const auto& n = t_.network;
      const Vector2d mid = StreetFrame(s, 0.5 * s.arclength.back()).p;
      const Vector2d centre = 0.5 * (n.nodes.front() + n.nodes.back());
      const Frame2 f = StreetFrame(s, 0.5 * s.arclength.back());
      const bool border = (s.a % n.grid_x == s.b % n.grid_x && (s.a % n.grid_x == 0 || s.a % n.grid_x == n.grid_x - 1)) ||
                          (s.a / n.grid_x == s.b / n.grid_x && (s.a / n.grid_x == 0 || s.a / n.grid_x == n.grid_y - 1));
      if (!border || (side * f.n).dot(mid - centre) < 0) return;
      front = hw + 7.0;
    }
    for (double a = s0 + rng_.Uniform(0, 3); a < s1;) {
      const double w = res ? rng_.Uniform(9, 14) : rng_.Uniform(8, 24);
      const double gap = res ? rng_.Uniform(4, 10) : (rng_.Bernoulli(0.15) ? rng_.Uniform(3, 8) : rng_.Uniform(0, 1.2));
      if (a + w > s1) break;
      if (rng_.Bernoulli(o_.town.building_fill)) Building(s, side, a, w, front);
      a += w + gap;
    }
  }

  void Building(const Street& s, int side, double a, double w, double front) {
    const bool res = Residential();
    const Frame2 fa = StreetFrame(s, a), fb = StreetFrame(s, a + w);
    Vector2d t = (fb.p - fa.p).normalized();
    const Vector2d n(-t.y(), t.x());
    const Vector2d mid = 0.5 * (fa.p + fb.p);
    const double depth = res ? rng_.Uniform(8, 12) : rng_.Uniform(10, 18);
    double setback = res ? rng_.Uniform(3, 8) : rng_.Uniform(0.2, 1.5);
    const double clear = o_.town.road_half_width_m + (Parking() ? 6.5 : o_.town.sidewalk_width_m) + 0.3;
    const double hl = 0.5 * w, hd = 0.5 * depth;
    Vector2d c;
    bool ok = false;
    for (int attempt = 0; attempt < 3 && !ok; ++attempt, setback += 2) {
      c = mid + side * (front + setback + hd) * n;
      ok = occ_.ForFootprint(c, t, hl, hd, [&](const Vector2d& p) {
        return occ_.Free(p) && t_.index.Query(p).distance >= clear;
      });
    }
    if (!ok) return;
    occ_.ForFootprint(c, t, hl, hd, [&](const Vector2d& p) {
      occ_.Mark(p);
      return true;
    });
    ObjectStyle st;
    st.floor_height = float(res ? rng_.Uniform(2.8, 3.1) : rng_.Uniform(3.0, 4.0));
    const int max_floors = std::max(1, int(o_.town.building_max_height_m / st.floor_height));
    const int min_floors = std::max(1, int(std::ceil(o_.town.building_min_height_m / st.floor_height)));
    const int floors = rng_.Int(std::min(min_floors, max_floors), max_floors);
    const float height = floors * st.floor_height + float(rng_.Uniform(0.3, 1.0));
    st.wall_kind = res ? (rng_.Bernoulli(0.5) ? 3 : rng_.Int(0, 1)) : rng_.Int(0, 4);
    const float hue = float(rng_.Uniform());
    switch (st.wall_kind) {
      case 0: st.color = detail::HsvToRgb(float(rng_.Uniform(0.0, 0.08)), float(rng_.Uniform(0.1, 0.5)), float(rng_.Uniform(0.55, 1.0))); break;
      case 4: st.color = detail::HsvToRgb(float(rng_.Uniform(0.5, 0.65)), float(rng_.Uniform(0.1, 0.4)), float(rng_.Uniform(0.3, 0.6))); break;
      default: st.color = detail::HsvToRgb(hue, float(rng_.Uniform(0.05, 0.35)), float(rng_.Uniform(0.5, 0.92))); break;
    }
    st.color2 = detail::HsvToRgb(float(rng_.Uniform()), float(rng_.Uniform(0, 0.3)), float(rng_.Uniform(0.15, 0.95)));
    st.texture_scale = float(rng_.Uniform(1.6, 3.2));
    st.window_spacing = float(rng_.Uniform(2.2, 4.0));
    st.window_width = std::min(st.window_spacing - 0.5f, float(rng_.Uniform(0.8, 2.0)));
    st.window_height = std::min(st.floor_height - 1.0f, float(rng_.Uniform(1.1, 2.0)));
    st.sill_height = float(rng_.Uniform(0.6, 1.0));
    st.shop_floor = (!res && rng_.Bernoulli(0.6)) ? 1 : 0;
    if (st.shop_floor || rng_.Bernoulli(0.25)) {
      st.sign = static_cast<int>(t_.sign_texts.size());
      t_.sign_texts.push_back(ShopName(rng_));
    }
    st.texture = rng_.Bernoulli(0.35) ? rng_.Int(0, 5) : -1;  // a poster on a side wall
    st.door_u = float(rng_.Uniform(1.0, std::max(1.5, w - 2.0)));
    const std::uint32_t id = NewObject(st);
    SceneMesh& m = t_.mesh;
    const auto first = m.surfaces.size();
    const float heading = float(std::atan2(t.y(), t.x()));
    m.AddBox(c.cast<float>(), heading, float(hl), float(hd), 0.f, height, Material::kFacade, Material::kRoof, id);
    // Wall 0 lies on the -n side of the footprint, wall 2 on the +n side.
    m.surfaces[first + (side > 0 ? 0 : 2)].front = true;
    if (res) GableRoof(c, t, hl, hd, height, id);
  }

  void GableRoof(const Vector2d& c, const Vector2d& f, double hl, double hd, float top, std::uint32_t id) {
    const Vector2d l(-f.y(), f.x());
    const float rise = float(hd * rng_.Uniform(0.5, 0.9));
    const double eave = 0.4;
    const Vector2d q0 = c - (hl + eave) * f - (hd + eave) * l, q1 = c + (hl + eave) * f - (hd + eave) * l;
    const Vector2d q2 = c + (hl + eave) * f + (hd + eave) * l, q3 = c - (hl + eave) * f + (hd + eave) * l;
    const Vector2d r0 = c - (hl + eave) * f, r1 = c + (hl + eave) * f;
    const float zl = top - float(eave * rise / hd);
    SceneMesh& m = t_.mesh;
    m.AddQuad(Lift(q0, zl), Lift(q1, zl), Lift(r1, top + rise), Lift(r0, top + rise), Material::kRoof, id);
    m.AddQuad(Lift(q2, zl), Lift(q3, zl), Lift(r0, top + rise), Lift(r1, top + rise), Material::kRoof, id);
    // Gable ends, as facade.
    const Vector2d g0 = c - hl * f - hd * l, g3 = c - hl * f + hd * l, g1 = c + hl * f - hd * l, g2 = c + hl * f + hd * l;
    const Vector2d e0 = c - hl * f, e1 = c + hl * f;
    Surface s;
    s.material = Material::kFacade;
    s.object = id;
    s.origin = Lift(g0, 0);
    s.u_axis = Lift(l, 0);
    s.v_axis = Vector3f::UnitZ();
    auto sid = static_cast<std::uint32_t>(m.surfaces.size());
    m.surfaces.push_back(s);
    m.AddTriangle(Lift(g0, top), Lift(g3, top), Lift(e0, top + rise), sid);
    s.origin = Lift(g1, 0);
    sid = static_cast<std::uint32_t>(m.surfaces.size());
    m.surfaces.push_back(s);
    m.AddTriangle(Lift(g1, top), Lift(g2, top), Lift(e1, top + rise), sid);
  }

  const SimOptions& o_;
  Town& t_;
  Rng rng_;
  Occupancy occ_;
};

}  // namespace

void DressTown(const SimOptions& options, Town* town) { Dresser(options, town).Run(); }

}  // namespace hdpv::sim
