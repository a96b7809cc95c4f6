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

// One problem's parameters and cost functions, built once and shared by the
// robust stage and the refinement (each stage is a fresh ceres::Problem that
// leaves out the observations classified as outliers so far).
class BAWork {
 public:
  BAWork(const BundleAdjuster::Options& options, const BAProblem& problem)
      : options_(options),
        problem_(problem),
        bearing_loss_(std::sqrt(options.chi2_threshold)),
        range_loss_(std::sqrt(options.range_chi2_threshold)) {
    poses_.resize(problem.poses.size());
    for (size_t i = 0; i < poses_.size(); ++i) {
      poses_[i].q = problem.poses[i].cam_from_world.rotation.normalized();
      poses_[i].t = problem.poses[i].cam_from_world.translation;
    }
    points_.resize(problem.points.size());
    for (size_t i = 0; i < points_.size(); ++i) points_[i] = problem.points[i].p_in_world;
    BuildObservationCosts();
    BuildUpCosts();
  }

  int num_obs() const { return static_cast<int>(problem_.observations.size()); }

  // One Ceres solve over the active observations not in `outliers` (range
  // terms also not in `range_outliers`); false when nothing is left to solve
  // or the solution is not usable.
  bool RunStage(bool robust, int iterations, const std::vector<char>& outliers,
                const std::vector<char>& range_outliers, ceres::Solver::Summary* summary);

  // Chi-square tests of every observation at the current estimate.
  void Classify(BAResult* result) const;

  void NormalizeRotations() {
    for (auto& pb : poses_) pb.q.normalize();
  }

  // The free poses and points back into the problem.
  void WriteBack(BAProblem* problem) const {
    for (size_t i = 0; i < poses_.size(); ++i) {
      if (!problem->poses[i].fixed)
        problem->poses[i].cam_from_world = geometry::Rigid3d(poses_[i].q, poses_[i].t);
    }
    for (size_t i = 0; i < points_.size(); ++i) {
      if (!problem->points[i].fixed) problem->points[i].p_in_world = points_[i];
    }
  }

 private:
  void BuildObservationCosts() {
    const int n = num_obs();
    bearing_costs_.resize(n);
    range_costs_.resize(n);
    active_.assign(n, 0);
    for (int i = 0; i < n; ++i) {
      const BAObservation& o = problem_.observations[i];
      HDPV_CHECK(o.pose >= 0 && o.pose < static_cast<int>(poses_.size()),
                 "observation " << i << ": pose index " << o.pose);
      HDPV_CHECK(o.point >= 0 && o.point < static_cast<int>(points_.size()),
                 "observation " << i << ": point index " << o.point);
      // Nothing to estimate when both ends are fixed.
      if (problem_.poses[o.pose].fixed && problem_.points[o.point].fixed) continue;
      active_[i] = 1;
      bearing_costs_[i] = std::make_unique<BearingCostFunction>(o.bearing, o.sigma_rad);
      if (options_.use_range_priors && o.range_m > 0) {
        range_costs_[i] =
            std::make_unique<RangeCostFunction>(o.range_m, options_.range_noise.Sigma(o.range_m));
      }
    }
  }

  // Up priors of the free poses (a fixed pose has nothing to gain).
  void BuildUpCosts() {
    up_costs_.resize(poses_.size());
    for (size_t i = 0; i < poses_.size(); ++i) {
      const BAPose& bp = problem_.poses[i];
      if (bp.fixed || !(bp.up_sigma_rad > 0)) continue;
      up_costs_[i] = std::make_unique<ceres::AutoDiffCostFunction<UpPriorFunctor, 2, 4>>(
          new UpPriorFunctor(bp.up_in_cam, problem_.up_in_world, bp.up_sigma_rad));
    }
  }

  const BundleAdjuster::Options& options_;
  const BAProblem& problem_;
  std::vector<PoseBlock> poses_;
  std::vector<Eigen::Vector3d> points_;
  std::vector<std::unique_ptr<ceres::CostFunction>> bearing_costs_, range_costs_, up_costs_;
  std::vector<char> active_;  // observations with something free to estimate
  ceres::HuberLoss bearing_loss_, range_loss_;
  ceres::EigenQuaternionManifold quaternion_manifold_;
};

bool BAWork::RunStage(bool robust, int iterations, const std::vector<char>& outliers,
                      const std::vector<char>& range_outliers, ceres::Solver::Summary* summary) {
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem p(po);
  auto ordering = std::make_unique<ceres::ParameterBlockOrdering>();
  std::vector<char> pose_added(poses_.size(), 0), point_added(points_.size(), 0);
  int residuals = 0;
  for (int i = 0; i < num_obs(); ++i) {
    if (!active_[i] || outliers[i]) continue;
    const BAObservation& o = problem_.observations[i];
    PoseBlock& pb = poses_[o.pose];
    if (!pose_added[o.pose]) {
      pose_added[o.pose] = 1;
      p.AddParameterBlock(pb.q.coeffs().data(), 4, &quaternion_manifold_);
      p.AddParameterBlock(pb.t.data(), 3);
      if (problem_.poses[o.pose].fixed) {
        p.SetParameterBlockConstant(pb.q.coeffs().data());
        p.SetParameterBlockConstant(pb.t.data());
      }
      ordering->AddElementToGroup(pb.q.coeffs().data(), 1);
      ordering->AddElementToGroup(pb.t.data(), 1);
    }
    double* x = points_[o.point].data();
    if (!point_added[o.point]) {
      point_added[o.point] = 1;
      p.AddParameterBlock(x, 3);
      if (problem_.points[o.point].fixed) p.SetParameterBlockConstant(x);
      ordering->AddElementToGroup(x, 0);  // eliminated first (Schur)
    }
    p.AddResidualBlock(bearing_costs_[i].get(), robust ? &bearing_loss_ : nullptr, pb.q.coeffs().data(),
                       pb.t.data(), x);
    if (range_costs_[i] && !range_outliers[i]) {
      p.AddResidualBlock(range_costs_[i].get(), robust ? &range_loss_ : nullptr, pb.q.coeffs().data(),
                         pb.t.data(), x);
    }
    ++residuals;
  }
  if (residuals == 0) return false;
  for (size_t i = 0; i < poses_.size(); ++i) {
    if (up_costs_[i] && pose_added[i]) {
      p.AddResidualBlock(up_costs_[i].get(), robust ? &bearing_loss_ : nullptr, poses_[i].q.coeffs().data());
    }
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::SPARSE_SCHUR;
  so.sparse_linear_algebra_library_type = options_.suitesparse ? ceres::SUITE_SPARSE : ceres::EIGEN_SPARSE;
  so.linear_solver_ordering.reset(ordering.release());
  so.max_num_iterations = iterations;
  if (options_.max_time_s > 0) so.max_solver_time_in_seconds = options_.max_time_s;
  so.num_threads = options_.num_threads;
  so.logging_type = ceres::SILENT;
  ceres::Solve(so, &p, summary);
  return summary->IsSolutionUsable();
}

void BAWork::Classify(BAResult* result) const {
  result->num_outliers = 0;
  for (int i = 0; i < num_obs(); ++i) {
    const BAObservation& o = problem_.observations[i];
    const Eigen::Vector3d p_in_cam = poses_[o.pose].q * points_[o.point] + poses_[o.pose].t;
    result->outliers[i] = BearingChi2(p_in_cam, o.bearing, o.sigma_rad) > options_.chi2_threshold;
    if (range_costs_[i]) {
      const double e = (p_in_cam.norm() - o.range_m) / options_.range_noise.Sigma(o.range_m);
      result->range_outliers[i] = e * e > options_.range_chi2_threshold;
    }
    result->num_outliers += result->outliers[i];
  }
}

}  // namespace

BAResult BundleAdjuster::Solve(BAProblem* problem) const {
  HDPV_CHECK(problem != nullptr, "null problem");
  const auto start = std::chrono::steady_clock::now();
  BAResult result;
  BAWork work(options_, *problem);
  result.outliers.assign(work.num_obs(), 0);
  result.range_outliers.assign(work.num_obs(), 0);

  ceres::Solver::Summary s1;
  result.usable = work.RunStage(true, options_.max_iterations, result.outliers, result.range_outliers, &s1);
  result.initial_cost = s1.initial_cost;
  result.final_cost = s1.final_cost;
  result.iterations = static_cast<int>(s1.iterations.size());
  if (result.usable) {
    work.NormalizeRotations();
    work.Classify(&result);
    if (options_.refine_iterations > 0) {
      ceres::Solver::Summary s2;
      if (work.RunStage(false, options_.refine_iterations, result.outliers, result.range_outliers, &s2)) {
        work.NormalizeRotations();
        result.final_cost = s2.final_cost;
        result.iterations += static_cast<int>(s2.iterations.size());
        work.Classify(&result);
      }
    }
    work.WriteBack(problem);
  }
  result.solve_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace hdpv::optim
