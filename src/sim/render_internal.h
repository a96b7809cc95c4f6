#pragma once
// Private to src/sim: textures and the material shader used by renderer.cpp.
#include <embree3/rtcore.h>

#include <Eigen/Core>
#include <cmath>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "hdpv/sim/options.h"
#include "hdpv/sim/town.h"

namespace hdpv::sim::detail {

// A tiling RGB texture in linear [0, 1] with a mip pyramid.
class Texture {
 public:
  Texture() = default;
  explicit Texture(const cv::Mat& bgr8);  // sRGB-ish 8-bit BGR or gray
  // (u, v) in tiles (wrapping); footprint: texels of level 0 covered by one pixel.
  Eigen::Vector3f Sample(float u, float v, float footprint) const;
  // Same without wrapping: clamps to the border (posters, signs).
  Eigen::Vector3f SampleClamped(float u, float v, float footprint) const;
  int width() const { return mips_.empty() ? 0 : mips_[0].cols; }
  int height() const { return mips_.empty() ? 0 : mips_[0].rows; }
  bool empty() const { return mips_.empty(); }

 private:
  Eigen::Vector3f Fetch(int level, float x, float y, bool wrap) const;
  Eigen::Vector3f SampleImpl(float u, float v, float footprint, bool wrap) const;
  std::vector<cv::Mat> mips_;  // CV_32FC3, RGB order, continuous
};

enum PhotoId { kBrick = 0, kGravel, kGrass, kCamera, kCoffee, kChelsea, kAstronaut, kRocket, kText, kNumPhotos };

struct TextureSet {
  std::vector<Texture> photos;  // PhotoId order
  Texture noise;                // procedural fbm, gray
  Texture clouds;               // procedural fbm, gray, larger features
  std::vector<Texture> signs;   // Town::sign_texts rendered
};
TextureSet LoadTextures(const std::string& dir, const Town& town, std::uint64_t seed);

// HSV (each in [0, 1]) to linear RGB.
inline Eigen::Vector3f HsvToRgb(float h, float s, float v) {
  const float c = v * s, hp = h * 6, x = c * (1 - std::fabs(std::fmod(hp, 2.0f) - 1));
  Eigen::Vector3f rgb;
  if (hp < 1) rgb = {c, x, 0};
  else if (hp < 2) rgb = {x, c, 0};
  else if (hp < 3) rgb = {0, c, x};
  else if (hp < 4) rgb = {0, x, c};
  else if (hp < 5) rgb = {x, 0, c};
  else rgb = {c, 0, x};
  return rgb + Eigen::Vector3f::Constant(v - c);
}

// Result of shading one hit.
struct ShadeResult {
  Eigen::Vector3f albedo;   // linear
  float specular = 0;       // mirror-like sky reflection weight (glass, cars)
  float emission = 0;       // lamps
  float reflectivity = 0.3f;  // LiDAR
};

struct ShadeContext {
  const Town* town = nullptr;
  const TextureSet* textures = nullptr;
  const SimOptions* options = nullptr;
};

// p: world hit point, n: unit normal facing the viewer, footprint_m: size of
// one pixel on the surface.
ShadeResult ShadeSurface(const ShadeContext& c, const Surface& s, const Eigen::Vector3f& p,
                         const Eigen::Vector3f& n, float footprint_m);
// LiDAR return strength in [0, 1] before the incidence term (cheap: no textures).
float LidarReflectivity(const ShadeContext& c, const Surface& s, const Eigen::Vector3f& p);

// Sky radiance (linear) in world direction d (unit) seen from o; the cloud
// layer lies cloud_height above the road, shifted by drift (m) along it.
Eigen::Vector3f SkyColor(const TextureSet& t, const Eigen::Vector3f& d, const Eigen::Vector3f& sun_dir,
                         const Eigen::Vector3f& o, const Eigen::Vector2f& drift, float cloud_height);

}  // namespace hdpv::sim::detail
