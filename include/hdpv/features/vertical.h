#pragma once
// The camera's up direction from the vertical edges in a panorama.
//
// Why: frame-to-frame tracking drifts in roll and pitch as well as in yaw,
// and on generated streets that drift is a bias (measured at commit 83a59a1:
// features whose true depth exceeds their LiDAR depth tilt the camera nose
// up in forward motion), which makes the trajectory climb. Building corners,
// poles, window jambs and tree trunks are vertical in the world; each one
// fixes the up direction in the camera to a plane, and many of them fix it
// absolutely, so a keyframe's roll and pitch get a measurement that does not
// drift. Yaw stays unobserved (every vertical line is parallel).
//
// How: line segments (OpenCV's LSD) on the grey panorama resized to
// work_width, within max_abs_elevation_deg of the horizon. A 3D line's image
// is a great circle; its plane's normal n is refitted to the edge pixels
// (gradient maxima across the segment, sub-pixel), not taken from LSD's end
// points, which lie on a straight axis off the curve; segments that do not
// fit a great circle to 0.7 px are dropped. A vertical line's plane contains
// up, so n . up = 0. Segments whose n is within gate_deg of
// perpendicular to the predicted up (from the tracked pose) vote; up is the
// unit vector minimising sum w (n . up)^2 (w = segment angular length), i.e.
// the eigenvector of sum w n n^T with the smallest eigenvalue; it is
// re-estimated with the gate narrowed to refine_gate_deg around the estimate.
// Lines that are not vertical but whose plane holds the up direction (a
// horizontal line straight overhead along the road) pass the gate; they are
// few. Masked pixels (the vehicle body, which moves with the camera) vote
// for nothing.
#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "hdpv/core/config.h"
#include "hdpv/geometry/equirect_camera.h"

namespace hdpv::features {

// Section "features.vertical".
struct VerticalOptions {
  int work_width = 1024;          // LSD runs on the panorama resized to this width (px)
  double min_length_deg = 2.0;    // shorter segments do not vote (angular length)
  double gate_deg = 3.0;          // |asin(n . predicted up)| below this votes
  double refine_gate_deg = 1.0;   // the same around the first estimate
  int refine_iterations = 2;
  int min_segments = 20;          // fewer voting segments: no estimate
  double max_correction_deg = 3.0;  // an estimate farther from the prediction is refused
  double max_abs_elevation_deg = 70.0;  // rows farther from the horizon are not searched

  template <class V>
  void VisitFields(V& v) {
    v.Field("work_width", work_width, "LSD runs on the panorama resized to this width (px)");
    v.Field("min_length_deg", min_length_deg, "angular length a segment needs to vote (deg)");
    v.Field("gate_deg", gate_deg, "a segment votes when its plane is within this of holding the predicted up (deg)");
    v.Field("refine_gate_deg", refine_gate_deg, "the same gate around the first estimate (deg)");
    v.Field("refine_iterations", refine_iterations, "re-estimations with the narrow gate");
    v.Field("min_segments", min_segments, "voting segments needed for an estimate");
    v.Field("max_correction_deg", max_correction_deg, "estimates farther than this from the prediction are refused (deg)");
    v.Field("max_abs_elevation_deg", max_abs_elevation_deg, "only rows within this of the horizon are searched (deg)");
  }
  void Check() const;
};

struct VerticalEstimate {
  bool ok = false;
  Eigen::Vector3d up_in_cam = Eigen::Vector3d::UnitZ();  // unit
  int segments = 0;        // voting segments of the last iteration
  double rms_deg = 0.0;    // RMS of asin(n . up) over them
};

// grey: CV_8U panorama of camera's size; mask: empty or CV_8U of the same
// size, 0 = ignore (a segment votes when both its ends are unmasked).
// predicted_up_in_cam: unit.
VerticalEstimate EstimateVertical(const cv::Mat& grey, const cv::Mat& mask, const geometry::EquirectCamera& camera,
                                  const Eigen::Vector3d& predicted_up_in_cam, const VerticalOptions& options);

}  // namespace hdpv::features
