#include "hdpv/features/sky_mask.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "hdpv/features/feature_extractor.h"
#include "synthetic_image.h"

namespace hdpv::features {
namespace {

// 1024 x 512 panorama: a blue sky (lighter towards the horizon) with a white
// cloud, a textured "building" from the ground up to row 150 in columns
// 300..500, a blue box below the horizon (not sky: not connected to the top),
// a textured ground below the horizon.
cv::Mat StreetScene() {
  cv::Mat img(512, 1024, CV_8UC3);
  for (int r = 0; r < 256; ++r) {
    const double k = r / 256.0;
    img.row(r).setTo(cv::Scalar(216 + 20 * k, 145 + 70 * k, 97 + 110 * k));
  }
  cv::ellipse(img, cv::Point(750, 90), cv::Size(80, 25), 0, 0, 360, cv::Scalar(235, 232, 230), cv::FILLED);
  const cv::Mat tex_bgr = testing::TexturedImage(1024, 512, 3);
  // Brick-coloured facade: red channel raised so it is never "blue".
  cv::Mat facade = tex_bgr(cv::Rect(300, 150, 200, 200)).clone();
  facade.forEach<cv::Vec3b>([](cv::Vec3b& p, const int*) { p = cv::Vec3b(p[0] / 3, p[1] / 2, 120 + p[2] / 2); });
  facade.copyTo(img(cv::Rect(300, 150, 200, 200)));
  tex_bgr.rowRange(256, 512).copyTo(img.rowRange(256, 512));
  img(cv::Rect(600, 300, 100, 60)).setTo(cv::Scalar(200, 80, 40));  // a blue car
  return img;
}

TEST(SkyMask, FindsTheSkyAndNotTheBuildingOrABlueCar) {
  const cv::Mat img = StreetScene();
  const cv::Mat sky = SkyMask(img, SkyMaskOptions{});
  ASSERT_EQ(sky.size(), img.size());
  EXPECT_EQ(sky.at<std::uint8_t>(20, 100), 255);
  EXPECT_EQ(sky.at<std::uint8_t>(200, 100), 255);   // down to the horizon
  EXPECT_EQ(sky.at<std::uint8_t>(90, 750), 255);    // the cloud
  EXPECT_EQ(sky.at<std::uint8_t>(140, 400), 255);   // just above the roofline
  EXPECT_EQ(sky.at<std::uint8_t>(200, 400), 0);     // the facade
  EXPECT_EQ(sky.at<std::uint8_t>(330, 650), 0);     // the blue car
  EXPECT_EQ(cv::countNonZero(sky.rowRange(256, 512)), 0);
  // The whole facade is not sky.
  EXPECT_EQ(cv::countNonZero(sky(cv::Rect(302, 152, 196, 104))), 0);
}

TEST(SkyMask, ReflectionsOnlyWhenNotConnectedOrBlue) {
  // A window in the facade reflecting the blue sky: not connected to the sky.
  cv::Mat img = StreetScene();
  img(cv::Rect(350, 180, 30, 20)).setTo(cv::Scalar(200, 150, 110));
  SkyMaskOptions o;
  o.blue_patches = false;
  EXPECT_EQ(SkyMask(img, o).at<std::uint8_t>(190, 365), 0);
  o.connected = false;
  const cv::Mat loose = SkyMask(img, o);
  EXPECT_EQ(loose.at<std::uint8_t>(190, 365), 255);
  EXPECT_EQ(loose.at<std::uint8_t>(330, 650), 0);  // below the horizon: never sky
  EXPECT_EQ(loose.at<std::uint8_t>(200, 400), 0);  // the textured facade
}

TEST(SkyMask, BluePatchesAddBlueReflectionsNotPaleWalls) {
  // A window reflecting the blue sky and a pale grey panel, both in the
  // facade and not connected to the sky.
  cv::Mat img = StreetScene();
  img(cv::Rect(350, 180, 30, 20)).setTo(cv::Scalar(200, 150, 110));
  img(cv::Rect(420, 180, 30, 20)).setTo(cv::Scalar(205, 210, 200));
  SkyMaskOptions o;
  o.blue_patches = true;
  const cv::Mat sky = SkyMask(img, o);
  EXPECT_EQ(sky.at<std::uint8_t>(190, 365), 255);  // the blue reflection
  EXPECT_EQ(sky.at<std::uint8_t>(190, 435), 0);    // the pale panel
  EXPECT_EQ(sky.at<std::uint8_t>(330, 650), 0);    // the blue car: below the horizon
  EXPECT_EQ(sky.at<std::uint8_t>(90, 750), 255);   // the connected sky is still sky
  o.connected = false;                             // the pale panel only when not connected
  EXPECT_EQ(SkyMask(img, o).at<std::uint8_t>(190, 435), 255);
}

TEST(SkyMask, GreyImageHasNoSky) {
  cv::Mat grey;
  cv::cvtColor(testing::TexturedImage(512, 256, 1), grey, cv::COLOR_BGR2GRAY);
  EXPECT_EQ(cv::countNonZero(SkyMask(grey, SkyMaskOptions{})), 0);
}

TEST(SkyDistance, CrossesTheSeam) {
  cv::Mat sky(64, 128, CV_8U, cv::Scalar(0));
  sky.col(0).setTo(255);
  const cv::Mat d = SkyDistance(sky, 100);
  EXPECT_FLOAT_EQ(d.at<float>(10, 0), 0.f);
  EXPECT_NEAR(d.at<float>(10, 127), 1.f, 1e-3);
  EXPECT_NEAR(d.at<float>(10, 5), 5.f, 1e-3);
  EXPECT_NEAR(d.at<float>(10, 120), 8.f, 1e-3);
  // Limited: exact up to the limit, +inf beyond (rows far below the sky).
  cv::Mat low(64, 128, CV_8U, cv::Scalar(0));
  low.row(0).setTo(255);
  const cv::Mat dl = SkyDistance(low, 10);
  EXPECT_NEAR(dl.at<float>(10, 50), 10.f, 1e-3);
  EXPECT_TRUE(std::isinf(dl.at<float>(40, 50)));
  const cv::Mat none = SkyDistance(cv::Mat(8, 8, CV_8U, cv::Scalar(0)), 100);
  EXPECT_TRUE(std::isinf(none.at<float>(3, 3)));
}

TEST(FeatureExtractor, NoCornersNearTheSky) {
  const cv::Mat img = StreetScene();
  FeatureExtractorOptions on;
  on.mask_top_fraction = 0;
  FeatureExtractorOptions off = on;
  off.sky.enabled = false;
  const FrameFeatures a = FeatureExtractor(on).Extract(img), b = FeatureExtractor(off).Extract(img);
  const cv::Mat dist = SkyDistance(SkyMask(img, on.sky), 100);
  auto near_sky = [&](const FrameFeatures& f) {
    int n = 0;
    for (size_t i = 0; i < f.size(); ++i) {
      const double margin = on.sky.margin_px * std::pow(on.scale_factor, f.keypoints[i].octave);
      n += dist.at<float>(f.camera.Row(f.uv[i].y()), f.camera.Col(f.uv[i].x())) <= margin;
    }
    return n;
  };
  EXPECT_GE(near_sky(b), 5) << "the roofline should give corners without the sky test";
  EXPECT_EQ(near_sky(a), 0);
  EXPECT_EQ(a.size(), b.size()) << "the features are taken elsewhere";
}

TEST(SkyMaskOptions, CheckRejectsBadValues) {
  SkyMaskOptions o;
  o.margin_px = -1;
  EXPECT_THROW(o.Check(), core::OptionError);
  o = SkyMaskOptions();
  o.seed_fraction = 0;
  EXPECT_THROW(o.Check(), core::OptionError);
}

}  // namespace
}  // namespace hdpv::features
