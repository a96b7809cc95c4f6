#include "hdpv/mapping/point_creation.h"

#include <gtest/gtest.h>

#include "mapping_test_util.h"

namespace hdpv::mapping {
namespace {

TEST(PointCreation, FromDepthIsExactAndRecordsProvenance) {
  std::mt19937 rng(50);
  testing::Street s = testing::MakeStreet(2, 300, 2.0, rng);
  Map map;
  const KeyframeId kf = map.AddKeyframe(testing::MakeKeyframe(s, 0, 25.0, 12.0, rng));
  const auto created = CreateLandmarksFromDepth(map, kf, PointCreationOptions());
  int with_range = 0;
  for (double r : map.keyframe(kf).ranges) with_range += r > 0;
  ASSERT_EQ(static_cast<int>(created.size()), with_range);
  ASSERT_GT(with_range, 20);
  for (LandmarkId id : created) {
    const Landmark& lm = map.landmark(id);
    ASSERT_EQ(lm.NumObservations(), 1);
    const int f = lm.observations[0].feature;
    // Exact up to the keyframe's single-precision bearing and range (6e-8 relative).
    const Eigen::Vector3d truth = s.points[s.point_of_feature[0][f]];
    EXPECT_LT((lm.p_in_world - truth).norm(), 2e-7 * (truth - map.keyframe(kf).CentreInWorld()).norm());
    EXPECT_EQ(lm.origin, LandmarkOrigin::kDepth);
    EXPECT_EQ(lm.created_by, kf);
    EXPECT_EQ(lm.last_depth_frame, map.keyframe(kf).frame);
    EXPECT_DOUBLE_EQ(lm.last_depth_range_m, map.keyframe(kf).ranges[f]);
    EXPECT_DOUBLE_EQ(lm.creation_range_m, map.keyframe(kf).ranges[f]);
    EXPECT_FALSE(lm.modified_by_depth);
    EXPECT_GT(lm.max_distance_m, lm.min_distance_m);
  }
  // A second call creates nothing: every feature with range has its landmark.
  EXPECT_TRUE(CreateLandmarksFromDepth(map, kf, PointCreationOptions()).empty());
  ASSERT_NO_THROW(map.CheckConsistency());
}

TEST(PointCreation, TriangulationMatchesAlongEpipolarAndIsExact) {
  std::mt19937 rng(51);
  testing::Street s = testing::MakeStreet(2, 400, 3.0, rng);
  Map map;
  const KeyframeId a = map.AddKeyframe(testing::MakeKeyframe(s, 0, 25.0, 0.0, rng));  // no depth
  const KeyframeId b = map.AddKeyframe(testing::MakeKeyframe(s, 1, 25.0, 0.0, rng));
  const auto created = CreateLandmarksByTriangulation(map, b, PointCreationOptions());
  ASSERT_GT(created.size(), 100u);
  int wrong = 0;
  for (LandmarkId id : created) {
    const Landmark& lm = map.landmark(id);
    ASSERT_EQ(lm.NumObservations(), 2);
    const Observation* oa = lm.ObservationIn(a);
    const Observation* ob = lm.ObservationIn(b);
    ASSERT_TRUE(oa && ob);
    const int pa = s.point_of_feature[0][oa->feature];
    const int pb = s.point_of_feature[1][ob->feature];
    if (pa != pb) {
      ++wrong;
      continue;
    }
    // Exact up to the float bearings' 6e-8 rad, which triangulation over a
    // 3 m baseline at up to 25 m magnifies to some micrometres.
    EXPECT_LT((lm.p_in_world - s.points[pa]).norm(), 2e-5);
    EXPECT_EQ(lm.origin, LandmarkOrigin::kTriangulation);
    EXPECT_EQ(lm.created_by, b);
    EXPECT_FALSE(lm.last_depth_frame.Valid());
  }
  EXPECT_EQ(wrong, 0);  // random descriptors: a wrong match is a bug
  ASSERT_NO_THROW(map.CheckConsistency());
}

TEST(PointCreation, EpipolarSineIsZeroForConsistentPairs) {
  std::mt19937 rng(52);
  const geometry::Rigid3d c2_from_c1(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ())),
                                     Eigen::Vector3d(1, 0.2, 0));
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d p1 = testing::RandomUnit(rng) * 7.0;
    const Eigen::Vector3d p2 = c2_from_c1 * p1;
    EXPECT_NEAR(EpipolarPlaneSine(c2_from_c1, p1.normalized(), p2.normalized()), 0.0, 1e-12);
    const Eigen::Vector3d off = (p2 + Eigen::Vector3d(0, 0, 0.5)).normalized();
    EXPECT_GT(EpipolarPlaneSine(c2_from_c1, p1.normalized(), off), 1e-4);
  }
}

}  // namespace
}  // namespace hdpv::mapping
