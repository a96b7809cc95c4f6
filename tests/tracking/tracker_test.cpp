// Tracking on a synthetic scene (tracking_test_util.h): the tracker starts
// from a perturbed guess and must recover the pose and the matches.
#include "hdpv/tracking/tracker.h"

#include <gtest/gtest.h>

#include <random>

#include "tracking_test_util.h"

namespace hdpv::tracking {
namespace {

TEST(Tracker, RecoversKnownPoseFromPerturbedGuess) {
  std::mt19937 rng(11);
  const geometry::EquirectCamera cam(1024, 512);
  Scene s = MakeScene(rng, cam);
  const geometry::Rigid3d truth =
      geometry::Rigid3d::Exp((Eigen::Matrix<double, 6, 1>() << 0.01, -0.02, 0.05, 0.8, 0.1, 0.02).finished());
  mapping::Keyframe frame = MakeFrame(s, cam, truth, 0.0, rng);
  // Guess: 15 cm and ~0.6 deg off.
  frame.cam_from_world =
      geometry::Rigid3d::Exp(
          (Eigen::Matrix<double, 6, 1>() << 0.005, 0.0, -0.008, 0.1, -0.08, 0.05).finished()) *
      truth;
  Tracker tracker(TrackerOptions{});
  const TrackResult r = tracker.Track(&s.map, s.reference, 1, &frame);
  ASSERT_TRUE(r.ok);
  EXPECT_GT(r.inliers, 350);
  EXPECT_LT(geometry::TranslationDistance(frame.cam_from_world, truth), 1e-6);
  EXPECT_LT(geometry::RotationDistanceDeg(frame.cam_from_world, truth), 1e-6);
  // Every match is the right landmark (features were made in landmark order).
  int correct = 0, matched = 0;
  for (size_t i = 0; i < frame.landmarks.size(); ++i) {
    if (!frame.landmarks[i].Valid()) continue;
    ++matched;
    correct += mapping::HammingDistance(s.map.landmark(frame.landmarks[i]).descriptor,
                                        frame.descriptors.row(i)) == 0;
  }
  EXPECT_EQ(correct, matched);
}

TEST(Tracker, NoisyFeaturesGiveAccuratePose) {
  std::mt19937 rng(12);
  const geometry::EquirectCamera cam(1024, 512);
  Scene s = MakeScene(rng, cam);
  const geometry::Rigid3d truth(Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ())),
                                Eigen::Vector3d(-0.7, 0.2, 0.0));
  mapping::Keyframe frame = MakeFrame(s, cam, truth, 0.7, rng);
  frame.cam_from_world =
      geometry::Rigid3d(truth.rotation, truth.translation + Eigen::Vector3d(0.2, -0.1, 0.05));
  const TrackResult r = Tracker(TrackerOptions{}).Track(&s.map, s.reference, 1, &frame);
  ASSERT_TRUE(r.ok);
  EXPECT_LT(geometry::TranslationDistance(frame.cam_from_world, truth), 0.03);
  EXPECT_LT(geometry::RotationDistanceDeg(frame.cam_from_world, truth), 0.05);
}

// The tracked-ratio test waits min_frames_between_keyframes after a
// keyframe; too few inliers ask for one at once.
TEST(Tracker, KeyframeDecisionWaitsTheMinimumGapForTheRatioTest) {
  const geometry::EquirectCamera cam(1024, 512);
  const geometry::Rigid3d truth(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.3, 0, 0));
  auto decide = [&](size_t keep, int frames_since) {
    std::mt19937 rng(21);
    Scene s = MakeScene(rng, cam);
    mapping::Keyframe frame = MakeFrame(s, cam, truth, 0.0, rng);
    // Only the first `keep` features: fewer than 0.6 of the reference's 400.
    KeepFirstFeatures(&frame, keep);
    frame.cam_from_world = truth;
    const TrackResult r = Tracker(TrackerOptions{}).Track(&s.map, s.reference, frames_since, &frame);
    EXPECT_TRUE(r.ok);
    return r.need_keyframe;
  };
  EXPECT_FALSE(decide(200, 0));  // right after a keyframe: the ratio test waits
  EXPECT_TRUE(decide(200, 1));   // the gap has passed
  EXPECT_FALSE(decide(390, 1));  // enough tracked
  EXPECT_TRUE(decide(80, 0));    // below keyframe_min_inliers: at once
  TrackerOptions o;
  o.min_frames_between_keyframes = 0;
  EXPECT_THROW(o.Check(), core::OptionError);
}

TEST(Tracker, LostWhenNothingMatches) {
  std::mt19937 rng(13);
  const geometry::EquirectCamera cam(1024, 512);
  Scene s = MakeScene(rng, cam);
  Scene other = MakeScene(rng, cam);  // different descriptors
  mapping::Keyframe frame = MakeFrame(other, cam, geometry::Rigid3d(), 0.0, rng);
  frame.cam_from_world = geometry::Rigid3d();
  const TrackResult r = Tracker(TrackerOptions{}).Track(&s.map, s.reference, 1, &frame);
  EXPECT_FALSE(r.ok);
  for (const LandmarkId id : frame.landmarks) EXPECT_FALSE(id.Valid());
}

// A turn sharper than the motion model predicted: the guess is 33 deg off in
// yaw (~94 px at 1024 px), beyond the wide search window. Without the yawed
// recovery guesses the frame is lost; with them it is tracked exactly.
TEST(Tracker, YawRecoveryTracksSharpTurn) {
  std::mt19937 rng(14);
  const geometry::EquirectCamera cam(1024, 512);
  Scene s = MakeScene(rng, cam);
  const geometry::Rigid3d truth(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ())),
                                Eigen::Vector3d(0.6, 0.1, 0.0));
  const geometry::Rigid3d yaw_error(
      Eigen::Quaterniond(Eigen::AngleAxisd(33.0 * M_PI / 180, Eigen::Vector3d::UnitZ())),
      Eigen::Vector3d::Zero());
  const geometry::Rigid3d guess = yaw_error * truth;

  TrackerOptions off;
  off.recovery_yaw_step_deg = 0;
  mapping::Keyframe lost = MakeFrame(s, cam, truth, 0.0, rng);
  lost.cam_from_world = guess;
  EXPECT_FALSE(Tracker(off).Track(&s.map, s.reference, 1, &lost).ok);

  mapping::Keyframe frame = MakeFrame(s, cam, truth, 0.0, rng);
  frame.cam_from_world = guess;
  const TrackResult r = Tracker(TrackerOptions{}).Track(&s.map, s.reference, 1, &frame);
  ASSERT_TRUE(r.ok);
  EXPECT_NE(r.recovery_yaw_deg, 0.0);
  EXPECT_LT(geometry::TranslationDistance(frame.cam_from_world, truth), 1e-6);
  EXPECT_LT(geometry::RotationDistanceDeg(frame.cam_from_world, truth), 1e-6);
}

// After a stop the time-based prediction overshoots by metres; the extra
// guess (the per-frame motion) is tried when the own guess fails.
TEST(Tracker, ExtraGuessTracksAfterAStop) {
  std::mt19937 rng(15);
  const geometry::EquirectCamera cam(1024, 512);
  Scene s = MakeScene(rng, cam);
  const geometry::Rigid3d truth(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-0.8, 0.0, 0.0));
  // Far enough off that nothing projects near its feature: 10 m and 90 deg
  // (this synthetic scene's unique descriptors forgive a lot otherwise).
  const geometry::Rigid3d overshoot(Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ())),
                                    Eigen::Vector3d(-10.0, 0.0, 0.0));
  const geometry::Rigid3d per_frame(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-0.9, 0.05, 0.0));
  TrackerOptions o;
  o.recovery_yaw_step_deg = 0;

  mapping::Keyframe lost = MakeFrame(s, cam, truth, 0.0, rng);
  lost.cam_from_world = overshoot;
  EXPECT_FALSE(Tracker(o).Track(&s.map, s.reference, 1, &lost).ok);

  mapping::Keyframe frame = MakeFrame(s, cam, truth, 0.0, rng);
  frame.cam_from_world = overshoot;
  const TrackResult r = Tracker(o).Track(&s.map, s.reference, 1, &frame, {per_frame});
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.extra_guess, 1);
  EXPECT_LT(geometry::TranslationDistance(frame.cam_from_world, truth), 1e-6);
}

// Rows of identical parked cars: copies of 60 landmarks, 2.5 m further along
// x with the same descriptors, seen by the reference keyframe. A guess that
// overshoots by exactly 2.5 m sees the copies where the frame's features are
// and succeeds with ~60 wrong inliers; the per-frame guess near the truth
// competes (it is > competing_guess_min_m away) and wins with all 400.
TEST(Tracker, CompetingGuessBeatsAWrongButSuccessfulOwnGuess) {
  std::mt19937 rng(16);
  const geometry::EquirectCamera cam(1024, 512);
  Scene s = MakeScene(rng, cam);
  const Eigen::Vector3d offset(2.5, 0, 0);
  mapping::Keyframe& ref = s.map.MutableKeyframe(s.reference);
  std::vector<cv::Mat> descriptors{ref.descriptors};
  for (int i = 0; i < 60; ++i) {
    mapping::Landmark copy = s.map.landmark(s.ids[i]);
    copy.p_in_world += offset;
    copy.observations.clear();
    Eigen::Vector2d uv;
    if (!cam.Project(copy.p_in_world, &uv)) continue;
    ref.octaves.push_back(0);
    ref.bearings.push_back(copy.p_in_world.normalized().cast<float>());
    ref.ranges.push_back(static_cast<float>(copy.p_in_world.norm()));
    descriptors.push_back(copy.descriptor.AsMat());
    ref.landmarks.push_back(s.map.AddLandmark(copy));
  }
  cv::vconcat(descriptors, ref.descriptors);
  const geometry::Rigid3d truth(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-0.8, 0.0, 0.0));
  const geometry::Rigid3d overshoot(Eigen::Quaterniond::Identity(), truth.translation - offset);
  const geometry::Rigid3d per_frame(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-0.85, 0.03, 0.0));
  TrackerOptions o;
  o.recovery_yaw_step_deg = 0;

  o.competing_guess_min_m = 0;  // off: the wrong pose is kept
  mapping::Keyframe fooled = MakeFrame(s, cam, truth, 0.0, rng);
  fooled.cam_from_world = overshoot;
  const TrackResult wrong = Tracker(o).Track(&s.map, s.reference, 1, &fooled, {per_frame});
  ASSERT_TRUE(wrong.ok);
  EXPECT_EQ(wrong.extra_guess, 0);
  EXPECT_GT(geometry::TranslationDistance(fooled.cam_from_world, truth), 2.0);

  o.competing_guess_min_m = 0.3;
  mapping::Keyframe frame = MakeFrame(s, cam, truth, 0.0, rng);
  frame.cam_from_world = overshoot;
  const TrackResult r = Tracker(o).Track(&s.map, s.reference, 1, &frame, {per_frame});
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.extra_guess, 1);
  EXPECT_TRUE(r.competing_guess_won);
  EXPECT_GT(r.inliers, wrong.inliers);
  EXPECT_LT(geometry::TranslationDistance(frame.cam_from_world, truth), 1e-6);

  // A guess closer than competing_guess_min_m is not tracked as a competitor.
  mapping::Keyframe near = MakeFrame(s, cam, truth, 0.0, rng);
  near.cam_from_world = truth;
  const TrackResult same = Tracker(o).Track(&s.map, s.reference, 1, &near, {per_frame});
  ASSERT_TRUE(same.ok);
  EXPECT_EQ(same.extra_guess, 0);
}

TEST(TrackerOptions, RejectsBadRecoveryYaw) {
  TrackerOptions o;
  o.recovery_yaw_step_deg = -1;
  EXPECT_THROW(o.Check(), core::OptionError);
}

}  // namespace
}  // namespace hdpv::tracking
