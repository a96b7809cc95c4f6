#include "hdpv/sim/renderer.h"

#include <tbb/blocked_range.h>

#include <cmath>
#include <limits>
#include <mutex>
#include <opencv2/imgproc.hpp>

#include "hdpv/core/error.h"
#include "hdpv/core/parallel_for.h"
#include "hdpv/geometry/equirect_camera.h"
#include "hdpv/sim/random.h"
#include "hdpv/sim/traffic.h"
#include "hdpv/sim/trajectory.h"
#include "artefacts.h"
#include "ego.h"
#include "render_internal.h"

namespace hdpv::sim {

using Eigen::Vector3f;

std::vector<double> Hdl32ElevationsDeg() {
  std::vector<double> e(32);
  for (int i = 0; i < 32; ++i) e[i] = -30.67 + i * (41.34 / 31.0);
  return e;
}

struct Renderer::Impl {
  const Town* town = nullptr;
  SimOptions options;
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  detail::TextureSet textures;
  detail::ShadeContext ctx;
  Vector3f sun_dir;
  Eigen::Vector2f wind = Eigen::Vector2f::Zero();  // cloud drift velocity (m/s)
  float cloud_height = 1000.0f;                    // m above the road
  Vector3f sun_color{3.0f, 2.85f, 2.6f};
  Vector3f sky_ambient{0.55f, 0.62f, 0.75f};

  detail::EgoImage ego;                  // empty unless ego.enabled and SetRig was called
  Eigen::Matrix3f vehicle_from_cam_rot;  // for the sun on the ego body

  std::unique_ptr<Traffic> traffic;  // null: no moving agents
  // The agents at the time and place of the frame being rendered: set by
  // BeginFrame before the pixel loop (under frame_mutex, so two frames
  // rendered at once do not mix), read by Trace and Occluded.
  std::mutex frame_mutex;
  AgentSet frame_agents;

  std::unique_lock<std::mutex> BeginFrame(double t, const Eigen::Vector3d& camera) {
    std::unique_lock<std::mutex> lock(frame_mutex);
    if (traffic) traffic->Collect(t, camera, Traffic::kCullRadiusM, &frame_agents);
    return lock;
  }

  struct Hit {
    bool hit = false;
    float t = 0;
    unsigned prim = 0;
    int agent = -1;  // box of the AgentSet cast against; -1: the town mesh
    Vector3f n;      // unit, facing the ray origin
  };

  // The nearest of the town's hit and the agents' (when given).
  Hit Cast(const Vector3f& o, const Vector3f& d, float tfar, bool coherent, const AgentSet* agents = nullptr) const {
    RTCIntersectContext ic;
    rtcInitIntersectContext(&ic);
    if (coherent) ic.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    RTCRayHit rh;
    rh.ray.org_x = o.x();
    rh.ray.org_y = o.y();
    rh.ray.org_z = o.z();
    rh.ray.dir_x = d.x();
    rh.ray.dir_y = d.y();
    rh.ray.dir_z = d.z();
    rh.ray.tnear = 0.0f;
    rh.ray.tfar = tfar;
    rh.ray.mask = 0xFFFFFFFFu;
    rh.ray.flags = 0;
    rh.ray.time = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene, &ic, &rh);
    Hit h;
    if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
      h.hit = true;
      h.t = rh.ray.tfar;
      h.prim = rh.hit.primID;
      h.n = Vector3f(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z).normalized();
      if (h.n.dot(d) > 0) h.n = -h.n;
    }
    AgentSet::Hit ah;
    if (agents && agents->Intersect(o, d, h.hit ? h.t : tfar, &ah)) {
      h.hit = true;
      h.t = ah.t;
      h.agent = ah.box;
      h.n = ah.normal.dot(d) > 0 ? Vector3f(-ah.normal) : ah.normal;
    }
    return h;
  }

  // Towards d from o, is anything in the way: the town or the frame's agents.
  bool Occluded(const Vector3f& o, const Vector3f& d) const {
    if (frame_agents.Occluded(o, d, std::numeric_limits<float>::infinity())) return true;
    RTCIntersectContext ic;
    rtcInitIntersectContext(&ic);
    RTCRay r;
    r.org_x = o.x();
    r.org_y = o.y();
    r.org_z = o.z();
    r.dir_x = d.x();
    r.dir_y = d.y();
    r.dir_z = d.z();
    r.tnear = 0.0f;
    r.tfar = std::numeric_limits<float>::infinity();
    r.mask = 0xFFFFFFFFu;
    r.flags = 0;
    r.time = 0;
    rtcOccluded1(scene, &ic, &r);
    return r.tfar < 0;
  }

  // How far the clouds have drifted at time t (m).
  Eigen::Vector2f CloudDrift(double t) const { return wind * static_cast<float>(t); }

  // Linear radiance seen along d from o; depth = hit distance (0: sky);
  // drift: CloudDrift of the frame's time.
  Vector3f Trace(const Vector3f& o, const Vector3f& d, float pixel_angle, const Eigen::Vector2f& drift,
                 float* depth, bool* agent = nullptr) const {
    const Hit h = Cast(o, d, std::numeric_limits<float>::infinity(), true, &frame_agents);
    if (agent) *agent = h.hit && h.agent >= 0;
    if (!h.hit) {
      *depth = 0;
      return detail::SkyColor(textures, d, sun_dir, o, drift, cloud_height);
    }
    *depth = h.t;
    const Vector3f p = o + h.t * d;
    detail::ShadeResult sr;
    if (h.agent >= 0) {
      const AgentShade a = ShadeAgent(frame_agents.box(h.agent), p, h.n);
      sr.albedo = a.albedo;
      sr.specular = a.specular;
    } else {
      const Surface& s = town->mesh.surfaces[town->mesh.triangle_surface[h.prim]];
      const float cosi = std::max(0.15f, std::fabs(h.n.dot(d)));
      sr = detail::ShadeSurface(ctx, s, p, h.n, h.t * pixel_angle / cosi);
    }
    Vector3f c = Diffuse(sr.albedo, p, h.n) + Vector3f::Constant(sr.emission);
    if (sr.specular > 0) {
      const Vector3f refl = d - 2 * d.dot(h.n) * h.n;
      const float fres = Fresnel(sr.specular, d, h.n);
      c = c * (1 - fres) + detail::SkyColor(textures, refl.z() < 0 ? Vector3f(refl.x(), refl.y(), -refl.z()) : refl,
                                            sun_dir, p, drift, cloud_height) * fres * 0.8f;
    }
    return c;
  }

  // Sun (with the town's shadow) and hemisphere ambient light on a surface
  // of this albedo at p with unit normal n facing the viewer.
  Vector3f Diffuse(const Vector3f& albedo, const Vector3f& p, const Vector3f& n) const {
    const float ndl = n.dot(sun_dir);
    float sun = 0;
    if (ndl > 0) {
      sun = ndl;
      if (options.camera.shadows && Occluded(p + 0.02f * n, sun_dir)) sun = 0;
    }
    // Hemisphere ambient: more from the sky above, a little bounce from below.
    const float up = 0.5f + 0.5f * n.z();
    const Vector3f ambient = sky_ambient * (0.35f + 0.65f * up) + Vector3f(0.2f, 0.2f, 0.18f) * (1 - up);
    return albedo.cwiseProduct(sun_color * sun + ambient);
  }

  // Share of a mirror reflection of weight `specular` seen along d (Schlick-like).
  static float Fresnel(float specular, const Vector3f& d, const Vector3f& n) {
    return specular * (0.3f + 0.7f * std::pow(1 - std::fabs(d.dot(n)), 3.0f));
  }

  // The ego vehicle at pixel (x, y): white paint with a clear-coat
  // reflection of the town, dark rack and sensor; the band below is black.
  Vector3f ShadeEgo(int x, int y, const Eigen::Matrix3f& world_from_cam_rot, const Vector3f& o, const Vector3f& d,
                    float pixel_angle, const Eigen::Vector2f& drift) const {
    const auto part = static_cast<detail::EgoPart>(ego.part.at<std::uint8_t>(y, x));
    if (part == detail::EgoPart::kBand) return Vector3f::Zero();
    const cv::Vec4f& e = ego.hit.at<cv::Vec4f>(y, x);
    const Vector3f n = world_from_cam_rot * Vector3f(e[0], e[1], e[2]);
    const Vector3f p = o + e[3] * d;
    const bool paint = part == detail::EgoPart::kBody;
    const Vector3f albedo = paint ? Vector3f(0.62f, 0.62f, 0.60f)
                                  : (part == detail::EgoPart::kSensor ? Vector3f(0.05f, 0.05f, 0.05f)
                                                                      : Vector3f(0.12f, 0.12f, 0.13f));
    const Vector3f c = Diffuse(albedo, p, n);
    const Vector3f refl = d - 2 * d.dot(n) * n;
    const float fres = Fresnel(paint ? 0.35f : 0.1f, d, n);
    float unused;
    const Vector3f seen = Trace(p + 0.02f * n, refl.normalized(), pixel_angle, drift, &unused);
    return c * (1 - fres) + seen * fres;
  }

  // Linear float image -> 8-bit BGR with blur, gain, gamma and sensor noise.
  void Develop(const cv::Mat& linear, const FrameLook& look, bool wrap, cv::Mat* bgr) const {
    cv::Mat img = linear;
    const double sigma = options.camera.blur_sigma_px;
    if (sigma > 0) {
      const int pad = static_cast<int>(std::ceil(3 * sigma));
      thread_local cv::Mat padded, blurred;
      cv::copyMakeBorder(linear, padded, pad, pad, pad, pad, cv::BORDER_REFLECT);
      if (wrap) {  // the panorama's left and right edges are neighbours
        linear.colRange(linear.cols - pad, linear.cols).copyTo(padded(cv::Rect(0, pad, pad, linear.rows)));
        linear.colRange(0, pad).copyTo(padded(cv::Rect(pad + linear.cols, pad, pad, linear.rows)));
      }
      cv::GaussianBlur(padded, blurred, cv::Size(0, 0), sigma, sigma, cv::BORDER_REFLECT);
      img = blurred(cv::Rect(pad, pad, linear.cols, linear.rows));
    }
    bgr->create(img.rows, img.cols, CV_8UC3);
    // White balance folds into the gain per channel (exactly look.gain when off).
    float gain[3];
    for (int ch = 0; ch < 3; ++ch) gain[ch] = static_cast<float>(look.gain * look.channel_gain[ch]);
    const float noise = static_cast<float>(options.camera.noise_sigma);
    core::ParallelFor(tbb::blocked_range<int>(0, img.rows), [&](const tbb::blocked_range<int>& rows) {
      for (int y = rows.begin(); y < rows.end(); ++y) {
        const cv::Vec3f* in = img.ptr<cv::Vec3f>(y);
        cv::Vec3b* out = bgr->ptr<cv::Vec3b>(y);
        for (int x = 0; x < img.cols; ++x) {
          const std::uint64_t h = Hash(look.frame_seed, static_cast<std::uint64_t>(y) * img.cols + x);
          for (int ch = 0; ch < 3; ++ch) {
            float v = Display(in[x][ch] * gain[ch]);
            if (noise > 0) {
              // Shot-like: a bit more noise in bright pixels. Irwin-Hall sum of
              // four 16-bit uniforms: close to Gaussian, no transcendentals.
              const std::uint64_t r = SplitMix64(h + static_cast<std::uint64_t>(ch));
              const float g = (static_cast<float>((r & 0xFFFF) + ((r >> 16) & 0xFFFF) + ((r >> 32) & 0xFFFF) +
                                                  (r >> 48)) * (1.0f / 65536.0f) - 2.0f) * 1.7320508f;
              v += noise * (0.6f + 0.004f * v) * g;
            }
            out[x][2 - ch] = cv::saturate_cast<std::uint8_t>(v);
          }
        }
      }
    });
  }

  // Soft shoulder instead of hard clipping, then display gamma, through a
  // table indexed in the square-root domain (fine steps in the shadows).
  float Display(float v) const {
    v = std::max(0.0f, v);
    const float c = v / (1.0f + 0.25f * v);  // [0, 4)
    const float f = std::sqrt(c * 0.25f) * (kLut - 1);
    const int i = std::min(kLut - 2, static_cast<int>(f));
    const float a = f - i;
    return lut[i] + a * (lut[i + 1] - lut[i]);
  }
  static constexpr int kLut = 2048;
  std::vector<float> lut;
  void BuildLut() {
    lut.resize(kLut);
    for (int i = 0; i < kLut; ++i) {
      const double q = static_cast<double>(i) / (kLut - 1);
      lut[i] = static_cast<float>(255.0 * std::pow(4.0 * q * q, 1.0 / 2.2));
    }
  }
};

Renderer::Renderer(const Town& town, const SimOptions& options, const VehicleTrajectory* ego)
    : impl_(new Impl), options_(options) {
  Impl& m = *impl_;
  m.town = &town;
  m.options = options;
  if (Traffic::Enabled(options.traffic)) {
    HDPV_CHECK(ego != nullptr, "traffic needs the ego vehicle's trajectory");
    m.traffic = std::make_unique<Traffic>(town, options, *ego);
  }
  m.BuildLut();
  m.textures = detail::LoadTextures(options.town.texture_dir, town, options.seed);
  m.ctx.town = &town;
  m.ctx.textures = &m.textures;
  m.ctx.options = &m.options;
  Rng rng(Hash(options.seed, 0x5a9));
  const double sun_el = rng.Uniform(30, 60) * M_PI / 180, sun_az = rng.Uniform(0, 2 * M_PI);
  m.sun_dir = Vector3f(float(std::cos(sun_el) * std::cos(sun_az)), float(std::cos(sun_el) * std::sin(sun_az)),
                       float(std::sin(sun_el)));
  const double wind_az = 2 * M_PI * HashUniform(options.seed, 0x817d);
  m.wind = Eigen::Vector2f(float(options.town.wind_mps * std::cos(wind_az)), float(options.town.wind_mps * std::sin(wind_az)));
  m.cloud_height = static_cast<float>(options.town.cloud_height_m);
  m.device = rtcNewDevice(nullptr);
  HDPV_CHECK(m.device != nullptr, "rtcNewDevice failed: " << rtcGetDeviceError(nullptr));
  m.scene = rtcNewScene(m.device);
  rtcSetSceneBuildQuality(m.scene, RTC_BUILD_QUALITY_HIGH);
  rtcSetSceneFlags(m.scene, RTC_SCENE_FLAG_ROBUST);
  RTCGeometry geom = rtcNewGeometry(m.device, RTC_GEOMETRY_TYPE_TRIANGLE);
  const auto& mesh = town.mesh;
  auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                         3 * sizeof(float), mesh.vertices.size()));
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    vb[3 * i] = mesh.vertices[i].x();
    vb[3 * i + 1] = mesh.vertices[i].y();
    vb[3 * i + 2] = mesh.vertices[i].z();
  }
  auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                            3 * sizeof(unsigned), mesh.triangles.size()));
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    ib[3 * i] = static_cast<unsigned>(mesh.triangles[i].x());
    ib[3 * i + 1] = static_cast<unsigned>(mesh.triangles[i].y());
    ib[3 * i + 2] = static_cast<unsigned>(mesh.triangles[i].z());
  }
  rtcCommitGeometry(geom);
  rtcAttachGeometry(m.scene, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(m.scene);
  HDPV_CHECK(rtcGetDeviceError(m.device) == RTC_ERROR_NONE, "Embree scene build failed");
}

void Renderer::SetRig(const geometry::Rigid3d& imu_from_cam, const geometry::Rigid3d& imu_from_lidar) {
  if (!options_.ego.enabled) return;
  const auto shapes = detail::BuildEgoShapes(options_.ego, options_.route.imu_height_m, imu_from_lidar);
  impl_->ego = detail::RenderEgoImage(shapes, imu_from_cam, options_.camera.width, options_.camera.height,
                                      options_.ego.black_band_fraction);
}

Renderer::~Renderer() {
  if (impl_->scene) rtcReleaseScene(impl_->scene);
  if (impl_->device) rtcReleaseDevice(impl_->device);
}

const Traffic* Renderer::traffic() const { return impl_->traffic.get(); }

void Renderer::RenderPanorama(const geometry::Rigid3d& world_from_cam, const FrameLook& look, cv::Mat* bgr,
                              cv::Mat* depth, cv::Mat* moving) const {
  const auto frame_lock = impl_->BeginFrame(look.time_s, world_from_cam.translation);
  const int w = options_.camera.width, h = options_.camera.height;
  const geometry::EquirectCamera cam(w, h);
  const Eigen::Matrix3f rot = world_from_cam.rotation.toRotationMatrix().cast<float>();
  const Vector3f o = world_from_cam.translation.cast<float>();
  const Eigen::Vector2f drift = impl_->CloudDrift(look.time_s);
  // Reused between calls: fresh 6 MB buffers every frame cost page faults.
  // (Plain references: inside the TBB lambda a thread_local name would mean
  // the worker's own, empty, instance.)
  thread_local cv::Mat linear_buffer, depth_buffer;
  cv::Mat& linear = linear_buffer;
  cv::Mat& dep = depth_buffer;
  linear.create(h, w, CV_32FC3);
  dep.create(h, w, CV_32F);
  const float pixel_angle = static_cast<float>(2 * M_PI / w);
  // Bearings of the pixel centres (col + 0.5, row + 0.5) factor into a row
  // part (polar angle) and a column part (longitude).
  std::vector<Eigen::Vector2d> col_cs(w), row_sc(h);
  for (int x = 0; x < w; ++x) {
    const Eigen::Vector3d b = cam.Unproject(Eigen::Vector2d(x + 0.5, 0.5 * h));
    col_cs[x] = Eigen::Vector2d(b.x(), b.y()).normalized();
  }
  for (int y = 0; y < h; ++y) {
    const Eigen::Vector3d b = cam.Unproject(Eigen::Vector2d(0.5, y + 0.5));
    row_sc[y] = Eigen::Vector2d(Eigen::Vector2d(b.x(), b.y()).norm(), b.z());
  }
  if (moving) moving->create(h, w, CV_8U);
  thread_local cv::Mat ego_buffer;  // 255: the pixel shows the ego vehicle or the black band
  cv::Mat& ego = ego_buffer;
  const bool has_ego = !impl_->ego.part.empty();
  if (has_ego) {
    cv::compare(impl_->ego.part, 0, ego, cv::CMP_NE);
  } else {
    ego = cv::Mat::zeros(h, w, CV_8U);
  }
  core::ParallelFor(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& rows) {
    for (int y = rows.begin(); y < rows.end(); ++y) {
      cv::Vec3f* lin = linear.ptr<cv::Vec3f>(y);
      float* dp = dep.ptr<float>(y);
      const std::uint8_t* eg = ego.ptr<std::uint8_t>(y);
      std::uint8_t* mv = moving ? moving->ptr<std::uint8_t>(y) : nullptr;
      for (int x = 0; x < w; ++x) {
        const Eigen::Vector3d b(row_sc[y].x() * col_cs[x].x(), row_sc[y].x() * col_cs[x].y(), row_sc[y].y());
        const Vector3f d = (rot * b.cast<float>()).normalized();
        float t = 0;
        bool agent = false;
        const Vector3f c = eg[x] ? impl_->ShadeEgo(x, y, rot, o, d, pixel_angle, drift)
                                 : impl_->Trace(o, d, pixel_angle, drift, &t, &agent);
        lin[x] = cv::Vec3f(c.x(), c.y(), c.z());
        dp[x] = t;
        if (mv) mv[x] = agent ? 255 : 0;
      }
    }
  });
  if (depth) dep.copyTo(*depth);
  if (!bgr) return;
  const ArtefactOptions& art = options_.artefacts;
  if (!detail::AnyPanoramaArtefact(art)) {
    impl_->Develop(linear, look, true, bgr);
    return;
  }
  detail::PanoramaArtefactFrame frame;
  frame.seed = options_.seed;
  frame.frame_index = look.frame_index;
  frame.depth = &dep;
  frame.ego = &ego;
  frame.open_from_cam = look.cam_at_open_from_cam;
  frame.close_from_cam = look.cam_at_close_from_cam;
  if (art.glare && !impl_->Occluded(o, impl_->sun_dir)) {
    // A cloud in front of the sun dims its disk in the sky render; the glare
    // goes with it (the disk alone is ~6.5 in red, a cloud ~0.9).
    const Vector3f sky = detail::SkyColor(impl_->textures, impl_->sun_dir, impl_->sun_dir, o, drift,
                                          impl_->cloud_height);
    const float clear = std::clamp((sky.x() - 1.0f) / 5.0f, 0.0f, 1.0f);
    frame.sun_visible = clear > 0;
    frame.sun_in_cam = (rot.transpose() * impl_->sun_dir).normalized();
    frame.glare_strength = clear * detail::GlareStrength(std::asin(std::clamp(impl_->sun_dir.z(), -1.0f, 1.0f)));
  }
  impl_->Develop(detail::ApplyPanoramaArtefacts(art, frame, &linear), look, true, bgr);
}

void Renderer::RenderPinhole(const geometry::Rigid3d& world_from_cam, double fx, double fy, double cx, double cy,
                             int w, int h, const FrameLook& look, cv::Mat* bgr, cv::Mat* depth) const {
  const auto frame_lock = impl_->BeginFrame(look.time_s, world_from_cam.translation);
  const Eigen::Matrix3f rot = world_from_cam.rotation.toRotationMatrix().cast<float>();
  const Vector3f o = world_from_cam.translation.cast<float>();
  const Eigen::Vector2f drift = impl_->CloudDrift(look.time_s);
  cv::Mat linear(h, w, CV_32FC3);
  cv::Mat dep(h, w, CV_32F);
  const float pixel_angle = static_cast<float>(1.0 / fx);
  core::ParallelFor(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& rows) {
    for (int y = rows.begin(); y < rows.end(); ++y) {
      cv::Vec3f* lin = linear.ptr<cv::Vec3f>(y);
      float* dp = dep.ptr<float>(y);
      for (int x = 0; x < w; ++x) {
        // OpenCV pixel centres are at integers.
        const Vector3f ray_cam(float((x - cx) / fx), float((y - cy) / fy), 1.0f);
        const float norm = ray_cam.norm();
        const Vector3f d = rot * (ray_cam / norm);
        float t;
        const Vector3f c = impl_->Trace(o, d, pixel_angle, drift, &t);
        lin[x] = cv::Vec3f(c.x(), c.y(), c.z());
        dp[x] = t / norm;  // z-depth
      }
    }
  });
  if (depth) *depth = dep;
  if (bgr) impl_->Develop(linear, look, false, bgr);
}

std::vector<LidarPoint> Renderer::ScanWithPoses(const std::vector<geometry::Rigid3d>& poses,
                                                const std::vector<double>& times, std::uint64_t scan_seed) const {
  const LidarOptions& lo = options_.lidar;
  const int n = lo.azimuth_steps;
  HDPV_CHECK(static_cast<int>(poses.size()) == n && static_cast<int>(times.size()) == n,
             "one pose and one time per azimuth step expected");
  const Traffic* traffic = impl_->traffic.get();
  const std::vector<double> elev = Hdl32ElevationsDeg();
  const int beams = static_cast<int>(elev.size());
  std::vector<LidarPoint> all(static_cast<size_t>(n) * beams);
  std::vector<std::uint8_t> valid(all.size(), 0);
  core::ParallelFor(tbb::blocked_range<int>(0, n), [&](const tbb::blocked_range<int>& r) {
    // The agents at each azimuth's own time and place, collected again only
    // when those change (once per range for an instantaneous scan): the
    // result does not depend on how the azimuths are split.
    AgentSet agents;
    double agents_t = std::numeric_limits<double>::quiet_NaN();
    Eigen::Vector3d agents_at = Eigen::Vector3d::Zero();
    for (int j = r.begin(); j < r.end(); ++j) {
      const Eigen::Matrix3d rot = poses[j].rotation.toRotationMatrix();
      const Vector3f o = poses[j].translation.cast<float>();
      const double az = 2 * M_PI * j / n;
      if (traffic && !(times[j] == agents_t && poses[j].translation == agents_at)) {
        traffic->Collect(times[j], poses[j].translation, Traffic::kCullRadiusM, &agents);
        agents_t = times[j];
        agents_at = poses[j].translation;
      }
      for (int k = 0; k < beams; k += lo.beam_stride) {
        const double e = elev[k] * M_PI / 180;
        const Eigen::Vector3d d_s(std::cos(e) * std::cos(az), std::cos(e) * std::sin(az), std::sin(e));
        const Vector3f d = (rot * d_s).cast<float>();
        const Impl::Hit h = impl_->Cast(o, d, static_cast<float>(lo.max_range_m), false, traffic ? &agents : nullptr);
        if (!h.hit) continue;
        const std::uint64_t id = static_cast<std::uint64_t>(j) * beams + k;
        const double sigma = lo.range_noise_m + lo.range_noise_per_m * h.t;
        const double range = h.t + sigma * HashGaussian(scan_seed, id, 0);
        if (range < lo.min_range_m || range > lo.max_range_m) continue;
        const Vector3f p = o + h.t * d;
        float refl;
        if (h.agent >= 0) {
          refl = ShadeAgent(agents.box(h.agent), p, h.n).reflectivity;
        } else {
          const Surface& s = impl_->town->mesh.surfaces[impl_->town->mesh.triangle_surface[h.prim]];
          refl = detail::LidarReflectivity(impl_->ctx, s, p);
        }
        const double inten = 255.0 * std::clamp(refl * (0.35 + 0.65 * std::fabs(h.n.dot(d))) +
                                                    0.02 * HashGaussian(scan_seed, id, 1),
                                                0.0, 1.0);
        all[id] = {float(d_s.x() * range), float(d_s.y() * range), float(d_s.z() * range), float(std::round(inten))};
        valid[id] = 1;
      }
    }
  });
  std::vector<LidarPoint> out;
  out.reserve(all.size());
  for (size_t i = 0; i < all.size(); ++i)
    if (valid[i]) out.push_back(all[i]);
  return out;
}

}  // namespace hdpv::sim
