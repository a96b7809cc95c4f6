// Simulator throughput: one panorama (colour + depth) with its ~2 LiDAR scans,
// as hdpv_sim renders them per frame (file writing excluded; see the
// hdpv_sim summary line for end-to-end frames/s). Run with
//   sim_bench --benchmark_min_time=2
// and TBB uses every core; restrict with taskset to measure on 2 cores. The
// second argument turns on the yuto preset's traffic (cars and pedestrians).
#include <benchmark/benchmark.h>

#include <map>
#include <memory>

#include "hdpv/io/yuto_calibration.h"
#include "hdpv/sim/options.h"
#include "hdpv/sim/renderer.h"
#include "hdpv/sim/simulator.h"
#include "hdpv/sim/town.h"
#include "hdpv/sim/trajectory.h"

namespace {

using namespace hdpv;

struct World {
  sim::SimOptions options;
  sim::Town town;
  std::unique_ptr<sim::VehicleTrajectory> traj;
  std::unique_ptr<sim::Renderer> renderer;
  io::YutoCalibration calib;
};

World& GetWorld(int width, bool traffic) {
  static std::map<std::pair<int, bool>, std::unique_ptr<World>> worlds;
  auto& w = worlds[{width, traffic}];
  if (!w) {
    w = std::make_unique<World>();
    w->options = sim::PresetOptions("sample");
    if (traffic) w->options.traffic = sim::PresetOptions("yuto").traffic;
    w->options.camera.width = width;
    w->options.camera.height = width / 2;
    w->options.town.texture_dir = (sim::DataDir() / "textures").string();
    w->town = sim::BuildTown(w->options);
    w->traj = std::make_unique<sim::VehicleTrajectory>(w->town.route_centre, w->town.route_node_arclength,
                                                       w->options.route, w->options.seed);
    w->renderer = std::make_unique<sim::Renderer>(w->town, w->options, w->traj.get());
    const auto calib_dir = sim::DataDir() / "calib" / "param_b";
    w->calib = io::LoadYutoCalibration(calib_dir / "lidar.lcp", calib_dir / "camera.ccp");
  }
  return *w;
}

void BM_PanoramaWithDepthAndTwoScans(benchmark::State& state) {
  World& w = GetWorld(static_cast<int>(state.range(0)), state.range(1) != 0);
  const auto imu_from_cam = w.calib.imu_from_cam(), imu_from_lidar = w.calib.imu_from_lidar();
  double t = 5;
  std::uint64_t k = 0;
  for (auto _ : state) {
    const geometry::Rigid3d world_from_cam = w.traj->WorldFromVehicle(t) * imu_from_cam;
    cv::Mat bgr, depth;
    sim::FrameLook look;
    look.frame_seed = k;
    w.renderer->RenderPanorama(world_from_cam, look, &bgr, &depth);
    for (int s = 0; s < 2; ++s) {
      const double ts = t + 0.1 * s;
      auto pose = [&](double) { return w.traj->WorldFromVehicle(ts) * imu_from_lidar; };
      benchmark::DoNotOptimize(w.renderer->Scan(pose, [&](double) { return ts; }, k * 2 + s));
    }
    benchmark::DoNotOptimize(bgr.data);
    t += 0.2;
    if (t > w.traj->duration() - 1) t = 5;
    ++k;
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["frames_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PanoramaWithDepthAndTwoScans)
    ->Args({1024, 0})
    ->Args({1024, 1})
    ->Args({2000, 0})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
