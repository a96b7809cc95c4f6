#include "artefacts.h"

#include <tbb/blocked_range.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "hdpv/core/parallel_for.h"
#include "hdpv/sim/random.h"

namespace hdpv::sim::detail {
namespace {

// Random streams of the artefacts (second argument of Hash).
constexpr std::uint64_t kStreamJump = 0xa7e01;
constexpr std::uint64_t kStreamJumpLevel = 0xa7e02;
constexpr std::uint64_t kStreamWbStep = 0xa7e03;
constexpr std::uint64_t kStreamWbPhase = 0xa7e04;
constexpr std::uint64_t kStreamSensorFixed = 0xa7e05;
constexpr std::uint64_t kStreamSensorFrame = 0xa7e06;

constexpr double kSideFieldRad = 2 * M_PI / kSideSensors;  // 72 deg
constexpr double kDeg = M_PI / 180;

double WrapTwoPi(double a) {
  a = std::fmod(a, 2 * M_PI);
  return a < 0 ? a + 2 * M_PI : a;
}

float SmoothStep01(float x) {
  x = std::clamp(x, 0.0f, 1.0f);
  return x * x * (3 - 2 * x);
}

// Longitude and elevation of the pixel centres (col + 0.5, row + 0.5) of an
// equirectangular image, as geometry::EquirectCamera defines them.
double ColumnLongitude(int x, int w) { return (0.5 - (x + 0.5) / w) * 2 * M_PI; }
double RowElevation(int y, int h) { return 0.5 * M_PI - (y + 0.5) / h * M_PI; }

bool IsIdentity(const geometry::Rigid3d& p) {
  return p.translation == Eigen::Vector3d::Zero() && p.rotation.vec() == Eigen::Vector3d::Zero();
}

}  // namespace

double SideSensorAzimuth(int i) { return std::remainder(M_PI + i * kSideFieldRad, 2 * M_PI); }

int SensorOf(const Eigen::Vector3d& b) {
  if (b.z() > std::sin(kTopSensorElevationDeg * kDeg)) return kTopSensor;
  const double a = WrapTwoPi(std::atan2(b.y(), b.x()) - M_PI + 0.5 * kSideFieldRad);
  return std::min(kSideSensors - 1, static_cast<int>(a / kSideFieldRad));
}

ExposureStep ExposureStepAt(const ArtefactOptions& a, std::uint64_t seed, std::uint64_t k) {
  ExposureStep s;
  if (a.exposure_jump_probability <= 0 || HashUniform(seed, kStreamJump, k) >= a.exposure_jump_probability) return s;
  s.jump = true;
  s.level = a.exposure_jump_max * (2 * HashUniform(seed, kStreamJumpLevel, k) - 1);
  // Auto white balance re-adapts with the exposure: up to half the drift amplitude.
  for (int c = 0; c < 3; ++c)
    s.white_balance_level[c] = 0.5 * a.white_balance_variation * (2 * HashUniform(Hash(seed, kStreamWbStep), k, c) - 1);
  return s;
}

CameraResponse AutoExposureAndWhiteBalance(const ArtefactOptions& a, std::uint64_t seed, std::uint64_t k,
                                           double t) {
  CameraResponse r;
  std::array<double, 3> wb = {0, 0, 0};
  if (a.exposure_jump_probability > 0) {
    // The state is a pure function of k: replay the last kWindow frames from
    // the target then in force (the applied level is within 0.55^40 ~ 4e-11
    // of it by then), so no frame depends on which frames were rendered before.
    constexpr std::uint64_t kWindow = 40;
    const std::uint64_t first = k >= kWindow ? k - kWindow + 1 : 0;
    double level = 0;
    std::array<double, 3> wb_level = {0, 0, 0};
    for (std::uint64_t j = first; j-- > 0;) {
      const ExposureStep s = ExposureStepAt(a, seed, j);
      if (s.jump) {
        level = s.level;
        wb_level = s.white_balance_level;
        break;
      }
    }
    double applied = level;
    std::array<double, 3> wb_applied = wb_level;
    for (std::uint64_t j = first; j <= k; ++j) {
      const ExposureStep s = ExposureStepAt(a, seed, j);
      if (s.jump) {
        level = s.level;
        wb_level = s.white_balance_level;
      }
      applied += kExposureSettle * (level - applied);
      for (int c = 0; c < 3; ++c) wb_applied[c] += kExposureSettle * (wb_level[c] - wb_applied[c]);
    }
    r.log_exposure = applied;
    wb = wb_applied;
  }
  const double v = a.white_balance_variation;
  if (v > 0) {
    double mean = 0;
    for (int c = 0; c < 3; ++c) {
      const double p1 = 2 * M_PI * HashUniform(seed, kStreamWbPhase, 2 * c);
      const double p2 = 2 * M_PI * HashUniform(seed, kStreamWbPhase, 2 * c + 1);
      wb[c] += v * (0.7 * std::sin(2 * M_PI * t / 41.0 + p1) + 0.3 * std::sin(2 * M_PI * t / 13.0 + p2));
      mean += wb[c] / 3;
    }
    // Geometric mean 1: white balance shifts colour, the exposure sets brightness.
    for (int c = 0; c < 3; ++c) r.channel_gain[c] = std::exp(wb[c] - mean);
  }
  return r;
}

std::array<float, kSensors> SensorGains(std::uint64_t seed, double variation, std::uint64_t k) {
  std::array<float, kSensors> g;
  g.fill(1.0f);
  if (variation <= 0) return g;
  const std::uint64_t frame = Hash(seed, kStreamSensorFrame, k);
  for (int s = 0; s < kSensors; ++s) {
    const double fixed = 2 * HashUniform(seed, kStreamSensorFixed, s) - 1;
    const double wobble = 0.15 * (2 * HashUniform(frame, static_cast<std::uint64_t>(s)) - 1);
    g[s] = static_cast<float>(std::exp(variation * (fixed + wobble)));
  }
  return g;
}

void ApplySensorResponse(const std::array<float, kSensors>& gains, double vignetting, cv::Mat* linear) {
  const int w = linear->cols, h = linear->rows;
  const float s = static_cast<float>(vignetting);
  const double half_band = 0.5 * kSeamBandDeg * kDeg;
  // Column part: the side sensor, its neighbour across the nearer seam, the
  // neighbour's blend weight and cos(longitude from each axis).
  struct Column {
    int i, j;
    float wn, ci, cj;
  };
  std::vector<Column> cols(w);
  for (int x = 0; x < w; ++x) {
    const double lon = ColumnLongitude(x, w);
    const double a = WrapTwoPi(lon - M_PI + 0.5 * kSideFieldRad);
    const int i = std::min(kSideSensors - 1, static_cast<int>(a / kSideFieldRad));
    const double r = a - (i + 0.5) * kSideFieldRad;  // from the axis, [-36, 36) deg
    const int j = (r > 0 ? i + 1 : i + kSideSensors - 1) % kSideSensors;
    const double to_seam = 0.5 * kSideFieldRad - std::fabs(r);
    Column& c = cols[x];
    c.i = i;
    c.j = j;
    c.wn = to_seam < half_band ? 0.5f * (1 - SmoothStep01(static_cast<float>(to_seam / half_band))) : 0.0f;
    c.ci = static_cast<float>(std::cos(lon - SideSensorAzimuth(i)));
    c.cj = static_cast<float>(std::cos(lon - SideSensorAzimuth(j)));
  }
  const double top_el = kTopSensorElevationDeg * kDeg;
  core::ParallelFor(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& rows) {
    for (int y = rows.begin(); y < rows.end(); ++y) {
      const double el = RowElevation(y, h);
      const float ce = static_cast<float>(std::cos(el)), se = static_cast<float>(std::sin(el));
      const float wt = SmoothStep01(static_cast<float>((el - top_el + half_band) / (2 * half_band)));
      const float top = wt > 0 ? gains[kTopSensor] * VignettingFactor(se, s) : 0.0f;
      cv::Vec3f* p = linear->ptr<cv::Vec3f>(y);
      for (int x = 0; x < w; ++x) {
        float f = top;
        if (wt < 1) {
          const Column& c = cols[x];
          float side = gains[c.i] * VignettingFactor(ce * c.ci, s);
          if (c.wn > 0) side += c.wn * (gains[c.j] * VignettingFactor(ce * c.cj, s) - side);
          f = side + wt * (top - side);
        }
        p[x] *= f;
      }
    }
  });
}

float GlareStrength(float sun_elevation_rad) {
  const float c = std::cos(sun_elevation_rad);
  return 0.5f + 0.5f * c * c;
}

void AddGlare(const Eigen::Vector3f& sun, float strength, const cv::Mat& ego, cv::Mat* linear) {
  const int w = linear->cols, h = linear->rows;
  const float lon_s = std::atan2(sun.y(), sun.x());
  const float ce_s = std::hypot(sun.x(), sun.y()), se_s = sun.z();
  // Tangent directions at the sun: along the panorama's rows and columns.
  const Eigen::Vector3f east(-std::sin(lon_s), std::cos(lon_s), 0.0f);
  const Eigen::Vector3f up(-se_s * std::cos(lon_s), -se_s * std::sin(lon_s), ce_s);
  const float deg = static_cast<float>(kDeg);
  // Veiling glare (stray light over the whole lens), halo, bloom round the
  // disk, and a short vertical smear streak with a weaker horizontal spike.
  const float veil = 0.12f * strength, veil_w2 = (18 * deg) * (18 * deg);
  const float halo = 1.2f * strength, halo_w2 = (3 * deg) * (3 * deg);
  const float bloom = 8.0f * strength, bloom_2s2 = 2 * (0.7f * deg) * (0.7f * deg);
  const float streak = 2.5f * strength, streak_len = 6 * deg, streak_2w2 = 2 * (0.15f * deg) * (0.15f * deg);
  const float near_cos = std::cos(20 * deg);
  const cv::Vec3f tint(1.0f, 0.95f, 0.85f);
  std::vector<float> col_cos(w), col_sin(w);
  for (int x = 0; x < w; ++x) {
    const double lon = ColumnLongitude(x, w);
    col_cos[x] = static_cast<float>(std::cos(lon));
    col_sin[x] = static_cast<float>(std::sin(lon));
  }
  core::ParallelFor(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& rows) {
    for (int y = rows.begin(); y < rows.end(); ++y) {
      const double el = RowElevation(y, h);
      const float ce = static_cast<float>(std::cos(el)), se = static_cast<float>(std::sin(el));
      cv::Vec3f* p = linear->ptr<cv::Vec3f>(y);
      const std::uint8_t* eg = ego.empty() ? nullptr : ego.ptr<std::uint8_t>(y);
      for (int x = 0; x < w; ++x) {
        if (eg && eg[x] && p[x][0] == 0 && p[x][1] == 0 && p[x][2] == 0) continue;  // the black band
        const Eigen::Vector3f b(ce * col_cos[x], ce * col_sin[x], se);
        const float dot = b.dot(sun);
        const float g2 = 2 * (1 - dot);  // squared chord: the squared angle near the sun
        float v = veil / (1 + g2 / veil_w2) + halo / (1 + g2 / halo_w2);
        if (dot > near_cos) {
          v += bloom * std::exp(-g2 / bloom_2s2);
          const float across = b.dot(east), along = b.dot(up);
          v += streak * std::exp(-std::fabs(along) / streak_len - across * across / streak_2w2);
          v += 0.4f * streak * std::exp(-std::fabs(across) / streak_len - along * along / streak_2w2);
        }
        p[x] += v * tint;
      }
    }
  });
}

void MotionBlur(const cv::Mat& linear, const cv::Mat& depth, const cv::Mat& ego,
                const geometry::Rigid3d& open_from_cam, const geometry::Rigid3d& close_from_cam, cv::Mat* out) {
  const int w = linear.cols, h = linear.rows;
  if (IsIdentity(open_from_cam) && IsIdentity(close_from_cam)) {
    linear.copyTo(*out);
    return;
  }
  out->create(h, w, CV_32FC3);
  const Eigen::Matrix3f r_open = open_from_cam.rotation.toRotationMatrix().cast<float>();
  const Eigen::Matrix3f r_close = close_from_cam.rotation.toRotationMatrix().cast<float>();
  const Eigen::Vector3f t_open = open_from_cam.translation.cast<float>();
  const Eigen::Vector3f t_close = close_from_cam.translation.cast<float>();
  const float ku = static_cast<float>(-w / (2 * M_PI)), kv = static_cast<float>(h / M_PI);
  constexpr int kMaxSamples = 16;
  const float max_flow = 0.125f * w;  // near the poles the linear flow diverges
  std::vector<float> col_cos(w), col_sin(w);
  for (int x = 0; x < w; ++x) {
    const double lon = ColumnLongitude(x, w);
    col_cos[x] = static_cast<float>(std::cos(lon));
    col_sin[x] = static_cast<float>(std::sin(lon));
  }
  const bool has_ego = !ego.empty();
  core::ParallelFor(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& rows) {
    for (int y = rows.begin(); y < rows.end(); ++y) {
      const double el = RowElevation(y, h);
      const float ce = static_cast<float>(std::cos(el)), se = static_cast<float>(std::sin(el));
      const cv::Vec3f* in = linear.ptr<cv::Vec3f>(y);
      const float* dp = depth.ptr<float>(y);
      const std::uint8_t* eg = has_ego ? ego.ptr<std::uint8_t>(y) : nullptr;
      cv::Vec3f* o = out->ptr<cv::Vec3f>(y);
      for (int x = 0; x < w; ++x) {
        if (eg && eg[x]) {  // the rig moves with the camera
          o[x] = in[x];
          continue;
        }
        const float cl = col_cos[x], sl = col_sin[x];
        const Eigen::Vector3f b(ce * cl, ce * sl, se);
        // Displacement of the point, relative to its range (the flow is
        // linear in it: d(u, v)/dX at X = d b is the unit-sphere Jacobian / d).
        Eigen::Vector3f d_open, d_close;
        const float d = dp[x];
        if (d > 0) {
          d_open = r_open * b - b + t_open / d;
          d_close = r_close * b - b + t_close / d;
        } else {  // infinitely far: the rotation alone moves it
          d_open = r_open * b - b;
          d_close = r_close * b - b;
        }
        auto flow = [&](const Eigen::Vector3f& dx) {
          Eigen::Vector2f f(ku / ce * (-sl * dx.x() + cl * dx.y()),
                            kv * (cl * se * dx.x() + sl * se * dx.y() - ce * dx.z()));
          const float n = f.norm();
          if (n > max_flow) f *= max_flow / n;
          return f;
        };
        const Eigen::Vector2f f_open = flow(d_open), f_close = flow(d_close);
        const float len = f_open.norm() + f_close.norm();
        if (!(len > 1e-3f)) {
          o[x] = in[x];
          continue;
        }
        const int n = std::min(kMaxSamples, std::max(2, static_cast<int>(std::ceil(len)) + 1));
        cv::Vec3f sum(0, 0, 0);
        float wsum = 0;
        for (int i = 0; i < n; ++i) {
          // Midpoint rule over the shutter: open -> the frame's pose -> close.
          const float s = (i + 0.5f) / n;
          const Eigen::Vector2f f = s < 0.5f ? f_open * (1 - 2 * s) : f_close * (2 * s - 1);
          // What reaches this pixel at time s came from where the frame's
          // image shows it minus the flow (to first order in the motion).
          // Bilinear between pixel centres, wrapping across the left/right seam.
          const float fx = x - f.x(), fy = y - f.y();
          const float x0f = std::floor(fx), y0f = std::floor(fy);
          float ax = fx - x0f, ay = fy - y0f;
          int x0 = static_cast<int>(x0f) % w;
          if (x0 < 0) x0 += w;
          const int x1 = x0 + 1 == w ? 0 : x0 + 1;
          int y0 = static_cast<int>(y0f), y1 = y0 + 1;
          if (y0 < 0) y0 = y1 = 0, ay = 0;
          if (y1 > h - 1) y0 = y1 = h - 1, ay = 0;
          const int xs[2] = {x0, x1}, ys[2] = {y0, y1};
          const float wx[2] = {1 - ax, ax}, wy[2] = {1 - ay, ay};
          for (int jy = 0; jy < 2; ++jy) {
            const cv::Vec3f* row = linear.ptr<cv::Vec3f>(ys[jy]);
            const std::uint8_t* erow = has_ego ? ego.ptr<std::uint8_t>(ys[jy]) : nullptr;
            for (int jx = 0; jx < 2; ++jx) {
              const float wgt = wx[jx] * wy[jy];
              if (wgt <= 0 || (erow && erow[xs[jx]])) continue;  // no ego colour in the scene
              sum += wgt * row[xs[jx]];
              wsum += wgt;
            }
          }
        }
        o[x] = wsum > 1e-6f ? sum * (1.0f / wsum) : in[x];
      }
    }
  });
}

bool AnyPanoramaArtefact(const ArtefactOptions& a) {
  return a.glare || a.seam_gain_variation > 0 || a.vignetting > 0 || a.motion_blur_exposure_s > 0;
}

const cv::Mat& ApplyPanoramaArtefacts(const ArtefactOptions& a, const PanoramaArtefactFrame& f, cv::Mat* linear) {
  static const cv::Mat kNoEgo;
  const cv::Mat& ego = f.ego ? *f.ego : kNoEgo;
  cv::Mat* img = linear;
  thread_local cv::Mat blurred;
  if (a.motion_blur_exposure_s > 0 && f.depth &&
      !(IsIdentity(f.open_from_cam) && IsIdentity(f.close_from_cam))) {
    MotionBlur(*linear, *f.depth, ego, f.open_from_cam, f.close_from_cam, &blurred);
    img = &blurred;
  }
  if (a.glare && f.sun_visible && f.glare_strength > 0) AddGlare(f.sun_in_cam, f.glare_strength, ego, img);
  if (a.seam_gain_variation > 0 || a.vignetting > 0)
    ApplySensorResponse(SensorGains(f.seed, a.seam_gain_variation, f.frame_index), a.vignetting, img);
  return *img;
}

}  // namespace hdpv::sim::detail
