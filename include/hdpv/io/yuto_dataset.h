#pragma once
// A YUTO-layout sequence on disk (../shared/yuto/README.md), read lazily:
// opening parses the ground truth and lists the scans; pixels and points are
// read only when a frame is loaded.
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <array>
#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hdpv/geometry/rigid3.h"
#include "hdpv/io/yuto_calibration.h"

namespace hdpv::io {

// Config section "dataset".
struct DatasetOptions {
  std::string path;                   // the sequence folder (required)
  std::string lcp;                    // explicit lidar.lcp (absolute or relative to path); empty: search below path
  std::string ccp;                    // explicit camera.ccp (absolute or relative to path); empty: search below path
  std::string images_dir = "PanoramicImages";
  std::string lidar_dir = "LidarData";
  std::string ground_truth;           // file (absolute or relative to path); empty: the single GroundTruth*.txt in path
  std::string opk_convention = "rx_ry_rz";
  int extra_scans = 0;                // also pair this many previous and next scans
  double max_scan_offset_s = 0.2;     // nearest scan further than this: frame has no scan
  int first_frame = 0;
  int last_frame = -1;                // inclusive; -1 = to the end
  int frame_step = 1;
  // Input broken in the middle of a sequence (a ground-truth row that cannot
  // be parsed, duplicated or non-monotonic timestamps, a truncated or
  // misnamed scan, a frame without a scan, an image that cannot be decoded,
  // non-finite scan records): "skip" names it in the log, counts it in
  // metrics.json and goes on without it; "fail" stops with an InputError
  // naming it. What makes the whole run meaningless (no calibration, no
  // images, no rows) fails either way.
  std::string on_bad_frame = "skip";

  template <class V>
  void VisitFields(V& v) {
    v.Field("path", path, "sequence folder (YUTO layout)");
    v.Field("lcp", lcp, "lidar.lcp; empty: the single *.lcp below path");
    v.Field("ccp", ccp, "camera.ccp; empty: the single *.ccp below path");
    v.Field("images_dir", images_dir, "panorama folder below path");
    v.Field("lidar_dir", lidar_dir, "LiDAR scan folder below path");
    v.Field("ground_truth", ground_truth, "ground-truth file; empty: the single GroundTruth*.txt");
    v.Field("opk_convention", opk_convention, "rx_ry_rz or rz_ry_rx (R_world_from_camera)");
    v.Field("extra_scans", extra_scans, "previous/next scans paired with each frame besides the nearest");
    v.Field("max_scan_offset_s", max_scan_offset_s, "max |t_scan - t_frame| for pairing");
    v.Field("first_frame", first_frame, "first frame index used");
    v.Field("last_frame", last_frame, "last frame index used (inclusive), -1 = end");
    v.Field("frame_step", frame_step, "use every n-th frame");
    v.Field("on_bad_frame", on_bad_frame, "skip | fail: broken input in the middle of a sequence");
  }
  void Check() const;
};

// One row of GroundTruth_*.txt (16 columns).
struct GroundTruthRow {
  int im_num = 0;
  double gps_time_s = 0;
  std::string stem;                       // Filename without ".tif"
  Eigen::Vector3d east_north_height = Eigen::Vector3d::Zero();
  double omega_deg = 0, phi_deg = 0, kappa_deg = 0;
  int img_h = 0, img_w = 0;
};

// An input item left out under dataset.on_bad_frame = skip.
struct SkippedInput {
  std::string item;    // file, or file:line
  std::string reason;
};

// Parses the whole file; InputError "<file>:<line>: ..." on a bad row (column
// count other than 16, a non-numeric value in a column we use) or when it has
// no rows. With `skipped`, a bad row is appended there and left out instead. The first line is skipped when it is a header (first token not a
// number). Columns Cam, CamImNm, Rotate, Error and Index are not interpreted.
std::vector<GroundTruthRow> ReadGroundTruth(const std::filesystem::path& file,
                                            std::vector<SkippedInput>* skipped = nullptr);
// Writes rows in the same 16-column layout (header line, Filename = stem + ".tif",
// uninterpreted columns 0), atomically. For the simulator and tests.
void WriteGroundTruth(const std::filesystem::path& file, const std::vector<GroundTruthRow>& rows);

using Cloud = pcl::PointCloud<pcl::PointXYZI>;

struct LidarScan {
  std::int64_t timestamp_ns = 0;     // file name: GPSTime * 1e9
  std::filesystem::path path;
  Cloud::Ptr points;                 // LiDAR sensor frame; NaN/inf dropped
  size_t dropped_non_finite = 0;
};

// Reads float32 x y z intensity records (little-endian). InputError naming the
// file when its size is not a multiple of 16 bytes or it cannot be read.
// Records with any non-finite field are dropped and counted. timestamp_ns is
// taken from the file name when it is an integer, else 0.
LidarScan ReadLidarScan(const std::filesystem::path& bin);
// Every record of a .bin scan, in file order, non-finite ones included.
// InputError as ReadLidarScan.
std::vector<std::array<float, 4>> ReadLidarRecords(const std::filesystem::path& bin);
// The integer timestamp of a "<digits>.bin" name; nullopt for any other name.
std::optional<std::int64_t> ScanTimestampFromName(const std::filesystem::path& bin);
// Writes float32 x y z intensity records, atomically.
void WriteLidarScan(const std::filesystem::path& bin, const Cloud& points);

// The reference projection (YutoCalibration::cam_from_lidar, ReferenceProject)
// of scan records into a width x height panorama, one result per record in
// input order. Records with a non-finite field, and points at the camera
// centre, give u = v = range_m = NaN and valid = false.
struct ProjectedRecord {
  double u = 0, v = 0, range_m = 0;  // range_m: norm of the point in the camera frame
  bool valid = false;
};
std::vector<ProjectedRecord> ProjectRecords(const std::vector<std::array<float, 4>>& records,
                                            const YutoCalibration& calibration, int width, int height);

struct Frame {
  size_t index = 0;                  // position in the sequence (after first/last/step)
  double timestamp_s = 0;            // GPSTime
  std::string stem;
  cv::Mat image;                     // BGR, CV_8UC3
  std::vector<LidarScan> scans;      // nearest first, then the extra ones in time order;
                                     // empty when no scan is within max_scan_offset_s
  std::optional<geometry::Rigid3d> world_from_cam_gt;  // local frame (first position subtracted)
  cv::Mat depth_gt;                  // CV_32F metres along the ray, 0 = none; empty if absent
  // moving_gt/<stem>.png (our simulator's, with traffic): CV_8U, 255 where
  // a moving car or pedestrian is seen; empty if absent. For evaluation only.
  cv::Mat moving_gt;
};

class YutoDataset {
 public:
  // Validates the layout (folders, calibration, ground truth, scan names)
  // before any work; InputError naming what is missing or malformed.
  static YutoDataset Open(const DatasetOptions& options);

  size_t size() const;
  const YutoCalibration& calibration() const;
  geometry::Rigid3d cam_from_lidar() const;
  // Size of the panoramas on disk: the first selected image that decodes (read
  // once at Open), else the ground truth's img_w / img_h. Load() rejects a frame
  // whose image has another size.
  int image_width() const;
  int image_height() const;
  const std::vector<GroundTruthRow>& rows() const;  // the selected frames' rows
  // The depth_gt folder (our simulator's extension) and whether it exists.
  std::filesystem::path depth_gt_dir() const;
  bool has_depth_gt() const;
  // Ground-truth world_from_cam of every selected frame, local frame.
  std::vector<geometry::Rigid3d> GroundTruthPoses() const;
  std::vector<double> Timestamps() const;
  // East/North/Height of the first selected frame, subtracted to get the local frame.
  Eigen::Vector3d origin_enh() const;
  // Paths used (for logging and reports).
  std::filesystem::path image_path(size_t i) const;
  std::filesystem::path ground_truth_path() const;

  // Every scan of LidarData/, sorted by time (not only those paired with a
  // selected frame): the registered LiDAR map uses them all.
  size_t NumScans() const;
  // Scan indices from the scan nearest from_s to the scan nearest to_s, in
  // time order (each within max_scan_offset_s of its time, else none).
  std::vector<size_t> ScansBetween(double from_s, double to_s) const;
  std::int64_t scan_timestamp_ns(size_t k) const;
  std::filesystem::path scan_path(size_t k) const;
  // What Open left out under on_bad_frame = skip (ground-truth rows, scans,
  // frames without a scan), in the order found.
  const std::vector<SkippedInput>& skipped_at_open() const;

  // Loads frame i. Returns nullopt and fills *error (naming the file) when its
  // image is missing, cannot be decoded or has another size than the sequence:
  // the caller logs, counts and goes on. Scan sizes are checked by Open; a scan
  // or depth_gt file that still cannot be read throws InputError naming it.
  std::optional<Frame> Load(size_t i, std::string* error) const;

  // Inner state kept behind a pointer so the dataset is cheap to move.
  struct Impl;
  ~YutoDataset();
  YutoDataset(YutoDataset&&) noexcept;
  YutoDataset& operator=(YutoDataset&&) noexcept;

 private:
  explicit YutoDataset(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// depth_gt/<stem>.png: 16-bit, millimetres along the ray, 0 = no return.
// Read: InputError naming the file unless it is a single-channel 16-bit PNG.
cv::Mat ReadDepthPng(const std::filesystem::path& png);          // -> CV_32F metres
// Write (atomically): depth_m is CV_32F or CV_64F, one channel; rounded to mm;
// values <= 0, non-finite or above 65.535 m are written as 0 (no return).
void WriteDepthPng(const std::filesystem::path& png, const cv::Mat& depth_m);

}  // namespace hdpv::io
