#pragma once
// Dense depth D̂ and its trusted region OR_t, and the interface every
// densifier (interpolation baseline, PanoDARS) implements.
#include <opencv2/core.hpp>
#include <string>

#include "hdpv/depth/projection.h"
#include "hdpv/geometry/equirect_camera.h"

namespace hdpv::depth {

struct DenseDepth {
  geometry::EquirectCamera camera;
  cv::Mat range;    // CV_32F, metres along the ray; 0 = unknown. May be > 0 outside OR_t
                    // (an untrusted estimate): consumers that need trusted depth test or_mask.
  cv::Mat or_mask;  // CV_8U, 255 = inside OR_t (depth trusted), 0 = not
};

// Diagnostic ("oracle depth"): the values inside OR_t replaced by depth_gt
// (CV_32F of D̂'s size, metres along the ray, 0 = none), so a run shows what
// is left of the error once depth is perfect. Pixels of OR_t without ground
// truth (sky) leave OR_t. OR_t itself stays the densifier's.
void OverwriteWithGroundTruth(const cv::Mat& depth_gt, DenseDepth* dense);

class Densifier {
 public:
  virtual ~Densifier() = default;
  // The factory name ("interp", "panodars", ...).
  virtual std::string name() const = 0;
  // image_bgr: the frame's panorama (CV_8UC3, the sparse depth's size); a
  // densifier that does not look at pixels may ignore it. Not const: a
  // densifier may keep state between frames (e.g. warm-starting an optimiser),
  // so one instance serves one sequence, frames in order.
  virtual DenseDepth Densify(const cv::Mat& image_bgr, const SparseDepth& sparse) = 0;
};

}  // namespace hdpv::depth
