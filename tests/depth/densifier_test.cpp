#include "hdpv/depth/densifier.h"

#include <gtest/gtest.h>

namespace hdpv::depth {
namespace {

TEST(OverwriteWithGroundTruth, ReplacesInsideOrAndDropsPixelsWithoutTruth) {
  DenseDepth d;
  d.camera = geometry::EquirectCamera(4, 2);
  d.range = (cv::Mat_<float>(2, 4) << 5, 6, 7, 8, 9, 10, 11, 12);
  d.or_mask = (cv::Mat_<std::uint8_t>(2, 4) << 255, 255, 0, 255, 0, 255, 255, 0);
  const cv::Mat gt = (cv::Mat_<float>(2, 4) << 5.5f, 0, 7.5f, 8.5f, 9.5f, 10.5f, 0, 12.5f);
  OverwriteWithGroundTruth(gt, &d);
  // Inside OR_t with truth: the truth. Inside without truth: leaves OR_t.
  // Outside OR_t: untouched, still outside.
  const cv::Mat want_range = (cv::Mat_<float>(2, 4) << 5.5f, 6, 7, 8.5f, 9, 10.5f, 11, 12);
  const cv::Mat want_mask = (cv::Mat_<std::uint8_t>(2, 4) << 255, 0, 0, 255, 0, 255, 0, 0);
  EXPECT_EQ(cv::countNonZero(d.range != want_range), 0);
  EXPECT_EQ(cv::countNonZero(d.or_mask != want_mask), 0);
}

TEST(OverwriteWithGroundTruth, RejectsAMismatchedSize) {
  DenseDepth d;
  d.range = cv::Mat::zeros(2, 4, CV_32F);
  d.or_mask = cv::Mat::zeros(2, 4, CV_8U);
  EXPECT_ANY_THROW(OverwriteWithGroundTruth(cv::Mat::zeros(2, 3, CV_32F), &d));
}

}  // namespace
}  // namespace hdpv::depth
