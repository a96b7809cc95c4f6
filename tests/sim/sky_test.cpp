// The cloud layer: at a finite height (parallax with the camera's position)
// and drifting with the wind; static only when wind_mps = 0.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <string>

#include "hdpv/sim/options.h"
#include "hdpv/sim/renderer.h"
#include "hdpv/sim/town.h"

namespace hdpv::sim {
namespace {

// Mean absolute difference of two renders over the sky pixels (depth 0) of the upper half.
double SkyDifference(const cv::Mat& a, const cv::Mat& b, const cv::Mat& depth) {
  double sum = 0;
  int n = 0;
  for (int y = 0; y < a.rows / 2; ++y) {
    for (int x = 0; x < a.cols; ++x) {
      if (depth.at<float>(y, x) != 0.0f) continue;
      const cv::Vec3b p = a.at<cv::Vec3b>(y, x), q = b.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c) sum += std::abs(int(p[c]) - int(q[c]));
      ++n;
    }
  }
  EXPECT_GT(n, 1000) << "too little sky in view";
  return n > 0 ? sum / (3.0 * n) : 0;
}

TEST(SimSky, CloudsDriftWithTheWindAndShowParallax) {
  SimOptions o = PresetOptions("sample");
  o.camera.width = 256;
  o.camera.height = 128;
  o.camera.noise_sigma = 0;
  o.route.length_m = 60;
  o.town.texture_dir = std::string(HDPV_SOURCE_DIR) + "/data/textures";
  const Town town = BuildTown(o);
  // Camera frame of the panorama: z up (the YUTO camera convention).
  const geometry::Rigid3d upright(Eigen::Quaterniond::Identity(),
                                  Eigen::Vector3d(0, 0, 2.0));
  auto render = [&](const SimOptions& opts, const geometry::Rigid3d& pose, double t, cv::Mat* bgr, cv::Mat* depth) {
    const Renderer r(town, opts);
    FrameLook look;
    look.time_s = t;
    r.RenderPanorama(pose, look, bgr, depth);
  };
  cv::Mat a, b, depth;
  render(o, upright, 0.0, &a, &depth);
  render(o, upright, 0.0, &b, nullptr);
  EXPECT_EQ(SkyDifference(a, b, depth), 0.0);  // deterministic
  render(o, upright, 20.0, &b, nullptr);
  const double drift = SkyDifference(a, b, depth);
  EXPECT_GT(drift, 1.0) << "20 s of 8 m/s wind must move the clouds";

  SimOptions calm = o;
  calm.town.wind_mps = 0;
  cv::Mat c0, c1;
  render(calm, upright, 0.0, &c0, nullptr);
  render(calm, upright, 20.0, &c1, nullptr);
  EXPECT_EQ(SkyDifference(c0, c1, depth), 0.0);
  // Parallax: 150 m sideways changes the view of a 1 km layer (at infinity it would not).
  cv::Mat far, far_depth;
  geometry::Rigid3d shifted = upright;
  shifted.translation = Eigen::Vector3d(150, 0, 2.0);
  render(calm, shifted, 0.0, &far, &far_depth);
  cv::Mat both_sky = depth.clone();
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x)
      if (far_depth.at<float>(y, x) != 0.0f) both_sky.at<float>(y, x) = 1.0f;
  EXPECT_GT(SkyDifference(c0, far, both_sky), 1.0);
}

}  // namespace
}  // namespace hdpv::sim
