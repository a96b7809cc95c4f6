// Pose-only optimisation (500 observations) and local BA (10 keyframes,
// 3000 points) on synthetic scenes with noise and 10% outliers.
#include <benchmark/benchmark.h>

#include <random>

#include "hdpv/mapping/local_ba.h"
#include "hdpv/optim/pose_optimizer.h"

namespace {

using hdpv::geometry::Rigid3d;

Eigen::Vector3d RandomUnit(std::mt19937& rng) {
  std::normal_distribution<double> n;
  return Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
}

Eigen::Vector3d Perturb(const Eigen::Vector3d& b, double angle, std::mt19937& rng) {
  return (Eigen::AngleAxisd(angle, b.cross(RandomUnit(rng)).normalized()) * b).normalized();
}

void BM_PoseOptimizer(benchmark::State& state) {
  std::mt19937 rng(1);
  const int n = static_cast<int>(state.range(0));
  const Rigid3d truth(Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ())),
                      Eigen::Vector3d(1, 2, 0.5));
  const double sigma = hdpv::optim::BearingSigmaRad(512, 0, 1.2);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<hdpv::optim::PoseObservation> obs(n);
  for (auto& o : obs) {
    const Eigen::Vector3d p_in_cam = RandomUnit(rng) * (3 + 40 * u(rng));
    o.p_in_world = truth.Inverse() * p_in_cam;
    o.bearing = Perturb(p_in_cam.normalized(), sigma * 0.7, rng);
    if (u(rng) < 0.1) o.bearing = Perturb(o.bearing, 0.1, rng);
    o.sigma_rad = sigma;
    if (u(rng) < 0.5) o.range_m = p_in_cam.norm();
  }
  const Rigid3d guess(Eigen::Quaterniond(Eigen::AngleAxisd(0.42, Eigen::Vector3d::UnitZ())),
                      Eigen::Vector3d(1.1, 2.05, 0.45));
  const hdpv::optim::PoseOptimizer optimizer;
  for (auto _ : state) {
    auto r = optimizer.Optimize(guess, obs);
    benchmark::DoNotOptimize(r);
    if (!r.ok()) state.SkipWithError("pose optimisation failed");
  }
}
BENCHMARK(BM_PoseOptimizer)->Arg(500)->Unit(benchmark::kMillisecond);

hdpv::mapping::Map MakeStreetMap(int num_keyframes, int num_points, std::mt19937& rng) {
  using namespace hdpv;
  mapping::Map map;
  std::uniform_real_distribution<double> ux(-10, 2.0 * num_keyframes + 10), uz(-2, 12), u(0, 1);
  std::vector<Eigen::Vector3d> points;
  std::vector<cv::Mat> desc;
  for (int j = 0; j < num_points; ++j) {
    const double y = u(rng) < 0.5 ? -6 - 6 * u(rng) : 6 + 6 * u(rng);
    points.emplace_back(ux(rng), y, uz(rng));
    cv::Mat d(1, 32, CV_8U);
    cv::randu(d, 0, 256);
    desc.push_back(d);
    mapping::Landmark lm;
    lm.p_in_world = points.back() + RandomUnit(rng) * 0.05;
    lm.descriptor = d;
    map.AddLandmark(lm);
  }
  const double sigma = optim::BearingSigmaRad(512, 0, 1.2);
  for (int i = 0; i < num_keyframes; ++i) {
    const Rigid3d world_from_cam(Eigen::Quaterniond::Identity(), Eigen::Vector3d(2.0 * i, 0, 0));
    mapping::Keyframe kf;
    kf.camera = geometry::EquirectCamera(1024, 512);
    kf.cam_from_world = world_from_cam.Inverse();
    for (int j = 0; j < num_points; ++j) {
      const Eigen::Vector3d p_in_cam = kf.cam_from_world * points[j];
      if (p_in_cam.norm() > 20) continue;
      kf.octaves.push_back(0);
      Eigen::Vector3d b = Perturb(p_in_cam.normalized(), sigma * 0.7, rng);
      if (u(rng) < 0.05) b = Perturb(b, 0.1, rng);
      kf.bearings.push_back(b.cast<float>());
      kf.ranges.push_back(p_in_cam.norm() < 12 ? static_cast<float>(p_in_cam.norm()) : 0.f);
      kf.landmarks.push_back(LandmarkId(static_cast<uint32_t>(j)));
      kf.descriptors.push_back(desc[j]);
    }
    if (i > 0) {  // drift the later keyframes
      kf.cam_from_world.translation += RandomUnit(rng) * 0.05;
    }
    map.AddKeyframe(std::move(kf));
  }
  return map;
}

void BM_LocalBA(benchmark::State& state) {
  std::mt19937 rng(2);
  const hdpv::mapping::Map base = MakeStreetMap(10, static_cast<int>(state.range(0)), rng);
  hdpv::mapping::LocalBAOptions opt;
  opt.max_window_keyframes = 10;
  opt.short_window_min_ranged = 0;  // all ten, whatever their ranges
  int observations = 0;
  for (auto _ : state) {
    state.PauseTiming();
    hdpv::mapping::Map map = base;
    state.ResumeTiming();
    const auto st = hdpv::mapping::RunLocalBundleAdjustment(map, hdpv::KeyframeId(9), opt);
    observations = st.observations;
    if (!st.usable) state.SkipWithError("local BA failed");
  }
  state.counters["observations"] = observations;
}
BENCHMARK(BM_LocalBA)->Arg(3000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
