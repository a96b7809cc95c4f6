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
  // Pyramid level (ORB octave). The keypoint itself is not kept: uv holds
  // its position, and a cv::KeyPoint cost 28 bytes per feature (about 56 KB
  // per keyframe at 2000 features) for the one byte read.
  std::vector<std::int8_t> octaves;
  cv::Mat descriptors;                   // N x 32 CV_8U (row i)
  std::vector<Eigen::Vector2d> uv;       // continuous equirect coordinates
  std::vector<Eigen::Vector3d> bearings;  // unit, camera frame
  std::vector<double> ranges;            // densified range D̂ (m); 0 = outside OR_t
  std::vector<LandmarkId> landmarks;     // invalid = none; change only through Map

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
  int NumLandmarks() const;
  geometry::Rigid3d WorldFromCam() const { return cam_from_world.Inverse(); }
  Eigen::Vector3d CentreInWorld() const { return cam_from_world.Inverse().translation; }
  // Throws ContractError when the per-feature arrays disagree in length.
  void CheckSizes() const;
};

}  // namespace hdpv::mapping
