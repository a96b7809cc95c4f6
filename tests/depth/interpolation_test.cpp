#include "hdpv/depth/interpolation_densifier.h"

#include <gtest/gtest.h>

#include <cmath>

#include "hdpv/depth/densifier_factory.h"

namespace hdpv::depth {
namespace {

using geometry::EquirectCamera;

// Rays of a spinning multi-beam LiDAR at the camera centre whose spin axis is
// tilted by `tilt` about the camera x axis (like YUTO's 45 degree LiDAR).
std::vector<Eigen::Vector3d> TiltedLidarRays(int beams, double beam_step_deg, double az_step_deg,
                                             double tilt_rad) {
  const Eigen::Matrix3d tilt = Eigen::AngleAxisd(tilt_rad, Eigen::Vector3d::UnitX()).toRotationMatrix();
  std::vector<Eigen::Vector3d> rays;
  for (int b = 0; b < beams; ++b) {
    const double el = (b - 0.5 * (beams - 1)) * beam_step_deg * M_PI / 180;
    for (double az = 0; az < 360; az += az_step_deg) {
      const double a = az * M_PI / 180;
      rays.push_back(tilt * Eigen::Vector3d(std::cos(el) * std::cos(a), std::cos(el) * std::sin(a),
                                            std::sin(el)));
    }
  }
  return rays;
}

// Sparse depth of the plane n.p = d (camera frame, |n| = 1) along those
// rays that meet it at a cosine of at least min_cos, each sample at its
// pixel centre's exact range.
SparseDepth PlaneScan(const EquirectCamera& cam, const Eigen::Vector3d& n, double d, double min_cos) {
  cv::Mat range = cv::Mat::zeros(cam.height(), cam.width(), CV_32F);
  for (const auto& ray : TiltedLidarRays(32, 1.5, 0.4, 0.6)) {
    if (n.dot(ray) < min_cos) continue;
    Eigen::Vector2d uv;
    if (!cam.Project(Eigen::Vector3d(ray * (d / n.dot(ray))), &uv)) continue;
    // Snap to the pixel centre so the sample's range is exact for its pixel.
    const int c = cam.Col(uv.x()), r = cam.Row(uv.y());
    const Eigen::Vector3d b = cam.Unproject(Eigen::Vector2d(c + 0.5, r + 0.5));
    if (n.dot(b) <= 0) continue;
    range.at<float>(r, c) = static_cast<float>(d / n.dot(b));
  }
  return SparseFromImage(range, cam);
}

// Sparse depth of the wall x = wall_x (camera frame) seen along those rays.
SparseDepth WallScan(const EquirectCamera& cam, double wall_x) {
  return PlaneScan(cam, Eigen::Vector3d::UnitX(), wall_x, 0.2);
}

TEST(InterpolationDensifier, ReproducesAFieldLinearInPixelsExactly) {
  const EquirectCamera cam(200, 100);
  cv::Mat range = cv::Mat::zeros(100, 200, CV_32F);
  cv::RNG rng(3);
  auto field = [](int x, int y) { return 5.0 + 0.01 * x + 0.02 * y; };
  for (int y = 0; y < 100; ++y)
    for (int x = 0; x < 200; ++x)
      if (rng.uniform(0.0, 1.0) < 0.15) range.at<float>(y, x) = static_cast<float>(field(x, y));
  InterpolationOptions opt;
  opt.radius_px = 6;
  opt.max_relative_spread = 1.0;
  const DenseDepth dd = InterpolationDensifier(opt).Densify(SparseFromImage(range, cam));
  int checked = 0;
  for (int y = 0; y < 100; ++y)
    for (int x = opt.radius_px; x < 200 - opt.radius_px; ++x) {  // away from the seam
      if (!dd.or_mask.at<uchar>(y, x)) continue;
      ++checked;
      ASSERT_NEAR(dd.range.at<float>(y, x), field(x, y), 2e-5 * field(x, y)) << x << "," << y;
    }
  EXPECT_GT(checked, 100 * 150);
}

// A plane's range is not linear in pixels: the error is second order in the
// neighbour distance. Stated tolerance: |D̂ - r| / r <= (1 + 2 tan^2 a) (R dphi)^2 / 2,
// R = radius_px, dphi = 2 pi / W the pixel angle, a = the ray's angle to the
// wall normal (r = d / cos a, r'' / r = 1 + 2 tan^2 a along a great circle).
TEST(InterpolationDensifier, PlanarWallWithinSecondOrderTolerance) {
  const EquirectCamera cam(512, 256);
  const double wall_x = 10.0;
  const SparseDepth sd = WallScan(cam, wall_x);
  ASSERT_GT(sd.samples.size(), 3000u);
  InterpolationOptions opt;
  opt.radius_px = 4;  // beams ~2 px apart; a small radius keeps the bound tight
  const DenseDepth dd = InterpolationDensifier(opt).Densify(sd);
  const double dphi = 2 * M_PI / cam.width();
  int inside = 0;
  double worst = 0;
  for (int y = 0; y < cam.height(); ++y)
    for (int x = 0; x < cam.width(); ++x) {
      if (!dd.or_mask.at<uchar>(y, x)) continue;
      const Eigen::Vector3d b = cam.Unproject(Eigen::Vector2d(x + 0.5, y + 0.5));
      ASSERT_GT(b.x(), 0.0);
      const double truth = wall_x / b.x();
      const double tan2 = (1 - b.x() * b.x()) / (b.x() * b.x());
      const double tol = 0.5 * (1 + 2 * tan2) * std::pow(opt.radius_px * dphi, 2);
      const double rel = std::abs(dd.range.at<float>(y, x) - truth) / truth;
      worst = std::max(worst, rel / tol);
      ASSERT_LE(rel, tol) << x << "," << y;
      ++inside;
    }
  EXPECT_GT(inside, 8000);
  std::printf("wall: %d OR_t pixels, worst error %.3f of the tolerance\n", inside, worst);
}

// 1 / range is linear in the bearing on any plane, so the bearing fit
// reproduces a facade and the road exactly (to the float ranges' rounding),
// where the pixel fit is long by its second-order error.
TEST(InterpolationDensifier, InverseRangeReproducesPlanesExactly) {
  const EquirectCamera cam(512, 256);
  const std::vector<std::pair<Eigen::Vector3d, double>> planes = {
      {Eigen::Vector3d::UnitX(), 10.0},                          // a facade 10 m away
      {-Eigen::Vector3d::UnitZ(), 2.6},                          // the road 2.6 m below
      {Eigen::Vector3d(0.3, 0.5, -0.8).normalized(), 4.0}};      // a slanted one
  for (const auto& [n, d] : planes) {
    const SparseDepth sd = PlaneScan(cam, n, d, 0.1);
    ASSERT_GT(sd.samples.size(), 1000u);
    InterpolationOptions opt;
    opt.radius_px = 4;
    opt.max_relative_spread = 1.0;
    const DenseDepth pixels = InterpolationDensifier(opt).Densify(sd);
    opt.inverse_range = true;
    const DenseDepth bearings = InterpolationDensifier(opt).Densify(sd);
    int inside = 0;
    double bias_pixels = 0, bias_bearings = 0, worst_bearings = 0;
    for (int y = 0; y < cam.height(); ++y)
      for (int x = 0; x < cam.width(); ++x) {
        if (!bearings.or_mask.at<uchar>(y, x) || !pixels.or_mask.at<uchar>(y, x)) continue;
        if (sd.range.at<float>(y, x) > 0) continue;  // a return's own pixel
        const Eigen::Vector3d b = cam.Unproject(Eigen::Vector2d(x + 0.5, y + 0.5));
        const double truth = d / n.dot(b);
        const double e = bearings.range.at<float>(y, x) / truth - 1;
        bias_pixels += pixels.range.at<float>(y, x) / truth - 1;
        bias_bearings += e;
        worst_bearings = std::max(worst_bearings, std::abs(e));
        ++inside;
      }
    ASSERT_GT(inside, 3000) << n.transpose();
    EXPECT_LT(worst_bearings, 1e-5) << n.transpose();
    EXPECT_GT(bias_pixels / inside, 1e-5) << n.transpose();  // long, as the header says
    EXPECT_LT(std::abs(bias_bearings / inside), 1e-6) << n.transpose();
    std::printf("plane (%.2f %.2f %.2f) %.1f m: %d pixels, mean error pixel fit %+.2e, bearing fit %+.2e\n",
                n.x(), n.y(), n.z(), d, inside, bias_pixels / inside, bias_bearings / inside);
  }
}

// Left half at 10 m, right half at 20 m (a discontinuity at W/2 and at the seam).
SparseDepth StepScene(const EquirectCamera& cam, int step) {
  cv::Mat range = cv::Mat::zeros(cam.height(), cam.width(), CV_32F);
  for (int y = 0; y < cam.height(); y += step)
    for (int x = 0; x < cam.width(); x += step)
      range.at<float>(y, x) = x < cam.width() / 2 ? 10.f : 20.f;
  return SparseFromImage(range, cam);
}

TEST(InterpolationDensifier, NoTrustAcrossDiscontinuitiesAndAcrossTheSeamItWraps) {
  const EquirectCamera cam(128, 64);
  const SparseDepth sd = StepScene(cam, 3);
  InterpolationOptions opt;
  opt.radius_px = 5;
  const DenseDepth dd = InterpolationDensifier(opt).Densify(sd);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 128; ++x) {
      if (!dd.or_mask.at<uchar>(y, x)) continue;
      const float want = x < 64 ? 10.f : 20.f;
      ASSERT_EQ(dd.range.at<float>(y, x), want) << x << "," << y;
    }
  // Next to each edge nothing is trusted ...
  for (int y = 0; y < 64; ++y) {
    EXPECT_FALSE(dd.or_mask.at<uchar>(y, 63));
    EXPECT_FALSE(dd.or_mask.at<uchar>(y, 64));
    EXPECT_FALSE(dd.or_mask.at<uchar>(y, 127));
    EXPECT_FALSE(dd.or_mask.at<uchar>(y, 0));
  }
  // ... and away from them everything is (rows clear of the top/bottom border).
  for (int y = 3; y < 60; ++y)
    for (int x = 8; x < 56; ++x) ASSERT_TRUE(dd.or_mask.at<uchar>(y, x)) << x << "," << y;

  // The same depth on both sides of the seam: trusted across it.
  cv::Mat flat = cv::Mat::zeros(64, 128, CV_32F);
  for (int y = 0; y < 64; y += 3)
    for (int x = 0; x < 128; x += 3) flat.at<float>(y, x) = 7.f;
  const DenseDepth df = InterpolationDensifier(opt).Densify(SparseFromImage(flat, cam));
  for (int y = 3; y < 60; ++y) {
    for (int x : {0, 1, 126, 127}) {
      ASSERT_TRUE(df.or_mask.at<uchar>(y, x)) << x << "," << y;
      ASSERT_EQ(df.range.at<float>(y, x), 7.f);
    }
  }
}

TEST(InterpolationDensifier, FarFromReturnsNothingOrUntrusted) {
  const EquirectCamera cam(128, 64);
  cv::Mat range = cv::Mat::zeros(64, 128, CV_32F);
  for (int y = 20; y <= 40; y += 2)
    for (int x = 0; x < 128; x += 2) range.at<float>(y, x) = 12.f;
  range.at<float>(5, 60) = 30.f;  // an isolated return
  InterpolationOptions opt;
  opt.radius_px = 6;
  const DenseDepth dd = InterpolationDensifier(opt).Densify(SparseFromImage(range, cam));
  for (int x = 0; x < 128; ++x) {
    for (int y = 0; y < 14; ++y) {
      EXPECT_FALSE(dd.or_mask.at<uchar>(y, x));
      if (!(y == 5 && x == 60) && std::abs(x - 60) + std::abs(y - 5) > 12) {
        EXPECT_EQ(dd.range.at<float>(y, x), 0.f) << x << "," << y;
      }
    }
    for (int y = 15; y < 20; ++y) {  // within reach from below only: an untrusted estimate
      EXPECT_FALSE(dd.or_mask.at<uchar>(y, x));
      EXPECT_EQ(dd.range.at<float>(y, x), 12.f);
    }
    // Rows 20 and 40 lack returns above / below them: not all four quadrants.
    EXPECT_FALSE(dd.or_mask.at<uchar>(20, x));
    EXPECT_FALSE(dd.or_mask.at<uchar>(40, x));
    for (int y = 21; y < 40; ++y) EXPECT_TRUE(dd.or_mask.at<uchar>(y, x)) << x << "," << y;
    for (int y = 47; y < 64; ++y) EXPECT_EQ(dd.range.at<float>(y, x), 0.f);
  }
  EXPECT_EQ(dd.range.at<float>(5, 60), 30.f);  // the return itself is kept, untrusted
  EXPECT_FALSE(dd.or_mask.at<uchar>(5, 60));
}

TEST(InterpolationDensifier, ParallelEqualsSerial) {
  const EquirectCamera cam(512, 256);
  const SparseDepth sd = WallScan(cam, 6.0);
  InterpolationOptions serial;
  serial.parallel = false;
  const DenseDepth a = InterpolationDensifier(serial).Densify(sd);
  const DenseDepth b = InterpolationDensifier(InterpolationOptions()).Densify(sd);
  EXPECT_EQ(cv::norm(a.range, b.range, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.or_mask, b.or_mask, cv::NORM_INF), 0.0);
}

TEST(DensifierFactory, MakesInterpAndRejectsUnknownNames) {
  DensifierOptions o;
  auto d = MakeDensifier(o);
  ASSERT_TRUE(d);
  EXPECT_EQ(d->name(), "interp");
  o.method = "magic";
  EXPECT_THROW(MakeDensifier(o), core::OptionError);
  o.method = "interp";
  o.interp.radius_px = 0;
  try {
    o.Check();
    FAIL();
  } catch (const core::OptionError& e) {
    EXPECT_EQ(e.key(), "interp.radius_px");
  }
}

TEST(DensifierFactory, ReadsFromYaml) {
  DensifierOptions o;
  core::ReadOptions(YAML::Load("method: interp\ninterp: {radius_px: 5, max_relative_spread: 0.2}"),
                    "test.yaml", o);
  EXPECT_EQ(o.interp.radius_px, 5);
  EXPECT_DOUBLE_EQ(o.interp.max_relative_spread, 0.2);
  EXPECT_THROW(core::ReadOptions(YAML::Load("interp: {radius: 5}"), "test.yaml", o), ConfigError);
}

}  // namespace
}  // namespace hdpv::depth
