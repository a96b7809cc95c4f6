#include "hdpv/eval/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "hdpv/core/error.h"
#include "hdpv/eval/evaluate.h"
#include "hdpv/geometry/so3.h"

namespace hdpv::eval {
namespace {

using geometry::Rigid3d;

// A wiggly 3D path, 1 frame per ~0.5 m, with varying orientation.
std::vector<Rigid3d> WigglyPath(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Rigid3d> out;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int i = 0; i < n; ++i) {
    const double a = 0.05 * i;
    p += Eigen::Vector3d(0.5 * std::cos(a), 0.5 * std::sin(a), 0.05 * g(rng));
    out.emplace_back(geometry::SO3Exp(Eigen::Vector3d(0.1 * g(rng), 0.1 * g(rng), a)), p);
  }
  return out;
}

std::vector<Eigen::Vector3d> Positions(const std::vector<Rigid3d>& poses) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : poses) out.push_back(p.translation);
  return out;
}

TEST(Ate, GroundTruthUnderKnownSim3IsZeroWithSim3AndNotWithSe3) {
  const std::vector<Eigen::Vector3d> gt = Positions(WigglyPath(200, 1));
  const geometry::Sim3d est_from_gt(0.37, geometry::SO3Exp(Eigen::Vector3d(0.3, -1.2, 2.0)),
                                    Eigen::Vector3d(10, -4, 2));
  std::vector<Eigen::Vector3d> est;
  for (const auto& p : gt) est.push_back(est_from_gt * p);

  const AteResult sim3 = ComputeAte(gt, est, Alignment::kSim3);
  EXPECT_LT(sim3.stats.rmse, 1e-9);
  EXPECT_NEAR(sim3.gt_from_est.scale, 1.0 / 0.37, 1e-9);
  const geometry::Sim3d id = sim3.gt_from_est * est_from_gt;
  EXPECT_NEAR(id.scale, 1.0, 1e-9);
  EXPECT_LT(geometry::RotationAngle(id.rotation), 1e-9);
  EXPECT_LT(id.translation.norm(), 1e-8);

  const AteResult se3 = ComputeAte(gt, est, Alignment::kSE3);
  EXPECT_GT(se3.stats.rmse, 1.0);  // a 0.37 scale on a ~100 m path cannot be absorbed rigidly
  EXPECT_DOUBLE_EQ(se3.gt_from_est.scale, 1.0);
}

TEST(Ate, RigidMotionIsZeroWithSe3) {
  const std::vector<Eigen::Vector3d> gt = Positions(WigglyPath(100, 2));
  const Rigid3d est_from_gt(geometry::SO3Exp(Eigen::Vector3d(-0.4, 0.2, 1.0)), Eigen::Vector3d(3, 2, 1));
  std::vector<Eigen::Vector3d> est;
  for (const auto& p : gt) est.push_back(est_from_gt * p);
  EXPECT_LT(ComputeAte(gt, est, Alignment::kSE3).stats.rmse, 1e-9);
  EXPECT_GT(ComputeAte(gt, est, Alignment::kNone).stats.rmse, 1.0);
}

TEST(Ate, ConstantOffsetWithoutAlignmentGivesItsNorm) {
  const std::vector<Eigen::Vector3d> gt = Positions(WigglyPath(50, 3));
  const Eigen::Vector3d d(0.3, -0.4, 1.2);  // |d| = 1.3
  std::vector<Eigen::Vector3d> est;
  for (const auto& p : gt) est.push_back(p + d);
  const AteResult r = ComputeAte(gt, est, Alignment::kNone);
  EXPECT_NEAR(r.stats.rmse, 1.3, 1e-12);
  EXPECT_NEAR(r.stats.mean, 1.3, 1e-12);
  EXPECT_NEAR(r.stats.median, 1.3, 1e-12);
  EXPECT_NEAR(r.stats.max, 1.3, 1e-12);
  // se3 removes a pure offset completely.
  EXPECT_LT(ComputeAte(gt, est, Alignment::kSE3).stats.rmse, 1e-9);
}

TEST(Ate, KnownNoisyErrorIsRecovered) {
  // Isotropic noise of sigma per axis: RMSE of the 3D error -> sigma * sqrt(3).
  const std::vector<Eigen::Vector3d> gt = Positions(WigglyPath(20000, 4));
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0.0, 0.02);
  std::vector<Eigen::Vector3d> est;
  for (const auto& p : gt) est.push_back(p + Eigen::Vector3d(g(rng), g(rng), g(rng)));
  EXPECT_NEAR(ComputeAte(gt, est, Alignment::kSE3).stats.rmse, 0.02 * std::sqrt(3.0), 0.0005);
}

TEST(Stats, MedianOddEvenAndExtremes) {
  const Stats a = ComputeStats({3, 1, 2});
  EXPECT_DOUBLE_EQ(a.median, 2);
  EXPECT_DOUBLE_EQ(a.mean, 2);
  EXPECT_DOUBLE_EQ(a.rmse, std::sqrt(14.0 / 3));
  const Stats b = ComputeStats({4, 1, 3, 2});
  EXPECT_DOUBLE_EQ(b.median, 2.5);
  EXPECT_DOUBLE_EQ(b.min, 1);
  EXPECT_DOUBLE_EQ(b.max, 4);
  EXPECT_EQ(ComputeStats({}).n, 0u);
}

TEST(Alignment, ParseAndErrors) {
  EXPECT_EQ(ParseAlignment("sim3"), Alignment::kSim3);
  EXPECT_EQ(ToString(ParseAlignment("se3")), "se3");
  EXPECT_THROW(ParseAlignment("SE3x"), InputError);
  EvalOptions o;
  o.align = "affine";
  EXPECT_THROW(o.Check(), core::OptionError);
  KittiOptions k;
  k.lengths = {10, -1};
  EXPECT_THROW(k.Check(), core::OptionError);
  k.lengths.clear();
  EXPECT_THROW(k.Check(), core::OptionError);
}

// Straight line along x, one frame every `step` metres, identity rotations.
std::vector<Rigid3d> Line(int n, double step) {
  std::vector<Rigid3d> out;
  for (int i = 0; i < n; ++i) out.emplace_back(Eigen::Quaterniond::Identity(), Eigen::Vector3d(step * i, 0, 0));
  return out;
}

// Segment from `first` with length L on Line(.., step): the end is the first
// frame with distance > first*step + L, i.e. floor(L/step)+1 frames later.
double SegmentDistance(double len, double step) { return (std::floor(len / step + 1e-9) + 1) * step; }

TEST(Kitti, ConstantScaleDriftGivesKnownRte) {
  const double step = 0.7, k = 0.015;  // estimate 1.5 % too long
  const std::vector<Rigid3d> gt = Line(400, step);
  std::vector<Rigid3d> est = gt;
  for (auto& p : est) p.translation *= 1.0 + k;
  KittiOptions o;
  o.lengths = {10, 20, 40, 80};
  o.step_frames = 10;
  const KittiResult r = ComputeKittiErrors(gt, est, o);

  double expected = 0;
  std::size_t n = 0;
  const double total = step * 399;
  for (int first = 0; first < 400; first += 10) {
    for (double len : o.lengths) {
      if (first * step + SegmentDistance(len, step) > total + 1e-9) continue;
      expected += k * SegmentDistance(len, step) / len;
      ++n;
    }
  }
  ASSERT_EQ(r.n_pairs, n);
  EXPECT_NEAR(r.rte_percent, 100.0 * expected / n, 1e-9);
  EXPECT_NEAR(r.rre_deg_per_m, 0.0, 1e-9);
  ASSERT_EQ(r.per_length.size(), 4u);
  EXPECT_NEAR(r.per_length[0].rte_percent, 100 * k * SegmentDistance(10, step) / 10, 1e-9);
  EXPECT_EQ(r.lengths, o.lengths);
}

TEST(Kitti, ConstantHeadingDriftGivesKnownRre) {
  // The estimate's heading drifts by c rad per metre of path (positions exact):
  // the relative rotation error of a segment is c times its distance.
  const double step = 0.5, c = 0.002;
  const std::vector<Rigid3d> gt = Line(600, step);
  std::vector<Rigid3d> est = gt;
  for (std::size_t i = 0; i < est.size(); ++i) {
    est[i].rotation = geometry::SO3Exp(Eigen::Vector3d(0, 0, c * step * i));
  }
  KittiOptions o;
  o.lengths = {25, 50, 100};
  const KittiResult r = ComputeKittiErrors(gt, est, o);
  ASSERT_GT(r.n_pairs, 0u);
  double expected = 0;
  for (const KittiSegment& s : r.segments) {
    EXPECT_EQ(s.last - s.first, static_cast<std::size_t>(std::floor(s.length / step + 1e-9) + 1));
    expected += c * SegmentDistance(s.length, step) / s.length;
  }
  EXPECT_NEAR(r.rre_deg_per_m, expected / r.n_pairs * 180.0 / M_PI, 1e-9);
}

TEST(Kitti, IdenticalTrajectoriesGiveZeroNotNanAndTooShortGivesNoPair) {
  const std::vector<Rigid3d> gt = WigglyPath(300, 7);
  KittiOptions o;
  o.lengths = {10, 50};
  const KittiResult same = ComputeKittiErrors(gt, gt, o);
  ASSERT_GT(same.n_pairs, 0u);
  EXPECT_EQ(same.rte_percent, 0.0);
  EXPECT_FALSE(std::isnan(same.rre_deg_per_m));
  EXPECT_LT(same.rre_deg_per_m, 1e-5);
  o.lengths = {1e6};
  const KittiResult none = ComputeKittiErrors(gt, gt, o);
  EXPECT_EQ(none.n_pairs, 0u);
  EXPECT_TRUE(std::isnan(none.rte_percent));
}

TEST(Kitti, RigidlyMovedEstimateHasNoRelativeError) {
  // RTE/RRE compare relative motions: a global rigid change of the estimate's
  // world frame does not change them, but a per-frame change does.
  const std::vector<Rigid3d> gt = WigglyPath(400, 8);
  const Rigid3d w(geometry::SO3Exp(Eigen::Vector3d(1, 2, 3)), Eigen::Vector3d(5, 6, 7));
  std::vector<Rigid3d> est;
  for (const auto& p : gt) est.push_back(w * p);
  KittiOptions o;
  o.lengths = {20, 40};
  const KittiResult r = ComputeKittiErrors(gt, est, o);
  EXPECT_LT(r.rte_percent, 1e-9);
  EXPECT_LT(r.rre_deg_per_m, 1e-5);
}

TEST(Evaluate, ByIndexNeedsEqualSizesAndByTimeNeedsOverlap) {
  io::Trajectory gt, est;
  for (int i = 0; i < 20; ++i) gt.push_back({0.1 * i, Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(i, 0, 0))});
  est = gt;
  est.pop_back();
  EvalOptions o;
  o.kitti.lengths = {5};
  EXPECT_THROW(Evaluate(gt, est, Pairing::kByIndex, o), InputError);
  const EvalResult r = Evaluate(gt, est, Pairing::kByTime, o);
  EXPECT_EQ(r.n_poses, 19u);
  EXPECT_LT(r.ate.stats.rmse, 1e-9);
  ASSERT_EQ(r.path_distance_m.size(), 19u);
  EXPECT_NEAR(r.path_distance_m.back(), 18.0, 1e-12);
  for (auto& p : est) p.t += 100;
  EXPECT_THROW(Evaluate(gt, est, Pairing::kByTime, o), InputError);
}

TEST(Evaluate, JsonHasTheRequiredKeys) {
  io::Trajectory gt;
  for (int i = 0; i < 50; ++i) gt.push_back({1.0 * i, Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(i, 0, 0))});
  EvalOptions o;
  o.kitti.lengths = {10, 20};
  const std::string j = ToJson(Evaluate(gt, gt, Pairing::kByIndex, o));
  for (const char* key : {"\"ate_rmse_m\": 0", "\"rte_percent\": 0", "\"rre_deg_per_m\": ", "\"n_poses\": 50",
                          "\"n_pairs\": ", "\"align\": \"se3\"", "\"lengths_m\": [10, 20]",
                          "\"translation_error_m\": [", "\"path_distance_m\": ["}) {
    EXPECT_NE(j.find(key), std::string::npos) << key << "\n" << j.substr(0, 400);
  }
  o.kitti.lengths = {1000};
  EXPECT_NE(ToJson(Evaluate(gt, gt, Pairing::kByIndex, o)).find("\"rte_percent\": null"), std::string::npos);
}

}  // namespace
}  // namespace hdpv::eval

namespace hdpv::eval {
namespace {

TEST(ScaleError, ExactForAScaledAndMovedCopyOfTheTruth) {
  std::vector<geometry::Rigid3d> gt, est;
  const geometry::Rigid3d moved(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 0.3, 1).normalized())),
                                Eigen::Vector3d(5, -2, 1));
  for (int i = 0; i < 400; ++i) {
    // A gentle curve driven at 0.8 m per frame.
    const double s = 0.8 * i, a = s / 120.0;
    const geometry::Rigid3d p(Eigen::Quaterniond::Identity(),
                              Eigen::Vector3d(120 * std::sin(a), 120 * (1 - std::cos(a)), 0));
    gt.push_back(p);
    geometry::Rigid3d e = p;
    e.translation *= 1.01;
    est.push_back(moved * e);
  }
  const ScaleError r = ComputeScaleError(gt, est);
  EXPECT_NEAR(r.median, 0.01, 1e-12);
  EXPECT_GT(r.count, 300u);
  EXPECT_NEAR(ComputeScaleError(gt, gt).median, 0.0, 1e-12);
  // Shorter than the window: NaN, no windows.
  const std::vector<geometry::Rigid3d> shortg(gt.begin(), gt.begin() + 20), shorte(est.begin(), est.begin() + 20);
  EXPECT_TRUE(std::isnan(ComputeScaleError(shortg, shorte).median));
  EXPECT_EQ(ComputeScaleError(shortg, shorte).count, 0u);
}

}  // namespace
}  // namespace hdpv::eval
