#include "hdpv/pipeline/lidar_map.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <list>
#include <memory>
#include <ostream>
#include <set>
#include <unistd.h>

#include "hdpv/core/error.h"
#include "hdpv/core/fs.h"
#include "hdpv/core/interrupt.h"
#include "hdpv/core/logging.h"
#include "hdpv/core/progress.h"
#include "hdpv/geometry/equirect_camera.h"

namespace hdpv::pipeline {

void LidarMapOptions::Check() const {
  using core::CheckOption;
  CheckOption(voxel_m >= 0.01 && voxel_m <= 10, "voxel_m", "must be in [0.01, 10]");
  CheckOption(min_range_m >= 0, "min_range_m", "must be >= 0");
  CheckOption(max_range_m > min_range_m, "max_range_m", "must be > min_range_m");
  CheckOption(vehicle_box_min.size() == 3, "vehicle_box_min", "must hold 3 numbers [x, y, z]");
  CheckOption(vehicle_box_max.size() == 3, "vehicle_box_max", "must hold 3 numbers [x, y, z]");
  for (size_t k = 0; k < 3; ++k)
    CheckOption(vehicle_box_min[k] <= vehicle_box_max[k], "vehicle_box_max",
                "each coordinate must be >= the one of vehicle_box_min");
  CheckOption(max_pose_gap_s > 0, "max_pose_gap_s", "must be > 0");
}

namespace {

constexpr int kBits = 21;  // per axis
constexpr std::int64_t kHalf = std::int64_t{1} << (kBits - 1);
constexpr std::uint64_t kMask = (std::uint64_t{1} << kBits) - 1;

}  // namespace

VoxelAccumulator::VoxelAccumulator(double voxel_m)
    : voxel_m_(voxel_m), tile_voxels_(std::max<std::int64_t>(1, std::llround(kTileM / std::max(voxel_m, 1e-9)))) {
  HDPV_CHECK(voxel_m > 0, "voxel size must be > 0");
}

namespace {

std::int64_t FloorDiv(std::int64_t a, std::int64_t b) { return a / b - (a % b != 0 && (a < 0) != (b < 0)); }

}  // namespace

VoxelAccumulator::Tile VoxelAccumulator::TileOf(const Eigen::Vector3d& p) const {
  Tile t;
  for (int k = 0; k < 3; ++k)
    t[k] = FloorDiv(static_cast<std::int64_t>(std::floor(p[k] / voxel_m_)), tile_voxels_);
  return t;
}

void VoxelAccumulator::Add(const Eigen::Vector3d& p, const std::array<std::uint8_t, 3>& rgb) {
  std::uint64_t key = 0;
  std::array<std::int64_t, 3> index{};
  for (int k = 2; k >= 0; --k) {
    const std::int64_t i = static_cast<std::int64_t>(std::floor(p[k] / voxel_m_));
    // +-2^20 voxels: +-105 km at 0.1 m around the local origin.
    HDPV_CHECK(i >= -kHalf && i < kHalf, "point " << p.transpose() << " beyond the voxel grid's extent");
    key = (key << kBits) | (static_cast<std::uint64_t>(i + kHalf) & kMask);
    index[k] = i;
  }
  if (last_.sums == nullptr || key != last_.key) {
    Tile tile;
    for (int k = 0; k < 3; ++k) tile[k] = FloorDiv(index[k], tile_voxels_);
    if (last_.voxels == nullptr || tile != last_.tile) {
      last_.voxels = &tiles_[tile];
      last_.tile = tile;
    }
    Voxels& voxels = *last_.voxels;
    const size_t before = voxels.size();
    last_.sums = &voxels[key];
    last_.key = key;
    num_voxels_ += voxels.size() - before;
  }
  Sums& s = *last_.sums;
  s.p += p;
  for (int c = 0; c < 3; ++c) s.rgb[c] += rgb[c];
  ++s.n;
  ++added_;
}

void VoxelAccumulator::Append(std::vector<std::pair<std::uint64_t, const Sums*>> sorted,
                              std::vector<ColouredPoint>* out) {
  std::sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  out->reserve(out->size() + sorted.size());
  for (const auto& [key, s] : sorted) {
    ColouredPoint q;
    q.p = s->p / s->n;
    for (int c = 0; c < 3; ++c) q.rgb[c] = static_cast<std::uint8_t>((s->rgb[c] + s->n / 2) / s->n);
    out->push_back(q);
  }
}

std::vector<ColouredPoint> VoxelAccumulator::Points() const {
  std::vector<std::pair<std::uint64_t, const Sums*>> all;
  all.reserve(num_voxels_);
  for (const auto& [tile, voxels] : tiles_)
    for (const auto& [key, s] : voxels) all.emplace_back(key, &s);
  std::vector<ColouredPoint> out;
  Append(std::move(all), &out);
  return out;
}

std::vector<ColouredPoint> VoxelAccumulator::Take(const Tile& tile) {
  std::vector<ColouredPoint> out;
  const auto it = tiles_.find(tile);
  if (it == tiles_.end()) return out;
  std::vector<std::pair<std::uint64_t, const Sums*>> voxels;
  voxels.reserve(it->second.size());
  for (const auto& [key, s] : it->second) voxels.emplace_back(key, &s);
  Append(std::move(voxels), &out);
  num_voxels_ -= it->second.size();
  tiles_.erase(it);
  last_ = LastTile();
  return out;
}

size_t VoxelAccumulator::Spill(const Tile& tile, std::ostream& out) {
  const auto it = tiles_.find(tile);
  if (it == tiles_.end()) return 0;
  for (const auto& [key, s] : it->second) {
    out.write(reinterpret_cast<const char*>(&key), sizeof(key));
    out.write(reinterpret_cast<const char*>(&s), sizeof(s));
  }
  const size_t n = it->second.size();
  num_voxels_ -= n;
  tiles_.erase(it);
  last_ = LastTile();
  return n;
}

void VoxelAccumulator::Load(const Tile& tile, std::istream& in, size_t voxels) {
  if (voxels == 0) return;
  Voxels& v = tiles_[tile];
  const size_t before = v.size();
  v.reserve(v.size() + voxels);
  for (size_t i = 0; i < voxels; ++i) {
    std::uint64_t key = 0;
    Sums s;
    in.read(reinterpret_cast<char*>(&key), sizeof(key));
    in.read(reinterpret_cast<char*>(&s), sizeof(s));
    if (!in) throw InputError("LiDAR map: the spill file could not be read back");
    Sums& d = v[key];
    d.p += s.p;
    for (int c = 0; c < 3; ++c) d.rgb[c] += s.rgb[c];
    d.n += s.n;
  }
  num_voxels_ += v.size() - before;
}

std::vector<VoxelAccumulator::Tile> VoxelAccumulator::Tiles() const {
  std::vector<Tile> out;
  out.reserve(tiles_.size());
  for (const auto& [tile, voxels] : tiles_) out.push_back(tile);
  return out;
}

namespace {

// The selected frame whose timestamp equals t (trajectories carry the
// dataset's timestamps), or -1.
int FrameAt(const std::vector<double>& stamps, double t) {
  const auto it = std::lower_bound(stamps.begin(), stamps.end(), t - 1e-6);
  return it != stamps.end() && std::abs(*it - t) <= 1e-6 ? static_cast<int>(it - stamps.begin()) : -1;
}

// The panorama of one frame, read when the scans reach it (scans come in
// time order, so each image is read about once).
class PanoramaCache {
 public:
  explicit PanoramaCache(const io::YutoDataset& dataset) : dataset_(dataset) {}
  const cv::Mat& Get(int frame) {
    if (frame != frame_) {
      frame_ = frame;
      image_ = frame < 0 ? cv::Mat() : cv::imread(dataset_.image_path(static_cast<size_t>(frame)).string());
    }
    return image_;  // empty when unreadable: the scan stays grey
  }

 private:
  const io::YutoDataset& dataset_;
  int frame_ = -1;
  cv::Mat image_;
};

}  // namespace

namespace {

// A scan's pose in one map: the camera at the scan's time, and the panorama
// nearest in time for the colour.
struct ScanPose {
  bool valid = false;
  geometry::Rigid3d world_from_cam;
  geometry::Rigid3d pano_from_cam;
  int frame = -1;  // of the nearest panorama
};

std::vector<ScanPose> ScanPoses(const io::YutoDataset& dataset, const io::Trajectory& world_from_cam,
                                const std::vector<double>& stamps, double max_pose_gap_s) {
  std::vector<ScanPose> poses(dataset.NumScans());
  size_t seg = 0;  // world_from_cam[seg].t <= t < world_from_cam[seg + 1].t
  for (size_t k = 0; k < dataset.NumScans(); ++k) {
    const double t = dataset.scan_timestamp_ns(k) * 1e-9;
    if (world_from_cam.size() < 2 || t < world_from_cam.front().t || t > world_from_cam.back().t) continue;
    while (seg + 2 < world_from_cam.size() && world_from_cam[seg + 1].t <= t) ++seg;
    const io::StampedPose& a = world_from_cam[seg];
    const io::StampedPose& b = world_from_cam[seg + 1];
    if (b.t - a.t > max_pose_gap_s) continue;
    const double w = (t - a.t) / std::max(1e-12, b.t - a.t);
    ScanPose& p = poses[k];
    p.valid = true;
    p.world_from_cam = geometry::Interpolate(a.world_from_cam, b.world_from_cam, w);
    const io::StampedPose& nearest = w < 0.5 ? a : b;
    p.pano_from_cam = nearest.world_from_cam.Inverse() * p.world_from_cam;
    p.frame = FrameAt(stamps, nearest.t);
  }
  return poses;
}

using Tile = VoxelAccumulator::Tile;

std::vector<Tile> Neighbourhood(const Tile& t) {
  std::vector<Tile> n;
  n.reserve(27);
  for (std::int64_t dz = -1; dz <= 1; ++dz)
    for (std::int64_t dy = -1; dy <= 1; ++dy)
      for (std::int64_t dx = -1; dx <= 1; ++dx) n.push_back({t[0] + dx, t[1] + dy, t[2] + dz});
  return n;
}

// Cloud-to-cloud distance of map 0 against map 1, tile by tile: a tile's
// points are measured once it and its neighbours are final, against map 1's
// points in the tile grown by kMarginM. Until then only where the tile's
// points lie in each map's file is held; they are read back from there.
class TiledDistance {
 public:
  static constexpr double kMarginM = 8.0;
  TiledDistance(const std::map<Tile, size_t>* last_touch, PlyCloudWriter* compared, PlyCloudWriter* reference,
                double tile_m)
      : last_touch_(last_touch), files_{compared, reference}, tile_m_(tile_m) {}

  // Tile t was written: its points are records [first[m], first[m] + count[m]) of file m.
  void Flushed(const Tile& t, const std::array<size_t, 2>& first, const std::array<size_t, 2>& count) {
    held_[t] = Held{first, count, false};
    flushed_.insert(t);
  }
  // Measures whatever became ready around `tiles` (all when everything is final).
  void Measure(const std::vector<Tile>& tiles, bool all_final) {
    std::set<Tile> around;
    for (const Tile& t : tiles)
      for (const Tile& n : Neighbourhood(t)) around.insert(n);
    for (const Tile& t : around) {
      const auto it = held_.find(t);
      if (it == held_.end() || it->second.measured) continue;
      bool ready = true;
      for (const Tile& n : Neighbourhood(t)) ready = ready && (all_final || Final(n));
      if (!ready) continue;
      Held& h = it->second;
      std::vector<Eigen::Vector3d> reference;
      for (const Tile& n : Neighbourhood(t)) {
        const auto r = held_.find(n);
        if (r == held_.end()) continue;
        for (const Eigen::Vector3d& p : Reference(n, r->second))
          if (Near(p, t)) reference.push_back(p);
      }
      eval::AddCloudDistances(Read(0, h), reference, 6, &nn_, &plane_);
      h.measured = true;
    }
    // A tile is forgotten once every neighbour was measured.
    for (const Tile& t : around) {
      const auto it = held_.find(t);
      if (it == held_.end() || !it->second.measured) continue;
      bool done = true;
      for (const Tile& n : Neighbourhood(t)) {
        const auto r = held_.find(n);
        done = done && (r != held_.end() ? r->second.measured : (all_final || Final(n)));
      }
      if (done) {
        Forget(t);
        held_.erase(it);
      }
    }
  }
  eval::CloudDistance Result() const { return eval::Summarise(nn_, plane_); }

 private:
  struct Held {
    std::array<size_t, 2> first{}, count{};
    bool measured = false;
  };
  // No scan can add to it any more: written, or never reached by a scan.
  bool Final(const Tile& t) const { return flushed_.count(t) > 0 || last_touch_->count(t) == 0; }
  bool Near(const Eigen::Vector3d& p, const Tile& t) const {
    for (int k = 0; k < 3; ++k) {
      const double lo = t[k] * tile_m_ - kMarginM, hi = (t[k] + 1) * tile_m_ + kMarginM;
      if (p[k] < lo || p[k] > hi) return false;
    }
    return true;
  }
  // In the frame the maps were built in.
  std::vector<Eigen::Vector3d> Read(size_t m, const Held& h) const {
    std::vector<Eigen::Vector3d> p = files_[m]->ReadBack(h.first[m], h.count[m]);
    const geometry::Sim3d build_from_out = files_[m]->out_from_points().Inverse();
    for (Eigen::Vector3d& q : p) q = build_from_out * q;
    return p;
  }
  // Map 1's points of tile t: each is wanted by up to 27 tiles, measured
  // close together in time along the route, so the latest ones are kept
  // (at most kCachePoints) rather than read back from the file each time.
  const std::vector<Eigen::Vector3d>& Reference(const Tile& t, const Held& h) {
    const auto hit = cache_.find(t);
    if (hit != cache_.end()) {
      recent_.splice(recent_.begin(), recent_, hit->second.second);
      return hit->second.first;
    }
    std::vector<Eigen::Vector3d> p = Read(1, h);
    while (!recent_.empty() && cached_points_ + p.size() > kCachePoints) {
      const Tile oldest = recent_.back();
      Forget(oldest);
    }
    if (p.size() > kCachePoints) {
      uncached_ = std::move(p);
      return uncached_;
    }
    cached_points_ += p.size();
    recent_.push_front(t);
    return cache_.emplace(t, std::make_pair(std::move(p), recent_.begin())).first->second.first;
  }
  void Forget(const Tile& t) {
    const auto it = cache_.find(t);
    if (it == cache_.end()) return;
    cached_points_ -= it->second.first.size();
    recent_.erase(it->second.second);
    cache_.erase(it);
  }
  static constexpr size_t kCachePoints = size_t{1} << 19;  // 12 MB of positions
  const std::map<Tile, size_t>* last_touch_;
  std::array<PlyCloudWriter*, 2> files_;
  double tile_m_;
  std::map<Tile, Held> held_;
  std::list<Tile> recent_;  // most recently used first
  std::map<Tile, std::pair<std::vector<Eigen::Vector3d>, std::list<Tile>::iterator>> cache_;
  std::vector<Eigen::Vector3d> uncached_;
  size_t cached_points_ = 0;
  std::set<Tile> flushed_;
  eval::DistanceHistogram nn_, plane_;
};

// Voxel sums of tiles waiting for the vehicle to come back, in a file beside
// the map (or the system's temporary folder), removed when done.
class SpillFile {
 public:
  explicit SpillFile(const std::filesystem::path& beside)
      : path_((beside.empty() ? std::filesystem::temp_directory_path() / "hdpv_lidar_map" : beside).string() +
              ".spill-" + std::to_string(::getpid())) {}
  ~SpillFile() {
    file_.close();
    std::error_code ignored;
    std::filesystem::remove(path_, ignored);
  }
  size_t Save(const Tile& t, size_t map, VoxelAccumulator* voxels) {
    Open();
    file_.seekp(0, std::ios::end);
    const std::streamoff at = file_.tellp();
    const size_t n = voxels->Spill(t, file_);
    if (!file_) throw InputError(path_.string() + ": write failed (disk full?)");
    if (n > 0) where_[{t, map}] = {at, n};
    return n;
  }
  void Load(const Tile& t, size_t map, VoxelAccumulator* voxels) {
    const auto it = where_.find({t, map});
    if (it == where_.end()) return;
    file_.seekg(it->second.first);
    voxels->Load(t, file_, it->second.second);
    where_.erase(it);
  }

 private:
  void Open() {
    if (file_.is_open()) return;
    file_.open(path_, std::ios::binary | std::ios::in | std::ios::out | std::ios::trunc);
    if (!file_) throw InputError(path_.string() + ": cannot open for writing");
  }
  std::filesystem::path path_;
  std::fstream file_;
  std::map<std::pair<Tile, size_t>, std::pair<std::streamoff, size_t>> where_;
};

}  // namespace

LidarMapsResult BuildLidarMaps(const io::YutoDataset& dataset, const std::vector<LidarMapSpec>& specs,
                               const LidarMapOptions& options, const cv::Mat& usable, bool distance) {
  options.Check();
  HDPV_CHECK(!distance || specs.size() >= 2, "the distance needs two maps");
  const auto start = std::chrono::steady_clock::now();
  const size_t m_count = specs.size();
  LidarMapsResult result;
  result.stats.resize(m_count);
  const std::vector<double> stamps = dataset.Timestamps();
  const geometry::Rigid3d cam_from_lidar = dataset.cam_from_lidar();
  const geometry::EquirectCamera camera(dataset.image_width(), dataset.image_height());
  const Eigen::Vector3d box_lo(options.vehicle_box_min.data()), box_hi(options.vehicle_box_max.data());
  const std::array<std::uint8_t, 3> grey{128, 128, 128};

  std::vector<std::vector<ScanPose>> poses;
  std::vector<VoxelAccumulator> voxels;
  std::vector<std::unique_ptr<PlyCloudWriter>> writers;
  std::vector<std::unique_ptr<PanoramaCache>> panoramas;
  for (const LidarMapSpec& s : specs) {
    HDPV_CHECK(s.world_from_cam != nullptr, "a LiDAR map needs a trajectory");
    poses.push_back(ScanPoses(dataset, *s.world_from_cam, stamps, options.max_pose_gap_s));
    voxels.emplace_back(options.voxel_m);
    writers.push_back(s.ply.empty() ? nullptr : std::make_unique<PlyCloudWriter>(s.ply, s.comment, s.out_from_build));
    panoramas.push_back(std::make_unique<PanoramaCache>(dataset));
  }
  // The last scan that can reach each tile: every return lies within
  // max_range_m of its camera (times the build frame's scale).
  std::map<Tile, size_t> last_touch;
  std::vector<std::vector<Tile>> leave_after(dataset.NumScans()), back_before(dataset.NumScans());
  for (size_t k = 0; k < dataset.NumScans(); ++k) {
    for (size_t m = 0; m < m_count; ++m) {
      if (!poses[m][k].valid) continue;
      const Eigen::Vector3d c = specs[m].build_from_world * poses[m][k].world_from_cam.translation;
      const double reach = specs[m].build_from_world.scale * options.max_range_m + 1e-6;
      const Eigen::Vector3d r = Eigen::Vector3d::Constant(reach);
      const Tile lo = voxels[m].TileOf(c - r), hi = voxels[m].TileOf(c + r);
      const double e = voxels[m].tile_m();
      for (std::int64_t z = lo[2]; z <= hi[2]; ++z)
        for (std::int64_t y = lo[1]; y <= hi[1]; ++y)
          for (std::int64_t x = lo[0]; x <= hi[0]; ++x) {
            // The tile's cube against the ball the scan's returns lie in
            // (a margin of a voxel for the rounding of the tile's edges).
            const Eigen::Vector3d cube_lo(x * e, y * e, z * e), cube_hi = cube_lo + Eigen::Vector3d::Constant(e);
            const Eigen::Vector3d nearest = c.cwiseMax(cube_lo).cwiseMin(cube_hi);
            if ((nearest - c).norm() > reach + options.voxel_m) continue;
            const Tile t{x, y, z};
            auto [it, fresh] = last_touch.emplace(t, k);
            if (!fresh && k >= it->second + kRevisitScans) {
              leave_after[it->second].push_back(t);  // away until k: out to the spill file meanwhile
              back_before[k].push_back(t);
            }
            it->second = k;
          }
    }
  }
  for (auto* lists : {&leave_after, &back_before})
    for (auto& l : *lists) {
      std::sort(l.begin(), l.end());
      l.erase(std::unique(l.begin(), l.end()), l.end());
    }
  const double tile_m = voxels.empty() ? VoxelAccumulator::kTileM : voxels.front().tile_m();
  std::vector<std::vector<Tile>> final_after(dataset.NumScans());
  for (const auto& [tile, k] : last_touch) final_after[k].push_back(tile);
  SpillFile spill(specs.front().ply.empty() ? std::filesystem::path() : specs.front().ply);
  HDPV_CHECK(!distance || (writers[0] && writers[1]), "the distance reads the maps back from their files");
  TiledDistance c2c(&last_touch, writers[0].get(), distance ? writers[1].get() : nullptr, tile_m);
  const auto flush = [&](const std::vector<Tile>& tiles, bool all_final) {
    for (const Tile& t : tiles) {
      std::array<size_t, 2> first{}, count{};
      for (size_t m = 0; m < m_count; ++m) {
        if (m < 2 && writers[m]) first[m] = writers[m]->count();
        for (const ColouredPoint& q : voxels[m].Take(t)) {
          if (writers[m]) writers[m]->Add(q);
          ++result.stats[m].points;
        }
        if (m < 2 && writers[m]) count[m] = writers[m]->count() - first[m];
      }
      if (distance) c2c.Flushed(t, first, count);
    }
    if (distance) c2c.Measure(tiles, all_final);
  };

  for (size_t k = 0; k < dataset.NumScans(); ++k) {
    bool any = false;
    for (size_t m = 0; m < m_count; ++m) {
      any = any || poses[m][k].valid;
      if (!poses[m][k].valid) ++result.stats[m].scans_outside;
    }
    for (const Tile& t : back_before[k])
      for (size_t m = 0; m < m_count; ++m) spill.Load(t, m, &voxels[m]);
    if (any) {
      core::ThrowIfInterrupted("while building the LiDAR map");
      const io::LidarScan scan = io::ReadLidarScan(dataset.scan_path(k));
      std::vector<const cv::Mat*> images(m_count, nullptr);
      for (size_t m = 0; m < m_count; ++m) {
        if (!poses[m][k].valid) continue;
        ++result.stats[m].scans_used;
        if (!(specs[m].colour && options.colour)) continue;
        const cv::Mat& image = panoramas[m]->Get(poses[m][k].frame);
        if (!image.empty() && image.cols == camera.width() && image.rows == camera.height()) images[m] = &image;
      }
      for (const pcl::PointXYZI& q : scan.points->points) {
        const Eigen::Vector3d p_in_cam = cam_from_lidar * Eigen::Vector3d(q.x, q.y, q.z);
        const double range = p_in_cam.norm();
        const bool out_of_range = range < options.min_range_m || range > options.max_range_m;
        const bool on_vehicle = !out_of_range && (p_in_cam.array() >= box_lo.array()).all() &&
                                (p_in_cam.array() <= box_hi.array()).all();
        for (size_t m = 0; m < m_count; ++m) {
          const ScanPose& pose = poses[m][k];
          if (!pose.valid) continue;
          LidarMapStats& st = result.stats[m];
          if (out_of_range || on_vehicle) {
            ++(out_of_range ? st.returns_range : st.returns_vehicle);
            continue;
          }
          std::array<std::uint8_t, 3> rgb = grey;
          Eigen::Vector2d uv;
          if (images[m] && camera.Project(Eigen::Vector3d(pose.pano_from_cam * p_in_cam), &uv)) {
            const int r = camera.Row(uv.y()), c = camera.Col(uv.x());
            if (usable.empty() || usable.size() != images[m]->size() || usable.at<std::uint8_t>(r, c) != 0) {
              const cv::Vec3b bgr = images[m]->at<cv::Vec3b>(r, c);
              rgb = {bgr[2], bgr[1], bgr[0]};
            }
          }
          voxels[m].Add(specs[m].build_from_world * (pose.world_from_cam * p_in_cam), rgb);
          ++st.returns_used;
        }
      }
      size_t held = 0;
      for (const VoxelAccumulator& v : voxels) held += v.NumVoxels();
      result.peak_voxels = std::max(result.peak_voxels, held);
    }
    flush(final_after[k], false);
    for (const Tile& t : leave_after[k])
      for (size_t m = 0; m < m_count; ++m) result.stats[m].voxels_spilled += spill.Save(t, m, &voxels[m]);
  }
  // Whatever is left (none, by the schedule) goes last, in tile order.
  std::set<Tile> left;
  for (const VoxelAccumulator& v : voxels)
    for (const Tile& t : v.Tiles()) left.insert(t);
  flush(std::vector<Tile>(left.begin(), left.end()), true);
  if (distance) {
    std::vector<Tile> all;
    for (const auto& [tile, k] : last_touch) all.push_back(tile);
    c2c.Measure(all, true);
    result.c2c = c2c.Result();
  }
  for (auto& w : writers)
    if (w) w->Commit();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  for (LidarMapStats& st : result.stats) st.seconds = seconds;
  return result;
}

PlyCloudWriter::PlyCloudWriter(std::filesystem::path path, std::string comment,
                               const geometry::Sim3d& out_from_points)
    : path_(std::move(path)),
      body_(path_.string() + ".body-" + std::to_string(::getpid())),
      comment_(std::move(comment)),
      out_from_points_(out_from_points),
      out_(body_, std::ios::binary | std::ios::trunc) {
  if (!out_) throw InputError(body_.string() + ": cannot open for writing");
}

PlyCloudWriter::~PlyCloudWriter() {
  out_.close();
  reader_.close();
  std::error_code ignored;
  std::filesystem::remove(body_, ignored);
}

void PlyCloudWriter::Add(const ColouredPoint& q) {
  // Little-endian hosts only (x86-64, arm64): the bytes are written as they are.
  char record[kRecordBytes];
  const Eigen::Vector3d p = out_from_points_ * q.p;
  std::memcpy(record, p.data(), 3 * sizeof(double));
  std::memcpy(record + 3 * sizeof(double), q.rgb.data(), 3);
  out_.write(record, sizeof(record));
  ++count_;
}

std::vector<Eigen::Vector3d> PlyCloudWriter::ReadBack(size_t first, size_t n) {
  HDPV_CHECK(first + n <= count_ && !committed_, "PlyCloudWriter::ReadBack beyond what was written");
  std::vector<Eigen::Vector3d> p(n);
  if (n == 0) return p;
  out_.flush();
  if (!reader_.is_open()) reader_.open(body_, std::ios::binary);
  reader_.clear();
  reader_.seekg(static_cast<std::streamoff>(first * kRecordBytes));
  char record[kRecordBytes];
  for (size_t i = 0; i < n; ++i) {
    reader_.read(record, sizeof(record));
    std::memcpy(p[i].data(), record, 3 * sizeof(double));
  }
  if (!out_ || !reader_) throw InputError(body_.string() + ": cannot read back what was written");
  return p;
}

void PlyCloudWriter::Commit() {
  HDPV_CHECK(!committed_, "PlyCloudWriter committed twice");
  out_.close();
  reader_.close();
  if (out_.fail()) throw InputError(body_.string() + ": write failed");
  std::ifstream body(body_, std::ios::binary);
  if (!body) throw InputError(body_.string() + ": cannot read back");
  core::WriteFileAtomically(path_, [&](std::ostream& out) {
    out << "ply\nformat binary_little_endian 1.0\ncomment " << comment_ << "\nelement vertex " << count_
        << "\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\nproperty uchar "
           "green\n"
           "property uchar blue\nend_header\n";
    if (count_ > 0) out << body.rdbuf();
  });
  committed_ = true;
}

void WriteCloudPly(const std::filesystem::path& path, const std::vector<ColouredPoint>& points,
                   const std::string& comment, const geometry::Sim3d& out_from_points) {
  PlyCloudWriter writer(path, comment, out_from_points);
  for (const ColouredPoint& q : points) writer.Add(q);
  writer.Commit();
}

}  // namespace hdpv::pipeline
