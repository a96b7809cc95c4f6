// EstimateVertical on rendered panoramas whose only edges are vertical in the
// world: sectors of world azimuth painted alternately dark and light, so every
// sector boundary is a vertical plane through the camera. The camera is tilted;
// the estimate must give the world's up in the camera frame.
#include "hdpv/features/vertical.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <random>

#include "hdpv/core/error.h"

namespace hdpv::features {
namespace {

constexpr double kDeg = M_PI / 180.0;

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) / kDeg;
}

// world_from_cam rotation R; sectors of `sector_deg` of world azimuth within
// |elevation| < 50 deg, uniform grey beyond (no edges there); 4x4
// supersampled so the edges are anti-aliased like a real image's.
cv::Mat Render(const Eigen::Matrix3d& world_from_cam, int width, double sector_deg, double noise_sigma = 0,
               double horizontal_line_elev_deg = 1000) {
  const geometry::EquirectCamera cam(width, width / 2);
  cv::Mat img(width / 2, width, CV_8U);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, noise_sigma > 0 ? noise_sigma : 1);
  for (int r = 0; r < img.rows; ++r) {
    for (int c = 0; c < img.cols; ++c) {
      double sum = 0;
      for (int sy = 0; sy < 4; ++sy) {
        for (int sx = 0; sx < 4; ++sx) {
          const Eigen::Vector3d d = world_from_cam * cam.Unproject(Eigen::Vector2d(c + (sx + 0.5) / 4, r + (sy + 0.5) / 4));
          const double elev = std::asin(std::clamp(d.z(), -1.0, 1.0)) / kDeg;
          const double az = std::atan2(d.y(), d.x()) / kDeg + 180.0;
          double v = 128;
          if (std::abs(elev) < 50) v = (static_cast<int>(az / sector_deg) % 2) ? 200 : 60;
          // A horizontal line (a roof edge at constant elevation): not vertical.
          if (std::abs(elev - horizontal_line_elev_deg) < 1.0) v = 10;
          sum += v;
        }
      }
      double v = sum / 16;
      if (noise_sigma > 0) v += noise(rng);
      img.at<std::uint8_t>(r, c) = cv::saturate_cast<std::uint8_t>(v);
    }
  }
  return img;
}

TEST(EstimateVertical, RecoversTheTiltOfACleanScene) {
  const Eigen::Matrix3d world_from_cam =
      (Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(2.0 * kDeg, Eigen::Vector3d(1, 2, 0).normalized()))
          .toRotationMatrix();
  const cv::Mat img = Render(world_from_cam, 1024, 15);
  const geometry::EquirectCamera cam(1024, 512);
  const Eigen::Vector3d truth = world_from_cam.transpose() * Eigen::Vector3d::UnitZ();
  // Predicted as level: 2 deg off, inside the 3 deg gate.
  const VerticalEstimate e = EstimateVertical(img, cv::Mat(), cam, Eigen::Vector3d::UnitZ(), VerticalOptions{});
  ASSERT_TRUE(e.ok);
  EXPECT_GE(e.segments, 20);
  EXPECT_LT(AngleDeg(e.up_in_cam, truth), 0.05) << AngleDeg(e.up_in_cam, truth);
  EXPECT_GT(e.up_in_cam.dot(truth), 0);  // the sign follows the prediction
  EXPECT_LT(e.rms_deg, 0.2);
}

TEST(EstimateVertical, NoisyImageWithAHorizontalEdgeWithinTolerance) {
  const Eigen::Matrix3d world_from_cam =
      (Eigen::AngleAxisd(-1.1, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(1.5 * kDeg, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  const cv::Mat img = Render(world_from_cam, 1024, 20, 8.0, 20.0);
  const geometry::EquirectCamera cam(1024, 512);
  const Eigen::Vector3d truth = world_from_cam.transpose() * Eigen::Vector3d::UnitZ();
  const VerticalEstimate e = EstimateVertical(img, cv::Mat(), cam, Eigen::Vector3d::UnitZ(), VerticalOptions{});
  ASSERT_TRUE(e.ok);
  EXPECT_LT(AngleDeg(e.up_in_cam, truth), 0.15) << AngleDeg(e.up_in_cam, truth);
}

TEST(EstimateVertical, MaskedOrEdgelessImagesGiveNoEstimate) {
  const geometry::EquirectCamera cam(512, 256);
  const cv::Mat flat(256, 512, CV_8U, cv::Scalar(90));
  EXPECT_FALSE(EstimateVertical(flat, cv::Mat(), cam, Eigen::Vector3d::UnitZ(), VerticalOptions{}).ok);
  const cv::Mat img = Render(Eigen::Matrix3d::Identity(), 512, 15);
  VerticalOptions o;
  o.work_width = 512;
  EXPECT_TRUE(EstimateVertical(img, cv::Mat(), cam, Eigen::Vector3d::UnitZ(), o).ok);
  const cv::Mat all_masked(256, 512, CV_8U, cv::Scalar(0));
  EXPECT_FALSE(EstimateVertical(img, all_masked, cam, Eigen::Vector3d::UnitZ(), o).ok);
  // A prediction far outside the gate finds no vertical segments.
  EXPECT_FALSE(EstimateVertical(img, cv::Mat(), cam, Eigen::Vector3d(0.2, 0, 1).normalized(), o).ok);
}

TEST(EstimateVertical, BadInput) {
  const geometry::EquirectCamera cam(512, 256);
  EXPECT_THROW(EstimateVertical(cv::Mat(100, 100, CV_8U), cv::Mat(), cam, Eigen::Vector3d::UnitZ(), VerticalOptions{}),
               ContractError);
  VerticalOptions o;
  o.refine_gate_deg = 5;  // wider than gate_deg
  EXPECT_THROW(o.Check(), core::OptionError);
}

}  // namespace
}  // namespace hdpv::features
