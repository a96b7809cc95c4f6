#pragma once
// A map point. Owned by mapping::Map by value; refer to it by LandmarkId.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "hdpv/core/ids.h"

namespace hdpv::mapping {

// Feature `feature` of keyframe `keyframe` observes the landmark.
struct Observation {
  KeyframeId keyframe;
  int feature = -1;
  friend bool operator==(const Observation& a, const Observation& b) {
    return a.keyframe == b.keyframe && a.feature == b.feature;
  }
};

// A 256-bit ORB descriptor by value: a cv::Mat per landmark costs about
// 300 bytes of header and allocations for its 32 bytes of data.
struct OrbDescriptor {
  std::array<std::uint8_t, 32> bytes{};
  bool valid = false;

  OrbDescriptor() = default;
  // row: 1 x 32 CV_8U (ContractError otherwise).
  OrbDescriptor& operator=(const cv::Mat& row);
  bool empty() const { return !valid; }
  const std::uint8_t* data() const { return bytes.data(); }
  cv::Mat AsMat() const;  // 1 x 32 CV_8U copy (empty when not valid)
};

enum class LandmarkOrigin { kDepth, kTriangulation };
const char* ToString(LandmarkOrigin o);

struct Landmark {
  LandmarkId id;
  Eigen::Vector3d p_in_world = Eigen::Vector3d::Zero();
  OrbDescriptor descriptor;               // the most representative observation's
  std::vector<Observation> observations;  // kept consistent by Map

  // Provenance (the depth-association pass, Algorithm 1, reads and writes these).
  LandmarkOrigin origin = LandmarkOrigin::kDepth;
  KeyframeId created_by;
  double creation_range_m = 0.0;    // range from created_by at creation (depth or triangulated)
  bool modified_by_depth = false;   // moved by depth association since creation
  FrameId last_depth_frame;         // frame whose depth last created/modified it (invalid: none)
  double last_depth_range_m = 0.0;  // that depth (0: never set by depth)

  // Culling counters (ORB-SLAM's): frames in whose view it was predicted, and
  // frames in which it was actually matched.
  int visible = 1;
  int found = 1;

  // View checks: mean viewing direction (unit, world) and the distance range
  // over which ORB can detect it (from the reference observation's octave).
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  double min_distance_m = 0.0;
  double max_distance_m = 0.0;

  double FoundRatio() const { return visible > 0 ? static_cast<double>(found) / visible : 0.0; }
  int NumObservations() const { return static_cast<int>(observations.size()); }
  // The observation by keyframe kf, or nullptr.
  const Observation* ObservationIn(KeyframeId kf) const;
};

}  // namespace hdpv::mapping
