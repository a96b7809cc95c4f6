// Camera artefacts of the simulator (artefacts section): the Ladybug sensor
// layout, vignetting, seams, motion blur along the true flow, sun glare,
// auto-exposure and white balance; determinism, and that geometry, depth_gt
// and the LiDAR never depend on them.
#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "../../src/sim/artefacts.h"
#include "sim_test_util.h"
#include "hdpv/geometry/equirect_camera.h"
#include "hdpv/sim/options.h"
#include "hdpv/sim/random.h"
#include "hdpv/sim/renderer.h"
#include "hdpv/sim/simulator.h"
#include "hdpv/sim/town.h"

namespace hdpv::sim {
namespace {

namespace fs = std::filesystem;
using sim_test::ReadAll;
constexpr double kDeg = M_PI / 180;

// The documented layout, written out independently of artefacts.cpp: side
// sensor i looks along camera azimuth 180 + 72 i deg, the top one up.
Eigen::Vector3d SensorAxis(int sensor) {
  if (sensor == detail::kTopSensor) return Eigen::Vector3d::UnitZ();
  const double az = (180.0 + 72.0 * sensor) * kDeg;
  return Eigen::Vector3d(std::cos(az), std::sin(az), 0);
}

// Bearing of pixel (x, y)'s centre.
Eigen::Vector3d Bearing(const geometry::EquirectCamera& cam, int x, int y) {
  return cam.Unproject(Eigen::Vector2d(x + 0.5, y + 0.5));
}

// Angular distance (rad) of a bearing to the nearest sensor boundary.
double DistanceToSeam(const Eigen::Vector3d& b) {
  const double el = std::asin(b.z());
  const double to_top = std::fabs(el - detail::kTopSensorElevationDeg * kDeg);
  if (el > detail::kTopSensorElevationDeg * kDeg) return to_top;
  const double az = std::atan2(b.y(), b.x()) / kDeg;
  const double r = std::fmod(std::fmod(az - 180.0 - 36.0, 72.0) + 72.0, 72.0);  // 0 at a side seam
  return std::min(to_top, std::min(r, 72.0 - r) * kDeg * std::cos(el));
}

cv::Mat Flat(int w, int h, float v) { return cv::Mat(h, w, CV_32FC3, cv::Scalar::all(v)); }

bool SameBytes(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  for (int y = 0; y < a.rows; ++y)
    if (std::memcmp(a.ptr(y), b.ptr(y), a.cols * a.elemSize()) != 0) return false;
  return true;
}

// The values of a real street (the yuto preset's).
ArtefactOptions AllOn() {
  ArtefactOptions a;
  a.exposure_jump_probability = 0.3;
  a.exposure_jump_max = 0.5;
  a.white_balance_variation = 0.06;
  a.glare = true;
  a.seam_gain_variation = 0.08;
  a.vignetting = 0.35;
  a.motion_blur_exposure_s = 0.008;
  return a;
}

TEST(SimArtefacts, SensorLayoutIsTheLadybugs) {
  EXPECT_NEAR(std::fabs(detail::SideSensorAzimuth(0)), M_PI, 1e-12);  // forward: camera azimuth 180 deg
  for (int s = 0; s < detail::kSensors; ++s) {
    EXPECT_EQ(detail::SensorOf(SensorAxis(s)), s) << s;
    if (s < detail::kSideSensors) {
      EXPECT_NEAR(std::remainder(detail::SideSensorAzimuth(s) - (180.0 + 72 * s) * kDeg, 2 * M_PI), 0, 1e-12);
      // Just inside either edge of the 72 deg field, and at 50 deg up.
      for (double off : {-35.5, 35.5}) {
        const double az = (180.0 + 72 * s + off) * kDeg;
        EXPECT_EQ(detail::SensorOf(Eigen::Vector3d(std::cos(az), std::sin(az), 0)), s) << s << " " << off;
        const double el = 50 * kDeg;
        EXPECT_EQ(detail::SensorOf(Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                                                   std::sin(el))),
                  s);
      }
    }
  }
  const double el = 60 * kDeg;
  EXPECT_EQ(detail::SensorOf(Eigen::Vector3d(std::cos(el), 0, std::sin(el))), detail::kTopSensor);
}

TEST(SimArtefacts, VignettingKeepsSensorCentresAndDarkensEdgesByCos4) {
  const int w = 1024, h = 512;
  const geometry::EquirectCamera cam(w, h);
  std::array<float, detail::kSensors> ones;
  ones.fill(1.0f);
  {  // Strength 0 and unit gains: the identity.
    cv::Mat img = Flat(w, h, 0.7f), before = img.clone();
    detail::ApplySensorResponse(ones, 0.0, &img);
    EXPECT_TRUE(SameBytes(img, before));
  }
  const double s = 0.6;
  cv::Mat img = Flat(w, h, 1.0f);
  detail::ApplySensorResponse(ones, s, &img);
  const double band = detail::kSeamBandDeg * kDeg;
  int checked = 0;
  double darkest = 1;
  for (int y = 0; y < h * 9 / 10; ++y) {
    for (int x = 0; x < w; ++x) {
      const Eigen::Vector3d b = Bearing(cam, x, y);
      if (DistanceToSeam(b) < 0.5 * band + 0.2 * kDeg) continue;  // the blend band
      const double c = SensorAxis(detail::SensorOf(b)).dot(b);
      const double expect = 1 - s * (1 - std::pow(c, 4));
      ASSERT_NEAR(img.at<cv::Vec3f>(y, x)[1], expect, 2e-5) << x << " " << y;
      darkest = std::min(darkest, expect);
      ++checked;
    }
  }
  EXPECT_GT(checked, w * h / 2);
  EXPECT_LT(darkest, 0.7);  // the field corners
  // Sensor centres (the pixels next to each axis) are untouched; a pixel 4 px
  // inside a side seam is darker by the cos^4 of its ~35 deg off-axis angle.
  for (int sensor = 0; sensor < detail::kSideSensors; ++sensor) {
    Eigen::Vector2d uv;
    ASSERT_TRUE(cam.Project(SensorAxis(sensor), &uv));
    const int x = static_cast<int>(uv.x()) % w;
    EXPECT_GT(img.at<cv::Vec3f>(h / 2, x)[0], 0.9999f) << sensor;
    const double seam_az = (180.0 + 72 * sensor + 36) * kDeg;
    ASSERT_TRUE(cam.Project(Eigen::Vector3d(std::cos(seam_az), std::sin(seam_az), 0), &uv));
    const int xe = (static_cast<int>(std::round(uv.x())) + 4) % w;  // +u is towards lower azimuth: this sensor
    const double c = SensorAxis(sensor).dot(Bearing(cam, xe, h / 2));
    EXPECT_LT(c, std::cos(34 * kDeg));
    EXPECT_NEAR(img.at<cv::Vec3f>(h / 2, xe)[2], 1 - s * (1 - std::pow(c, 4)), 2e-5) << sensor;
  }
}

TEST(SimArtefacts, SeamsShowThePerSensorGainRatio) {
  const int w = 1024, h = 512;
  const geometry::EquirectCamera cam(w, h);
  const std::array<float, detail::kSensors> gains = {1.00f, 1.12f, 0.91f, 1.05f, 0.95f, 1.20f};
  cv::Mat img = Flat(w, h, 0.5f);
  detail::ApplySensorResponse(gains, 0.0, &img);
  for (int sensor = 0; sensor < detail::kSideSensors; ++sensor) {
    const int next = (sensor + 1) % detail::kSideSensors;  // across the seam at +36 deg
    const double seam_az = (180.0 + 72 * sensor + 36) * kDeg;
    Eigen::Vector2d uv;
    ASSERT_TRUE(cam.Project(Eigen::Vector3d(std::cos(seam_az), std::sin(seam_az), 0), &uv));
    const int seam_x = static_cast<int>(std::round(uv.x()));
    const int x_this = (seam_x + 4) % w, x_next = (seam_x - 5 + w) % w;
    const float a = img.at<cv::Vec3f>(h / 2, x_this)[0], b = img.at<cv::Vec3f>(h / 2, x_next)[0];
    EXPECT_NEAR(a, 0.5f * gains[sensor], 1e-6) << sensor;
    EXPECT_NEAR(b / a, gains[next] / gains[sensor], 1e-5) << sensor;
    // A narrow blend: only a few columns lie between the two levels.
    int between = 0;
    for (int dx = -12; dx <= 12; ++dx) {
      const float v = img.at<cv::Vec3f>(h / 2, (seam_x + dx + w) % w)[0];
      if (std::fabs(v - a) > 1e-6f && std::fabs(v - b) > 1e-6f) ++between;
    }
    EXPECT_GE(between, 2) << sensor;
    EXPECT_LE(between, 6) << sensor;
    // The top sensor above 55 deg.
    Eigen::Vector2d axis_uv;
    ASSERT_TRUE(cam.Project(SensorAxis(sensor), &axis_uv));
    const int xc = static_cast<int>(axis_uv.x()) % w;
    const int top_row = static_cast<int>(h * (90.0 - 55.0) / 180.0);
    const float below = img.at<cv::Vec3f>(top_row + 4, xc)[1], above = img.at<cv::Vec3f>(top_row - 4, xc)[1];
    EXPECT_NEAR(above / below, gains[detail::kTopSensor] / gains[sensor], 1e-5) << sensor;
  }
  // The gains: 1 at variation 0; fixed per sensor with a little per-frame
  // wobble; a pure function of (seed, frame).
  for (float g : detail::SensorGains(7, 0.0, 3)) EXPECT_EQ(g, 1.0f);
  const auto g3 = detail::SensorGains(7, 0.08, 3), g4 = detail::SensorGains(7, 0.08, 4);
  EXPECT_EQ(g3, detail::SensorGains(7, 0.08, 3));
  EXPECT_NE(g3, g4);
  EXPECT_NE(g3, detail::SensorGains(8, 0.08, 3));
  double spread = 0;
  for (int s = 0; s < detail::kSensors; ++s) {
    EXPECT_LE(std::fabs(std::log(g3[s])), 0.08 * 1.15 + 1e-6);
    EXPECT_LE(std::fabs(std::log(g3[s] / g4[s])), 0.08 * 0.3 + 1e-6);
    spread = std::max(spread, std::fabs(std::log(double(g3[s]))));
  }
  EXPECT_GT(spread, 0.02);
}

TEST(SimArtefacts, MotionBlurWithoutMotionIsTheIdentity) {
  const int w = 256, h = 128;
  cv::Mat img(h, w, CV_32FC3), depth(h, w, CV_32F), out;
  cv::randu(img, 0.0, 3.0);
  cv::randu(depth, 0.0, 40.0);
  const cv::Mat ego = cv::Mat::zeros(h, w, CV_8U);
  detail::MotionBlur(img, depth, ego, geometry::Rigid3d(), geometry::Rigid3d(), &out);
  EXPECT_TRUE(SameBytes(img, out));
  // The whole chain with every artefact at zero hands back the image untouched.
  cv::Mat linear = img.clone();
  detail::PanoramaArtefactFrame f;
  f.depth = &depth;
  f.ego = &ego;
  f.open_from_cam.translation = Eigen::Vector3d(0.1, 0, 0);
  const cv::Mat& result = detail::ApplyPanoramaArtefacts(ArtefactOptions(), f, &linear);
  EXPECT_TRUE(SameBytes(result, img));
  EXPECT_FALSE(detail::AnyPanoramaArtefact(ArtefactOptions()));
}

// A single bright pixel at bearing b, depth d, under a shutter from `open`
// to `close`: the smear lies on the segment between its projections in the
// two cameras. Checks centroid, direction, length and energy.
void ExpectSmear(const Eigen::Vector3d& b, double d, const geometry::Rigid3d& open, const geometry::Rigid3d& close,
                 const std::string& what) {
  SCOPED_TRACE(what);
  const int w = 1024, h = 512;
  const geometry::EquirectCamera cam(w, h);
  Eigen::Vector2d uv;
  ASSERT_TRUE(cam.Project(b, &uv));
  const int qx = static_cast<int>(uv.x()), qy = static_cast<int>(uv.y());
  cv::Mat img = Flat(w, h, 0.0f), out;
  img.at<cv::Vec3f>(qy, qx) = cv::Vec3f(100, 100, 100);
  const cv::Mat depth(h, w, CV_32F, cv::Scalar(d));
  detail::MotionBlur(img, depth, cv::Mat(), open, close, &out);
  // Predicted ends: the pixel centre's scene point seen from the open and
  // close cameras (an infinitely far point: rotation only).
  const Eigen::Vector3d q = Bearing(cam, qx, qy);
  const Eigen::Vector3d X = d > 0 ? Eigen::Vector3d(d * q) : q;
  auto project = [&](const geometry::Rigid3d& p) {
    Eigen::Vector2d e;
    EXPECT_TRUE(cam.Project(d > 0 ? Eigen::Vector3d(p * X) : Eigen::Vector3d(p.rotation * X), &e));
    e.x() = qx + 0.5 + cam.WrapDeltaU(e.x() - (qx + 0.5));  // unwrapped near q
    return e;
  };
  const Eigen::Vector2d e0 = project(open), e1 = project(close);
  const Eigen::Vector2d dir = (e1 - e0).normalized(), mid = 0.5 * (e0 + e1);
  const double len = (e1 - e0).norm();
  ASSERT_GT(len, 2.0);
  double sum = 0, along2 = 0, across2 = 0;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const float v = out.at<cv::Vec3f>(y, x)[0];
      if (v <= 0) continue;
      const Eigen::Vector2d p(qx + 0.5 + cam.WrapDeltaU(x - qx), y + 0.5);  // unwrapped
      const Eigen::Vector2d rel = p - mid;
      sum += v;
      centroid += v * p;
      along2 += v * rel.dot(dir) * rel.dot(dir);
      across2 += v * (rel.x() * dir.y() - rel.y() * dir.x()) * (rel.x() * dir.y() - rel.y() * dir.x());
    }
  }
  centroid /= sum;
  along2 /= sum;
  across2 /= sum;
  EXPECT_NEAR(sum, 100.0, 10.0);  // the light is spread, not lost
  EXPECT_NEAR((centroid - mid).norm(), 0.0, 0.3);
  // A uniform segment of length L has variance L^2 / 12; bilinear sampling
  // adds its tent's 1/6 px^2 in every direction.
  EXPECT_NEAR(std::sqrt(std::max(0.0, 12 * (along2 - 1.0 / 6))), len, 0.5);
  EXPECT_LT(across2, 0.35);  // along the predicted direction only
}

TEST(SimArtefacts, MotionBlurSmearsAlongThePredictedFlow) {
  const double el = 0.5 * kDeg;  // near the horizon
  // Sideways translation seen at 90 deg: horizontal smear of 2 atan(0.08 / 4).
  geometry::Rigid3d open, close;
  open.translation = Eigen::Vector3d(0.08, 0, 0);
  close.translation = Eigen::Vector3d(-0.08, 0, 0);
  ExpectSmear(Eigen::Vector3d(0, std::cos(el), std::sin(el)), 4.0, open, close, "x translation, point at +y");
  // Vertical translation: a vertical smear.
  open.translation = Eigen::Vector3d(0, 0, 0.06);
  close.translation = Eigen::Vector3d(0, 0, -0.06);
  ExpectSmear(Eigen::Vector3d(std::cos(el), 0, std::sin(el)), 3.0, open, close, "z translation, point at +x");
  // An oblique one on a nearby point below the horizon.
  open.translation = Eigen::Vector3d(0.03, 0.05, 0.02);
  close.translation = -open.translation;
  const double el2 = -25 * kDeg, az2 = 40 * kDeg;
  ExpectSmear(Eigen::Vector3d(std::cos(el2) * std::cos(az2), std::cos(el2) * std::sin(az2), std::sin(el2)), 2.5,
              open, close, "oblique");
  // Sky (depth 0) at the left/right seam: only the yaw moves it, the
  // translation does not; the smear wraps across the seam.
  open = geometry::Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitZ())),
                           Eigen::Vector3d(5, 5, 5));
  close = geometry::Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(-0.02, Eigen::Vector3d::UnitZ())),
                            Eigen::Vector3d(-5, -5, -5));
  ExpectSmear(Eigen::Vector3d(-std::cos(el), 1e-4, std::sin(el)), 0.0, open, close, "sky at the seam");
}

TEST(SimArtefacts, MotionBlurKeepsTheEgoVehicleSharpAndOutOfTheScene) {
  const int w = 512, h = 256;
  cv::Mat img(h, w, CV_32FC3), out;
  cv::randu(img, 0.1, 0.3);
  cv::Mat ego = cv::Mat::zeros(h, w, CV_8U);
  ego.rowRange(h * 3 / 4, h).setTo(255);                 // body and black band
  ego(cv::Rect(w / 2 - 3, h / 2 - 20, 6, 40)).setTo(255);  // a mast in the scene
  img.setTo(cv::Scalar::all(5.0), ego);
  const cv::Mat depth(h, w, CV_32F, cv::Scalar(3.0));
  geometry::Rigid3d open, close;
  open.translation = Eigen::Vector3d(0.2, 0.1, 0.15);
  close.translation = -open.translation;
  detail::MotionBlur(img, depth, ego, open, close, &out);
  float scene_max = 0;
  int moved = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const cv::Vec3f a = img.at<cv::Vec3f>(y, x), b = out.at<cv::Vec3f>(y, x);
      if (ego.at<std::uint8_t>(y, x)) {
        ASSERT_EQ(a, b) << x << " " << y;
      } else {
        scene_max = std::max({scene_max, b[0], b[1], b[2]});
        if (a != b) ++moved;
      }
    }
  }
  EXPECT_LE(scene_max, 0.3f + 1e-5f);  // no ego colour smeared into the scene
  EXPECT_GT(moved, w * h / 2);
}

TEST(SimArtefacts, GlarePeaksAtTheSunAndFallsOffWithAngle) {
  const int w = 1024, h = 512;
  const geometry::EquirectCamera cam(w, h);
  const double az = 30 * kDeg, el = 40 * kDeg;
  const Eigen::Vector3d sun(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  cv::Mat img = Flat(w, h, 0.0f);
  cv::Mat ego = cv::Mat::zeros(h, w, CV_8U);
  ego.rowRange(h * 4 / 5, h).setTo(255);       // black band: zero radiance
  ego.rowRange(h * 3 / 5, h * 4 / 5).setTo(255);  // ego body, lit
  img.rowRange(h * 3 / 5, h * 4 / 5).setTo(cv::Scalar::all(0.5));
  detail::AddGlare(sun.cast<float>(), 1.0f, ego, &img);
  Eigen::Vector2d uv;
  ASSERT_TRUE(cam.Project(sun, &uv));
  cv::Point peak;
  cv::Mat green;
  cv::extractChannel(img, green, 1);
  cv::minMaxLoc(green, nullptr, nullptr, nullptr, &peak);
  EXPECT_LE(std::fabs(peak.x + 0.5 - uv.x()), 1.0);
  EXPECT_LE(std::fabs(peak.y + 0.5 - uv.y()), 1.0);
  // Falls off with the angle from the sun (here straight down-right, off the streaks).
  auto at_angle = [&](double deg, double dir_deg) {
    const Eigen::Vector3d east(-std::sin(az), std::cos(az), 0);
    const Eigen::Vector3d up = sun.cross(east).normalized();
    const Eigen::Vector3d t = std::cos(dir_deg * kDeg) * east + std::sin(dir_deg * kDeg) * up;
    const Eigen::Vector3d b = std::cos(deg * kDeg) * sun + std::sin(deg * kDeg) * t;
    Eigen::Vector2d p = Eigen::Vector2d::Zero();
    EXPECT_TRUE(cam.Project(b, &p));
    return img.at<cv::Vec3f>(static_cast<int>(p.y()), static_cast<int>(p.x()))[1];
  };
  float last = 1e9f;
  for (double deg : {0.0, 1.0, 2.0, 4.0, 8.0, 15.0, 30.0, 50.0}) {
    const float v = at_angle(deg, -45);
    EXPECT_LT(v, last) << deg;
    EXPECT_GT(v, 0.0f) << deg;
    last = v;
  }
  // The streak: brighter straight above and below the sun than at the same angle diagonally.
  EXPECT_GT(at_angle(3, 90), 2 * at_angle(3, 45));
  EXPECT_GT(at_angle(3, -90), 2 * at_angle(3, -45));
  // The black band gets none, the lit ego body its share of veiling glare.
  EXPECT_EQ(img.at<cv::Vec3f>(h - 2, 10), cv::Vec3f(0, 0, 0));
  EXPECT_GT(img.at<cv::Vec3f>(h * 7 / 10, 10)[0], 0.5f);
  EXPECT_GT(detail::GlareStrength(30 * kDeg), detail::GlareStrength(60 * kDeg));
}

TEST(SimArtefacts, AutoExposureStepsAndSettlesOverAFewFrames) {
  ArtefactOptions a;
  {
    const detail::CameraResponse r = detail::AutoExposureAndWhiteBalance(a, 5, 17, 3.2);
    EXPECT_EQ(r.log_exposure, 0.0);
    EXPECT_EQ(r.channel_gain, (std::array<double, 3>{1, 1, 1}));
  }
  a.exposure_jump_probability = 0.1;
  a.exposure_jump_max = 0.5;
  a.white_balance_variation = 0.06;
  double level = 0, previous = 0;
  int jumps = 0, checked = 0;
  std::uint64_t last_jump = 0;
  for (std::uint64_t k = 0; k < 2000; ++k) {
    const detail::ExposureStep s = detail::ExposureStepAt(a, 5, k);
    const detail::CameraResponse r = detail::AutoExposureAndWhiteBalance(a, 5, k, 0.1 * k);
    ASSERT_LE(std::fabs(r.log_exposure), a.exposure_jump_max + 1e-12);
    if (s.jump) {
      ++jumps;
      last_jump = k;
      ASSERT_LE(std::fabs(s.level), a.exposure_jump_max);
      level = s.level;
    }
    // Each frame closes the same fraction of the gap to the target.
    ASSERT_NEAR(level - r.log_exposure, (1 - detail::kExposureSettle) * (level - previous), 1e-9) << k;
    if (jumps > 0 && k - last_jump == 4) {
      EXPECT_LT(std::fabs(level - r.log_exposure), 0.1 * 2 * a.exposure_jump_max);
      ++checked;
    }
    double log_product = 0;
    for (double g : r.channel_gain) log_product += std::log(g);
    ASSERT_NEAR(log_product, 0.0, 1e-12);  // white balance changes colour, not brightness
    for (double g : r.channel_gain) ASSERT_LE(std::fabs(std::log(g)), 3 * a.white_balance_variation);
    previous = r.log_exposure;
    // A pure function of the frame: recomputing gives the same numbers.
    if (k % 97 == 0) {
      const detail::CameraResponse again = detail::AutoExposureAndWhiteBalance(a, 5, k, 0.1 * k);
      EXPECT_EQ(again.log_exposure, r.log_exposure);
      EXPECT_EQ(again.channel_gain, r.channel_gain);
    }
  }
  EXPECT_GT(jumps, 140);
  EXPECT_LT(jumps, 260);
  EXPECT_GT(checked, 50);
}

// One small town for the rendering tests.
struct RenderFixture {
  SimOptions options;
  Town town;
  static const RenderFixture& Get() {
    static const RenderFixture f;
    return f;
  }

 private:
  RenderFixture() : options(Options()), town(BuildTown(options)) {}
  static SimOptions Options() {
    SimOptions o = PresetOptions("sample");
    o.camera.width = 512;
    o.camera.height = 256;
    o.camera.noise_sigma = 0;
    o.route.length_m = 60;
    o.town.texture_dir = std::string(HDPV_SOURCE_DIR) + "/data/textures";
    o.ego.enabled = false;
    return o;
  }
};

geometry::Rigid3d UprightAt(const Town& town, double z) {
  const Eigen::Vector2d p = town.route_centre.front();
  return geometry::Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(p.x(), p.y(), z));
}

TEST(SimArtefacts, GlareOnlyWhenTheSunIsVisible) {
  const RenderFixture& f = RenderFixture::Get();
  SimOptions with = f.options;
  with.artefacts.glare = true;
  const Renderer plain(f.town, f.options), glare(f.town, with);
  // High above the town nothing hides the sun; a few times, in case a cloud does.
  bool seen = false;
  for (double t = 0; t < 400 && !seen; t += 50) {
    FrameLook look;
    look.time_s = t;
    look.gain = 0.05;  // dark enough that neither the sun disk nor its glare saturates
    cv::Mat a, b, depth;
    const geometry::Rigid3d high = UprightAt(f.town, 300);
    plain.RenderPanorama(high, look, &a, &depth);
    glare.RenderPanorama(high, look, &b, nullptr);
    cv::Mat diff;
    cv::absdiff(b, a, diff);
    cv::Mat gray;
    cv::cvtColor(diff, gray, cv::COLOR_BGR2GRAY);
    double max_diff;
    cv::Point peak;
    cv::minMaxLoc(gray, nullptr, &max_diff, nullptr, &peak);
    if (max_diff == 0) continue;  // behind a cloud
    seen = true;
    EXPECT_GT(max_diff, 20);
    // The added light falls off with the distance from its peak (the sun).
    const geometry::EquirectCamera cam(a.cols, a.rows);
    const Eigen::Vector3d sun = Bearing(cam, peak.x, peak.y);
    double ring[3] = {0, 0, 0};
    int count[3] = {0, 0, 0};
    for (int y = 0; y < a.rows; ++y) {
      for (int x = 0; x < a.cols; ++x) {
        const double ang = std::acos(std::clamp(Bearing(cam, x, y).dot(sun), -1.0, 1.0)) / kDeg;
        const int r = ang > 4 && ang < 6 ? 0 : ang > 12 && ang < 16 ? 1 : ang > 40 && ang < 50 ? 2 : -1;
        if (r < 0) continue;
        ring[r] += int(b.at<cv::Vec3b>(y, x)[1]) - int(a.at<cv::Vec3b>(y, x)[1]);
        ++count[r];
      }
    }
    for (int r = 0; r < 3; ++r) ring[r] /= std::max(1, count[r]);
    EXPECT_GT(ring[0], ring[1]);
    EXPECT_GT(ring[1], ring[2]);
    EXPECT_GT(ring[0], 2);
    // Below the road the ground hides the sun: no glare at all.
    const geometry::Rigid3d under = UprightAt(f.town, -1.0);
    cv::Mat c, d, under_depth;
    plain.RenderPanorama(under, look, &c, &under_depth);
    glare.RenderPanorama(under, look, &d, nullptr);
    EXPECT_GT(under_depth.at<float>(under_depth.rows / 8, under_depth.cols / 3), 0.0f);  // something overhead
    EXPECT_TRUE(SameBytes(c, d));
  }
  EXPECT_TRUE(seen) << "the sun was behind clouds every time";
}

TEST(SimArtefacts, SameBytesWhateverTheThreadCountAndOffChangesNothing) {
  const RenderFixture& f = RenderFixture::Get();
  SimOptions on = f.options;
  on.artefacts = AllOn();
  const Renderer renderer(f.town, on), plain(f.town, f.options);
  const geometry::Rigid3d pose(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ())),
                               UprightAt(f.town, 2.6).translation);
  FrameLook look;
  look.frame_seed = 99;
  look.frame_index = 12;
  look.time_s = 4.0;
  look.channel_gain = {1.05, 0.98, 0.97};
  look.cam_at_open_from_cam.translation = Eigen::Vector3d(0.03, 0.01, 0);
  look.cam_at_close_from_cam.translation = Eigen::Vector3d(-0.03, -0.01, 0);
  cv::Mat a, b, c, depth_on, depth_off;
  renderer.RenderPanorama(pose, look, &a, &depth_on);
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    renderer.RenderPanorama(pose, look, &b, nullptr);
  }
  EXPECT_TRUE(SameBytes(a, b));
  // Depth never depends on the artefacts; the image does.
  plain.RenderPanorama(pose, look, &c, &depth_off);
  EXPECT_TRUE(SameBytes(depth_on, depth_off));
  EXPECT_FALSE(SameBytes(a, c));
  // Artefacts off: the shutter poses and the frame index are ignored, and a
  // look that only carries them renders as a plain one.
  FrameLook bare;
  bare.frame_seed = 99;
  bare.time_s = 4.0;
  bare.channel_gain = look.channel_gain;
  cv::Mat e;
  plain.RenderPanorama(pose, bare, &e, nullptr);
  EXPECT_TRUE(SameBytes(c, e));
}

TEST(SimArtefacts, GroundTruthAndLidarDoNotDependOnArtefacts) {
  const fs::path root = fs::temp_directory_path() / ("hdpv_artefacts_test_" + std::to_string(::getpid()));
  fs::remove_all(root);
  SimOptions o = PresetOptions("sample");
  o.seed = 4;
  o.camera.width = 256;
  o.camera.height = 128;
  o.route.length_m = 8;
  o.lidar.azimuth_steps = 600;
  SimOptions with = o;
  with.artefacts = AllOn();
  RunSimulation(o, root / "off", false, false);
  RunSimulation(with, root / "on", false, false);
  int same = 0, images = 0, images_differ = 0;
  for (const auto& e : fs::recursive_directory_iterator(root / "off")) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), root / "off");
    ASSERT_TRUE(fs::exists(root / "on" / rel)) << rel;
    const bool equal = ReadAll(e.path()) == ReadAll(root / "on" / rel);
    if (rel.parent_path() == "PanoramicImages") {
      ++images;
      images_differ += !equal;
    } else if (rel != "sim_config.yaml") {
      EXPECT_TRUE(equal) << rel;  // depth_gt, LidarData, poses, calibration
      ++same;
    }
  }
  EXPECT_GT(same, 20);
  EXPECT_GT(images, 5);
  EXPECT_EQ(images_differ, images);
  fs::remove_all(root);
}

// Cost of the per-pixel artefacts on a 1024 x 512 panorama on one core
// (printed; the bound only catches a gross regression). A sanitizer build runs
// this code 5-15 times slower (measured 3.2 s under ASan + UBSan at -O1): the
// bound grows with it.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr double kCostBoundScale = 25;
#else
constexpr double kCostBoundScale = 1;
#endif
TEST(SimArtefacts, CostPerPanoramaOnOneCore) {
  const int w = 1024, h = 512;
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  cv::Mat img(h, w, CV_32FC3), depth(h, w, CV_32F), out;
  cv::randu(img, 0.0, 2.0);
  // Road 2.6 m below, walls 8 m away, sky above.
  for (int y = 0; y < h; ++y) {
    const double el = M_PI / 2 - (y + 0.5) / h * M_PI;
    for (int x = 0; x < w; ++x)
      depth.at<float>(y, x) = el < -0.05 ? float(std::min(8.0 / std::cos(el), 2.6 / -std::sin(el)))
                                         : el < 0.6 ? float(8.0 / std::cos(el)) : 0.0f;
  }
  cv::Mat ego = cv::Mat::zeros(h, w, CV_8U);
  ego.rowRange(h * 4 / 5, h).setTo(255);
  // 8 m/s over an 8 ms shutter, turning at 0.3 rad/s.
  const geometry::Rigid3d open(Eigen::Quaterniond(Eigen::AngleAxisd(0.0012, Eigen::Vector3d::UnitZ())),
                               Eigen::Vector3d(0.032, 0, 0));
  const geometry::Rigid3d close = open.Inverse();
  using Clock = std::chrono::steady_clock;
  auto ms = [](Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double, std::milli>(b - a).count();
  };
  detail::MotionBlur(img, depth, ego, open, close, &out);  // warm up the buffers
  const auto t0 = Clock::now();
  detail::MotionBlur(img, depth, ego, open, close, &out);
  const auto t1 = Clock::now();
  const Eigen::Vector3f sun = Eigen::Vector3f(0.5f, 0.3f, 0.8f).normalized();
  detail::AddGlare(sun, 1.0f, ego, &out);
  const auto t2 = Clock::now();
  detail::ApplySensorResponse(detail::SensorGains(1, 0.08, 3), 0.35, &out);
  const auto t3 = Clock::now();
  std::cout << "artefacts on one core, 1024x512: motion blur " << ms(t0, t1) << " ms, glare " << ms(t1, t2)
            << " ms, seams + vignetting " << ms(t2, t3) << " ms\n";
  EXPECT_LT(ms(t0, t2), 400.0 * kCostBoundScale);
}

}  // namespace
}  // namespace hdpv::sim
