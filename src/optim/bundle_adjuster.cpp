#include "hdpv/optim/bundle_adjuster.h"

#include <chrono>
#include <memory>

#include "hdpv/core/error.h"

namespace hdpv::optim {

void BundleAdjuster::Options::Check() const {
  core::CheckOption(max_iterations >= 1, "max_iterations", "must be >= 1");
  core::CheckOption(refine_iterations >= 0, "refine_iterations", "must be >= 0");
  core::CheckOption(max_time_s >= 0, "max_time_s", "must be >= 0");
  core::CheckOption(chi2_threshold > 0, "chi2_threshold", "must be > 0");
  core::CheckOption(range_chi2_threshold > 0, "range_chi2_threshold", "must be > 0");
  core::CheckOption(range_noise.a_m > 0, "range_sigma_a_m", "must be > 0");
  core::CheckOption(range_noise.b >= 0, "range_sigma_b", "must be >= 0");
  core::CheckOption(num_threads >= 1, "num_threads", "must be >= 1");
}

BundleAdjuster::BundleAdjuster(const Options& options) : options_(options) { options_.Check(); }

namespace {

struct PoseBlock {
  Eigen::Quaterniond q;
  Eigen::Vector3d t;
};

}  // namespace

BAResult BundleAdjuster::Solve(BAProblem* problem) const {
  HDPV_CHECK(problem != nullptr, "null problem");
  const auto start = std::chrono::steady_clock::now();
  BAResult result;
  const int num_obs = static_cast<int>(problem->observations.size());
  result.outliers.assign(num_obs, 0);
  result.range_outliers.assign(num_obs, 0);

  std::vector<PoseBlock> poses(problem->poses.size());
  for (size_t i = 0; i < poses.size(); ++i) {
    poses[i].q = problem->poses[i].cam_from_world.rotation.normalized();
    poses[i].t = problem->poses[i].cam_from_world.translation;
  }
  std::vector<Eigen::Vector3d> points(problem->points.size());
  for (size_t i = 0; i < points.size(); ++i) points[i] = problem->points[i].p_in_world;

  std::vector<std::unique_ptr<ceres::CostFunction>> bearing_costs(num_obs);
  std::vector<std::unique_ptr<ceres::CostFunction>> range_costs(num_obs);
  std::vector<char> active(num_obs, 0);
  for (int i = 0; i < num_obs; ++i) {
    const BAObservation& o = problem->observations[i];
    HDPV_CHECK(o.pose >= 0 && o.pose < static_cast<int>(poses.size()),
               "observation " << i << ": pose index " << o.pose);
    HDPV_CHECK(o.point >= 0 && o.point < static_cast<int>(points.size()),
               "observation " << i << ": point index " << o.point);
    // Nothing to estimate when both ends are fixed.
    if (problem->poses[o.pose].fixed && problem->points[o.point].fixed) continue;
    active[i] = 1;
    bearing_costs[i] = std::make_unique<BearingCostFunction>(o.bearing, o.sigma_rad);
    if (options_.use_range_priors && o.range_m > 0) {
      range_costs[i] =
          std::make_unique<RangeCostFunction>(o.range_m, options_.range_noise.Sigma(o.range_m));
    }
  }

  // Up priors of the free poses (a fixed pose has nothing to gain).
  std::vector<std::unique_ptr<ceres::CostFunction>> up_costs(poses.size());
  for (size_t i = 0; i < poses.size(); ++i) {
    const BAPose& bp = problem->poses[i];
    if (bp.fixed || !(bp.up_sigma_rad > 0)) continue;
    up_costs[i] = std::make_unique<ceres::AutoDiffCostFunction<UpPriorFunctor, 2, 4>>(
        new UpPriorFunctor(bp.up_in_cam, problem->up_in_world, bp.up_sigma_rad));
  }

  ceres::HuberLoss bearing_loss(std::sqrt(options_.chi2_threshold));
  ceres::HuberLoss range_loss(std::sqrt(options_.range_chi2_threshold));
  ceres::EigenQuaternionManifold quaternion_manifold;

  auto run_stage = [&](bool robust, int iterations, ceres::Solver::Summary* summary) {
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem p(po);
    auto* ordering = new ceres::ParameterBlockOrdering;
    std::vector<char> pose_added(poses.size(), 0), point_added(points.size(), 0);
    int residuals = 0;
    for (int i = 0; i < num_obs; ++i) {
      if (!active[i] || result.outliers[i]) continue;
      const BAObservation& o = problem->observations[i];
      PoseBlock& pb = poses[o.pose];
      if (!pose_added[o.pose]) {
        pose_added[o.pose] = 1;
        p.AddParameterBlock(pb.q.coeffs().data(), 4, &quaternion_manifold);
        p.AddParameterBlock(pb.t.data(), 3);
        if (problem->poses[o.pose].fixed) {
          p.SetParameterBlockConstant(pb.q.coeffs().data());
          p.SetParameterBlockConstant(pb.t.data());
        }
        ordering->AddElementToGroup(pb.q.coeffs().data(), 1);
        ordering->AddElementToGroup(pb.t.data(), 1);
      }
      double* x = points[o.point].data();
      if (!point_added[o.point]) {
        point_added[o.point] = 1;
        p.AddParameterBlock(x, 3);
        if (problem->points[o.point].fixed) p.SetParameterBlockConstant(x);
        ordering->AddElementToGroup(x, 0);  // eliminated first (Schur)
      }
      p.AddResidualBlock(bearing_costs[i].get(), robust ? &bearing_loss : nullptr,
                         pb.q.coeffs().data(), pb.t.data(), x);
      if (range_costs[i] && !result.range_outliers[i]) {
        p.AddResidualBlock(range_costs[i].get(), robust ? &range_loss : nullptr,
                           pb.q.coeffs().data(), pb.t.data(), x);
      }
      ++residuals;
    }
    if (residuals == 0) {
      delete ordering;
      return false;
    }
    for (size_t i = 0; i < poses.size(); ++i) {
      if (up_costs[i] && pose_added[i]) {
        p.AddResidualBlock(up_costs[i].get(), robust ? &bearing_loss : nullptr, poses[i].q.coeffs().data());
      }
    }
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::SPARSE_SCHUR;
    so.sparse_linear_algebra_library_type =
        options_.suitesparse ? ceres::SUITE_SPARSE : ceres::EIGEN_SPARSE;
    so.linear_solver_ordering.reset(ordering);
    so.max_num_iterations = iterations;
    if (options_.max_time_s > 0) so.max_solver_time_in_seconds = options_.max_time_s;
    so.num_threads = options_.num_threads;
    so.logging_type = ceres::SILENT;
    ceres::Solve(so, &p, summary);
    return summary->IsSolutionUsable();
  };

  auto classify = [&]() {
    result.num_outliers = 0;
    for (int i = 0; i < num_obs; ++i) {
      const BAObservation& o = problem->observations[i];
      const Eigen::Vector3d p_in_cam = poses[o.pose].q * points[o.point] + poses[o.pose].t;
      result.outliers[i] =
          BearingChi2(p_in_cam, o.bearing, o.sigma_rad) > options_.chi2_threshold;
      if (range_costs[i]) {
        const double e = (p_in_cam.norm() - o.range_m) / options_.range_noise.Sigma(o.range_m);
        result.range_outliers[i] = e * e > options_.range_chi2_threshold;
      }
      result.num_outliers += result.outliers[i];
    }
  };

  ceres::Solver::Summary s1;
  result.usable = run_stage(true, options_.max_iterations, &s1);
  result.initial_cost = s1.initial_cost;
  result.final_cost = s1.final_cost;
  result.iterations = static_cast<int>(s1.iterations.size());
  if (result.usable) {
    for (auto& pb : poses) pb.q.normalize();
    classify();
    if (options_.refine_iterations > 0) {
      ceres::Solver::Summary s2;
      if (run_stage(false, options_.refine_iterations, &s2)) {
        for (auto& pb : poses) pb.q.normalize();
        result.final_cost = s2.final_cost;
        result.iterations += static_cast<int>(s2.iterations.size());
        classify();
      }
    }
    for (size_t i = 0; i < poses.size(); ++i) {
      if (!problem->poses[i].fixed) {
        problem->poses[i].cam_from_world = geometry::Rigid3d(poses[i].q, poses[i].t);
      }
    }
    for (size_t i = 0; i < points.size(); ++i) {
      if (!problem->points[i].fixed) problem->points[i].p_in_world = points[i];
    }
  }
  result.solve_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace hdpv::optim
