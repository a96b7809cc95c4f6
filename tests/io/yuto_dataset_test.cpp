#include "hdpv/io/yuto_dataset.h"

#include <gtest/gtest.h>

#include <tuple>

#include <cmath>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "hdpv/core/config.h"
#include "hdpv/core/error.h"
#include "io_test_util.h"

namespace hdpv::io {
namespace {
namespace fs = std::filesystem;

using testing::ExpectInputError;
using testing::kCalib;


Cloud MakeCloud(std::initializer_list<std::array<float, 4>> pts) {
  Cloud c;
  for (const auto& p : pts) {
    pcl::PointXYZI q;
    q.x = p[0];
    q.y = p[1];
    q.z = p[2];
    q.intensity = p[3];
    c.push_back(q);
  }
  return c;
}

// A three-frame sequence in the YUTO layout, calibration copied from param_b.
// Frame times 100.0, 100.5, 101.05 s; scans at 99.9, 100.02, 100.3, 100.55, 100.8, 102.0 s.
struct Sequence {
  fs::path root;
  static constexpr int kW = 64, kH = 32;
  const double frame_t[3] = {100.0, 100.5, 101.05};
  const std::int64_t scan_ns[6] = {99900000000, 100020000000, 100300000000,
                                   100550000000, 100800000000, 102000000000};
  const Eigen::Vector3d enh[3] = {{630000.5, 4850000.25, 180.0}, {630003.5, 4850004.25, 180.5},
                                  {630006.0, 4850010.0, 181.0}};
  const double opk[3][3] = {{1, 2, 30}, {-3, 4, 45}, {0.5, -1, 90}};

  Sequence() {
    root = fs::temp_directory_path() / ("hdpv_io_seq_" + std::to_string(std::random_device()()));
    fs::create_directories(root / "PanoramicImages");
    fs::create_directories(root / "LidarData");
    fs::create_directories(root / "Calibration files");
    fs::copy_file(kCalib / "param_b" / "lidar.lcp", root / "Calibration files" / "lidar.lcp");
    fs::copy_file(kCalib / "param_b" / "camera.ccp", root / "Calibration files" / "camera.ccp");
    std::vector<GroundTruthRow> rows;
    for (int i = 0; i < 3; ++i) {
      GroundTruthRow r;
      r.im_num = i + 1;
      r.gps_time_s = frame_t[i];
      r.stem = "pano_" + std::to_string(i);
      r.east_north_height = enh[i];
      r.omega_deg = opk[i][0];
      r.phi_deg = opk[i][1];
      r.kappa_deg = opk[i][2];
      r.img_h = 4000;  // as in the real files: the size of the source tif, not of the JPEG
      r.img_w = 8000;
      rows.push_back(r);
      cv::Mat img(kH, kW, CV_8UC3, cv::Scalar(10 * i, 100, 200));
      cv::imwrite((root / "PanoramicImages" / (r.stem + ".jpg")).string(), img);
    }
    WriteGroundTruth(root / "GroundTruth_LBP_HQ_WGS_84_UTM___zone_17N_s.txt", rows);
    for (int s = 0; s < 6; ++s) {
      // Scan s holds s + 1 points so the tests can tell scans apart.
      Cloud c;
      for (int k = 0; k <= s; ++k) c += MakeCloud({{float(k), 1.0f, 2.0f, float(s)}});
      WriteLidarScan(root / "LidarData" / (std::to_string(scan_ns[s]) + ".bin"), c);
    }
  }
  ~Sequence() {
    std::error_code ec;
    fs::remove_all(root, ec);
  }
  DatasetOptions Options() const {
    DatasetOptions o;
    o.path = root.string();
    return o;
  }
  void WriteFile(const std::string& rel, const std::string& bytes) const {
    std::ofstream(root / rel, std::ios::binary) << bytes;
  }
};

TEST(YutoDataset, OpensAndPairsNearestScans) {
  Sequence seq;
  const YutoDataset d = YutoDataset::Open(seq.Options());
  ASSERT_EQ(d.size(), 3u);
  EXPECT_EQ(d.image_width(), Sequence::kW);
  EXPECT_EQ(d.image_height(), Sequence::kH);
  EXPECT_EQ(d.calibration().lcp_path, seq.root / "Calibration files" / "lidar.lcp");
  EXPECT_EQ(d.Timestamps(), std::vector<double>({100.0, 100.5, 101.05}));

  std::string err;
  const std::optional<Frame> f0 = d.Load(0, &err);
  ASSERT_TRUE(f0) << err;
  EXPECT_EQ(f0->image.type(), CV_8UC3);
  EXPECT_EQ(f0->stem, "pano_0");
  ASSERT_EQ(f0->scans.size(), 1u);
  EXPECT_EQ(f0->scans[0].timestamp_ns, seq.scan_ns[1]);  // 100.02 is nearest to 100.0
  EXPECT_EQ(f0->scans[0].points->size(), 2u);
  EXPECT_TRUE(f0->depth_gt.empty());

  const std::optional<Frame> f1 = d.Load(1, &err);
  ASSERT_TRUE(f1) << err;
  ASSERT_EQ(f1->scans.size(), 1u);
  EXPECT_EQ(f1->scans[0].timestamp_ns, seq.scan_ns[3]);
  // 101.05 s is 0.25 s from the nearest scan (100.8): beyond max_scan_offset_s = 0.2.
  const std::optional<Frame> f2 = d.Load(2, &err);
  ASSERT_TRUE(f2) << err;
  EXPECT_TRUE(f2->scans.empty());

  DatasetOptions o = seq.Options();
  o.max_scan_offset_s = 0.3;
  o.extra_scans = 1;
  const YutoDataset d2 = YutoDataset::Open(o);
  const std::optional<Frame> g0 = d2.Load(0, &err);
  ASSERT_TRUE(g0);
  ASSERT_EQ(g0->scans.size(), 3u);  // nearest, then the previous and next in time order
  EXPECT_EQ(g0->scans[0].timestamp_ns, seq.scan_ns[1]);
  EXPECT_EQ(g0->scans[1].timestamp_ns, seq.scan_ns[0]);
  EXPECT_EQ(g0->scans[2].timestamp_ns, seq.scan_ns[2]);
  const std::optional<Frame> g2 = d2.Load(2, &err);
  ASSERT_EQ(g2->scans.size(), 3u);
  EXPECT_EQ(g2->scans[0].timestamp_ns, seq.scan_ns[4]);
  EXPECT_EQ(g2->scans[1].timestamp_ns, seq.scan_ns[3]);
  EXPECT_EQ(g2->scans[2].timestamp_ns, seq.scan_ns[5]);
}

// The scans across a gap (tracking.lidar_bridge): from the one nearest the
// first time to the one nearest the second, each within max_scan_offset_s.
TEST(YutoDataset, ScansBetweenTwoTimes) {
  Sequence seq;
  const YutoDataset d = YutoDataset::Open(seq.Options());
  EXPECT_EQ(d.ScansBetween(100.0, 100.5), std::vector<size_t>({1, 2, 3}));
  EXPECT_EQ(d.ScansBetween(100.0, 100.0), std::vector<size_t>({1}));
  EXPECT_EQ(d.scan_timestamp_ns(d.ScansBetween(99.9, 100.3).back()), seq.scan_ns[2]);
  EXPECT_TRUE(d.ScansBetween(100.5, 100.0).empty());   // backwards
  EXPECT_TRUE(d.ScansBetween(100.0, 101.05).empty());  // no scan within 0.2 s of 101.05
}

TEST(YutoDataset, GroundTruthPosesInLocalFrame) {
  Sequence seq;
  const YutoDataset d = YutoDataset::Open(seq.Options());
  const std::vector<geometry::Rigid3d> poses = d.GroundTruthPoses();
  ASSERT_EQ(poses.size(), 3u);
  EXPECT_EQ(d.origin_enh(), seq.enh[0]);
  for (int i = 0; i < 3; ++i) {
    // East/north/height minus the first row; the default convention Rx(o) Ry(p) Rz(k).
    const Eigen::Vector3d t = seq.enh[i] - seq.enh[0];
    EXPECT_NEAR((poses[i].translation - t).norm(), 0, 1e-9);
    const double deg = M_PI / 180;
    const Eigen::Matrix3d r = (Eigen::AngleAxisd(seq.opk[i][0] * deg, Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(seq.opk[i][1] * deg, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(seq.opk[i][2] * deg, Eigen::Vector3d::UnitZ()))
                                  .toRotationMatrix();
    EXPECT_NEAR((poses[i].rotation.toRotationMatrix() - r).norm(), 0, 1e-12);
    std::string err;
    const auto f = d.Load(i, &err);
    ASSERT_TRUE(f->world_from_cam_gt);
    EXPECT_NEAR((f->world_from_cam_gt->translation - t).norm(), 0, 1e-9);
  }
  EXPECT_EQ(poses[0].translation, Eigen::Vector3d::Zero());

  // Selection: the local origin is the first selected row.
  DatasetOptions o = seq.Options();
  o.first_frame = 1;
  o.frame_step = 5;
  o.opk_convention = "rz_ry_rx";
  const YutoDataset sel = YutoDataset::Open(o);
  ASSERT_EQ(sel.size(), 1u);
  EXPECT_EQ(sel.rows()[0].stem, "pano_1");
  EXPECT_EQ(sel.origin_enh(), seq.enh[1]);
  EXPECT_NEAR((sel.GroundTruthPoses()[0].rotation.toRotationMatrix() -
               OpkToRotation(-3, 4, 45, OpkConvention::kRzRyRx)).norm(), 0, 1e-12);
  o.first_frame = 0;
  o.last_frame = 3;
  o.frame_step = 1;
  EXPECT_CONTAINS(ExpectInputError([&] { YutoDataset::Open(o); }), "last_frame");
}

TEST(YutoDataset, LoadsGroundTruthDepthWhenPresent) {
  Sequence seq;
  cv::Mat depth(Sequence::kH, Sequence::kW, CV_32F, cv::Scalar(0));
  depth.at<float>(3, 4) = 12.345f;
  depth.at<float>(10, 20) = 1.0f;
  fs::create_directories(seq.root / "depth_gt");
  WriteDepthPng(seq.root / "depth_gt" / "pano_1.png", depth);
  const YutoDataset d = YutoDataset::Open(seq.Options());
  std::string err;
  EXPECT_TRUE(d.Load(0, &err)->depth_gt.empty());
  const cv::Mat got = d.Load(1, &err)->depth_gt;
  ASSERT_EQ(got.type(), CV_32F);
  EXPECT_NEAR(got.at<float>(3, 4), 12.345, 1e-6);
  EXPECT_EQ(got.at<float>(10, 20), 1.0f);
  EXPECT_EQ(got.at<float>(0, 0), 0.0f);
}

TEST(YutoDataset, LoadsTheMovingObjectMaskWhenPresent) {
  Sequence seq;
  cv::Mat mask(Sequence::kH, Sequence::kW, CV_8U, cv::Scalar(0));
  mask.at<std::uint8_t>(3, 4) = 255;
  fs::create_directories(seq.root / "moving_gt");
  ASSERT_TRUE(cv::imwrite((seq.root / "moving_gt" / "pano_1.png").string(), mask));
  cv::Mat wrong(Sequence::kH + 1, Sequence::kW, CV_8U, cv::Scalar(0));
  ASSERT_TRUE(cv::imwrite((seq.root / "moving_gt" / "pano_2.png").string(), wrong));
  const YutoDataset d = YutoDataset::Open(seq.Options());
  std::string err;
  EXPECT_TRUE(d.Load(0, &err)->moving_gt.empty());
  const cv::Mat got = d.Load(1, &err)->moving_gt;
  ASSERT_EQ(got.type(), CV_8U);
  EXPECT_EQ(cv::countNonZero(got), 1);
  EXPECT_EQ(got.at<std::uint8_t>(3, 4), 255);
  const std::string why = ExpectInputError([&] { d.Load(2, &err); });
  EXPECT_CONTAINS(why, "moving_gt");
  EXPECT_CONTAINS(why, "pano_2.png");
}

TEST(YutoDataset, UndecodableImageIsAnExpectedFailure) {
  Sequence seq;
  seq.WriteFile("PanoramicImages/pano_1.jpg", "not a jpeg");
  const YutoDataset d = YutoDataset::Open(seq.Options());
  std::string err;
  EXPECT_TRUE(d.Load(0, &err));
  EXPECT_FALSE(d.Load(1, &err));
  EXPECT_CONTAINS(err, "pano_1.jpg");
  EXPECT_CONTAINS(err, "decode");
  fs::remove(seq.root / "PanoramicImages" / "pano_2.jpg");
  err.clear();
  EXPECT_FALSE(d.Load(2, &err));
  EXPECT_CONTAINS(err, "pano_2.jpg");
  // An image of another size than the sequence's is rejected, not silently used.
  cv::imwrite((seq.root / "PanoramicImages" / "pano_2.jpg").string(), cv::Mat(8, 16, CV_8UC3));
  EXPECT_FALSE(d.Load(2, &err));
  EXPECT_CONTAINS(err, "differs");
}

TEST(YutoDataset, MissingFoldersAndFilesAreNamed) {
  {
    Sequence seq;
    fs::remove_all(seq.root / "PanoramicImages");
    EXPECT_CONTAINS(ExpectInputError([&] { YutoDataset::Open(seq.Options()); }), "PanoramicImages");
  }
  {
    Sequence seq;
    fs::remove_all(seq.root / "LidarData");
    EXPECT_CONTAINS(ExpectInputError([&] { YutoDataset::Open(seq.Options()); }), "LidarData");
  }
  {
    Sequence seq;
    fs::remove(seq.root / "Calibration files" / "lidar.lcp");
    EXPECT_CONTAINS(ExpectInputError([&] { YutoDataset::Open(seq.Options()); }), "lcp");
    DatasetOptions o = seq.Options();
    o.lcp = (kCalib / "param_a" / "lidar.lcp").string();  // explicit absolute path
    EXPECT_EQ(YutoDataset::Open(o).calibration().lcp_path, kCalib / "param_a" / "lidar.lcp");
  }
  {
    Sequence seq;
    fs::remove(seq.root / "GroundTruth_LBP_HQ_WGS_84_UTM___zone_17N_s.txt");
    EXPECT_CONTAINS(ExpectInputError([&] { YutoDataset::Open(seq.Options()); }), "GroundTruth");
  }
  {
    Sequence seq;
    for (int i = 0; i < 3; ++i) fs::remove(seq.root / "PanoramicImages" / ("pano_" + std::to_string(i) + ".jpg"));
    EXPECT_CONTAINS(ExpectInputError([&] { YutoDataset::Open(seq.Options()); }), "pano_0.jpg");
  }
  DatasetOptions o;
  o.path = "/nonexistent/hdpv/seq";
  EXPECT_CONTAINS(ExpectInputError([&] { YutoDataset::Open(o); }), "/nonexistent/hdpv/seq");
}

// on_bad_frame = fail: a truncated or misnamed scan stops Open, naming it;
// skip (the default): Open leaves it out and lists it.
TEST(YutoDataset, BadScansAndCalibrationFailAtOpen) {
  for (const auto& [name, bytes, reason] :
       {std::tuple<const char*, size_t, const char*>{"LidarData/12345.bin", 17, "multiple of 16"},
        {"LidarData/scan_a.bin", 16, "not an integer timestamp"}}) {
    Sequence seq;
    seq.WriteFile(name, std::string(bytes, '\0'));
    DatasetOptions o = seq.Options();
    o.on_bad_frame = "fail";
    const std::string msg = ExpectInputError([&] { YutoDataset::Open(o); });
    EXPECT_CONTAINS(msg, std::filesystem::path(name).filename().string());
    EXPECT_CONTAINS(msg, reason);
    EXPECT_CONTAINS(msg, "on_bad_frame");
    o.on_bad_frame = "skip";
    const YutoDataset d = YutoDataset::Open(o);
    EXPECT_EQ(d.NumScans(), 6u) << name;  // the fixture's own scans
    bool listed = false;
    for (const SkippedInput& s : d.skipped_at_open())
      listed = listed || (s.item.find(std::filesystem::path(name).filename().string()) != std::string::npos &&
                          s.reason.find(reason) != std::string::npos);
    EXPECT_TRUE(listed) << name;
  }
  {
    Sequence seq;
    seq.WriteFile("Calibration files/camera.ccp", "<boost_serialization><Camera>");
    const std::string msg = ExpectInputError([&] { YutoDataset::Open(seq.Options()); });
    EXPECT_CONTAINS(msg, "camera.ccp");
    EXPECT_CONTAINS(msg, "malformed XML");
  }
}

TEST(DatasetOptions, CheckNamesTheKey) {
  const auto key_of = [](const DatasetOptions& o) -> std::string {
    try {
      o.Check();
    } catch (const core::OptionError& e) {
      return e.key();
    }
    return "";
  };
  DatasetOptions o;
  EXPECT_EQ(key_of(o), "path");
  o.path = "x";
  EXPECT_EQ(key_of(o), "");
  DatasetOptions b = o;
  b.frame_step = 0;
  EXPECT_EQ(key_of(b), "frame_step");
  b = o;
  b.opk_convention = "xyz";
  EXPECT_EQ(key_of(b), "opk_convention");
  b = o;
  b.extra_scans = -1;
  EXPECT_EQ(key_of(b), "extra_scans");
  b = o;
  b.max_scan_offset_s = 0;
  EXPECT_EQ(key_of(b), "max_scan_offset_s");
  b = o;
  b.first_frame = -2;
  EXPECT_EQ(key_of(b), "first_frame");
  b = o;
  b.first_frame = 5;
  b.last_frame = 4;
  EXPECT_EQ(key_of(b), "last_frame");
  b = o;
  b.images_dir = "";
  EXPECT_EQ(key_of(b), "images_dir");
  // Open reports the key too.
  b = o;
  b.frame_step = 0;
  EXPECT_CONTAINS(ExpectInputError([&] { YutoDataset::Open(b); }), "dataset.frame_step");
}

}  // namespace
}  // namespace hdpv::io
