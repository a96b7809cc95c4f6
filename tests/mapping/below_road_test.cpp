#include "hdpv/mapping/below_road.h"

#include <gtest/gtest.h>

#include <cmath>

namespace hdpv::mapping {
namespace {

TEST(BelowRoad, ThresholdIsRoadPlusMarginPlusGradeTimesHorizontalDistance) {
  BelowRoadOptions o;  // grade 0.10, margin 0.5
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  // 100 m out: the limit is 2.6 + 0.5 + 10 = 13.1 m below the camera, in any direction.
  for (double az : {0.0, 1.0, 2.5, -2.0}) {
    const Eigen::Vector3d h(100 * std::cos(az), 100 * std::sin(az), 0);
    EXPECT_TRUE(BelowRoad(h + Eigen::Vector3d(0, 0, -13.11), up, 2.6, o)) << az;
    EXPECT_FALSE(BelowRoad(h + Eigen::Vector3d(0, 0, -13.09), up, 2.6, o)) << az;
  }
  // Beside the vehicle the road itself and a kerb-side drain are not below it.
  EXPECT_FALSE(BelowRoad({4, 0, -2.6}, up, 2.6, o));
  EXPECT_FALSE(BelowRoad({4, 0, -3.0}, up, 2.6, o));
  EXPECT_TRUE(BelowRoad({4, 0, -3.6}, up, 2.6, o));
  // Anything above the camera never is.
  EXPECT_FALSE(BelowRoad({0.1, 0, 50}, up, 2.6, o));
}

TEST(BelowRoad, FollowsTheMeasuredUpDirection) {
  BelowRoadOptions o;
  o.grade = 0;
  o.margin_m = 0;
  // The camera pitched by 10 deg: its up vector is tilted, the road is not.
  const Eigen::Vector3d up = Eigen::AngleAxisd(0.1745, Eigen::Vector3d::UnitY()) * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d horizontal = Eigen::AngleAxisd(0.1745, Eigen::Vector3d::UnitY()) * Eigen::Vector3d::UnitX();
  EXPECT_FALSE(BelowRoad(30 * horizontal - 2.59 * up, up, 2.6, o));
  EXPECT_TRUE(BelowRoad(30 * horizontal - 2.61 * up, up, 2.6, o));
}

// A car 12 m ahead at 90 % of our speed, seen from two keyframes 8 m apart:
// the ray intersection of its bumper's corner lies 10x as far, under the
// road. Landmark 0 is that twin; 1..3 are static points of the street.
struct TwinScene {
  Map map;
  std::vector<KeyframeId> kfs;
  std::vector<LandmarkId> ids;
  Eigen::Vector3d twin;
};

TwinScene MakeTwinScene() {
  TwinScene t;
  const double v = 8.0, u = 7.2, dt = 1.0;
  for (int i = 0; i < 2; ++i) {
    Keyframe kf;
    kf.frame = FrameId(static_cast<uint32_t>(i));
    kf.camera = geometry::EquirectCamera(1024, 512);
    kf.cam_from_world = geometry::Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-v * dt * i, 0, 0));
    t.kfs.push_back(t.map.AddKeyframe(std::move(kf)));
  }
  // The corner 0.6 m above the road (camera 2.6 m above it), 1.5 m to the side.
  const Eigen::Vector3d car0(12, 1.5, -2.0), car1 = car0 + Eigen::Vector3d(u * dt, 0, 0);
  // Static twin: the same bearings from both centres, k = v / (v - u) times as far.
  t.twin = v / (v - u) * car0;
  const Eigen::Vector3d c1(v * dt, 0, 0);
  EXPECT_NEAR(((t.twin - c1).normalized() - (car1 - c1).normalized()).norm(), 0, 1e-12);
  const std::vector<Eigen::Vector3d> points = {t.twin, {15, -6, 3}, {30, 7, -2.5}, {60, 0, -5.0}};
  for (const KeyframeId id : t.kfs) {
    Keyframe& kf = t.map.MutableKeyframe(id);
    for (const Eigen::Vector3d& p : points) {
      kf.bearings.push_back((kf.cam_from_world * p).normalized().cast<float>());
      kf.ranges.push_back(0.f);
      kf.octaves.push_back(0);
      kf.landmarks.push_back(LandmarkId());
    }
    kf.descriptors = cv::Mat::zeros(static_cast<int>(points.size()), 32, CV_8U);
  }
  for (size_t j = 0; j < points.size(); ++j) {
    Landmark lm;
    lm.p_in_world = points[j];
    const LandmarkId id = t.map.AddLandmark(std::move(lm));
    for (const KeyframeId kf : t.kfs) t.map.AddObservation(id, kf, static_cast<int>(j));
    t.ids.push_back(id);
  }
  return t;
}

TEST(ResolveLandmarksBelowRoad, MovesTheStaticTwinOfALeadingCarOntoTheRoad) {
  TwinScene t = MakeTwinScene();
  ASSERT_EQ(BelowRoadOptions().action, "road");
  EXPECT_EQ(ResolveLandmarksBelowRoad(t.map, t.kfs[1], 2.6, BelowRoadOptions()), 1);
  const Keyframe& k = t.map.keyframe(t.kfs[1]);
  const Eigen::Vector3d before = k.cam_from_world * t.twin;
  const Eigen::Vector3d after = k.cam_from_world * t.map.landmark(t.ids[0]).p_in_world;
  EXPECT_NEAR(after.z(), -2.6, 1e-9);                                 // on the road
  EXPECT_NEAR((after.normalized() - before.normalized()).norm(), 0, 1e-12);  // along the same ray
  EXPECT_EQ(t.map.landmark(t.ids[1]).p_in_world, Eigen::Vector3d(15, -6, 3));
  EXPECT_EQ(t.map.landmark(t.ids[2]).p_in_world, Eigen::Vector3d(30, 7, -2.5));
  EXPECT_EQ(t.map.landmark(t.ids[3]).p_in_world, Eigen::Vector3d(60, 0, -5.0));
}

TEST(ResolveLandmarksBelowRoad, OnTheRoadItIsNotFoundAgain) {
  TwinScene t = MakeTwinScene();
  ASSERT_EQ(ResolveLandmarksBelowRoad(t.map, t.kfs[1], 2.6, BelowRoadOptions()), 1);
  EXPECT_EQ(ResolveLandmarksBelowRoad(t.map, t.kfs[1], 2.6, BelowRoadOptions()), 0);
  EXPECT_EQ(ResolveLandmarksBelowRoad(t.map, t.kfs[0], 2.6, BelowRoadOptions()), 0);
}

TEST(ResolveLandmarksBelowRoad, EraseDropsItAndKeepsTheStreet) {
  TwinScene t = MakeTwinScene();
  BelowRoadOptions o;
  o.action = "erase";
  EXPECT_EQ(ResolveLandmarksBelowRoad(t.map, t.kfs[1], 2.6, o), 1);
  EXPECT_EQ(t.map.FindLandmark(t.ids[0]), nullptr);
  for (size_t j = 1; j < t.ids.size(); ++j) EXPECT_NE(t.map.FindLandmark(t.ids[j]), nullptr) << j;
  EXPECT_FALSE(t.map.keyframe(t.kfs[0]).landmarks[0].Valid());
}

TEST(ResolveLandmarksBelowRoad, LandmarksWithFewObservationsAreNotTested) {
  TwinScene t = MakeTwinScene();
  BelowRoadOptions o;
  o.min_observations = 3;
  EXPECT_EQ(ResolveLandmarksBelowRoad(t.map, t.kfs[1], 2.6, o), 0);
  EXPECT_EQ(t.map.landmark(t.ids[0]).p_in_world, t.twin);
}

TEST(BelowRoadOptions, CheckNamesTheKey) {
  BelowRoadOptions o;
  o.grade = -0.1;
  EXPECT_THROW(o.Check(), core::OptionError);
  o = BelowRoadOptions();
  o.road_frames = 0;
  EXPECT_THROW(o.Check(), core::OptionError);
  o = BelowRoadOptions();
  o.action = "drop";
  EXPECT_THROW(o.Check(), core::OptionError);
}

}  // namespace
}  // namespace hdpv::mapping
