#include "hdpv/optim/sim3_pose_graph.h"

#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <chrono>
#include <cmath>
#include <memory>

#include "hdpv/optim/sim3_manifold.h"

namespace hdpv::optim {

Matrix7d Sim3PoseGraphEdge::DiagonalInformation(double w_rotation, double w_translation,
                                                double w_scale) {
  HDPV_CHECK(w_rotation > 0 && w_translation > 0 && w_scale > 0, "weights must be > 0");
  Matrix7d m = Matrix7d::Zero();
  m.diagonal() << w_rotation, w_rotation, w_rotation, w_translation, w_translation,
      w_translation, w_scale;
  return m;
}

Sim3PoseGraph::Sim3PoseGraph(Sim3PoseGraphOptions options) : options_(options) {
  options_.Check();
}

int Sim3PoseGraph::AddVertex(const geometry::Sim3d& cam_from_world, bool fixed) {
  HDPV_CHECK(cam_from_world.scale > 0 && std::isfinite(cam_from_world.scale),
             "vertex scale must be positive, got " << cam_from_world.scale);
  Block b;
  Sim3ToAmbient(cam_from_world, b.x);
  b.fixed = fixed;
  blocks_.push_back(b);
  return NumVertices() - 1;
}

void Sim3PoseGraph::SetFixed(int vertex, bool fixed) {
  HDPV_CHECK(vertex >= 0 && vertex < NumVertices(), "vertex " << vertex << " out of range");
  blocks_[vertex].fixed = fixed;
}

void Sim3PoseGraph::AddEdge(const Sim3PoseGraphEdge& edge) {
  HDPV_CHECK(edge.i >= 0 && edge.i < NumVertices() && edge.j >= 0 && edge.j < NumVertices(),
             "edge (" << edge.i << ", " << edge.j << ") names a missing vertex");
  HDPV_CHECK(edge.i != edge.j, "edge connects vertex " << edge.i << " to itself");
  HDPV_CHECK(edge.i_from_j.scale > 0, "edge scale must be positive");
  HDPV_CHECK(edge.information.allFinite() && edge.information.isApprox(edge.information.transpose()) &&
                 Eigen::LLT<Matrix7d>(edge.information).info() == Eigen::Success,
             "edge (" << edge.i << ", " << edge.j << ") information is not symmetric positive definite");
  edges_.push_back(edge);
}

geometry::Sim3d Sim3PoseGraph::Vertex(int vertex) const {
  HDPV_CHECK(vertex >= 0 && vertex < NumVertices(), "vertex " << vertex << " out of range");
  return Sim3FromAmbient(blocks_[vertex].x);
}

double Sim3PoseGraph::Cost() const {
  double cost = 0;
  for (const Sim3PoseGraphEdge& e : edges_) {
    const Sim3RelativeEdgeAnalyticCost f(e.i_from_j, e.information);
    double r[7];
    const double* params[2] = {blocks_[e.i].x, blocks_[e.j].x};
    f.Evaluate(params, r, nullptr);
    for (double v : r) cost += 0.5 * v * v;
  }
  return cost;
}

Sim3PoseGraphSummary Sim3PoseGraph::Solve() {
  HDPV_CHECK(!blocks_.empty(), "pose graph has no vertices");
  Sim3PoseGraphSummary summary;
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<Block> before = blocks_;

  // One manifold shared by all blocks, owned here.
  Sim3Manifold manifold;
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  for (Block& b : blocks_) {
    problem.AddParameterBlock(b.x, 8, &manifold);
  }
  for (const Sim3PoseGraphEdge& e : edges_) {
    ceres::LossFunction* loss =
        options_.huber_delta > 0 ? new ceres::HuberLoss(options_.huber_delta) : nullptr;
    problem.AddResidualBlock(new Sim3RelativeEdgeAnalyticCost(e.i_from_j, e.information), loss,
                             blocks_[e.i].x, blocks_[e.j].x);
  }
  bool any_fixed = false;
  for (Block& b : blocks_) {
    if (b.fixed) {
      problem.SetParameterBlockConstant(b.x);
      any_fixed = true;
    }
  }
  if (!any_fixed) problem.SetParameterBlockConstant(blocks_[0].x);

  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  // Eigen's sparse Cholesky factorises this graph (7x7 blocks, a long chain
  // with a few loop edges) in 2/3 of SuiteSparse's time: 1000-keyframe ring,
  // 0.32 s vs 0.45 s over 20 iterations on 2 cores.
  solver_options.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
  solver_options.max_num_iterations = options_.max_iterations;
  solver_options.function_tolerance = options_.function_tolerance;
  solver_options.parameter_tolerance = options_.parameter_tolerance;
  solver_options.gradient_tolerance = 1e-14;
  solver_options.num_threads = options_.num_threads;
  solver_options.logging_type = ceres::SILENT;
  ceres::Solver::Summary ceres_summary;
  ceres::Solve(solver_options, &problem, &ceres_summary);

  summary.iterations = static_cast<int>(ceres_summary.iterations.size());
  summary.initial_cost = ceres_summary.initial_cost;
  summary.final_cost = ceres_summary.final_cost;
  summary.message = ceres_summary.message;
  summary.usable = ceres_summary.termination_type == ceres::CONVERGENCE ||
                   ceres_summary.termination_type == ceres::NO_CONVERGENCE;
  if (summary.usable && !std::isfinite(ceres_summary.final_cost)) {
    summary.usable = false;
    summary.message = "final cost is not finite";
  }
  for (int k = 0; summary.usable && k < NumVertices(); ++k) {
    const double* x = blocks_[k].x;
    for (int c = 0; c < 8; ++c) {
      if (!std::isfinite(x[c])) {
        summary.usable = false;
        summary.message = "vertex " + std::to_string(k) + " is not finite";
      }
    }
    const double s = std::exp(x[7]);
    if (summary.usable && (s < options_.min_scale || s > options_.max_scale)) {
      summary.usable = false;
      summary.message = "vertex " + std::to_string(k) + " scale " + std::to_string(s) +
                        " outside [min_scale, max_scale]";
    }
  }
  if (!summary.usable) blocks_ = before;
  summary.solve_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

}  // namespace hdpv::optim
