#include "hdpv/features/ego_mask.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

namespace hdpv::features {
namespace {

// A scene texture that moves sideways by `shift` px, a static "vehicle" with
// a curved outline and stripes sitting on a black band, and a static block
// at the top that does not touch the bottom (as the sky would be). gain:
// exposure of the frame.
cv::Mat Frame(int w, int h, int shift, double gain, cv::Mat* vehicle_truth) {
  cv::Mat scene(h, w + 200, CV_8U);
  cv::RNG rng(7);
  rng.fill(scene, cv::RNG::UNIFORM, 30, 220);
  cv::GaussianBlur(scene, scene, cv::Size(0, 0), 2.0);
  cv::Mat img = scene(cv::Rect(shift % 200, 0, w, h)).clone();
  cv::Mat vehicle = cv::Mat::zeros(h, w, CV_8U);
  const int band = static_cast<int>(0.8 * h);
  for (int x = 0; x < w; ++x) {
    // Outline: a smooth bump, 0.62 h at its top.
    const int top = static_cast<int>(band - 0.18 * h * std::exp(-std::pow((x - 0.5 * w) / (0.18 * w), 2)));
    for (int y = top; y < h; ++y) {
      vehicle.at<std::uint8_t>(y, x) = 255;
      std::uint8_t v = y >= band ? 0 : static_cast<std::uint8_t>(200 + 30 * ((x / 9) % 2));
      img.at<std::uint8_t>(y, x) = v;
    }
  }
  img(cv::Rect(w / 4, 2, w / 8, h / 10)).setTo(230);  // static, not on the vehicle
  img.convertTo(img, CV_8U, gain);
  if (vehicle_truth) *vehicle_truth = vehicle;
  return img;
}

TEST(EgoMask, FindsTheStaticVehicleOnTheBandAndNothingElse) {
  const int w = 512, h = 256;
  EgoMaskOptions o;
  o.margin_px = 0;
  EgoMaskEstimator est(o);
  cv::Mat truth;
  for (int k = 0; k < 30; ++k) est.Add(Frame(w, h, 13 * k, 0.8 + 0.4 * ((k * 7) % 5) / 4.0, &truth));
  const EgoMask m = est.Estimate();
  ASSERT_EQ(m.vehicle.size(), truth.size());
  const double vehicle_px = cv::countNonZero(truth);
  const double missed = cv::countNonZero(truth & ~m.vehicle);
  const double extra = cv::countNonZero(m.vehicle & ~truth);
  EXPECT_LT(missed / vehicle_px, 0.01);
  EXPECT_LT(extra / vehicle_px, 0.05);
  // The static block at the top is not connected to the bottom: usable.
  EXPECT_EQ(cv::countNonZero(m.vehicle(cv::Rect(w / 4, 0, w / 8, h / 8))), 0);
  EXPECT_EQ(m.frames_used, 30);
}

TEST(EgoMask, MovingSceneOnlyGivesNoMask) {
  EgoMaskOptions o;
  EgoMaskEstimator est(o);
  for (int k = 0; k < 20; ++k) {
    cv::Mat scene(128, 456, CV_8U);
    cv::RNG rng(3);
    rng.fill(scene, cv::RNG::UNIFORM, 30, 220);
    cv::GaussianBlur(scene, scene, cv::Size(0, 0), 2.0);
    est.Add(scene(cv::Rect(9 * k, 0, 256, 128)).clone());
  }
  EXPECT_EQ(cv::countNonZero(est.Estimate().vehicle), 0);
}

TEST(EgoMask, MarginGrowsTheMaskAcrossTheWrap) {
  const int w = 512, h = 256;
  EgoMaskOptions o;
  o.margin_px = 20;  // 10 px at this width
  EgoMaskEstimator est(o);
  for (int k = 0; k < 10; ++k) est.Add(Frame(w, h, 11 * k, 1.0, nullptr));
  const EgoMask m = est.Estimate();
  // The band's rows are all vehicle; 10 px above it too, at both image edges.
  const int band = static_cast<int>(0.8 * h);
  EXPECT_EQ(m.vehicle.at<std::uint8_t>(band - 8, 0), 255);
  EXPECT_EQ(m.vehicle.at<std::uint8_t>(band - 8, w - 1), 255);
  EXPECT_EQ(m.vehicle.at<std::uint8_t>(band - 14, 0), 0);
}

TEST(EgoMask, OptionsAreChecked) {
  EgoMaskOptions o;
  o.min_coherence = 1.5;
  EXPECT_THROW(o.Check(), core::OptionError);
  EgoMaskEstimator est(EgoMaskOptions{});
  EXPECT_ANY_THROW(est.Estimate());
}

}  // namespace
}  // namespace hdpv::features
