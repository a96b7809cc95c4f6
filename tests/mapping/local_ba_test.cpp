#include "hdpv/mapping/local_ba.h"

#include <gtest/gtest.h>

#include "mapping_test_util.h"

namespace hdpv::mapping {
namespace {

double PoseError(const Map& map, const testing::Street& s, KeyframeId id) {
  return geometry::TranslationDistance(map.keyframe(id).cam_from_world, s.cam_from_world[id.value]);
}

TEST(LocalBA, MovesPerturbedPosesBack) {
  std::mt19937 rng(60);
  testing::Street s = testing::MakeStreet(10, 800, 2.0, rng);
  std::vector<LandmarkId> lm_of_point;
  Map map = testing::MakeLinkedMap(s, 14.0, rng, &lm_of_point);
  // Perturb the newest keyframes and the points they see.
  const KeyframeId current(9);
  const LocalWindow w = map.GetLocalWindow(current, 4);
  ASSERT_FALSE(w.fixed_keyframes.empty());
  std::normal_distribution<double> n;
  for (KeyframeId k : w.keyframes) {
    geometry::Rigid3d& pose = map.MutableKeyframe(k).cam_from_world;
    pose.translation += Eigen::Vector3d(n(rng), n(rng), n(rng)) * 0.1;
    pose.rotation = (Eigen::Quaterniond(Eigen::AngleAxisd(0.005, testing::RandomUnit(rng))) * pose.rotation).normalized();
  }
  for (LandmarkId id : w.landmarks) map.MutableLandmark(id).p_in_world += testing::RandomUnit(rng) * 0.05;
  double before = 0;
  for (KeyframeId k : w.keyframes) before = std::max(before, PoseError(map, s, k));
  ASSERT_GT(before, 0.05);
  std::vector<geometry::Rigid3d> fixed_before;
  for (KeyframeId k : w.fixed_keyframes) fixed_before.push_back(map.keyframe(k).cam_from_world);

  LocalBAOptions opt;
  opt.max_window_keyframes = 4;
  opt.solver.max_iterations = 30;
  const LocalBAStats st = RunLocalBundleAdjustment(map, current, opt);
  ASSERT_TRUE(st.usable);
  EXPECT_EQ(st.window_keyframes, 4);
  EXPECT_EQ(st.fixed_keyframes, static_cast<int>(w.fixed_keyframes.size()));
  EXPECT_GT(st.range_priors, 0);
  EXPECT_EQ(st.outliers_removed, 0);
  double after = 0;
  for (KeyframeId k : w.keyframes) after = std::max(after, PoseError(map, s, k));
  EXPECT_LT(after, 1e-6);  // noise-free observations and exact ranges
  for (size_t i = 0; i < w.fixed_keyframes.size(); ++i) {
    EXPECT_EQ(map.keyframe(w.fixed_keyframes[i]).cam_from_world.translation, fixed_before[i].translation);
  }
  for (LandmarkId id : w.landmarks) {
    const auto it = std::find(lm_of_point.begin(), lm_of_point.end(), id);
    EXPECT_LT((map.landmark(id).p_in_world - s.points[it - lm_of_point.begin()]).norm(), 1e-5);
  }
  ASSERT_NO_THROW(map.CheckConsistency());
}

// Keeps exactly `ranged` features with a range on landmarks in every keyframe.
void KeepRanged(Map* map, int ranged) {
  for (const auto& [id, kf] : map->keyframes()) {
    Keyframe& k = map->MutableKeyframe(id);
    int kept = 0;
    for (size_t f = 0; f < k.ranges.size(); ++f) {
      if (!k.landmarks[f].Valid() || k.ranges[f] <= 0) continue;
      if (kept < ranged) {
        ++kept;
      } else {
        k.ranges[f] = 0;
      }
    }
    ASSERT_EQ(kept, ranged) << "keyframe " << id.value << " has too few ranged landmark features";
  }
}

TEST(LocalBA, ShortWindowWhereTheCandidatesCarryRanges) {
  std::mt19937 rng(63);
  testing::Street s = testing::MakeStreet(16, 1200, 2.0, rng);
  std::vector<LandmarkId> lm_of_point;
  Map map = testing::MakeLinkedMap(s, 14.0, rng, &lm_of_point);
  KeepRanged(&map, 30);
  const KeyframeId current(15);
  const LocalWindow full = map.GetLocalWindow(current, 10);
  const LocalWindow short_window = map.GetLocalWindow(current, 4);
  ASSERT_EQ(full.keyframes.size(), 10u);

  LocalBAOptions opt;
  opt.max_window_keyframes = 10;
  opt.short_window_keyframes = 4;
  auto expect_window = [&](const LocalWindow& want) {
    const LocalWindow got = SelectLocalWindow(map, current, opt);
    EXPECT_EQ(got.keyframes, want.keyframes);
    EXPECT_EQ(got.landmarks, want.landmarks);
    EXPECT_EQ(got.fixed_keyframes, want.fixed_keyframes);
  };
  opt.short_window_min_ranged = 0;  // never short
  expect_window(full);
  opt.short_window_min_ranged = 30;  // 30 per keyframe: short, the 4 most covisible
  expect_window(short_window);
  opt.short_window_min_ranged = 30.5;
  expect_window(full);
  // The mean is over the candidates, not the current keyframe alone: 90 of its
  // ranges and 30 of each other candidate's average 36 per keyframe.
  {
    Keyframe& kf = map.MutableKeyframe(current);
    int added = 0;
    for (size_t f = 0; f < kf.ranges.size() && added < 60; ++f) {
      if (kf.landmarks[f].Valid() && kf.ranges[f] <= 0) {
        kf.ranges[f] = 10.0f;
        ++added;
      }
    }
    ASSERT_EQ(added, 60);
  }
  opt.short_window_min_ranged = 36;
  expect_window(short_window);
  opt.short_window_min_ranged = 36.5;
  expect_window(full);
  opt.short_window_min_ranged = 36;
  const LocalBAStats st = RunLocalBundleAdjustment(map, current, opt);
  EXPECT_EQ(st.window_keyframes, 4);
  EXPECT_EQ(st.window_ranged_features, 90 + 3 * 30);
}

TEST(LocalBA, WindowOptionsAreChecked) {
  LocalBAOptions opt;
  EXPECT_NO_THROW(opt.Check());
  opt.short_window_keyframes = 0;
  EXPECT_THROW(opt.Check(), std::exception);
  opt.short_window_keyframes = opt.max_window_keyframes + 1;
  EXPECT_THROW(opt.Check(), std::exception);
  opt.max_window_keyframes = 0;  // all covisible: any short window
  EXPECT_NO_THROW(opt.Check());
  opt.short_window_min_ranged = -1;
  EXPECT_THROW(opt.Check(), std::exception);
}

TEST(LocalBA, RemovesOutlierObservations) {
  std::mt19937 rng(61);
  testing::Street s = testing::MakeStreet(8, 600, 2.0, rng);
  std::vector<LandmarkId> lm_of_point;
  Map map = testing::MakeLinkedMap(s, 14.0, rng, &lm_of_point);
  // Corrupt a few bearings of the current keyframe.
  const KeyframeId current(7);
  Keyframe& kf = map.MutableKeyframe(current);
  std::vector<int> corrupted;
  for (int i = 0; i < kf.NumFeatures(); i += 25) {
    kf.bearings[i] = (kf.bearings[i] + Eigen::Vector3f(0, 0, 0.2f)).normalized();
    kf.ranges[i] = 0;  // no range prior to fight with
    corrupted.push_back(i);
  }
  // The default (robust stage only): the outliers go, and Huber bounds
  // their pull on the pose. With the refinement stage the pose is exact again.
  for (const int refine : {0, 10}) {
    Map m = map;
    LocalBAOptions o;
    EXPECT_EQ(o.solver.refine_iterations, 0);
    o.solver.refine_iterations = refine;
    const LocalBAStats st = RunLocalBundleAdjustment(m, current, o);
    ASSERT_TRUE(st.usable);
    EXPECT_GE(st.outliers_removed, static_cast<int>(corrupted.size()));
    for (int i : corrupted) {
      const LandmarkId id = m.keyframe(current).landmarks[i];
      EXPECT_FALSE(id.Valid()) << "feature " << i;
    }
    EXPECT_LT(PoseError(m, s, current), refine > 0 ? 1e-3 : 5e-3) << "refine " << refine;
    ASSERT_NO_THROW(m.CheckConsistency());
  }
}

// A feature on a cloud: a landmark 3 km out along the ray of a feature of
// the current keyframe. It is erased by default, kept with the limit off.
TEST(LocalBA, ErasesLandmarksBeyondMaxRange) {
  for (const double limit : {300.0, 0.0}) {
    std::mt19937 rng(62);
    testing::Street s = testing::MakeStreet(8, 600, 2.0, rng);
    std::vector<LandmarkId> lm_of_point;
    Map map = testing::MakeLinkedMap(s, 14.0, rng, &lm_of_point);
    const KeyframeId current(7);
    const Keyframe& kf = map.keyframe(current);
    const int free = 0;  // freed: its landmark keeps its other observations
    ASSERT_TRUE(kf.landmarks[free].Valid());
    map.RemoveObservation(kf.landmarks[free], current);
    map.MutableKeyframe(current).ranges[free] = 0;
    Landmark far;
    far.p_in_world = kf.CentreInWorld() + kf.WorldFromCam().rotation * kf.Bearing(free) * 3000.0;
    far.descriptor = kf.descriptors.row(free).clone();
    const LandmarkId id = map.AddLandmark(far);
    map.AddObservation(id, current, free);

    LocalBAOptions opt;
    opt.max_landmark_range_m = limit;
    const LocalBAStats st = RunLocalBundleAdjustment(map, current, opt);
    ASSERT_TRUE(st.usable);
    EXPECT_EQ(map.HasLandmark(id), limit == 0) << "limit " << limit;
    EXPECT_LT(PoseError(map, s, current), 1e-4);
    ASSERT_NO_THROW(map.CheckConsistency());
  }
}

}  // namespace
}  // namespace hdpv::mapping
