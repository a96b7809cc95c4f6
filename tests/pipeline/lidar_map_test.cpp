#include "hdpv/pipeline/lidar_map.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "hdpv/core/error.h"

namespace hdpv::pipeline {
namespace {

using Rgb = std::array<std::uint8_t, 3>;

TEST(VoxelAccumulator, OneCentroidAndMeanColourPerVoxel) {
  VoxelAccumulator acc(0.5);
  acc.Add({0.1, 0.1, 0.1}, Rgb{10, 20, 30});
  acc.Add({0.3, 0.2, 0.4}, Rgb{20, 40, 61});
  acc.Add({0.7, 0.1, 0.1}, Rgb{0, 0, 0});     // next voxel in x
  acc.Add({-0.1, 0.1, 0.1}, Rgb{1, 1, 1});    // floor: voxel -1, not 0
  EXPECT_EQ(acc.NumAdded(), 4u);
  ASSERT_EQ(acc.NumVoxels(), 3u);
  const std::vector<ColouredPoint> pts = acc.Points();
  ASSERT_EQ(pts.size(), 3u);
  // Sorted by (z, y, x) voxel index: x = -1, 0, 1.
  EXPECT_EQ(pts[0].p, Eigen::Vector3d(-0.1, 0.1, 0.1));
  EXPECT_NEAR((pts[1].p - Eigen::Vector3d(0.2, 0.15, 0.25)).norm(), 0, 1e-15);
  EXPECT_EQ(pts[1].rgb, (Rgb{15, 30, 46}));  // 45.5 rounds half up
  EXPECT_EQ(pts[2].p, Eigen::Vector3d(0.7, 0.1, 0.1));
}

TEST(VoxelAccumulator, OrderDoesNotDependOnInsertion) {
  VoxelAccumulator a(0.1), b(0.1);
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < 200; ++i) p.emplace_back(std::sin(i) * 30, std::cos(3 * i) * 20, i * 0.01 - 1);
  for (const auto& q : p) a.Add(q, Rgb{});
  for (auto it = p.rbegin(); it != p.rend(); ++it) b.Add(*it, Rgb{});
  const auto pa = a.Points(), pb = b.Points();
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_LT((pa[i].p - pb[i].p).norm(), 1e-12) << i;
}

// Add remembers the voxel and tile it last wrote to: a tile taken, spilled
// or copied must not be written through that memory.
TEST(VoxelAccumulator, RepeatedVoxelsAfterTakeSpillAndCopyLandInTheirOwnMap) {
  VoxelAccumulator a(0.5);
  const Eigen::Vector3d p(0.1, 0.1, 0.1);
  a.Add(p, Rgb{100, 0, 0});
  VoxelAccumulator b = a;  // the copy's first Add looks its voxel up afresh
  b.Add(p, Rgb{0, 100, 0});
  a.Add(p, Rgb{100, 0, 0});
  ASSERT_EQ(a.Points().size(), 1u);
  EXPECT_EQ(a.Points()[0].rgb, (Rgb{100, 0, 0}));
  EXPECT_EQ(b.Points()[0].rgb, (Rgb{50, 50, 0}));
  const VoxelAccumulator::Tile t = a.TileOf(p);
  EXPECT_EQ(a.Take(t).size(), 1u);
  a.Add(p, Rgb{0, 0, 90});  // the same voxel again: a new tile, one point
  ASSERT_EQ(a.NumVoxels(), 1u);
  std::vector<ColouredPoint> again = a.Take(t);
  ASSERT_EQ(again.size(), 1u);
  EXPECT_EQ(again[0].rgb, (Rgb{0, 0, 90}));
  a.Add(p, Rgb{0, 0, 90});
  std::stringstream spill;
  EXPECT_EQ(a.Spill(t, spill), 1u);
  a.Add(p, Rgb{0, 0, 30});  // after the spill: a fresh tile, merged on Load
  a.Load(t, spill, 1);
  again = a.Take(t);
  ASSERT_EQ(again.size(), 1u);
  EXPECT_EQ(again[0].rgb, (Rgb{0, 0, 60}));
  EXPECT_EQ(a.NumVoxels(), 0u);
}

TEST(VoxelAccumulator, RefusesPointsBeyondItsExtent) {
  VoxelAccumulator acc(0.1);
  EXPECT_NO_THROW(acc.Add({1e5, -1e5, 0}, Rgb{}));  // +-100 km around the local origin
  EXPECT_THROW(acc.Add({4.8e6, 0, 0}, Rgb{}), ContractError);  // a UTM northing: build locally, move when writing
}

TEST(VoxelAccumulator, TilesTakenOneByOneGiveEveryCentroidOnce) {
  VoxelAccumulator acc(0.25);
  EXPECT_DOUBLE_EQ(acc.tile_m(), 32.0);  // 128 voxels
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < 3000; ++i) p.emplace_back(std::sin(0.7 * i) * 90, std::cos(1.3 * i) * 70, (i % 50) * 0.3 - 7);
  for (const auto& q : p) acc.Add(q, Rgb{});
  const std::vector<ColouredPoint> all = acc.Points();
  const auto tiles = acc.Tiles();
  EXPECT_GT(tiles.size(), 20u);
  EXPECT_TRUE(std::is_sorted(tiles.begin(), tiles.end()));
  std::vector<ColouredPoint> taken;
  for (const auto& t : tiles) {
    const std::vector<ColouredPoint> in_tile = acc.Take(t);
    EXPECT_FALSE(in_tile.empty());
    for (const ColouredPoint& q : in_tile) EXPECT_EQ(acc.TileOf(q.p), t);  // a centroid stays in its voxel
    taken.insert(taken.end(), in_tile.begin(), in_tile.end());
    EXPECT_TRUE(acc.Take(t).empty());  // gone
  }
  EXPECT_EQ(acc.NumVoxels(), 0u);
  ASSERT_EQ(taken.size(), all.size());
  const auto by_position = [](const ColouredPoint& a, const ColouredPoint& b) {
    return std::lexicographical_compare(a.p.data(), a.p.data() + 3, b.p.data(), b.p.data() + 3);
  };
  std::vector<ColouredPoint> sorted_all = all;
  std::sort(sorted_all.begin(), sorted_all.end(), by_position);
  std::sort(taken.begin(), taken.end(), by_position);
  for (size_t i = 0; i < taken.size(); ++i) EXPECT_EQ(taken[i].p, sorted_all[i].p) << i;
}

TEST(VoxelAccumulator, TileOfFloorsNegativeCoordinates) {
  VoxelAccumulator acc(0.5);  // tiles of 64 voxels, 32 m
  EXPECT_EQ(acc.TileOf({0.0, 31.99, 32.0}), (VoxelAccumulator::Tile{0, 0, 1}));
  EXPECT_EQ(acc.TileOf({-0.01, -32.0, -32.01}), (VoxelAccumulator::Tile{-1, -1, -2}));
}

TEST(VoxelAccumulator, SpilledTileComesBackTheSame) {
  VoxelAccumulator a(0.2), b(0.2);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d p(std::sin(0.3 * i) * 50, std::cos(0.9 * i) * 50, i * 0.002);
    a.Add(p, Rgb{static_cast<std::uint8_t>(i), 7, 9});
    b.Add(p, Rgb{static_cast<std::uint8_t>(i), 7, 9});
  }
  const auto t = a.Tiles().front();
  std::stringstream file;
  const size_t n = a.Spill(t, file);
  EXPECT_GT(n, 0u);
  EXPECT_TRUE(a.Take(t).empty());
  a.Load(t, file, n);
  EXPECT_EQ(a.NumVoxels(), b.NumVoxels());
  a.Add({0.01, 0.01, 0.01}, Rgb{1, 2, 3});  // and goes on accumulating
  b.Add({0.01, 0.01, 0.01}, Rgb{1, 2, 3});
  const auto pa = a.Points(), pb = b.Points();
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t i = 0; i < pa.size(); ++i) {
    EXPECT_EQ(pa[i].p, pb[i].p) << i;
    EXPECT_EQ(pa[i].rgb, pb[i].rgb) << i;
  }
  std::stringstream empty;
  EXPECT_THROW(a.Load(t, empty, 3), InputError);  // a short file is an error, not garbage
}

TEST(LidarMapOptions, ChecksNameTheKey) {
  LidarMapOptions o;
  EXPECT_NO_THROW(o.Check());
  o.vehicle_box_min = {1, 2};
  try {
    o.Check();
    FAIL() << "no error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("vehicle_box_min"), std::string::npos) << e.what();
  }
  o = LidarMapOptions();
  o.max_range_m = 0.5;
  EXPECT_THROW(o.Check(), std::exception);
}

TEST(WriteCloudPly, BinaryRecordsReadBack) {
  const std::filesystem::path path = ::testing::TempDir() + "hdpv_cloud_test.ply";
  const std::vector<ColouredPoint> pts = {{{631234.5678, 4851234.5678, 182.25}, Rgb{1, 2, 3}},
                                          {{-1.5, 0.25, 1e-3}, Rgb{255, 128, 0}}};
  WriteCloudPly(path, pts, "test cloud");
  std::ifstream in(path, std::ios::binary);
  std::string line, header;
  while (std::getline(in, line) && line != "end_header") header += line + "\n";
  EXPECT_NE(header.find("format binary_little_endian 1.0"), std::string::npos);
  EXPECT_NE(header.find("element vertex 2"), std::string::npos);
  EXPECT_NE(header.find("comment test cloud"), std::string::npos);
  for (const ColouredPoint& q : pts) {
    double xyz[3];
    std::uint8_t rgb[3];
    in.read(reinterpret_cast<char*>(xyz), sizeof(xyz));
    in.read(reinterpret_cast<char*>(rgb), sizeof(rgb));
    EXPECT_EQ(Eigen::Vector3d(xyz[0], xyz[1], xyz[2]), q.p);  // doubles: UTM kept exactly
    EXPECT_EQ(std::memcmp(rgb, q.rgb.data(), 3), 0);
  }
  EXPECT_EQ(in.peek(), std::char_traits<char>::eof());
  std::filesystem::remove(path);
}

TEST(PlyCloudWriter, NothingIsLeftUncommitted) {
  const std::filesystem::path path = ::testing::TempDir() + "hdpv_cloud_uncommitted.ply";
  std::filesystem::remove(path);
  {
    const geometry::Sim3d shift(2.0, Eigen::Quaterniond::Identity(), Eigen::Vector3d(10, 0, 0));
    PlyCloudWriter w(path, "never committed", shift);
    w.Add({{1, 2, 3}, Rgb{}});
    w.Add({{-1, 0.5, 0}, Rgb{}});
    EXPECT_EQ(w.count(), 2u);
    // What was written can be read back while writing goes on (as written: shifted).
    const std::vector<Eigen::Vector3d> back = w.ReadBack(1, 1);
    ASSERT_EQ(back.size(), 1u);
    EXPECT_EQ(back[0], Eigen::Vector3d(8, 1, 0));
    w.Add({{0, 0, 0}, Rgb{}});
    EXPECT_EQ(w.ReadBack(0, 3)[2], Eigen::Vector3d(10, 0, 0));
    EXPECT_THROW(w.ReadBack(2, 2), ContractError);
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  for (const auto& e : std::filesystem::directory_iterator(path.parent_path()))
    EXPECT_EQ(e.path().filename().string().find("hdpv_cloud_uncommitted"), std::string::npos) << e.path();
}

}  // namespace
}  // namespace hdpv::pipeline
