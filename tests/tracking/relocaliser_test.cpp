// Relocalisation: P3P RANSAC over bearing vectors on exact and noisy
// synthetic correspondences with outliers, and a frame whose guess is far
// off (kidnapped) relocalised in the synthetic tracking scene.
#include "hdpv/tracking/relocaliser.h"

#include <gtest/gtest.h>

#include <random>

#include "tracking_test_util.h"

namespace hdpv::tracking {
namespace {

struct Correspondences {
  std::vector<Eigen::Vector3d> bearings, points;
  std::vector<char> is_inlier;
};

// Points all around the camera (in front, behind, above and below), a share
// of them paired with a wrong bearing.
Correspondences MakeCorrespondences(const geometry::Rigid3d& cam_from_world, int n, double outlier_share,
                                    double noise_rad, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> n01(0, 1);
  Correspondences c;
  for (int i = 0; i < n; ++i) {
    const double az = M_PI * u(rng), el = 1.2 * u(rng), r = 15 + 12 * u(rng);
    const Eigen::Vector3d p_in_cam(r * std::cos(el) * std::cos(az), r * std::cos(el) * std::sin(az),
                                   r * std::sin(el));
    c.points.push_back(cam_from_world.Inverse() * p_in_cam);
    const bool outlier = (u(rng) + 1) / 2 < outlier_share;
    Eigen::Vector3d b = outlier ? Eigen::Vector3d(u(rng), u(rng), u(rng)) : p_in_cam;
    b.normalize();
    if (!outlier && noise_rad > 0) {
      // A random tangent offset of the given sigma per axis.
      Eigen::Vector3d t = b.unitOrthogonal(), s = b.cross(t);
      b = (b + noise_rad * (n01(rng) * t + n01(rng) * s)).normalized();
    }
    c.bearings.push_back(b);
    c.is_inlier.push_back(!outlier);
  }
  return c;
}

const geometry::Rigid3d kTruth(Eigen::Quaterniond(Eigen::AngleAxisd(2.1, Eigen::Vector3d(0.1, -0.2, 1).normalized())),
                               Eigen::Vector3d(12.0, -4.0, 0.7));

TEST(AbsolutePoseRansac, ExactCorrespondencesWithHalfOutliersGiveTheExactPose) {
  std::mt19937 rng(1);
  const Correspondences c = MakeCorrespondences(kTruth, 200, 0.5, 0.0, rng);
  const AbsolutePoseResult r = EstimateAbsolutePoseRansac(c.bearings, c.points, 1e-3, 1000, 15, 7);
  ASSERT_TRUE(r.ok);
  EXPECT_LT(geometry::TranslationDistance(r.cam_from_world, kTruth), 1e-6);
  EXPECT_LT(geometry::RotationDistanceDeg(r.cam_from_world, kTruth), 1e-6);
  int wrong = 0;
  for (size_t i = 0; i < c.is_inlier.size(); ++i) wrong += r.inliers[i] != c.is_inlier[i];
  EXPECT_EQ(wrong, 0);
  // Early termination: far fewer samples than the bound once half are inliers.
  EXPECT_LT(r.iterations, 200);
}

TEST(AbsolutePoseRansac, NoisyBearingsGiveAnAccuratePose) {
  std::mt19937 rng(2);
  const double px = 2 * M_PI / 1024;  // one pixel's angle at 1024 px width
  const Correspondences c = MakeCorrespondences(kTruth, 300, 0.6, 0.7 * px, rng);
  const AbsolutePoseResult r = EstimateAbsolutePoseRansac(c.bearings, c.points, 3 * px, 500, 15, 8);
  ASSERT_TRUE(r.ok);
  // Refined over ~120 inliers at 0.7 px: centimetres at 15 m.
  EXPECT_LT(geometry::TranslationDistance(r.cam_from_world, kTruth), 0.05);
  EXPECT_LT(geometry::RotationDistanceDeg(r.cam_from_world, kTruth), 0.05);
  EXPECT_GT(r.num_inliers, 80);
}

TEST(AbsolutePoseRansac, SameSeedSameResultAndNoPoseFromOutliersAlone) {
  std::mt19937 rng(3);
  const Correspondences c = MakeCorrespondences(kTruth, 120, 0.4, 0.0, rng);
  const AbsolutePoseResult a = EstimateAbsolutePoseRansac(c.bearings, c.points, 1e-3, 300, 15, 42);
  const AbsolutePoseResult b = EstimateAbsolutePoseRansac(c.bearings, c.points, 1e-3, 300, 15, 42);
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.inliers, b.inliers);
  EXPECT_EQ(a.cam_from_world.translation, b.cam_from_world.translation);

  const Correspondences junk = MakeCorrespondences(kTruth, 120, 1.0, 0.0, rng);
  const AbsolutePoseResult none = EstimateAbsolutePoseRansac(junk.bearings, junk.points, 1e-3, 300, 15, 42);
  EXPECT_FALSE(none.ok);
  EXPECT_THROW(EstimateAbsolutePoseRansac(c.bearings, {}, 1e-3, 300, 15, 1), ContractError);
}

// Kidnapped: the guess is 12 m and 120 deg off, so tracking from it fails;
// relocalisation against the reference keyframe finds the exact pose.
TEST(Relocalise, KidnappedFrameIsRelocalisedExactly) {
  std::mt19937 rng(31);
  const geometry::EquirectCamera cam(1024, 512);
  Scene s = MakeScene(rng, cam);
  const geometry::Rigid3d truth(Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ())),
                                Eigen::Vector3d(1.5, -0.5, 0.1));
  const geometry::Rigid3d guess(Eigen::Quaterniond(Eigen::AngleAxisd(2.5, Eigen::Vector3d::UnitZ())),
                                Eigen::Vector3d(-10.0, 6.0, 0.0));
  TrackerOptions to;
  to.recovery_yaw_step_deg = 0;
  const Tracker tracker(to);
  mapping::Keyframe lost = MakeFrame(s, cam, truth, 0.0, rng);
  lost.cam_from_world = guess;
  ASSERT_FALSE(tracker.Track(&s.map, s.reference, 1, &lost).ok);

  mapping::Keyframe frame = MakeFrame(s, cam, truth, 0.0, rng);
  frame.cam_from_world = guess;
  RelocalisationOptions o;
  const RelocalisationResult r = Relocalise(&s.map, {KeyframeId(), s.reference}, tracker, o, 5, 1, &frame);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.keyframe, s.reference);
  EXPECT_EQ(r.candidates_tried, 1);  // the invalid id is passed over
  EXPECT_GT(r.matches, 350);
  EXPECT_GT(r.track.inliers, 350);
  EXPECT_LT(geometry::TranslationDistance(frame.cam_from_world, truth), 1e-6);
  EXPECT_LT(geometry::RotationDistanceDeg(frame.cam_from_world, truth), 1e-6);
}

TEST(Relocalise, FrameOfAnotherPlaceIsNotRelocalised) {
  std::mt19937 rng(32);
  const geometry::EquirectCamera cam(1024, 512);
  Scene s = MakeScene(rng, cam);
  Scene other = MakeScene(rng, cam);  // different descriptors
  mapping::Keyframe frame = MakeFrame(other, cam, geometry::Rigid3d(), 0.0, rng);
  const geometry::Rigid3d guess(Eigen::Quaterniond::Identity(), Eigen::Vector3d(3, 2, 1));
  frame.cam_from_world = guess;
  const RelocalisationResult r =
      Relocalise(&s.map, {s.reference}, Tracker(TrackerOptions{}), RelocalisationOptions{}, 5, 1, &frame);
  EXPECT_FALSE(r.ok);
  EXPECT_LT(r.matches, RelocalisationOptions{}.min_matches);
  EXPECT_EQ(frame.cam_from_world.translation, guess.translation);
  for (const LandmarkId id : frame.landmarks) EXPECT_FALSE(id.Valid());
}

// A segment's second frame that sees only 20 of its keyframe's landmarks:
// tracking needs 25 inliers and fails; Bootstrap poses it exactly from the
// 20, links them and asks for a keyframe. A frame of another place is left
// as it was.
TEST(Bootstrap, FewLandmarksArePosedAndMadeAKeyframe) {
  std::mt19937 rng(33);
  const geometry::EquirectCamera cam(1024, 512);
  Scene s = MakeScene(rng, cam);
  const geometry::Rigid3d truth(Eigen::Quaterniond(Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitZ())),
                                Eigen::Vector3d(0.8, 0.0, 0.0));
  mapping::Keyframe frame = MakeFrame(s, cam, truth, 0.0, rng);
  const size_t keep = 20;
  KeepFirstFeatures(&frame, keep);
  frame.cam_from_world = geometry::Rigid3d();
  mapping::Keyframe tracked = frame;
  EXPECT_FALSE(Tracker(TrackerOptions{}).Track(&s.map, s.reference, 1, &tracked).ok);

  const TrackResult r = Bootstrap(s.map, s.reference, RelocalisationOptions{}, 9, &frame);
  ASSERT_TRUE(r.ok);
  EXPECT_TRUE(r.need_keyframe);
  EXPECT_EQ(r.inliers, 20);
  EXPECT_LT(geometry::TranslationDistance(frame.cam_from_world, truth), 1e-6);
  EXPECT_LT(geometry::RotationDistanceDeg(frame.cam_from_world, truth), 1e-6);
  for (size_t i = 0; i < keep; ++i) EXPECT_EQ(frame.landmarks[i], s.ids[i]);

  Scene other = MakeScene(rng, cam);
  mapping::Keyframe elsewhere = MakeFrame(other, cam, truth, 0.0, rng);
  const geometry::Rigid3d guess(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1, 2, 3));
  elsewhere.cam_from_world = guess;
  EXPECT_FALSE(Bootstrap(s.map, s.reference, RelocalisationOptions{}, 9, &elsewhere).ok);
  EXPECT_EQ(elsewhere.cam_from_world.translation, guess.translation);
  for (const LandmarkId id : elsewhere.landmarks) EXPECT_FALSE(id.Valid());
}

TEST(RelocalisationOptions, BadValuesNameTheKey) {
  RelocalisationOptions o;
  o.inlier_px = 0;
  try {
    o.Check();
    FAIL() << "no error";
  } catch (const core::OptionError& e) {
    EXPECT_NE(std::string(e.what()).find("inlier_px"), std::string::npos);
  }
}

}  // namespace
}  // namespace hdpv::tracking
