// Materials of the town: albedo from photo textures, procedural detail and
// per-object style; the sky.
#include <algorithm>
#include <cmath>

#include "hdpv/sim/random.h"
#include "render_internal.h"

namespace hdpv::sim::detail {
namespace {

using Eigen::Vector3f;

float Fract(float x) { return x - std::floor(x); }
float Smooth(float a, float b, float x) {
  const float t = std::clamp((x - a) / (b - a), 0.0f, 1.0f);
  return t * t * (3 - 2 * t);
}
float Gray(const Vector3f& c) { return 0.3f * c.x() + 0.59f * c.y() + 0.11f * c.z(); }
float Hash01(std::uint64_t a, std::int64_t b, std::int64_t c = 0) {
  return static_cast<float>(HashUniform(a, static_cast<std::uint64_t>(b), static_cast<std::uint64_t>(c)));
}

// Photo texture used as a gray detail map around 1, contrast k.
float Detail(const Texture& t, float u, float v, float fp, float k) {
  return 1.0f + k * (Gray(t.Sample(u, v, fp)) * 2.5f - 1.0f);
}

ShadeResult Ground(const ShadeContext& c, const Vector3f& p, float fp) {
  const TextureSet& tx = *c.textures;
  const TownOptions& to = c.options->town;
  const double hw = to.road_half_width_m, sw = to.sidewalk_width_m;
  const StreetQuery q = c.town->index.Query(Eigen::Vector2d(p.x(), p.y()));
  const bool parking = to.style == "parking";
  ShadeResult r;
  const float stain = Gray(tx.noise.Sample(p.x() / 23.0f, p.y() / 23.0f, fp * 256 / 23.0f));
  const float grain = Detail(tx.photos[kGravel], p.x() / 1.7f, p.y() / 1.7f, fp * 512 / 1.7f, 0.35f);
  const double d = q.distance;
  if (d < hw || (parking && d < hw + 5.6)) {
    // Asphalt with stains and patches.
    float base = 0.085f + 0.05f * stain;
    r.albedo = Vector3f(base, base * 1.01f, base * 1.04f) * grain;
    r.reflectivity = 0.12f;
    bool paint = false;
    const float lat = static_cast<float>(d);
    const float s = static_cast<float>(q.arclength);
    const bool in_junction = q.node_distance < hw + 0.5;
    if (!in_junction && d < hw) {
      if (!parking && lat < 0.08f && Fract(s / 6.0f) < 0.5f && q.node_distance > hw + 4.5) paint = true;
      if (!parking && std::fabs(lat - (hw - 0.35f)) < 0.07f) paint = true;
      // Zebra crossing in front of each junction.
      if (!parking && q.node_distance > hw + 1.0 && q.node_distance < hw + 4.0 && Fract(lat / 1.0f) < 0.5f)
        paint = true;
    }
    if (parking && d >= hw && d < hw + 5.4 && Fract(s / 2.7f) < 0.045f) paint = true;
    if (paint) {
      const float wear = 0.55f + 0.45f * Gray(tx.noise.Sample(p.x() / 3.0f, p.y() / 3.0f, fp * 256 / 3.0f));
      r.albedo = r.albedo * (1 - wear) + Vector3f(0.75f, 0.75f, 0.7f) * wear;
      r.reflectivity = 0.6f;
    }
    return r;
  }
  if (!parking && d < hw + sw) {
    // Concrete slabs: joints across every 1.5 m and one along the middle.
    const float s = static_cast<float>(q.arclength);
    const float slab = Hash01(0x51ab, static_cast<std::int64_t>(std::floor(s / 1.5f)), q.street);
    float base = 0.32f + 0.08f * slab + 0.05f * stain;
    const float joint = std::min(std::fabs(Fract(s / 1.5f) - 0.5f) * 1.5f, 99.0f);
    if (0.75f - joint < 0.02f) base *= 0.55f;
    r.albedo = Vector3f(base, base * 0.98f, base * 0.94f) * (0.8f + 0.2f * grain);
    r.reflectivity = 0.3f;
    return r;
  }
  // Beyond the sidewalk: lawn with worn, earthy patches; paved in places.
  const Vector3f grass = tx.photos[kGrass].Sample(p.x() / 2.3f, p.y() / 2.3f, fp * 512 / 2.3f);
  const float g = Gray(grass) * 2.2f;
  const float patch = Smooth(0.55f, 0.75f, stain);
  const Vector3f lawn = Vector3f(0.09f, 0.16f, 0.05f) * g;
  const Vector3f earth = Vector3f(0.16f, 0.13f, 0.09f) * grain;
  r.albedo = lawn * (1 - patch) + earth * patch;
  r.reflectivity = 0.25f;
  return r;
}

Vector3f WallBase(const ShadeContext& c, const ObjectStyle& st, float u, float v, float fp) {
  const TextureSet& tx = *c.textures;
  const float sc = st.texture_scale;
  switch (st.wall_kind) {
    case 0: {  // brick photo, tinted
      const Vector3f b = tx.photos[kBrick].Sample(u / sc, v / sc, fp * 512 / sc);
      return st.color.cwiseProduct(Vector3f(0.55f, 0.28f, 0.2f)) * (Gray(b) * 3.0f);
    }
    case 1: {  // plaster with dirt
      const float n = Gray(tx.noise.Sample(u / 6.0f, v / 6.0f, fp * 256 / 6.0f));
      return st.color * 0.55f * (0.85f + 0.3f * n) * Detail(tx.photos[kGravel], u / 3.0f, v / 3.0f, fp * 512 / 3.0f, 0.12f);
    }
    case 2: {  // concrete panels
      const float pw = 1.5f, ph = st.floor_height;
      const int iu = static_cast<int>(std::floor(u / pw)), iv = static_cast<int>(std::floor(v / ph));
      float k = 0.9f + 0.2f * Hash01(st.seed, iu, iv);
      if (Fract(u / pw) * pw < 0.03f || Fract(v / ph) * ph < 0.03f) k *= 0.45f;
      return st.color * 0.5f * k * Detail(tx.photos[kGravel], u / 2.0f, v / 2.0f, fp * 512 / 2.0f, 0.15f);
    }
    case 3: {  // horizontal siding boards
      const float board = Fract(v / 0.2f);
      const float k = board < 0.12f ? 0.6f : 0.95f + 0.05f * board;
      return st.color * 0.55f * k * Detail(tx.photos[kGravel], u / 4.0f, v / 1.0f, fp * 512 / 4.0f, 0.08f);
    }
    default: {  // curtain wall: mullions and tinted panes
      const float pw = 1.5f;
      const int iu = static_cast<int>(std::floor(u / pw)), iv = static_cast<int>(std::floor(v / st.floor_height));
      if (Fract(u / pw) * pw < 0.08f || Fract(v / st.floor_height) * st.floor_height < 0.25f)
        return st.color2 * 0.4f;
      return st.color * (0.15f + 0.1f * Hash01(st.seed, iu, iv));
    }
  }
}

ShadeResult Facade(const ShadeContext& c, const Surface& s, const Vector3f& p, float fp) {
  const TextureSet& tx = *c.textures;
  const ObjectStyle& st = c.town->objects[s.object];
  const Vector3f rel = p - s.origin;
  const float u = rel.dot(s.u_axis), v = rel.dot(s.v_axis);
  ShadeResult r;
  r.reflectivity = 0.35f;
  r.albedo = WallBase(c, st, u, v, fp);
  const float W = s.u_extent;
  const bool glass_wall = st.wall_kind == 4;
  // Dirt towards the ground.
  r.albedo *= 0.75f + 0.25f * Smooth(0.0f, 1.2f, v);
  const int floor = static_cast<int>(std::floor(v / st.floor_height));
  const float fv = v - floor * st.floor_height;
  auto window_glass = [&](float wu, float wv, std::int64_t id) {
    const float lit = Hash01(st.seed ^ 0x77, id, floor);
    Vector3f g = Vector3f(0.05f, 0.06f, 0.08f) * (0.6f + 0.8f * wv);
    if (lit > 0.85f) g = Vector3f(0.35f, 0.3f, 0.2f);             // lit room
    else if (lit > 0.6f) g = Vector3f(0.25f, 0.22f, 0.2f) * (0.7f + 0.3f * Fract(wu * 3));  // curtain
    r.albedo = g;
    r.specular = lit > 0.6f ? 0.1f : 0.45f;
    r.reflectivity = 0.05f;
  };
  // Shop floor: big windows, sign band, door.
  if (s.front && st.shop_floor && floor == 0 && W > 4) {
    if (fv > 2.75f && fv < 3.45f) {
      if (st.sign >= 0) {
        const Texture& sign = tx.signs[st.sign];
        const float len = std::min(W - 1.0f, 0.7f * sign.width() / sign.height());
        const float u0 = 0.5f * (W - len);
        if (u >= u0 && u <= u0 + len) {
          r.albedo = sign.SampleClamped((u - u0) / len, (fv - 2.75f) / 0.7f, fp * sign.height() / 0.7f);
          r.reflectivity = 0.5f;
          return r;
        }
      }
      r.albedo = st.color2 * 0.5f;
      return r;
    }
    if (fv < 2.6f && fv > 0.45f && u > 0.5f && u < W - 0.5f) {
      const float du = std::fabs(u - st.door_u);
      if (du < 0.6f && fv < 2.3f) {
        r.albedo = du > 0.5f ? st.color2 * 0.3f : Vector3f(0.1f, 0.1f, 0.11f);
        r.specular = 0.3f;
        return r;
      }
      const float seg = 2.2f;
      const float su = Fract(u / seg) * seg;
      if (su < 0.12f || fv < 0.55f || fv > 2.5f) {
        r.albedo = st.color2 * 0.35f;
      } else {
        window_glass(u / seg, (fv - 0.45f) / 2.1f, static_cast<std::int64_t>(u / seg) + 1000);
        // Goods behind the glass: a blurred photo.
        const Vector3f goods = tx.photos[kCoffee + (st.seed % 4)].Sample(u / 3.1f, fv / 2.0f, fp * 400 / 3.1f);
        r.albedo = 0.5f * r.albedo + 0.35f * goods;
      }
      return r;
    }
  }
  if (s.front && !(st.shop_floor && floor == 0) && floor == 0 && std::fabs(u - st.door_u) < 0.65f && fv < 2.3f) {
    r.albedo = std::fabs(u - st.door_u) > 0.55f || fv > 2.2f ? st.color2 * 0.4f : st.color2 * 0.18f;
    return r;
  }
  // Poster on a side wall.
  if (!s.front && st.texture >= 0 && floor == 1 && W > 6) {
    const float pu = u - 1.5f, pv = fv - 0.3f, pw = 4.0f, ph = std::min(2.6f, st.floor_height - 0.5f);
    if (pu > 0 && pu < pw && pv > 0 && pv < ph) {
      const Texture& img = tx.photos[kCamera + st.texture];
      r.albedo = img.SampleClamped(pu / pw, pv / ph, fp * img.height() / ph);
      return r;
    }
  }
  // Regular windows.
  if (!glass_wall && u > 0.7f && u < W - 0.7f && v < s.v_extent) {
    const float sp = st.window_spacing;
    const float off = Fract((W - 1.4f) / sp) * sp * 0.5f + 0.7f;
    const float cu = std::fmod(u - off, sp);
    const float wu = cu - 0.5f * (sp - st.window_width);
    const float wv = fv - st.sill_height;
    const float frame = 0.09f;
    if (wu > -frame && wu < st.window_width + frame && wv > -frame - 0.06f && wv < st.window_height + frame) {
      if (wu < 0 || wu > st.window_width || wv < 0 || wv > st.window_height) {
        r.albedo = st.color2 * 0.6f;
      } else if (std::fabs(wu - 0.5f * st.window_width) < 0.04f) {
        r.albedo = st.color2 * 0.5f;  // mullion
      } else {
        window_glass(wu / st.window_width, wv / st.window_height, static_cast<std::int64_t>((u - off) / sp));
      }
      return r;
    }
  }
  if (glass_wall) {
    r.specular = 0.35f;
    r.reflectivity = 0.1f;
  }
  return r;
}

ShadeResult Roof(const ShadeContext& c, const Surface& s, const Vector3f& p, const Vector3f& n, float fp) {
  const ObjectStyle& st = c.town->objects[s.object];
  ShadeResult r;
  if (std::fabs(n.z()) > 0.97f) {
    r.albedo = Vector3f::Constant(0.18f) * Detail(c.textures->photos[kGravel], p.x() / 2.0f, p.y() / 2.0f,
                                                  fp * 512 / 2.0f, 0.4f);
  } else {  // shingles
    const Vector3f rel = p - s.origin;
    const float v = rel.dot(s.v_axis), u = rel.dot(s.u_axis);
    const float row = std::floor(v / 0.25f);
    const float k = Fract(v / 0.25f) < 0.15f || Fract(u / 0.35f + 0.5f * row) < 0.06f ? 0.55f : 1.0f;
    r.albedo = st.color2.cwiseProduct(Vector3f(0.5f, 0.35f, 0.3f)) * k;
  }
  r.reflectivity = 0.2f;
  return r;
}

}  // namespace

ShadeResult ShadeSurface(const ShadeContext& c, const Surface& s, const Vector3f& p, const Vector3f& n,
                         float fp) {
  const TextureSet& tx = *c.textures;
  const ObjectStyle& st = c.town->objects[s.object];
  ShadeResult r;
  switch (s.material) {
    case Material::kGround: return Ground(c, p, fp);
    case Material::kCurb:
      r.albedo = Vector3f::Constant(0.38f) * Detail(tx.photos[kGravel], p.x() + p.y(), p.z() * 3, fp * 512, 0.3f);
      r.reflectivity = 0.35f;
      return r;
    case Material::kFacade: return Facade(c, s, p, fp);
    case Material::kRoof: return Roof(c, s, p, n, fp);
    case Material::kTrunk:
      r.albedo = st.color2 * Detail(tx.photos[kGravel], (p.x() + p.y()) * 0.7f, p.z() * 0.3f, fp * 512, 0.4f);
      r.reflectivity = 0.3f;
      return r;
    case Material::kFoliage: {
      const Vector3f g = tx.photos[kGrass].Sample((p.x() - p.y()) / 1.3f, p.z() / 1.3f + p.x() * 0.3f, fp * 512 / 1.3f);
      r.albedo = st.color * (0.35f + 1.6f * Gray(g));
      r.reflectivity = 0.3f;
      return r;
    }
    case Material::kPole: r.albedo = st.color * 0.8f; r.reflectivity = 0.4f; return r;
    case Material::kLamp: r.albedo = Vector3f(0.8f, 0.8f, 0.75f); r.emission = 0.3f; return r;
    case Material::kCarBody: r.albedo = st.color * 0.7f; r.specular = 0.15f; r.reflectivity = 0.45f; return r;
    case Material::kCarGlass: r.albedo = Vector3f(0.03f, 0.035f, 0.04f); r.specular = 0.5f; r.reflectivity = 0.05f; return r;
    case Material::kTire: r.albedo = Vector3f::Constant(0.03f); r.reflectivity = 0.1f; return r;
    case Material::kSignPlate: {
      const Vector3f rel = p - s.origin;
      const float u = rel.dot(s.u_axis) / std::max(0.01f, s.u_extent), v = rel.dot(s.v_axis) / std::max(0.01f, s.v_extent);
      const float e = std::min(std::min(u, 1 - u), std::min(v, 1 - v));
      const float cx = u - 0.5f, cy = v - 0.5f;
      bool white = e < 0.07f;
      switch (st.wall_kind) {
        case 0: white = white || (std::fabs(cy) < 0.09f && std::fabs(cx) < 0.32f); break;
        case 1: white = white || (cx * cx + cy * cy < 0.09f && cx * cx + cy * cy > 0.05f); break;
        case 2: white = white || (std::fabs(cx) + std::fabs(cy) < 0.2f); break;
        default: white = white || (std::fabs(cx) < 0.08f || (cy > 0.1f && std::fabs(cx) < 0.28f)); break;
      }
      r.albedo = white ? Vector3f(0.85f, 0.85f, 0.85f) : st.color;
      r.reflectivity = 0.95f;
      return r;
    }
  }
  r.albedo = Vector3f::Constant(0.5f);
  return r;
}

float LidarReflectivity(const ShadeContext& c, const Surface& s, const Vector3f& p) {
  switch (s.material) {
    case Material::kGround: {
      const TownOptions& to = c.options->town;
      const StreetQuery q = c.town->index.Query(Eigen::Vector2d(p.x(), p.y()));
      const double hw = to.road_half_width_m;
      if (q.distance < hw) {
        const bool lines = q.node_distance > hw + 0.5 &&
                           ((q.distance < 0.08 && Fract(static_cast<float>(q.arclength) / 6.0f) < 0.5f) ||
                            std::fabs(q.distance - (hw - 0.35)) < 0.07);
        return lines ? 0.6f : 0.12f;
      }
      return q.distance < hw + to.sidewalk_width_m ? 0.3f : 0.25f;
    }
    case Material::kCurb: return 0.35f;
    case Material::kFacade: return 0.35f;
    case Material::kRoof: return 0.2f;
    case Material::kTrunk: return 0.3f;
    case Material::kFoliage: return 0.3f;
    case Material::kPole: return 0.4f;
    case Material::kLamp: return 0.5f;
    case Material::kCarBody: return 0.45f;
    case Material::kCarGlass: return 0.05f;
    case Material::kTire: return 0.1f;
    case Material::kSignPlate: return 0.95f;
  }
  return 0.3f;
}

Vector3f SkyColor(const TextureSet& t, const Vector3f& d, const Vector3f& sun, const Vector3f& o,
                  const Eigen::Vector2f& drift, float cloud_height) {
  const float el = std::max(0.0f, d.z());
  const Vector3f horizon(0.62f, 0.7f, 0.82f), zenith(0.12f, 0.28f, 0.68f);
  const float k = std::pow(el, 0.5f);
  Vector3f c = horizon * (1 - k) + zenith * k;
  const float cs = std::max(0.0f, d.dot(sun));
  c += Vector3f(1.0f, 0.9f, 0.7f) * (0.25f * std::pow(cs, 8.0f) + 6.0f * std::pow(cs, 900.0f));
  if (d.z() > 0.02f) {
    // Clouds on a plane cloud_height up, where the ray meets it; thinner
    // towards the horizon.
    const float s = std::max(1.0f, cloud_height - o.z()) / d.z();
    const float cu = (o.x() + d.x() * s - drift.x()) / 3000.0f, cv = (o.y() + d.y() * s - drift.y()) / 3000.0f;
    const float dens = Smooth(0.45f, 0.75f, Gray(t.clouds.Sample(cu, cv, 1.0f + s / 800.0f)));
    const float fade = Smooth(0.02f, 0.2f, d.z());
    const Vector3f cloud = Vector3f(0.85f, 0.86f, 0.9f) * (0.75f + 0.25f * Gray(t.noise.Sample(cu * 7, cv * 7, 1)));
    c = c * (1 - dens * fade) + cloud * (dens * fade);
  }
  if (d.z() < 0) c = Vector3f(0.55f, 0.58f, 0.62f);  // haze below the horizon
  return c;
}

}  // namespace hdpv::sim::detail
