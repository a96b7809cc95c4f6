#include <gtest/gtest.h>

#include "hdpv/core/error.h"
#include "hdpv/mapping/map.h"
#include "hdpv/mapping/state_io.h"
#include "mapping_test_util.h"

namespace hdpv::mapping {
namespace {

Map StreetMap() {
  std::mt19937 rng(7);
  testing::Street s = testing::MakeStreet(8, 300, 2.0, rng);
  std::vector<LandmarkId> of_point;
  Map map = testing::MakeLinkedMap(s, 25.0, rng, &of_point);
  // Provenance, counters, up and a culled keyframe, so that every field and
  // a gap in the ids are exercised.
  for (auto& [id, lm] : map.landmarks()) {
    Landmark& m = map.MutableLandmark(id);
    m.origin = id.value % 2 ? LandmarkOrigin::kTriangulation : LandmarkOrigin::kDepth;
    m.modified_by_depth = id.value % 3 == 0;
    m.visible = 5 + static_cast<int>(id.value % 4);
    m.last_depth_range_m = 0.1 * id.value;
    map.UpdateNormalAndDistance(id);
    map.UpdateDescriptor(id);
  }
  map.MutableKeyframe(KeyframeId(2)).up_in_cam = Eigen::Vector3d(0.01, 0.02, 1).normalized();
  map.MutableKeyframe(KeyframeId(2)).up_sigma_rad = 0.004;
  map.MutableKeyframe(KeyframeId(3)).loop_edges = {KeyframeId(0)};
  map.SetUpInWorld(Eigen::Vector3d(0, 0.01, 1));
  map.EraseKeyframe(KeyframeId(5));
  return map;
}

std::string Bytes(const Map& map) {
  core::BinaryWriter w;
  map.Save(&w);
  return w.data();
}

TEST(MapIo, LoadRestoresTheMapBitForBit) {
  const Map map = StreetMap();
  const std::string saved = Bytes(map);
  core::BinaryReader r(saved, "map.bin");
  const Map loaded = Map::Load(&r, map.options());
  EXPECT_EQ(r.remaining(), 0u);
  EXPECT_EQ(Bytes(loaded), saved);
  ASSERT_EQ(loaded.NumKeyframes(), map.NumKeyframes());
  ASSERT_EQ(loaded.NumLandmarks(), map.NumLandmarks());
  EXPECT_FALSE(loaded.HasKeyframe(KeyframeId(5)));
  for (const auto& [id, kf] : map.keyframes()) {
    const Keyframe& k = loaded.keyframe(id);
    EXPECT_EQ(k.cam_from_world.translation, kf.cam_from_world.translation);
    EXPECT_EQ(k.landmarks, kf.landmarks);
    EXPECT_EQ(k.parent, kf.parent);
    EXPECT_EQ(cv::norm(k.descriptors, kf.descriptors, cv::NORM_HAMMING), 0);
    EXPECT_EQ(k.loop_edges, kf.loop_edges);
  }
  EXPECT_EQ(*loaded.UpInWorld(), *map.UpInWorld());
  loaded.CheckConsistency();
}

TEST(MapIo, IdsContinueWhereTheSavedMapStopped) {
  Map map = StreetMap();
  const std::string saved = Bytes(map);
  core::BinaryReader r(saved, "map.bin");
  Map loaded = Map::Load(&r, map.options());
  EXPECT_EQ(loaded.AddLandmark(Landmark()), map.AddLandmark(Landmark()));
}

TEST(MapIo, CorruptRecordsAreInputErrors) {
  const std::string saved = Bytes(StreetMap());
  // Cut short anywhere: an InputError, never a crash.
  for (size_t n : {size_t{0}, size_t{3}, saved.size() / 3, saved.size() / 2, saved.size() - 1}) {
    core::BinaryReader r(saved.substr(0, n), "map.bin");
    EXPECT_THROW(Map::Load(&r, MapOptions()), InputError) << n;
  }
  // A landmark pointing at a feature slot that does not link back.
  std::string bad = saved;
  bad[bad.size() - 150] ^= 0x55;
  core::BinaryReader r(bad, "map.bin");
  try {
    Map::Load(&r, MapOptions());
  } catch (const InputError&) {
  }  // either refused or, if the byte was a coordinate, loaded: never a crash
}

}  // namespace
}  // namespace hdpv::mapping
