#pragma once
// Private to src/sim: the camera artefacts of a real Ladybug-5 panorama
// (ArtefactOptions, docs/simulator.md "Camera artefacts"). They act on the
// linear image only, after the per-pixel render and before Develop, so
// geometry, depth_gt and the LiDAR never see them.
//
// The Ladybug-5 layout in the YUTO camera frame (x = the panorama's centre
// column, which looks backwards; y left; z up): five side sensors, 72 deg of
// azimuth each, side sensor 0 looking forward (camera azimuth 180 deg, the
// panorama's left/right seam) and sensor i at 180 + 72 i deg (counter-
// clockwise seen from above, i.e. towards the left of the vehicle), plus one
// top sensor for elevations above kTopSensorElevationDeg.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <opencv2/core.hpp>

#include "hdpv/geometry/rigid3.h"
#include "hdpv/sim/options.h"

namespace hdpv::sim::detail {

constexpr int kSideSensors = 5;
constexpr int kTopSensor = 5;
constexpr int kSensors = 6;
constexpr double kTopSensorElevationDeg = 55;
// Full width of the stitching blend at a seam (about 4 px at 1024 px width).
constexpr double kSeamBandDeg = 1.5;
// Auto-exposure: fraction of the remaining step taken per frame.
constexpr double kExposureSettle = 0.45;

// Camera azimuth (atan2(y, x), rad, in (-pi, pi]) of side sensor i's axis.
double SideSensorAzimuth(int i);
// The sensor (0..4 side, kTopSensor) whose field holds the unit bearing b
// (camera frame), ignoring the blend bands.
int SensorOf(const Eigen::Vector3d& b);

// Auto-exposure target of one frame: whether the target steps in frame k
// and the level it steps to (log gain in [-max, max] around the slow drift).
struct ExposureStep {
  bool jump = false;
  double level = 0;
  std::array<double, 3> white_balance_level = {0, 0, 0};  // log gain per channel (R G B)
};
ExposureStep ExposureStepAt(const ArtefactOptions& a, std::uint64_t seed, std::uint64_t k);

// Photometric state of frame k at time t: the applied auto-exposure (log
// gain, moving towards the target by kExposureSettle per frame) and the
// white-balance gains (R G B, geometric mean 1). Exactly 0 and {1, 1, 1}
// when the options are off.
struct CameraResponse {
  double log_exposure = 0;
  std::array<double, 3> channel_gain = {1, 1, 1};
};
CameraResponse AutoExposureAndWhiteBalance(const ArtefactOptions& a, std::uint64_t seed, std::uint64_t k,
                                           double t);

// Gains of the 6 sensors in frame k: exp(variation * (fixed part of the
// sensor + a little per-frame wobble)); all exactly 1 at variation 0.
std::array<float, kSensors> SensorGains(std::uint64_t seed, double variation, std::uint64_t k);

// Vignetting factor at cos(angle from the sensor's axis): 1 - s (1 - cos^4).
inline float VignettingFactor(float cos_angle, float strength) {
  const float c = cos_angle > 0 ? cos_angle : 0.0f;
  const float c2 = c * c;
  return 1.0f - strength * (1.0f - c2 * c2);
}

// Multiplies the linear RGB panorama (CV_32FC3, equirectangular) by each
// sensor's gain times its vignetting, blended over kSeamBandDeg at the seams.
void ApplySensorResponse(const std::array<float, kSensors>& gains, double vignetting, cv::Mat* linear);

// Adds the sun's glare to the linear panorama: sun_in_cam is the unit sun
// direction in the camera frame, strength scales everything (elevation and
// cloud cover are the caller's). Pixels of `ego` (CV_8U, may be empty) with
// zero radiance are the black band no sensor sees and get none.
void AddGlare(const Eigen::Vector3f& sun_in_cam, float strength, const cv::Mat& ego, cv::Mat* linear);
// Glare strength for a visible sun at this elevation (rad): a low sun
// shines more directly into the side lenses through more haze.
float GlareStrength(float sun_elevation_rad);

// Motion blur of a linear panorama over the shutter. open_from_cam and
// close_from_cam are the camera's poses at shutter open and close in the
// frame's camera (cam_at_open_from_cam). For pixel p, f(s) is the image flow
// of its scene point (at `depth`, metres along the ray, 0 = infinitely far)
// from the frame's camera to the camera at shutter time s (open -> frame ->
// close); p averages the image at p - f(s) over the shutter, which to first
// order in the motion is the light that reaches p while it is open. Pixels
// and bilinear taps on `ego` (CV_8U, 255 = ego vehicle or black band; may be
// empty) are left out. Identity poses give an exact copy.
void MotionBlur(const cv::Mat& linear, const cv::Mat& depth, const cv::Mat& ego,
                const geometry::Rigid3d& open_from_cam, const geometry::Rigid3d& close_from_cam, cv::Mat* out);

// True when some panorama-only artefact (glare, seams, vignetting, motion
// blur) is switched on; the render then goes through ApplyPanoramaArtefacts.
bool AnyPanoramaArtefact(const ArtefactOptions& a);

struct PanoramaArtefactFrame {
  std::uint64_t seed = 0;
  std::uint64_t frame_index = 0;
  const cv::Mat* depth = nullptr;  // CV_32F
  const cv::Mat* ego = nullptr;    // CV_8U or empty
  geometry::Rigid3d open_from_cam, close_from_cam;
  bool sun_visible = false;  // not occluded, glare on
  Eigen::Vector3f sun_in_cam = Eigen::Vector3f::UnitZ();
  float glare_strength = 0;  // GlareStrength x cloud clearance
};

// Motion blur, glare, then the sensor response, on the linear panorama.
// Returns the image to develop: *linear (changed in place) or a buffer of
// this thread's own.
const cv::Mat& ApplyPanoramaArtefacts(const ArtefactOptions& a, const PanoramaArtefactFrame& f, cv::Mat* linear);

}  // namespace hdpv::sim::detail
