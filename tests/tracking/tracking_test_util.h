#pragma once
// A synthetic tracking scene: 400 landmarks at 5..30 m around the origin with
// random descriptors, seen by one reference keyframe at the origin, and
// frames whose features are the landmarks' projections under a known pose
// (in landmark order, so feature i is landmark i when all are in view).
#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/core.hpp>
#include <random>
#include <vector>

#include "hdpv/mapping/map.h"

namespace hdpv::tracking {
namespace {

struct Scene {
  mapping::Map map;
  KeyframeId reference;
  std::vector<LandmarkId> ids;
  std::vector<cv::Mat> descriptors;
};

Scene MakeScene(std::mt19937& rng, const geometry::EquirectCamera& cam) {
  Scene s;
  std::uniform_real_distribution<double> u(-1, 1);
  std::uniform_int_distribution<int> byte(0, 255);
  mapping::Keyframe kf;
  kf.camera = cam;
  const int n = 400;
  for (int i = 0; i < n; ++i) {
    // Points around the camera at 5..30 m, away from the poles.
    const double az = M_PI * u(rng), el = 0.6 * u(rng), r = 17.5 + 12.5 * u(rng);
    const Eigen::Vector3d p(r * std::cos(el) * std::cos(az), r * std::cos(el) * std::sin(az),
                            r * std::sin(el));
    mapping::Landmark lm;
    lm.p_in_world = p;
    cv::Mat d(1, 32, CV_8U);
    for (int b = 0; b < 32; ++b) d.at<uint8_t>(0, b) = static_cast<uint8_t>(byte(rng));
    lm.descriptor = d;
    s.descriptors.push_back(d);
    s.ids.push_back(s.map.AddLandmark(lm));
    kf.octaves.push_back(0);
    kf.bearings.push_back(p.normalized().cast<float>());
    kf.ranges.push_back(static_cast<float>(p.norm()));
    kf.landmarks.push_back(s.ids.back());
  }
  cv::vconcat(s.descriptors, kf.descriptors);
  s.reference = s.map.AddKeyframe(kf);
  return s;
}

mapping::Keyframe MakeFrame(const Scene& s, const geometry::EquirectCamera& cam,
                            const geometry::Rigid3d& cam_from_world, double pixel_noise, std::mt19937& rng) {
  std::normal_distribution<double> n01(0, 1);
  mapping::Keyframe f;
  f.camera = cam;
  std::vector<cv::Mat> ds;
  for (size_t i = 0; i < s.ids.size(); ++i) {
    const Eigen::Vector3d p_in_cam = cam_from_world * s.map.landmark(s.ids[i]).p_in_world;
    Eigen::Vector2d uv;
    if (!cam.Project(p_in_cam, &uv)) continue;
    uv += pixel_noise * Eigen::Vector2d(n01(rng), n01(rng));
    f.octaves.push_back(0);
    f.bearings.push_back(cam.Unproject(uv).cast<float>());
    f.ranges.push_back(0.f);
    f.landmarks.push_back(LandmarkId());
    ds.push_back(s.descriptors[i]);
  }
  cv::vconcat(ds, f.descriptors);
  return f;
}

// Only the first n features of a frame (the others never detected).
void KeepFirstFeatures(mapping::Keyframe* f, size_t n) {
  f->octaves.resize(n);
  f->bearings.resize(n);
  f->ranges.resize(n);
  f->landmarks.resize(n);
  f->descriptors = f->descriptors.rowRange(0, static_cast<int>(n)).clone();
}

}  // namespace
}  // namespace hdpv::tracking
