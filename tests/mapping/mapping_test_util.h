#pragma once
// A synthetic street: keyframes driving along x, points on facades, one
// random binary descriptor per point (observations flip a few bits).
#include <random>
#include <vector>

#include "hdpv/mapping/map.h"

namespace hdpv::mapping::testing {

struct Street {
  std::vector<geometry::Rigid3d> cam_from_world;
  std::vector<Eigen::Vector3d> points;
  std::vector<cv::Mat> descriptors;  // per point
  std::vector<std::vector<int>> point_of_feature;  // per keyframe
};

inline Eigen::Vector3d RandomUnit(std::mt19937& rng) {
  std::normal_distribution<double> n;
  return Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
}

inline Street MakeStreet(int num_keyframes, int num_points, double spacing_m, std::mt19937& rng) {
  Street s;
  for (int i = 0; i < num_keyframes; ++i) {
    const Eigen::Quaterniond r(Eigen::AngleAxisd(0.02 * i, Eigen::Vector3d::UnitZ()));
    s.cam_from_world.push_back(
        geometry::Rigid3d(r, Eigen::Vector3d(spacing_m * i, 0.2 * std::sin(i), 0)).Inverse());
  }
  std::uniform_real_distribution<double> ux(-15, spacing_m * num_keyframes + 15), uz(-2, 12), u(0, 1);
  for (int j = 0; j < num_points; ++j) {
    const double y = u(rng) < 0.5 ? -6 - 6 * u(rng) : 6 + 6 * u(rng);
    s.points.emplace_back(ux(rng), y, uz(rng));
    cv::Mat d(1, 32, CV_8U);
    for (int b = 0; b < 32; ++b) d.at<uint8_t>(0, b) = static_cast<uint8_t>(rng() & 0xff);
    s.descriptors.push_back(d);
  }
  return s;
}

// Keyframe i's features: every point within max_view_m, shuffled; ranges set
// for points within depth_range_m (the OR_t stand-in), no landmarks linked.
inline Keyframe MakeKeyframe(Street& s, int i, double max_view_m, double depth_range_m,
                             std::mt19937& rng) {
  Keyframe kf;
  kf.frame = FrameId(static_cast<uint32_t>(10 * i));
  kf.timestamp_s = 0.1 * i;
  kf.cam_from_world = s.cam_from_world[i];
  kf.camera = geometry::EquirectCamera(1024, 512);
  std::vector<int> visible;
  for (size_t j = 0; j < s.points.size(); ++j) {
    if ((s.cam_from_world[i] * s.points[j]).norm() < max_view_m) visible.push_back(static_cast<int>(j));
  }
  std::shuffle(visible.begin(), visible.end(), rng);
  kf.descriptors = cv::Mat(static_cast<int>(visible.size()), 32, CV_8U);
  for (size_t f = 0; f < visible.size(); ++f) {
    const int j = visible[f];
    const Eigen::Vector3d p_in_cam = s.cam_from_world[i] * s.points[j];
    const Eigen::Vector3d b = p_in_cam.normalized();
    kf.octaves.push_back(0);
    kf.bearings.push_back(b.cast<float>());
    kf.ranges.push_back(p_in_cam.norm() < depth_range_m ? static_cast<float>(p_in_cam.norm()) : 0.f);
    kf.landmarks.push_back(LandmarkId());
    cv::Mat row = kf.descriptors.row(static_cast<int>(f));
    s.descriptors[j].copyTo(row);
    row.at<uint8_t>(0, rng() % 32) ^= static_cast<uint8_t>(1u << (rng() % 8));  // one flipped bit
  }
  s.point_of_feature.push_back(visible);
  return kf;
}

// A map over the whole street with one landmark per point seen by >= 1
// keyframe, every observation linked. landmark_of_point[j] (invalid if unseen).
inline Map MakeLinkedMap(Street& s, double max_view_m, std::mt19937& rng,
                         std::vector<LandmarkId>* landmark_of_point) {
  Map map;
  landmark_of_point->assign(s.points.size(), LandmarkId());
  std::vector<KeyframeId> kf_ids;
  for (size_t i = 0; i < s.cam_from_world.size(); ++i) {
    Keyframe kf = MakeKeyframe(s, static_cast<int>(i), max_view_m, max_view_m, rng);
    for (size_t f = 0; f < kf.landmarks.size(); ++f) {
      const int j = s.point_of_feature[i][f];
      if (!(*landmark_of_point)[j].Valid()) {
        Landmark lm;
        lm.p_in_world = s.points[j];
        lm.descriptor = s.descriptors[j].clone();
        lm.created_by = KeyframeId(static_cast<uint32_t>(i));
        (*landmark_of_point)[j] = map.AddLandmark(lm);
      }
      kf.landmarks[f] = (*landmark_of_point)[j];
    }
    kf_ids.push_back(map.AddKeyframe(std::move(kf)));
  }
  return map;
}

}  // namespace hdpv::mapping::testing
