// Loop closing: Sim(3) pose graph over 1000 keyframes (odometry chain,
// covisibility edges to the 2nd and 3rd neighbour, one loop edge, started from
// the raw drifted odometry chain; 20 LM iterations as ORB-SLAM runs), vocabulary transform of 2000 ORB descriptors, Sim(3) RANSAC on 300
// correspondences with 40% outliers.
#include <benchmark/benchmark.h>

#include <random>

#include "hdpv/loop/sim3_ransac.h"
#include "hdpv/loop/vocabulary.h"
#include "hdpv/optim/sim3_pose_graph.h"

namespace {

using hdpv::geometry::Sim3d;
using Vec7 = Eigen::Matrix<double, 7, 1>;

void BM_Sim3PoseGraph(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  std::vector<Sim3d> truth;
  for (int k = 0; k < n; ++k) {
    const double a = 2 * M_PI * k / n;
    const Sim3d world_from_cam(1.0, Eigen::Quaterniond(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ())),
                               Eigen::Vector3d(300 * std::cos(a), 300 * std::sin(a), 0));
    truth.push_back(world_from_cam.Inverse());
  }
  std::mt19937 rng(1);
  std::normal_distribution<double> g(0.0, 1e-3);
  Vec7 drift;
  drift << 2e-4, -1e-4, 3e-4, 0.01, -0.005, 0.002, 1e-4;
  auto rel = [&](int i, int j, bool noisy) {
    Vec7 d = noisy ? drift : Vec7::Zero();
    if (noisy) for (int c = 0; c < 7; ++c) d(c) += g(rng);
    return truth[i] * truth[j].Inverse() * Sim3d::Exp(d);
  };
  std::vector<hdpv::optim::Sim3PoseGraphEdge> edges;
  for (int k = 0; k + 1 < n; ++k) edges.push_back({k, k + 1, rel(k, k + 1, true)});
  for (int k = 0; k + 2 < n; ++k) edges.push_back({k, k + 2, rel(k, k + 2, true)});
  for (int k = 0; k + 3 < n; ++k) edges.push_back({k, k + 3, rel(k, k + 3, true)});
  edges.push_back({n - 1, 0, rel(n - 1, 0, false), 100 * hdpv::optim::Matrix7d::Identity()});
  std::vector<Sim3d> start{truth[0]};
  for (int k = 0; k + 1 < n; ++k) start.push_back(edges[k].i_from_j.Inverse() * start.back());
  int iterations = 0;
  double initial_cost = 0, final_cost = 0;
  for (auto _ : state) {
    hdpv::optim::Sim3PoseGraphOptions options;
    options.max_iterations = static_cast<int>(state.range(1));
    hdpv::optim::Sim3PoseGraph graph(options);
    for (int k = 0; k < n; ++k) graph.AddVertex(start[k], k == 0);
    for (const auto& e : edges) graph.AddEdge(e);
    const auto summary = graph.Solve();
    if (!summary.usable) state.SkipWithError(summary.message.c_str());
    iterations = summary.iterations;
    initial_cost = summary.initial_cost;
    final_cost = summary.final_cost;
  }
  state.counters["edges"] = static_cast<double>(edges.size());
  state.counters["lm_iterations"] = iterations;
  state.counters["initial_cost"] = initial_cost;
  state.counters["final_cost"] = final_cost;
}
BENCHMARK(BM_Sim3PoseGraph)->Args({1000, 20})->Args({5000, 20})->Unit(benchmark::kMillisecond);

std::vector<hdpv::loop::Descriptor> RandomDescriptors(int n, std::mt19937_64& rng) {
  // Clustered around 200 prototypes so the tree is not degenerate.
  std::vector<hdpv::loop::Descriptor> protos(200), out;
  for (auto& p : protos) for (auto& w : p) w = rng();
  for (int i = 0; i < n; ++i) {
    hdpv::loop::Descriptor d = protos[rng() % protos.size()];
    for (int f = 0; f < 30; ++f) {
      const int b = static_cast<int>(rng() % 256);
      d[b / 64] ^= std::uint64_t{1} << (b % 64);
    }
    out.push_back(d);
  }
  return out;
}

void BM_VocabularyTransform(benchmark::State& state) {
  std::mt19937_64 rng(2);
  std::vector<std::vector<hdpv::loop::Descriptor>> train;
  for (int i = 0; i < 50; ++i) train.push_back(RandomDescriptors(1000, rng));
  hdpv::loop::VocabularyOptions o;  // k = 10, L = 4
  const hdpv::loop::Vocabulary voc = hdpv::loop::Vocabulary::Train(train, o);
  const auto query = RandomDescriptors(static_cast<int>(state.range(0)), rng);
  for (auto _ : state) {
    hdpv::loop::BowVector bow;
    hdpv::loop::FeatureVector fv;
    voc.Transform(query, &bow, &fv);
    benchmark::DoNotOptimize(bow.data());
  }
  state.counters["words"] = voc.NumWords();
}
BENCHMARK(BM_VocabularyTransform)->Arg(2000)->Unit(benchmark::kMillisecond);

void BM_Sim3Ransac(benchmark::State& state) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-20, 20);
  std::normal_distribution<double> g(0, 0.02);
  Vec7 xi;
  xi << 0.1, 0.2, -0.3, 1, 2, 0.5, 0.02;
  const Sim3d T = Sim3d::Exp(xi);
  std::vector<Eigen::Vector3d> a, b;
  for (int i = 0; i < 300; ++i) {
    a.emplace_back(u(rng), u(rng), 0.2 * u(rng));
    b.push_back(i < 120 ? Eigen::Vector3d(u(rng), u(rng), u(rng)) : T * a.back() + Eigen::Vector3d(g(rng), g(rng), g(rng)));
  }
  for (auto _ : state) {
    const auto r = hdpv::loop::EstimateSim3Ransac(a, b, {});
    benchmark::DoNotOptimize(r.num_inliers);
  }
}
BENCHMARK(BM_Sim3Ransac)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
