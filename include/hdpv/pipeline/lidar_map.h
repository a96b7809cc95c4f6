#pragma once
// The registered LiDAR map (map_lidar.ply): every scan of the recording moved
// into the world with a trajectory, coloured from the panorama nearest in
// time, with the vehicle's own returns removed, voxel-downsampled. Made from
// the estimate, and from the reference poses for comparison.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "hdpv/core/config.h"
#include "hdpv/eval/cloud_distance.h"
#include "hdpv/geometry/sim3.h"
#include "hdpv/io/trajectory.h"
#include "hdpv/io/yuto_dataset.h"

namespace hdpv::pipeline {

// Config section "lidar_map".
struct LidarMapOptions {
  bool enabled = true;
  // One point (the centroid) per voxel of this edge. The file grows with
  // the number of voxels (the sample's 252 m: 0.5 M points, 14 MB at 0.2 m);
  // memory with those near the vehicle only, the map being written tile by
  // tile (the 7 km seqB: 14.7 M points, at most 1.7 M voxels held;
  // docs/results.md, "Registered LiDAR map").
  double voxel_m = 0.20;
  double min_range_m = 1.0;
  // Range noise grows with range and far returns are few per voxel: 60 m
  // keeps the street's facades (our LiDAR reaches 100 m).
  double max_range_m = 60.0;
  // Returns inside this box of the camera frame (x toward the panorama's
  // centre column, y left, z up; metres) are the vehicle and its roof rack.
  // 3 m each way in x and y covers a car whichever way the camera's centre
  // column faces; the camera is ~2.6 m above the road, whose returns stay.
  std::vector<double> vehicle_box_min{-3.0, -3.0, -2.3};
  std::vector<double> vehicle_box_max{3.0, 3.0, 0.5};
  // A scan between two posed frames further apart than this (a loss) is left out.
  double max_pose_gap_s = 0.5;
  bool colour = true;  // from the panorama nearest in time (grey where none)

  template <class V>
  void VisitFields(V& v) {
    v.Field("enabled", enabled, "write map_lidar.ply (and map_lidar_gt.ply with reference poses)");
    v.Field("voxel_m", voxel_m, "voxel edge of the downsampling (m)");
    v.Field("min_range_m", min_range_m, "returns nearer than this are dropped (m)");
    v.Field("max_range_m", max_range_m, "returns farther than this are dropped (m)");
    v.Field("vehicle_box_min", vehicle_box_min, "vehicle box in the camera frame, lower corner (m)");
    v.Field("vehicle_box_max", vehicle_box_max, "vehicle box in the camera frame, upper corner (m)");
    v.Field("max_pose_gap_s", max_pose_gap_s,
            "scans in a gap of the trajectory longer than this are left out (s)");
    v.Field("colour", colour, "colour points from the nearest panorama");
  }
  void Check() const;
};

struct ColouredPoint {
  Eigen::Vector3d p;  // world
  std::array<std::uint8_t, 3> rgb{};
};

// Voxel-grid downsampling by accumulation: one centroid (and mean colour) per
// occupied voxel, points added one at a time. pcl::VoxelGrid needs the whole
// cloud in memory at once (hundreds of millions of returns on a 7 km run) and
// refuses extents whose voxel count overflows 32 bits (about 2 km square at
// 0.1 m); here memory is one entry per occupied voxel. Voxels are aligned to
// the world origin, as pcl::VoxelGrid's. They are grouped in cubic tiles of
// about kTileM (a whole number of voxels), so that a tile no scan can reach
// any more can be taken out and written while the run goes on.
class VoxelAccumulator {
 public:
  static constexpr double kTileM = 32.0;
  using Tile = std::array<std::int64_t, 3>;  // tile indices x, y, z

  explicit VoxelAccumulator(double voxel_m);
  void Add(const Eigen::Vector3d& p, const std::array<std::uint8_t, 3>& rgb);
  size_t NumVoxels() const { return num_voxels_; }
  size_t NumAdded() const { return added_; }
  // The tile holding p (for points beyond the grid's extent, Add throws).
  Tile TileOf(const Eigen::Vector3d& p) const;
  // Centroids sorted by voxel index (z, y, x), so the output does not
  // depend on the hash table's order.
  std::vector<ColouredPoint> Points() const;
  // The centroids of one tile (sorted as Points()), which leaves the
  // accumulator; an empty tile gives none.
  std::vector<ColouredPoint> Take(const Tile& tile);
  double tile_m() const { return static_cast<double>(tile_voxels_) * voxel_m_; }
  // Tiles holding voxels, sorted.
  std::vector<Tile> Tiles() const;
  // A tile's voxel sums written out as they are (it leaves the accumulator)
  // and read back; returns how many voxels were written.
  size_t Spill(const Tile& tile, std::ostream& out);
  void Load(const Tile& tile, std::istream& in, size_t voxels);

 private:
  struct Sums {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    std::array<std::uint32_t, 3> rgb{};
    std::uint32_t n = 0;
  };
  using Voxels = std::unordered_map<std::uint64_t, Sums>;
  static void Append(std::vector<std::pair<std::uint64_t, const Sums*>> voxels, std::vector<ColouredPoint>* out);
  double voxel_m_;
  std::int64_t tile_voxels_;
  size_t added_ = 0, num_voxels_ = 0;
  std::map<Tile, Voxels> tiles_;
  // A scan's consecutive returns mostly fall in one voxel, and nearly always
  // in one tile: the lookups are skipped for them (nodes of a std::map and
  // elements of an unordered_map stay put until erased). A copy or move
  // starts without them, as the pointers are into the source's maps.
  struct LastTile {
    Tile tile{};
    Voxels* voxels = nullptr;
    std::uint64_t key = 0;
    Sums* sums = nullptr;
    LastTile() = default;
    LastTile(const LastTile&) {}
    LastTile& operator=(const LastTile&) {
      voxels = nullptr;
      sums = nullptr;
      return *this;
    }
  };
  LastTile last_;
};

struct LidarMapStats {
  size_t scans_used = 0, scans_outside = 0;  // outside: beyond the trajectory or in a gap of it
  size_t returns_used = 0, returns_vehicle = 0, returns_range = 0;
  size_t points = 0;  // after downsampling
  double seconds = 0;
  size_t voxels_spilled = 0;  // written to the spill file while their tile waited for a revisit
};

// One registered map: every scan of the dataset whose time lies within
// `world_from_cam` (sorted by time; the pose at a scan's time is interpolated
// between its two frames) moved by world_from_cam(t_scan) * cam_from_lidar
// and then by `build_from_world` (e.g. the ATE alignment), voxelised in that
// frame and written to `ply` as out_from_build * centroid.
struct LidarMapSpec {
  const io::Trajectory* world_from_cam = nullptr;
  geometry::Sim3d build_from_world;
  // Colour: the return projected into the panorama of the trajectory's frame
  // nearest in time, unless `usable` (CV_8U, 0 = the ego vehicle) marks the
  // pixel; grey otherwise.
  bool colour = true;
  std::filesystem::path ply;
  std::string comment;
  geometry::Sim3d out_from_build;
};

struct LidarMapsResult {
  std::vector<LidarMapStats> stats;        // per spec
  std::optional<eval::CloudDistance> c2c;  // map 0 against map 1, when asked
  size_t peak_voxels = 0;                   // the most voxels of all maps held in memory at once
};

// Builds the maps of `specs` in one pass over the scans, each scan read once.
// A tile is written as soon as no later scan of any map can reach it
// (max_range_m around each scan's camera), so memory holds the tiles around
// the vehicle, not the whole map; a tile the vehicle leaves and comes back
// to later (kRevisitScans or more scans on) waits in a spill file beside the
// first map's file, removed at the end. With
// `distance`, maps 0 and 1 must be built in the same frame: each point of
// map 0 is measured against map 1 (eval::AddCloudDistances) once its tile
// and the 26 around it are final, so a nearest neighbour up to one tile
// away is found exactly; points with no point of map 1 within their tile and
// its neighbours are not counted. Each file is atomic: on a throw (an
// interrupt, a bad scan) none is left.
constexpr size_t kRevisitScans = 50;
LidarMapsResult BuildLidarMaps(const io::YutoDataset& dataset, const std::vector<LidarMapSpec>& specs,
                               const LidarMapOptions& options, const cv::Mat& usable = cv::Mat(),
                               bool distance = false);

// Binary little-endian PLY: x y z as double (so UTM coordinates keep their
// millimetres), red green blue; atomic.
// Each point is written as out_from_points * p.
void WriteCloudPly(const std::filesystem::path& path, const std::vector<ColouredPoint>& points,
                   const std::string& comment, const geometry::Sim3d& out_from_points = geometry::Sim3d());

// The same, written a point at a time: the records go to a temporary file,
// and Commit() writes the header with their count, then them, atomically.
// Destroyed uncommitted, it leaves no file.
class PlyCloudWriter {
 public:
  PlyCloudWriter(std::filesystem::path path, std::string comment, const geometry::Sim3d& out_from_points);
  ~PlyCloudWriter();
  PlyCloudWriter(const PlyCloudWriter&) = delete;
  PlyCloudWriter& operator=(const PlyCloudWriter&) = delete;
  void Add(const ColouredPoint& q);
  size_t count() const { return count_; }
  const geometry::Sim3d& out_from_points() const { return out_from_points_; }
  // Positions (as written, out_from_points * p) of records [first, first + n).
  std::vector<Eigen::Vector3d> ReadBack(size_t first, size_t n);
  void Commit();

 private:
  std::filesystem::path path_, body_;
  std::string comment_;
  geometry::Sim3d out_from_points_;
  static constexpr size_t kRecordBytes = 3 * sizeof(double) + 3;
  std::ofstream out_;
  std::ifstream reader_;
  size_t count_ = 0;
  bool committed_ = false;
};

}  // namespace hdpv::pipeline
