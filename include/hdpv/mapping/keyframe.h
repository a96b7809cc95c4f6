#pragma once
#include <cstdint>
// A keyframe: pose, features and the feature -> landmark association. Owned by
// mapping::Map by value; refer to it by KeyframeId.
#include <Eigen/Core>
#include <map>
#include <opencv2/core.hpp>
#include <vector>

#include "hdpv/core/ids.h"
#include "hdpv/geometry/equirect_camera.h"
#include "hdpv/geometry/rigid3.h"

namespace hdpv::mapping {

struct Keyframe {
  KeyframeId id;
  FrameId frame;
  double timestamp_s = 0.0;
  geometry::Rigid3d cam_from_world;
  geometry::EquirectCamera camera;  // resolution: bearing sigma = pi / H * scale^octave

  // Per feature i (all of the same length):
  // Pyramid level (ORB octave). The keypoint itself is not kept: Uv() gives
  // its position, and a cv::KeyPoint cost 28 bytes per feature (about 56 KB
  // per keyframe at 2000 features) for the one byte read.
  std::vector<std::int8_t> octaves;
  cv::Mat descriptors;  // N x 32 CV_8U (row i)
  // Unit, camera frame. Single precision: its rounding (6e-8 rad) is 1e-5 of
  // a pixel's angle at 1024 px, and it halves the largest array after the
  // descriptors (24 KB per keyframe at 2000 features). The image position is
  // not stored: Uv() projects the bearing (another 32 KB per keyframe).
  std::vector<Eigen::Vector3f> bearings;
  std::vector<float> ranges;          // densified range D̂ (m); 0 = outside OR_t
  std::vector<LandmarkId> landmarks;  // invalid = none; change only through Map

  // Up direction measured in the image (features::EstimateVertical; unit,
  // camera frame) and its angular sigma; up_sigma_rad <= 0: none. Local BA
  // turns it into a roll/pitch prior toward Map::UpInWorld().
  Eigen::Vector3d up_in_cam = Eigen::Vector3d::UnitZ();
  double up_sigma_rad = 0.0;

  // Spanning tree (ORB-SLAM's): the covisible keyframe sharing most landmarks
  // when it was inserted; maintained by Map on keyframe erasure.
  KeyframeId parent;
  // Loop edges, for the loop closer; a keyframe with loop edges is not culled.
  std::vector<KeyframeId> loop_edges;

  int NumFeatures() const { return static_cast<int>(bearings.size()); }
  Eigen::Vector3d Bearing(int i) const { return bearings[static_cast<size_t>(i)].cast<double>(); }
  double Range(int i) const { return ranges[static_cast<size_t>(i)]; }
  // Continuous equirect coordinates of feature i (camera.Project of its bearing).
  Eigen::Vector2d Uv(int i) const;
  std::vector<Eigen::Vector2d> Uvs() const;
  int NumLandmarks() const;
  geometry::Rigid3d WorldFromCam() const { return cam_from_world.Inverse(); }
  Eigen::Vector3d CentreInWorld() const { return cam_from_world.Inverse().translation; }
  // Throws ContractError when the per-feature arrays disagree in length.
  void CheckSizes() const;
};

}  // namespace hdpv::mapping
