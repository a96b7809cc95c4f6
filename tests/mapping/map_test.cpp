#include "hdpv/mapping/map.h"

#include <gtest/gtest.h>

#include <set>

#include "mapping_test_util.h"

namespace hdpv::mapping {
namespace {

// A keyframe keeps float bearings and no image positions: Uv() gives the
// position back from the bearing, across the seam and near the poles.
TEST(Keyframe, UvFromTheFloatBearingIsTheFeaturePosition) {
  Keyframe kf;
  kf.camera = geometry::EquirectCamera(1024, 512);
  const std::vector<Eigen::Vector2d> uv = {
      {0.5, 256.0}, {1023.9, 256.0}, {512.25, 0.75}, {100.4, 511.2}, {777.7, 123.4}, {0.01, 400.0}};
  for (const Eigen::Vector2d& x : uv) kf.bearings.push_back(kf.camera.Unproject(x).cast<float>());
  for (size_t i = 0; i < uv.size(); ++i) {
    const Eigen::Vector2d back = kf.Uv(static_cast<int>(i));
    // Single precision: about 1e-5 px at 1024 px; the seam wraps.
    EXPECT_NEAR(kf.camera.WrapDeltaU(back.x() - uv[i].x()), 0.0, 2e-3) << i;
    EXPECT_NEAR(back.y(), uv[i].y(), 2e-3) << i;
    EXPECT_GE(back.x(), 0.0);
    EXPECT_LT(back.x(), 1024.0);
  }
  EXPECT_EQ(kf.Uvs().size(), uv.size());
  // A bearing on the pole has no longitude; it still maps to the image's edge.
  kf.bearings = {Eigen::Vector3f::UnitZ(), -Eigen::Vector3f::UnitZ()};
  EXPECT_EQ(kf.Uv(0).y(), 0.0);
  EXPECT_EQ(kf.Uv(1).y(), 512.0);
}

TEST(Map, LinkedMapIsConsistentAndCovisibilityWeightsAreSharedCounts) {
  std::mt19937 rng(40);
  testing::Street s = testing::MakeStreet(8, 400, 2.0, rng);
  std::vector<LandmarkId> lm_of_point;
  const Map map = testing::MakeLinkedMap(s, 18.0, rng, &lm_of_point);
  ASSERT_NO_THROW(map.CheckConsistency());
  EXPECT_EQ(map.NumKeyframes(), 8u);
  for (const auto& [id, kf] : map.keyframes()) {
    const std::set<int> mine(s.point_of_feature[id.value].begin(), s.point_of_feature[id.value].end());
    std::map<KeyframeId, int> expected;
    for (const auto& [other, okf] : map.keyframes()) {
      if (other == id) continue;
      int n = 0;
      for (int j : s.point_of_feature[other.value]) n += mine.count(j);
      if (n >= 10) expected[other] = n;
    }
    const auto cov = map.Covisible(id, 10);
    ASSERT_EQ(cov.size(), expected.size());
    for (size_t k = 0; k < cov.size(); ++k) {
      EXPECT_EQ(cov[k].second, expected[cov[k].first]);
      if (k > 0) {
        EXPECT_GE(cov[k - 1].second, cov[k].second);
      }
    }
  }
  // Parents: the best covisible among earlier keyframes at insertion.
  EXPECT_FALSE(map.keyframe(KeyframeId(0)).parent.Valid());
  EXPECT_EQ(map.keyframe(KeyframeId(1)).parent, KeyframeId(0));
}

TEST(Map, EraseKeyframeAndLandmarkKeepObservationsConsistent) {
  std::mt19937 rng(41);
  testing::Street s = testing::MakeStreet(6, 300, 2.0, rng);
  std::vector<LandmarkId> lm_of_point;
  Map map = testing::MakeLinkedMap(s, 18.0, rng, &lm_of_point);
  // Landmarks seen only by keyframe 2 must disappear with it.
  std::vector<LandmarkId> only_in_2, shared_with_2;
  for (const auto& [id, lm] : map.landmarks()) {
    if (!lm.ObservationIn(KeyframeId(2))) continue;
    (lm.NumObservations() == 1 ? only_in_2 : shared_with_2).push_back(id);
  }
  ASSERT_FALSE(shared_with_2.empty());
  map.EraseKeyframe(KeyframeId(2));
  ASSERT_NO_THROW(map.CheckConsistency());
  EXPECT_FALSE(map.HasKeyframe(KeyframeId(2)));
  for (LandmarkId id : only_in_2) EXPECT_FALSE(map.HasLandmark(id));
  for (LandmarkId id : shared_with_2) {
    ASSERT_TRUE(map.HasLandmark(id));
    EXPECT_EQ(map.landmark(id).ObservationIn(KeyframeId(2)), nullptr);
  }
  for (const auto& [id, kf] : map.keyframes()) EXPECT_NE(kf.parent, KeyframeId(2));

  const LandmarkId victim = shared_with_2.front();
  const std::vector<Observation> obs = map.landmark(victim).observations;
  map.EraseLandmark(victim);
  ASSERT_NO_THROW(map.CheckConsistency());
  for (const Observation& o : obs) EXPECT_FALSE(map.keyframe(o.keyframe).landmarks[o.feature].Valid());

  // Remove + re-add an observation; duplicates and taken slots are refused.
  const LandmarkId lm = shared_with_2.back();
  const Observation o = map.landmark(lm).observations.front();
  map.RemoveObservation(lm, o.keyframe);
  EXPECT_FALSE(map.keyframe(o.keyframe).landmarks[o.feature].Valid());
  EXPECT_TRUE(map.AddObservation(lm, o.keyframe, o.feature));
  EXPECT_FALSE(map.AddObservation(lm, o.keyframe, o.feature));
  const Observation o2 = map.landmark(lm).observations.back();
  int taken = -1;
  const Keyframe& kf2 = map.keyframe(o2.keyframe);
  for (int i = 0; i < kf2.NumFeatures(); ++i) {
    if (kf2.landmarks[i].Valid() && kf2.landmarks[i] != lm) taken = i;
  }
  ASSERT_GE(taken, 0);
  map.RemoveObservation(lm, o2.keyframe);
  EXPECT_THROW(map.AddObservation(lm, o2.keyframe, taken), ContractError);
  ASSERT_NO_THROW(map.CheckConsistency());
}

TEST(Map, FuseMovesObservations) {
  std::mt19937 rng(42);
  testing::Street s = testing::MakeStreet(4, 200, 2.0, rng);
  std::vector<LandmarkId> lm_of_point;
  Map map = testing::MakeLinkedMap(s, 18.0, rng, &lm_of_point);
  // Two landmarks never seen by the same keyframe pair conflict-free: pick any two.
  const LandmarkId a = map.landmarks().begin()->first;
  const LandmarkId b = std::next(map.landmarks().begin(), 5)->first;
  const int na = map.landmark(a).NumObservations(), nb = map.landmark(b).NumObservations();
  int common = 0;
  for (const Observation& o : map.landmark(b).observations) common += map.landmark(a).ObservationIn(o.keyframe) != nullptr;
  map.FuseLandmarks(a, b);
  EXPECT_FALSE(map.HasLandmark(b));
  EXPECT_EQ(map.landmark(a).NumObservations(), na + nb - common);
  ASSERT_NO_THROW(map.CheckConsistency());
}

TEST(Map, DescriptorIsTheMostRepresentative) {
  Map map;
  Keyframe proto;
  proto.camera = geometry::EquirectCamera(1024, 512);
  cv::Mat base(1, 32, CV_8U, cv::Scalar(0));
  // Descriptors at Hamming distance 0+k from base: base itself is the median-most
  // of {base, base^1bit, base^2bits, base^3bits, far}.
  std::vector<cv::Mat> ds;
  for (int k : {3, 0, 1, 2}) {
    cv::Mat d = base.clone();
    for (int b = 0; b < k; ++b) d.at<uint8_t>(0, b) = 1;
    ds.push_back(d);
  }
  ds.push_back(cv::Mat(1, 32, CV_8U, cv::Scalar(0xff)));
  const LandmarkId lm = map.AddLandmark(Landmark());
  for (const cv::Mat& d : ds) {
    Keyframe kf = proto;
    kf.octaves = {0};
    kf.descriptors = d.clone();
    kf.bearings = {Eigen::Vector3f::UnitX()};
    kf.ranges = {0.f};
    kf.landmarks = {LandmarkId()};
    const KeyframeId id = map.AddKeyframe(kf);
    map.AddObservation(lm, id, 0);
  }
  map.UpdateDescriptor(lm);
  EXPECT_EQ(HammingDistance(map.landmark(lm).descriptor, ds[2]), 0);  // the 1-bit one
  EXPECT_EQ(HammingDistance(ds[0], ds[4]), 256 - 3);
}

TEST(Map, CullsRecentLandmarksByRatioAndObservations) {
  std::mt19937 rng(43);
  testing::Street s = testing::MakeStreet(5, 200, 2.0, rng);
  std::vector<LandmarkId> lm_of_point;
  Map map = testing::MakeLinkedMap(s, 18.0, rng, &lm_of_point);
  std::vector<LandmarkId> recent;
  LandmarkId low_ratio, single, young_single;
  for (const auto& [id, lm] : map.landmarks()) {
    if (!low_ratio.Valid() && lm.NumObservations() >= 3) low_ratio = id;
  }
  map.MutableLandmark(low_ratio).visible = 10;
  map.MutableLandmark(low_ratio).found = 2;
  // An old single-observation landmark, and a young one.
  for (const auto& [id, lm] : map.landmarks()) {
    if (id == low_ratio || lm.NumObservations() < 2) continue;
    if (!single.Valid()) single = id;
    else if (!young_single.Valid()) { young_single = id; break; }
  }
  auto strip_to_one = [&](LandmarkId id) {
    while (map.landmark(id).NumObservations() > 1) map.RemoveObservation(id, map.landmark(id).observations.back().keyframe);
  };
  strip_to_one(single);
  strip_to_one(young_single);
  map.MutableLandmark(single).created_by = KeyframeId(1);
  map.MutableLandmark(young_single).created_by = KeyframeId(4);
  const LandmarkId healthy = std::prev(map.landmarks().end())->first;
  map.MutableLandmark(healthy).created_by = KeyframeId(4);
  recent = {low_ratio, single, young_single, healthy};
  const int erased = map.CullRecentLandmarks(&recent, KeyframeId(4), LandmarkCullingOptions());
  EXPECT_EQ(erased, 2);
  EXPECT_FALSE(map.HasLandmark(low_ratio));
  EXPECT_FALSE(map.HasLandmark(single));
  EXPECT_TRUE(map.HasLandmark(young_single));
  EXPECT_EQ(recent.size(), map.HasLandmark(healthy) ? 2u : 1u);
  ASSERT_NO_THROW(map.CheckConsistency());
}

TEST(Map, CullsRedundantKeyframesOnly) {
  std::mt19937 rng(44);
  // Keyframes 0.5 m apart seeing the same points: the middle ones are redundant.
  testing::Street s = testing::MakeStreet(7, 300, 0.5, rng);
  std::vector<LandmarkId> lm_of_point;
  Map map = testing::MakeLinkedMap(s, 40.0, rng, &lm_of_point);
  const Map before = map;
  const auto culled = map.CullKeyframes(KeyframeId(6), KeyframeCullingOptions());
  std::vector<KeyframeId> erased;
  for (const Map::CulledKeyframe& c : culled) {
    erased.push_back(c.id);
    // Its pose relative to the parent it had when erased, which was still there.
    ASSERT_TRUE(before.HasKeyframe(c.parent));
    const geometry::Rigid3d cam_from_world = c.culled_from_parent * before.keyframe(c.parent).cam_from_world;
    EXPECT_LT((cam_from_world.translation - before.keyframe(c.id).cam_from_world.translation).norm(), 1e-12);
    EXPECT_LT(cam_from_world.rotation.angularDistance(before.keyframe(c.id).cam_from_world.rotation), 1e-12);
  }
  EXPECT_FALSE(erased.empty());
  EXPECT_TRUE(map.HasKeyframe(KeyframeId(0)));
  EXPECT_TRUE(map.HasKeyframe(KeyframeId(6)));
  // Every landmark starts with 7 observations; covisible keyframes are tried
  // in id order (equal weights) and culled while a landmark still has 3 other
  // observers: 1, 2, 3, 4 go, then 5 (its landmarks have 2 others) stays.
  EXPECT_EQ(erased, (std::vector<KeyframeId>{KeyframeId(1), KeyframeId(2), KeyframeId(3), KeyframeId(4)}));
  EXPECT_EQ(map.NumKeyframes(), 3u);
  ASSERT_NO_THROW(map.CheckConsistency());

  // Sparse keyframes 6 m apart over short views share too little: nothing culled.
  testing::Street far = testing::MakeStreet(7, 300, 6.0, rng);
  Map map2 = testing::MakeLinkedMap(far, 12.0, rng, &lm_of_point);
  EXPECT_TRUE(map2.CullKeyframes(KeyframeId(6), KeyframeCullingOptions()).empty());
}

TEST(Map, LocalWindowFixesOutsideObservers) {
  std::mt19937 rng(45);
  testing::Street s = testing::MakeStreet(10, 500, 3.0, rng);
  std::vector<LandmarkId> lm_of_point;
  const Map map = testing::MakeLinkedMap(s, 15.0, rng, &lm_of_point);
  const LocalWindow w = map.GetLocalWindow(KeyframeId(5), 3);
  ASSERT_EQ(w.keyframes.size(), 3u);
  EXPECT_EQ(w.keyframes[0], KeyframeId(5));
  for (KeyframeId k : w.fixed_keyframes) {
    EXPECT_EQ(std::count(w.keyframes.begin(), w.keyframes.end(), k), 0);
    bool sees = false;
    for (LandmarkId id : w.landmarks) sees |= map.landmark(id).ObservationIn(k) != nullptr;
    EXPECT_TRUE(sees);
  }
  EXPECT_FALSE(w.fixed_keyframes.empty());
  for (LandmarkId id : w.landmarks) {
    bool seen = false;
    for (KeyframeId k : w.keyframes) seen |= map.landmark(id).ObservationIn(k) != nullptr;
    EXPECT_TRUE(seen);
  }
}

}  // namespace
}  // namespace hdpv::mapping
