#pragma once
// Global-best particle swarm optimisation (Kennedy & Eberhart 1995) with
// inertia weight, velocity clamping and box bounds. Used by PanoDARS stage 2 to
// search the channel-wise feature scales/biases; small and derivative-free.
#include <Eigen/Core>

#include <cstdint>
#include <functional>
#include <vector>

#include "hdpv/core/config.h"

namespace hdpv::depth {

struct PsoOptions {
  int particles = 12;            // swarm size
  int iterations = 8;            // velocity/position updates after the initial evaluation
  double inertia = 0.7;          // w: weight of the previous velocity
  double cognitive = 1.5;        // c1: pull toward the particle's own best
  double social = 1.5;           // c2: pull toward the swarm's best
  double lower = -0.3;           // box lower bound of every coordinate
  double upper = 0.3;            // box upper bound of every coordinate
  double max_velocity = 0.5;     // |v_i| <= max_velocity * (upper - lower)
  bool start_at_origin = true;   // particle 0 starts at x = 0 (the unmodified network)
  std::uint64_t seed = 1;        // RNG seed (initial positions and random weights)

  template <class V>
  void VisitFields(V& v) {
    v.Field("particles", particles, "swarm size");
    v.Field("iterations", iterations, "PSO iterations after the initial evaluation");
    v.Field("inertia", inertia, "inertia weight w");
    v.Field("cognitive", cognitive, "cognitive weight c1 (own best)");
    v.Field("social", social, "social weight c2 (swarm best)");
    v.Field("lower", lower, "lower bound of every coordinate");
    v.Field("upper", upper, "upper bound of every coordinate");
    v.Field("max_velocity", max_velocity, "velocity clamp as a fraction of (upper - lower)");
    v.Field("start_at_origin", start_at_origin, "particle 0 starts at the origin");
    v.Field("seed", seed, "RNG seed");
  }
  void Check() const;
};

struct PsoResult {
  Eigen::VectorXd best_x;
  double best_cost = 0;
  int evaluations = 0;
  std::vector<double> best_cost_per_iteration;  // initial evaluation first; non-increasing
};

using PsoCost = std::function<double(const Eigen::VectorXd&)>;

// Minimises cost over [lower, upper]^dim. Deterministic for a given seed.
// parallel: a sweep's particles are evaluated concurrently (cost must then be
// thread-safe and pure); the bookkeeping runs in particle order afterwards, so
// the result is the same as with parallel = false.
PsoResult MinimizePso(const PsoCost& cost, int dim, const PsoOptions& options, bool parallel = false);

}  // namespace hdpv::depth
