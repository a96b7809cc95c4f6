#include "hdpv/depth/depth_accuracy.h"

#include <gtest/gtest.h>

namespace hdpv::depth {
namespace {

using geometry::EquirectCamera;

DenseDepth Constant(const EquirectCamera& cam, float value) {
  DenseDepth d;
  d.camera = cam;
  d.range = cv::Mat(cam.height(), cam.width(), CV_32F, cv::Scalar(value));
  d.or_mask = cv::Mat(cam.height(), cam.width(), CV_8U, cv::Scalar(255));
  return d;
}

TEST(EvaluateDepth, KnownErrorsInsideAndInTheBand) {
  const EquirectCamera cam(100, 50);
  DenseDepth est = Constant(cam, 0.f);
  est.or_mask.setTo(0);
  cv::Mat gt(50, 100, CV_32F, cv::Scalar(10.f));
  // OR_t: rows 10..19, est = 11 (error 1, rel 0.1). Band of 3: rows 7..9 and 20..22;
  // est = 20 there (error 10, rel 1, outside delta1) except row 22 unknown.
  est.or_mask.rowRange(10, 20).setTo(255);
  est.range.rowRange(10, 20).setTo(11.f);
  est.range.rowRange(7, 10).setTo(20.f);
  est.range.rowRange(20, 22).setTo(20.f);
  est.range.rowRange(30, 40).setTo(5.f);  // far from OR_t: not counted anywhere
  gt.at<float>(12, 5) = 0.f;              // no ground truth there
  const DepthAccuracy acc = EvaluateDepth(est, gt, 3);
  EXPECT_EQ(acc.or_pixels, 1000u);
  EXPECT_EQ(acc.or_gt_pixels, 999u);
  const DepthErrorStats in = acc.in_or.Stats();
  EXPECT_EQ(in.pixels, 999u);
  EXPECT_NEAR(in.mae_m, 1.0, 1e-9);
  EXPECT_NEAR(in.rmse_m, 1.0, 1e-9);
  EXPECT_NEAR(in.absrel, 0.1, 1e-9);
  EXPECT_NEAR(in.relbias, 0.1, 1e-9);
  EXPECT_NEAR(in.delta1, 1.0, 1e-12);
  EXPECT_EQ(acc.band_gt_pixels, 600u);
  const DepthErrorStats band = acc.band.Stats();
  EXPECT_EQ(band.pixels, 500u);
  EXPECT_NEAR(band.mae_m, 10.0, 1e-9);
  EXPECT_NEAR(band.absrel, 1.0, 1e-9);
  EXPECT_EQ(band.delta1, 0.0);
}

TEST(EvaluateDepth, BandWrapsAcrossTheSeam) {
  const EquirectCamera cam(100, 50);
  DenseDepth est = Constant(cam, 10.f);
  est.or_mask.setTo(0);
  est.or_mask.col(0).setTo(255);
  const cv::Mat gt(50, 100, CV_32F, cv::Scalar(10.f));
  const DepthAccuracy acc = EvaluateDepth(est, gt, 2);
  EXPECT_EQ(acc.band_gt_pixels, 50u * 4u);  // columns 98, 99, 1, 2
}

TEST(DepthErrorSums, MergeEqualsPooled) {
  DepthErrorSums a, b, all;
  a.Add(1.0, 2.0);
  b.Add(3.0, 2.5);
  b.Add(10.0, 4.0);
  all.Add(1.0, 2.0);
  all.Add(3.0, 2.5);
  all.Add(10.0, 4.0);
  a.Merge(b);
  EXPECT_DOUBLE_EQ(a.Stats().rmse_m, all.Stats().rmse_m);
  EXPECT_DOUBLE_EQ(a.Stats().mae_m, (1.0 + 0.5 + 6.0) / 3);
  EXPECT_DOUBLE_EQ(a.Stats().delta1, 1.0 / 3);
  EXPECT_DOUBLE_EQ(a.Stats().relbias, all.Stats().relbias);
  EXPECT_EQ(DepthErrorSums().Stats().pixels, 0u);
}

// A bias is signed: errors of both signs cancel in it, not in AbsRel.
TEST(DepthErrorSums, BiasIsSignedAbsRelIsNot) {
  DepthErrorSums s;
  s.Add(11.0, 10.0);
  s.Add(18.0, 20.0);
  EXPECT_NEAR(s.Stats().absrel, (0.1 + 0.1) / 2, 1e-12);
  EXPECT_NEAR(s.Stats().relbias, (0.1 - 0.1) / 2, 1e-12);
  s.Add(9.0, 10.0);
  EXPECT_NEAR(s.Stats().relbias, -0.1 / 3, 1e-12);
}

TEST(SampleDepth, BilinearInsideNearestAtTheEdgeZeroOutside) {
  const EquirectCamera cam(40, 20);
  DenseDepth d = Constant(cam, 0.f);
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 40; ++x) d.range.at<float>(y, x) = static_cast<float>(2.0 + 0.5 * x + 0.25 * y);
  // Bilinear reproduces the linear field at any point between pixel centres.
  EXPECT_NEAR(SampleDepth(d, {10.5, 5.5}), 2.0 + 0.5 * 10 + 0.25 * 5, 1e-5);
  EXPECT_NEAR(SampleDepth(d, {10.8, 5.1}), 2.0 + 0.5 * 10.3 + 0.25 * 4.6, 1e-5);
  // Outside OR_t: 0; with a neighbour outside OR_t: the nearest pixel's value.
  d.or_mask.at<uchar>(5, 11) = 0;
  EXPECT_EQ(SampleDepth(d, {11.2, 5.7}), 0.f);
  EXPECT_FLOAT_EQ(SampleDepth(d, {10.8, 5.7}), d.range.at<float>(5, 10));
  // Across the seam: u = 0.2 blends columns 39 and 0.
  DenseDepth c = Constant(cam, 0.f);
  c.range.col(39).setTo(4.f);
  c.range.col(0).setTo(8.f);
  EXPECT_NEAR(SampleDepth(c, {0.2, 10.5}), 0.3 * 4 + 0.7 * 8, 1e-5);
  EXPECT_NEAR(SampleDepth(c, {39.9, 10.5}), 0.6 * 4 + 0.4 * 8, 1e-5);
}

}  // namespace
}  // namespace hdpv::depth
