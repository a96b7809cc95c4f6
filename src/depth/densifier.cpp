#include "hdpv/depth/densifier.h"

#include "hdpv/core/error.h"

namespace hdpv::depth {

void OverwriteWithGroundTruth(const cv::Mat& depth_gt, DenseDepth* dense) {
  HDPV_CHECK(depth_gt.type() == CV_32F && depth_gt.size() == dense->range.size(),
             "depth_gt must be CV_32F of D̂'s size");
  HDPV_CHECK(dense->range.type() == CV_32F && dense->or_mask.type() == CV_8U &&
                 dense->or_mask.size() == dense->range.size(),
             "D̂ must be CV_32F with a CV_8U OR_t mask of its size");
  for (int r = 0; r < depth_gt.rows; ++r) {
    const float* g = depth_gt.ptr<float>(r);
    float* d = dense->range.ptr<float>(r);
    std::uint8_t* m = dense->or_mask.ptr<std::uint8_t>(r);
    for (int c = 0; c < depth_gt.cols; ++c) {
      if (!m[c]) continue;
      if (g[c] > 0) {
        d[c] = g[c];
      } else {
        m[c] = 0;
      }
    }
  }
}

}  // namespace hdpv::depth
