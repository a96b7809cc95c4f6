#include "hdpv/tracking/two_view.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "hdpv/core/error.h"
#include "hdpv/tracking/relocaliser.h"
#include "tracking_test_util.h"

namespace hdpv::tracking {
namespace {

// Points all around the first camera (5..30 m), both views' bearings, and
// the pose between them: a short forward drive with a small turn.
struct TwoViews {
  std::vector<Eigen::Vector3d> b1, b2, p_in_cam1;
  geometry::Rigid3d cam2_from_cam1;
};

TwoViews MakeTwoViews(std::mt19937& rng, int n, double noise_rad) {
  TwoViews v;
  v.cam2_from_cam1 = geometry::Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.08, Eigen::Vector3d::UnitZ()) *
                                                          Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitX())),
                                       Eigen::Vector3d(-0.8, 0.05, 0.02));
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> n01(0, 1);
  auto noisy = [&](const Eigen::Vector3d& d) {
    if (noise_rad <= 0) return d.normalized();
    return (d.normalized() + noise_rad * Eigen::Vector3d(n01(rng), n01(rng), n01(rng))).normalized();
  };
  while (static_cast<int>(v.b1.size()) < n) {
    const double az = M_PI * u(rng), el = 0.6 * u(rng), r = 17.5 + 12.5 * u(rng);
    const Eigen::Vector3d p(r * std::cos(el) * std::cos(az), r * std::cos(el) * std::sin(az), r * std::sin(el));
    v.p_in_cam1.push_back(p);
    v.b1.push_back(noisy(p));
    v.b2.push_back(noisy(v.cam2_from_cam1 * p));
  }
  return v;
}

double DirectionErrorDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / M_PI;
}

TEST(EssentialFromBearings, NoiseFreePairsAreOnTheirEpipolarPlanes) {
  std::mt19937 rng(1);
  const TwoViews v = MakeTwoViews(rng, 8, 0.0);
  const Eigen::Matrix3d e = EssentialFromBearings(v.b1, v.b2, {0, 1, 2, 3, 4, 5, 6, 7});
  ASSERT_FALSE(e.isZero());
  for (int i = 0; i < 8; ++i) EXPECT_NEAR(v.b2[i].dot(e * v.b1[i]), 0.0, 1e-10);
  // E is [t]x R up to scale and sign.
  const Eigen::Vector3d t = v.cam2_from_cam1.translation.normalized();
  Eigen::Matrix3d tx;
  tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  const Eigen::Matrix3d truth = tx * v.cam2_from_cam1.rotation.toRotationMatrix();
  const double s = truth.norm() / e.norm();
  EXPECT_LT(std::min((e * s - truth).norm(), (e * s + truth).norm()), 1e-8);
  EXPECT_TRUE(EssentialFromBearings(v.b1, v.b2, {0, 1, 2}).isZero());
}

TEST(TriangulateRange, ExactOnNoiseFreeRays) {
  std::mt19937 rng(2);
  const TwoViews v = MakeTwoViews(rng, 20, 0.0);
  for (size_t i = 0; i < v.b1.size(); ++i) {
    double r2 = 0, parallax = 0;
    const double r1 = TriangulateRange(v.cam2_from_cam1, v.b1[i], v.b2[i], &r2, &parallax);
    EXPECT_NEAR(r1, v.p_in_cam1[i].norm(), 1e-6);
    EXPECT_NEAR(r2, (v.cam2_from_cam1 * v.p_in_cam1[i]).norm(), 1e-6);
    EXPECT_GT(parallax, 0.0);
  }
}

TEST(RelativePoseRansac, ExactOnNoiseFreePairs) {
  std::mt19937 rng(5);
  const TwoViews v = MakeTwoViews(rng, 100, 0.0);
  const RelativePoseResult r = EstimateRelativePoseRansac(v.b1, v.b2, 3 * 2 * M_PI / 1024, 1000, 50, 7);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.num_inliers, 100);
  EXPECT_LT(geometry::RotationDistanceDeg(r.cam2_from_cam1, v.cam2_from_cam1), 1e-6);
  EXPECT_LT(DirectionErrorDeg(r.cam2_from_cam1.translation, v.cam2_from_cam1.translation), 1e-6);
}

// A third of the pairs are wrong matches; the rest are found. A few wrong
// ones fall inside the 3 px band by chance and pull the linear estimate a
// little (local BA refines a bootstrapped keyframe with its points).
TEST(RelativePoseRansac, PoseFromPairsWithAThirdOutliers) {
  for (const double noise_px : {0.0, 0.7}) {
    std::mt19937 rng(3);
    const double rad_per_px = 2 * M_PI / 1024;
    TwoViews v = MakeTwoViews(rng, 300, noise_px * rad_per_px);
    std::uniform_real_distribution<double> u(-1, 1);
    std::vector<char> wrong(v.b1.size(), 0);
    for (size_t i = 0; i < v.b1.size(); i += 3) {
      v.b2[i] = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
      wrong[i] = 1;
    }
    const RelativePoseResult r = EstimateRelativePoseRansac(v.b1, v.b2, 3 * rad_per_px, 1000, 100, 7);
    ASSERT_TRUE(r.ok) << noise_px;
    const double rot_tol = noise_px == 0 ? 0.02 : 0.3, dir_tol = noise_px == 0 ? 0.5 : 3.0;
    EXPECT_LT(geometry::RotationDistanceDeg(r.cam2_from_cam1, v.cam2_from_cam1), rot_tol) << noise_px;
    EXPECT_LT(DirectionErrorDeg(r.cam2_from_cam1.translation, v.cam2_from_cam1.translation), dir_tol) << noise_px;
    EXPECT_NEAR(r.cam2_from_cam1.translation.norm(), 1.0, 1e-9);
    int right_in = 0, wrong_in = 0;
    for (size_t i = 0; i < v.b1.size(); ++i) (wrong[i] ? wrong_in : right_in) += r.inliers[i];
    EXPECT_GE(right_in, noise_px == 0 ? 200 : 190) << noise_px;
    EXPECT_LE(wrong_in, 3) << noise_px;  // a random direction can lie on its epipolar plane
    EXPECT_EQ(r.num_inliers, right_in + wrong_in);

    const RelativePoseResult again = EstimateRelativePoseRansac(v.b1, v.b2, 3 * rad_per_px, 1000, 100, 7);
    EXPECT_EQ(again.inliers, r.inliers);
    EXPECT_EQ(again.cam2_from_cam1.translation, r.cam2_from_cam1.translation);
  }
}

TEST(RelativePoseRansac, UnrelatedDirectionsAreRefused) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Eigen::Vector3d> b1, b2;
  for (int i = 0; i < 200; ++i) {
    b1.push_back(Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized());
    b2.push_back(Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized());
  }
  EXPECT_FALSE(EstimateRelativePoseRansac(b1, b2, 3 * 2 * M_PI / 1024, 1000, 100, 7).ok);
  EXPECT_FALSE(EstimateRelativePoseRansac({b1.begin(), b1.begin() + 5}, {b2.begin(), b2.begin() + 5}, 0.01, 100,
                                          5, 7)
                   .ok);
  EXPECT_THROW(EstimateRelativePoseRansac(b1, {b2.begin(), b2.begin() + 5}, 0.01, 100, 5, 7), ContractError);
}

// The segment's only keyframe holds 10 landmarks (P3P's bootstrap needs 12)
// and 30 features with depth; the frame 0.8 m on matches all 400 features.
// The pose comes out exact, its scale from the 30 ranges, the 10 landmarks
// are linked and a keyframe is asked for. Without ranges it is refused.
TEST(TwoViewBootstrap, FewLandmarksAndFewRangesArePosedFromAllMatches) {
  std::mt19937 rng(33);
  const geometry::EquirectCamera cam(1024, 512);
  Scene s = MakeScene(rng, cam);
  mapping::Keyframe& kf = s.map.MutableKeyframe(s.reference);
  for (size_t i = 0; i < kf.ranges.size(); ++i) {
    if (i >= 30) kf.ranges[i] = 0.f;
    if (i >= 10) kf.landmarks[i] = LandmarkId();
  }
  const geometry::Rigid3d truth(Eigen::Quaterniond(Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitZ())),
                                Eigen::Vector3d(0.8, 0.0, 0.0));
  mapping::Keyframe frame = MakeFrame(s, cam, truth, 0.0, rng);
  ASSERT_EQ(frame.NumFeatures(), 400);
  frame.cam_from_world = geometry::Rigid3d();
  mapping::Keyframe p3p = frame;
  EXPECT_FALSE(Bootstrap(s.map, s.reference, RelocalisationOptions{}, 9, &p3p).ok);

  mapping::Keyframe posed = frame;
  const TrackResult r = TwoViewBootstrap(s.map, s.reference, RelocalisationOptions{}, 9, &posed);
  ASSERT_TRUE(r.ok);
  EXPECT_TRUE(r.need_keyframe);
  EXPECT_EQ(r.matches, 400);
  EXPECT_EQ(r.inliers, 400);
  EXPECT_LT(geometry::TranslationDistance(posed.cam_from_world, truth), 1e-6);
  EXPECT_LT(geometry::RotationDistanceDeg(posed.cam_from_world, truth), 1e-6);
  for (size_t i = 0; i < 400; ++i) EXPECT_EQ(posed.landmarks[i], i < 10 ? s.ids[i] : LandmarkId()) << i;

  RelocalisationOptions off;
  off.two_view_min_inliers = 0;
  mapping::Keyframe untouched = frame;
  EXPECT_FALSE(TwoViewBootstrap(s.map, s.reference, off, 9, &untouched).ok);
  for (size_t i = 0; i < kf.ranges.size(); ++i) kf.ranges[i] = i < 5 ? kf.ranges[i] : 0.f;
  const TrackResult few = TwoViewBootstrap(s.map, s.reference, RelocalisationOptions{}, 9, &untouched);
  EXPECT_FALSE(few.ok);
  EXPECT_EQ(few.inliers, 400);
  EXPECT_EQ(untouched.cam_from_world.translation, frame.cam_from_world.translation);
  for (const LandmarkId id : untouched.landmarks) EXPECT_FALSE(id.Valid());
}

// Ranges that disagree about the baseline (each off by up to +-40 %) are
// refused rather than averaged.
TEST(TwoViewBootstrap, DisagreeingRangesAreRefused) {
  std::mt19937 rng(34);
  const geometry::EquirectCamera cam(1024, 512);
  Scene s = MakeScene(rng, cam);
  mapping::Keyframe& kf = s.map.MutableKeyframe(s.reference);
  std::uniform_real_distribution<float> off(0.6f, 1.4f);
  for (size_t i = 0; i < kf.ranges.size(); ++i) kf.ranges[i] = i < 40 ? kf.ranges[i] * off(rng) : 0.f;
  const geometry::Rigid3d truth(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.8, 0.0, 0.0));
  mapping::Keyframe frame = MakeFrame(s, cam, truth, 0.0, rng);
  EXPECT_FALSE(TwoViewBootstrap(s.map, s.reference, RelocalisationOptions{}, 9, &frame).ok);
  RelocalisationOptions loose;
  loose.two_view_max_scale_spread = 0.6;
  EXPECT_TRUE(TwoViewBootstrap(s.map, s.reference, loose, 9, &frame).ok);
}

TEST(RelocalisationOptions, TwoViewBadValuesNameTheKey) {
  RelocalisationOptions o;
  o.two_view_min_inliers = 5;
  try {
    o.Check();
    FAIL() << "no error";
  } catch (const core::OptionError& e) {
    EXPECT_NE(std::string(e.what()).find("two_view_min_inliers"), std::string::npos);
  }
  RelocalisationOptions p;
  p.two_view_max_scale_spread = 0;
  EXPECT_THROW(p.Check(), core::OptionError);
}

}  // namespace
}  // namespace hdpv::tracking
