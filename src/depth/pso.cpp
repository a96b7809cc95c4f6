#include "hdpv/depth/pso.h"

#include <opencv2/core/utility.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

namespace hdpv::depth {

void PsoOptions::Check() const {
  core::CheckOption(particles >= 1, "particles", "must be >= 1");
  core::CheckOption(iterations >= 0, "iterations", "must be >= 0");
  core::CheckOption(inertia >= 0 && inertia < 1.5, "inertia", "must be in [0, 1.5)");
  core::CheckOption(cognitive >= 0, "cognitive", "must be >= 0");
  core::CheckOption(social >= 0, "social", "must be >= 0");
  core::CheckOption(std::isfinite(lower) && std::isfinite(upper) && lower < upper, "upper",
                    "must be finite and > lower");
  core::CheckOption(max_velocity > 0, "max_velocity", "must be > 0");
  core::CheckOption(!start_at_origin || (lower <= 0 && upper >= 0), "start_at_origin",
                    "the origin must lie inside [lower, upper]");
}

PsoResult MinimizePso(const PsoCost& cost, int dim, const PsoOptions& o, bool parallel) {
  o.Check();
  HDPV_CHECK(dim >= 1, "PSO dimension " << dim);
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double span = o.upper - o.lower;
  const double vmax = o.max_velocity * span;

  const int n = o.particles;
  std::vector<Eigen::VectorXd> x(n, Eigen::VectorXd(dim)), v(n, Eigen::VectorXd(dim)), pbest(n);
  std::vector<double> pcost(n);
  for (int i = 0; i < n; ++i) {
    for (int d = 0; d < dim; ++d) {
      x[i](d) = o.lower + span * unit(rng);
      v[i](d) = (2 * unit(rng) - 1) * vmax * 0.5;
    }
  }
  if (o.start_at_origin) x[0].setZero();

  PsoResult res;
  res.best_cost = std::numeric_limits<double>::infinity();
  std::vector<double> sweep(n);
  auto evaluate_all = [&] {
    if (parallel && n > 1) {
      cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& r) {
        for (int i = r.start; i < r.end; ++i) sweep[i] = cost(x[i]);
      }, n);
    } else {
      for (int i = 0; i < n; ++i) sweep[i] = cost(x[i]);
    }
  };
  auto evaluate = [&](int i) {
    double c = sweep[i];
    ++res.evaluations;
    if (!std::isfinite(c)) c = std::numeric_limits<double>::infinity();  // NaN never wins
    if (pbest[i].size() == 0 || c < pcost[i]) {
      pcost[i] = c;
      pbest[i] = x[i];
    }
    if (res.best_x.size() == 0 || c < res.best_cost) {
      res.best_cost = c;
      res.best_x = x[i];
    }
  };
  evaluate_all();
  for (int i = 0; i < n; ++i) evaluate(i);
  res.best_cost_per_iteration.push_back(res.best_cost);

  for (int it = 0; it < o.iterations; ++it) {
    const Eigen::VectorXd g = res.best_x;  // synchronous update: the best of the previous sweep
    for (int i = 0; i < n; ++i) {
      for (int d = 0; d < dim; ++d) {
        const double r1 = unit(rng), r2 = unit(rng);
        double vd = o.inertia * v[i](d) + o.cognitive * r1 * (pbest[i](d) - x[i](d)) +
                    o.social * r2 * (g(d) - x[i](d));
        vd = std::clamp(vd, -vmax, vmax);
        double xd = x[i](d) + vd;
        // Reflect off the walls and kill the outward velocity.
        if (xd < o.lower) { xd = o.lower; vd = 0; }
        if (xd > o.upper) { xd = o.upper; vd = 0; }
        x[i](d) = xd;
        v[i](d) = vd;
      }
    }
    evaluate_all();
    for (int i = 0; i < n; ++i) evaluate(i);
    res.best_cost_per_iteration.push_back(res.best_cost);
  }
  return res;
}

}  // namespace hdpv::depth
