#include "hdpv/io/yuto_dataset.h"

#include <algorithm>
#include <iomanip>
#include <sstream>
#include <cmath>
#include <opencv2/imgcodecs.hpp>

#include "hdpv/core/config.h"
#include "hdpv/core/error.h"
#include "hdpv/core/fs.h"
#include "hdpv/core/logging.h"

namespace hdpv::io {
namespace fs = std::filesystem;

void DatasetOptions::Check() const {
  core::CheckOption(!path.empty(), "path", "must name the sequence folder");
  core::CheckOption(!images_dir.empty(), "images_dir", "must not be empty");
  core::CheckOption(!lidar_dir.empty(), "lidar_dir", "must not be empty");
  core::CheckOption(opk_convention == "rx_ry_rz" || opk_convention == "rz_ry_rx", "opk_convention",
                    "must be rx_ry_rz or rz_ry_rx, got '" + opk_convention + "'");
  core::CheckOption(extra_scans >= 0 && extra_scans <= 16, "extra_scans", "must be in [0, 16]");
  core::CheckOption(std::isfinite(max_scan_offset_s) && max_scan_offset_s > 0, "max_scan_offset_s",
                    "must be > 0");
  core::CheckOption(first_frame >= 0, "first_frame", "must be >= 0");
  core::CheckOption(last_frame == -1 || last_frame >= first_frame, "last_frame",
                    "must be -1 or >= first_frame");
  core::CheckOption(frame_step >= 1, "frame_step", "must be >= 1");
  core::CheckOption(on_bad_frame == "skip" || on_bad_frame == "fail", "on_bad_frame",
                    "must be skip or fail, got '" + on_bad_frame + "'");
}

struct YutoDataset::Impl {
  DatasetOptions options;
  fs::path root, images, depth_dir, moving_dir, gt_file;
  YutoCalibration calibration;
  geometry::Rigid3d cam_from_lidar;
  OpkConvention opk = OpkConvention::kRxRyRz;
  std::vector<GroundTruthRow> rows;        // selected
  std::vector<fs::path> scan_paths;        // sorted by time
  std::vector<std::int64_t> scan_times;
  std::vector<std::vector<size_t>> pairs;  // per frame: scan indices, nearest first
  std::vector<SkippedInput> skipped;       // left out by Open (on_bad_frame = skip)
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  int width = 0, height = 0;
};

namespace {

// Relative names in the options are below the sequence folder.
fs::path Below(const fs::path& root, const std::string& p) {
  const fs::path q(p);
  return q.is_absolute() ? q : root / q;
}

fs::path FindGroundTruth(const fs::path& root) {
  std::vector<fs::path> found;
  for (const auto& e : fs::directory_iterator(root)) {
    const std::string name = e.path().filename().string();
    if (e.is_regular_file() && name.rfind("GroundTruth", 0) == 0 && e.path().extension() == ".txt")
      found.push_back(e.path());
  }
  std::sort(found.begin(), found.end());
  if (found.empty())
    throw InputError(root.string() + ": no GroundTruth*.txt in the sequence folder; set dataset.ground_truth");
  if (found.size() > 1) {
    std::string list;
    for (const auto& f : found) list += "\n  " + f.string();
    throw InputError(root.string() + ": several GroundTruth*.txt; set dataset.ground_truth:" + list);
  }
  return found.front();
}

// A bad item: appended to `skipped` when given (on_bad_frame = skip), else
// an InputError naming it.
void Bad(std::vector<SkippedInput>* skipped, const std::string& item, const std::string& reason) {
  if (!skipped) throw InputError(item + ": " + reason + " (dataset.on_bad_frame is fail; skip goes on without it)");
  skipped->push_back({item, reason});
}

void ListScans(const fs::path& dir, std::vector<fs::path>* paths, std::vector<std::int64_t>* times,
               std::vector<SkippedInput>* skipped) {
  std::vector<std::pair<std::int64_t, fs::path>> scans;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file() || e.path().extension() != ".bin") continue;
    const std::optional<std::int64_t> t = ScanTimestampFromName(e.path());
    if (!t) {
      Bad(skipped, e.path().string(), "LiDAR scan name is not an integer timestamp (GPSTime * 1e9)");
      continue;
    }
    // Checked here so a truncated scan is known before any work, not hours in.
    const std::uintmax_t size = e.file_size();
    if (size % 16 != 0) {
      Bad(skipped, e.path().string(),
          "size " + std::to_string(size) + " bytes is not a multiple of 16 (float32 x y z intensity records)");
      continue;
    }
    scans.emplace_back(*t, e.path());
  }
  std::sort(scans.begin(), scans.end());
  for (size_t i = 0; i < scans.size(); ++i) {
    if (i > 0 && scans[i].first == times->back()) {
      Bad(skipped, scans[i].second.string(), "same timestamp as " + paths->back().string());
      continue;
    }
    times->push_back(scans[i].first);
    paths->push_back(std::move(scans[i].second));
  }
}

// Nearest scan to t_ns (ties: the earlier one), then up to `extra` before and after it.
std::vector<size_t> PairScans(const std::vector<std::int64_t>& times, double t_s, double max_offset_s,
                              int extra) {
  std::vector<size_t> out;
  if (times.empty()) return out;
  const double t_ns = t_s * 1e9;
  const auto it = std::lower_bound(times.begin(), times.end(), static_cast<std::int64_t>(std::llround(t_ns)));
  size_t best = static_cast<size_t>(it - times.begin());
  if (best == times.size() ||
      (best > 0 && std::abs(t_ns - double(times[best - 1])) <= std::abs(double(times[best]) - t_ns)))
    --best;
  if (std::abs(double(times[best]) - t_ns) > max_offset_s * 1e9) return out;
  out.push_back(best);
  const size_t lo = best >= size_t(extra) ? best - extra : 0;
  const size_t hi = std::min(times.size() - 1, best + extra);
  for (size_t j = lo; j <= hi; ++j)
    if (j != best) out.push_back(j);
  return out;
}

}  // namespace

YutoDataset YutoDataset::Open(const DatasetOptions& options) {
  try {
    options.Check();
  } catch (const core::OptionError& e) {
    throw InputError("dataset." + e.key() + ": " + e.reason());
  }
  auto d = std::make_unique<Impl>();
  d->options = options;
  d->opk = ParseOpkConvention(options.opk_convention);
  d->root = options.path;
  core::RequireDirectory(d->root, "sequence folder (dataset.path)");
  d->images = d->root / options.images_dir;
  core::RequireDirectory(d->images, "panorama folder (dataset.images_dir)");
  const fs::path lidar = d->root / options.lidar_dir;
  core::RequireDirectory(lidar, "LiDAR folder (dataset.lidar_dir)");
  d->depth_dir = d->root / "depth_gt";
  d->moving_dir = d->root / "moving_gt";

  const fs::path lcp = options.lcp.empty() ? FindCalibrationFile(d->root, "lcp") : Below(d->root, options.lcp);
  const fs::path ccp = options.ccp.empty() ? FindCalibrationFile(d->root, "ccp") : Below(d->root, options.ccp);
  core::RequireFile(lcp, "LiDAR calibration (dataset.lcp)");
  core::RequireFile(ccp, "camera calibration (dataset.ccp)");
  d->calibration = LoadYutoCalibration(lcp, ccp);
  d->cam_from_lidar = d->calibration.cam_from_lidar();
  HDPV_LOG_INFO("calibration: {} and {}", lcp.string(), ccp.string());

  d->gt_file = options.ground_truth.empty() ? FindGroundTruth(d->root) : Below(d->root, options.ground_truth);
  core::RequireFile(d->gt_file, "ground-truth file (dataset.ground_truth)");
  std::vector<SkippedInput>* skipped = options.on_bad_frame == "skip" ? &d->skipped : nullptr;
  const std::vector<GroundTruthRow> all = ReadGroundTruth(d->gt_file, skipped);
  const int n = static_cast<int>(all.size());
  if (options.first_frame >= n || options.last_frame >= n)
    throw InputError("dataset.first_frame/last_frame (" + std::to_string(options.first_frame) + ", " +
                     std::to_string(options.last_frame) + ") beyond the " + std::to_string(n) +
                     " rows of " + d->gt_file.string());
  const int last = options.last_frame < 0 ? n - 1 : options.last_frame;
  for (int i = options.first_frame; i <= last; i += options.frame_step) {
    // A frame's time must follow the previous one's: a repeated or earlier
    // GPSTime is a broken row (the motion model and the pairing need order).
    if (!d->rows.empty() && !(all[i].gps_time_s > d->rows.back().gps_time_s)) {
      std::ostringstream why;
      why << std::setprecision(16) << "GPSTime " << all[i].gps_time_s << " of " << all[i].stem
          << " does not follow the previous frame's " << d->rows.back().gps_time_s;
      Bad(skipped, d->gt_file.string() + " (row ImNum " + std::to_string(all[i].im_num) + ")", why.str());
      continue;
    }
    d->rows.push_back(all[i]);
  }
  d->origin = d->rows.front().east_north_height;

  ListScans(lidar, &d->scan_paths, &d->scan_times, skipped);
  if (d->scan_paths.empty()) HDPV_LOG_WARN("{}: no LiDAR scans; frames get none", lidar.string());
  size_t unpaired = 0, missing = 0;
  for (const GroundTruthRow& r : d->rows) {
    d->pairs.push_back(PairScans(d->scan_times, r.gps_time_s, options.max_scan_offset_s, options.extra_scans));
    if (d->pairs.back().empty()) {
      ++unpaired;
      if (!d->scan_paths.empty()) {
        std::ostringstream why;
        why << "no LiDAR scan within " << options.max_scan_offset_s << " s (tracked without LiDAR depth)";
        Bad(skipped, (d->images / (r.stem + ".jpg")).string(), why.str());
      }
    }
    if (!fs::is_regular_file(d->images / (r.stem + ".jpg"))) ++missing;
  }
  if (missing == d->rows.size())
    throw InputError(d->images.string() + ": none of the " + std::to_string(missing) +
                     " panoramas named in " + d->gt_file.string() + " exists (e.g. " +
                     d->rows.front().stem + ".jpg)");
  if (missing) HDPV_LOG_WARN("{}: {} of {} panoramas missing", d->images.string(), missing, d->rows.size());
  if (unpaired)
    HDPV_LOG_WARN("{} of {} frames have no LiDAR scan within {} s", unpaired, d->rows.size(),
                  options.max_scan_offset_s);

  // The released JPEGs are smaller than the size the ground truth names, so the
  // size comes from an image when one can be decoded.
  d->width = d->rows.front().img_w;
  d->height = d->rows.front().img_h;
  int tries = 0;
  for (const GroundTruthRow& r : d->rows) {
    const fs::path p = d->images / (r.stem + ".jpg");
    if (!fs::is_regular_file(p)) continue;
    const cv::Mat img = cv::imread(p.string(), cv::IMREAD_COLOR);
    if (!img.empty()) {
      d->width = img.cols;
      d->height = img.rows;
      break;
    }
    if (++tries == 3) break;
  }
  if (d->width <= 0 || d->height <= 0)
    throw InputError(d->gt_file.string() + ": no decodable panorama and no img_w/img_h to take the size from");
  HDPV_LOG_INFO("dataset {}: {} frames, {} scans, panorama {}x{}", d->root.string(), d->rows.size(),
                d->scan_paths.size(), d->width, d->height);
  return YutoDataset(std::move(d));
}

YutoDataset::YutoDataset(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
YutoDataset::~YutoDataset() = default;
YutoDataset::YutoDataset(YutoDataset&&) noexcept = default;
YutoDataset& YutoDataset::operator=(YutoDataset&&) noexcept = default;

size_t YutoDataset::size() const { return impl_->rows.size(); }
fs::path YutoDataset::depth_gt_dir() const { return impl_->depth_dir; }
bool YutoDataset::has_depth_gt() const { return fs::is_directory(impl_->depth_dir); }
const YutoCalibration& YutoDataset::calibration() const { return impl_->calibration; }
geometry::Rigid3d YutoDataset::cam_from_lidar() const { return impl_->cam_from_lidar; }
int YutoDataset::image_width() const { return impl_->width; }
int YutoDataset::image_height() const { return impl_->height; }
const std::vector<GroundTruthRow>& YutoDataset::rows() const { return impl_->rows; }
Eigen::Vector3d YutoDataset::origin_enh() const { return impl_->origin; }
fs::path YutoDataset::ground_truth_path() const { return impl_->gt_file; }

size_t YutoDataset::NumScans() const { return impl_->scan_paths.size(); }

std::vector<size_t> YutoDataset::ScansBetween(double from_s, double to_s) const {
  const std::vector<size_t> a = PairScans(impl_->scan_times, from_s, impl_->options.max_scan_offset_s, 0);
  const std::vector<size_t> b = PairScans(impl_->scan_times, to_s, impl_->options.max_scan_offset_s, 0);
  std::vector<size_t> out;
  if (a.empty() || b.empty() || b[0] < a[0]) return out;
  for (size_t k = a[0]; k <= b[0]; ++k) out.push_back(k);
  return out;
}

std::int64_t YutoDataset::scan_timestamp_ns(size_t k) const {
  HDPV_CHECK(k < NumScans(), "scan " << k << " of " << NumScans());
  return impl_->scan_times[k];
}

fs::path YutoDataset::scan_path(size_t k) const {
  HDPV_CHECK(k < NumScans(), "scan " << k << " of " << NumScans());
  return impl_->scan_paths[k];
}

const std::vector<SkippedInput>& YutoDataset::skipped_at_open() const { return impl_->skipped; }

fs::path YutoDataset::image_path(size_t i) const {
  HDPV_CHECK(i < size(), "frame " << i << " of " << size());
  return impl_->images / (impl_->rows[i].stem + ".jpg");
}

std::vector<geometry::Rigid3d> YutoDataset::GroundTruthPoses() const {
  std::vector<geometry::Rigid3d> poses;
  poses.reserve(size());
  for (const GroundTruthRow& r : impl_->rows) {
    poses.emplace_back(OpkToRotation(r.omega_deg, r.phi_deg, r.kappa_deg, impl_->opk),
                       Eigen::Vector3d(r.east_north_height - impl_->origin));
  }
  return poses;
}

std::vector<double> YutoDataset::Timestamps() const {
  std::vector<double> t;
  t.reserve(size());
  for (const GroundTruthRow& r : impl_->rows) t.push_back(r.gps_time_s);
  return t;
}

std::optional<Frame> YutoDataset::Load(size_t i, std::string* error) const {
  HDPV_CHECK(i < size(), "frame " << i << " of " << size());
  const GroundTruthRow& r = impl_->rows[i];
  const fs::path img_path = image_path(i);
  const auto fail = [&](const std::string& why) -> std::optional<Frame> {
    if (error) *error = img_path.string() + ": " + why;
    return std::nullopt;
  };
  if (!fs::is_regular_file(img_path)) return fail("panorama not found");
  Frame f;
  f.image = cv::imread(img_path.string(), cv::IMREAD_COLOR);
  if (f.image.empty()) return fail("cannot read or decode image");
  if (f.image.cols != impl_->width || f.image.rows != impl_->height)
    return fail("size " + std::to_string(f.image.cols) + "x" + std::to_string(f.image.rows) +
                " differs from the sequence's " + std::to_string(impl_->width) + "x" +
                std::to_string(impl_->height));
  f.index = i;
  f.timestamp_s = r.gps_time_s;
  f.stem = r.stem;
  f.world_from_cam_gt = geometry::Rigid3d(OpkToRotation(r.omega_deg, r.phi_deg, r.kappa_deg, impl_->opk),
                                          Eigen::Vector3d(r.east_north_height - impl_->origin));
  for (size_t s : impl_->pairs[i]) f.scans.push_back(ReadLidarScan(impl_->scan_paths[s]));
  const fs::path depth = impl_->depth_dir / (r.stem + ".png");
  if (fs::is_regular_file(depth)) {
    f.depth_gt = ReadDepthPng(depth);
    if (f.depth_gt.size() != f.image.size())
      throw InputError(depth.string() + ": depth size differs from its panorama " + img_path.string());
  }
  const fs::path moving = impl_->moving_dir / (r.stem + ".png");
  if (fs::is_regular_file(moving)) {
    f.moving_gt = cv::imread(moving.string(), cv::IMREAD_GRAYSCALE);
    if (f.moving_gt.empty()) throw InputError(moving.string() + ": cannot read or decode the moving-object mask");
    if (f.moving_gt.size() != f.image.size())
      throw InputError(moving.string() + ": mask size differs from its panorama " + img_path.string());
  }
  return f;
}

}  // namespace hdpv::io
